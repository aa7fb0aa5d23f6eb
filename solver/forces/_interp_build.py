"""Build of the ``interpolator`` grid (docs/interpolator.md):

    python -m solver.forces.interpolator build [--out PATH] [--grid NY NR NA] [--workers 2]

Reynolds forces and minimum film at every node of the barrel grid
(:class:`solver.forces.interpolator.BarrelGrid`; the polar nodes s = 0 once per y, the
y = 0 nodes once for both blocks) and the 3×3 linearization (:func:`solver.thrust.linearize`)
at equidistant equilibrium positions of the aligned collar (the load path). The work goes
through the one parallel runner (:func:`solver.doe.runner.run_chunks`: ``--workers``
single-threaded processes, a tqdm bar, finished chunks kept in ``<out>.parts`` so that
Ctrl-C and a rerun of the same command resume); the result is deterministic (fixed nodes,
fixed chunks, every state solved from the same start). A node without a converged solution
stops the build with an error naming it (lower ``--tilt-fraction``).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver.collar import FORCE_UNITS, FORCES, STATE
from solver.forces.base import FILM, NOT_CONVERGED, OK
from solver.forces.interpolator import (
    DAMPING_WEIGHT_POWER,
    FORMAT,
    STATIC_WEIGHT_POWER,
    VERSION,
    BarrelGrid,
    InterpolatorError,
    RateAxis,
    bearing_sha256,
    default_path,
    write_interpolator,
)
from solver.status import Status

DEFAULT_GRID = (41, 17, 24)  #: NY (y levels, odd), NR (s levels), NA (alpha levels)
DEFAULT_TILT_FRACTION = 0.97  #: of the barrel's tilt limit (the direct pads reach the rim)
DEFAULT_DAMPING_NODES = 65  #: equilibria on the aligned load path (5 µm apart)
DEFAULT_RATE_GRID = (17, 7, 8)  #: NY NR NA of the rate tables (coarser than the forces')
DEFAULT_RATE_LEVELS = 3  #: squeeze-rate levels per sign of ydot (plus ydot = 0)
NODES_PER_RATE_CHUNK = 8  #: x (2 levels + 1) solves with exact gradients, ~1 s a chunk
Y_MAX_M = 160e-6  #: SPEC §3 barrel
YDOT_MAX_M_S = 0.4  #: rate ranges the damping fit is used in (SPEC §3)
TILT_RATE_MAX_RAD_S = 0.15
STATES_PER_CHUNK = 64  #: ~0.5 s of Reynolds per chunk; an interruption loses little
Y_PER_DAMPING_CHUNK = 4  #: linearizations per chunk
SPEED_RPM = 3600.0  #: the machine's constant speed (SPEC §1)


@dataclass(frozen=True)
class BuildResult:
    status: Status
    message: str
    path: Path | None
    n_states: int
    n_linearizations: int
    wall_s: float
    workers: int
    n_rate_states: int = 0


def unique_nodes(grid: BarrelGrid) -> tuple[np.ndarray, np.ndarray]:
    """The distinct node states (M, 3) and the index of every node among them,
    (2, n_a, n_s, n_alpha): the s = 0 nodes of one (block, a) are one state, and block 0
    at a = 0 (y = 0) is block 1's."""
    nodes = grid.node_states()
    index = np.empty(grid.shape, np.intp)
    rows: list[np.ndarray] = []
    count = 0
    for b in (1, 0):  # block 1 first: it owns y = 0
        for i in range(grid.n_a):
            if b == 0 and i == 0:
                index[0, 0] = index[1, 0]
                continue
            index[b, i, 0, :] = count
            rows.append(nodes[b, i, 0, :1])
            count += 1
            k = grid.n_alpha * (grid.n_s - 1)
            index[b, i, 1:, :] = (count + np.arange(k)).reshape(grid.n_s - 1, grid.n_alpha)
            rows.append(nodes[b, i, 1:].reshape(-1, 3))
            count += k
    return np.concatenate(rows), index


def _continued(spec, state, speed_rad_s, prev, depth: int = 0):
    """Reynolds at ``state`` started from the solved neighbour ``prev`` (the previous rate
    level of the same node): its warm start, else its tilts, else two half steps (up to
    three halvings). Continuation along ẏ is needed: started from the static similarity
    guess, a pad's tilt Newton fails at ~1 % of the large-rate states (measured)."""
    from solver.thrust import bearing

    r = bearing.evaluate(spec, state, speed_rad_s, warm=prev.warm)
    if r.status is not Status.NOT_CONVERGED:
        return r
    r = bearing.evaluate(spec, state, speed_rad_s, beta0=prev.tilt_rad)
    if r.status is not Status.NOT_CONVERGED or depth >= 3:
        return r
    mid = 0.5 * (np.asarray(state, float) + prev.state)
    half = _continued(spec, mid, speed_rad_s, prev, depth + 1)
    if half.status is Status.NOT_CONVERGED:
        return half
    return _continued(spec, state, speed_rad_s, half, depth + 1)


def rate_node(spec, speed_rad_s: float, q3, ydots) -> dict:
    """Forces, ``∂F/∂(ẏ, θ̇, ψ̇)`` (exact, :func:`solver.thrust.bearing.force_gradient`),
    minimum film and status at one static node ``q3`` for the squeeze rates ``ydots``
    (ascending, 0 in the middle), marching outward from ẏ = 0 on each side."""
    from solver.thrust import bearing

    n = len(ydots)
    mid = n // 2
    out = {"F": np.full((n, 3), np.nan), "D": np.full((n, 3, 3), np.nan),
           "h": np.full(n, np.nan), "code": np.full(n, NOT_CONVERGED, np.int8)}  # fmt: skip
    base = bearing.evaluate(spec, np.r_[q3, 0.0, 0.0, 0.0], speed_rad_s)

    def store(k, r):
        out["h"][k] = r.min_film_m
        out["code"][k] = {Status.OK: OK, Status.FILM_FAILURE: FILM}.get(r.status, NOT_CONVERGED)
        if np.isfinite(r.forces).all():
            J, _ = bearing.force_gradient(spec, r)
            out["F"][k] = r.forces
            out["D"][k] = J[:, 3:]

    store(mid, base)
    for step in (1, -1):
        prev = base
        for k in range(mid + step, n if step > 0 else -1, step):
            if not np.isfinite(prev.forces).all():
                break
            prev = _continued(spec, np.r_[q3, ydots[k], 0.0, 0.0], speed_rad_s, prev)
            store(k, prev)
    return out


def work_chunk(spec, speed_rad_s: float, payload: dict) -> dict:
    """The runner's pure function: Reynolds at static states, the squeeze-rate response at
    rate-grid nodes, or linearizations at y."""
    from solver.thrust import evaluate_many, linearize

    if str(payload["kind"]) == "rates":
        rows = [rate_node(spec, speed_rad_s, q3, yd)
                for q3, yd in zip(payload["states"], payload["ydots"], strict=True)]  # fmt: skip
        return {f"rate_{k}": np.stack([r[k] for r in rows]) for k in ("F", "D", "h", "code")}
    if str(payload["kind"]) == "static":
        b = evaluate_many(spec, payload["states"], speed_rad_s)
        codes = np.full(len(b.fy_n), OK, np.int8)
        codes[b.failed] = FILM
        codes[~b.converged] = NOT_CONVERGED
        return {"forces": b.forces, "min_film_m": b.min_film_m, "codes": codes}
    C, K, f0, failed = [], [], [], []
    for y in np.asarray(payload["y"], float):
        lin = linearize(spec, float(y), speed_rad_s)
        C.append(lin.C)
        K.append(lin.K)
        f0.append(lin.forces0)
        failed.append(lin.failed)
    return {"damping_C": np.array(C), "damping_K": np.array(K),
            "damping_forces0": np.array(f0), "damping_failed": np.array(failed)}  # fmt: skip


def _repo_relative(path: str) -> str:
    """A path inside the checkout relative to its root (the metadata stay portable)."""
    from solver.paths import REPO_ROOT

    p = Path(path).resolve()
    return str(p.relative_to(REPO_ROOT)) if p.is_relative_to(REPO_ROOT) else str(p)


def parts_dir_of(out: Path) -> Path:
    return out.with_name(out.name + ".parts")


def build(
    spec,
    out: str | Path | None = None,
    *,
    grid: tuple[int, int, int] = DEFAULT_GRID,
    speed_rad_s: float = SPEED_RPM * math.pi / 30.0,
    tilt_fraction: float = DEFAULT_TILT_FRACTION,
    damping_nodes: int = DEFAULT_DAMPING_NODES,
    rate_grid: tuple[int, int, int] | None = DEFAULT_RATE_GRID,
    rate_levels: int = DEFAULT_RATE_LEVELS,
    limiter: bool = True,
    workers: int = 2,
    progress: bool = True,
    command: str = "",
    static_from: str | Path | None = None,
) -> BuildResult:
    """Evaluate the nodes, the rate tables (``rate_grid`` None or ``rate_levels`` 0: none)
    and the load path and write the interpolator file ``out``. ``static_from``: take the
    static node values and the load path from that interpolator file instead of computing
    them (:func:`reused_static`: it must be of the same bearing, solver settings, speed,
    grid and load path); only the rate tables are computed."""
    from solver.doe.dataset import solver_settings
    from solver.doe.runner import SERIAL, Chunk, read_chunks, run_chunks, utc_now

    ny, nr, na = (int(v) for v in grid)
    if ny < 3 or ny % 2 == 0 or nr < 2 or na < 4:
        raise ValueError(f"--grid NY NR NA needs an odd NY >= 3, NR >= 2, NA >= 4; got {grid}")
    if not 0.0 < tilt_fraction < 1.0:
        raise ValueError(f"tilt fraction must lie in (0, 1), got {tilt_fraction}")
    if damping_nodes < 4:
        raise ValueError(f"need at least 4 damping nodes, got {damping_nodes}")
    if rate_grid is not None and rate_levels > 0:
        rny, rnr, rna = (int(v) for v in rate_grid)
        if rny < 3 or rny % 2 == 0 or rnr < 2 or rna < 4:
            raise ValueError(f"--rate-grid NY NR NA needs an odd NY >= 3, NR >= 2, NA >= 4; "
                             f"got {rate_grid}")  # fmt: skip
    else:
        rate_levels = 0
    out = Path(out) if out is not None else default_path(spec)
    g = BarrelGrid(0.5 * spec.clearance_m, spec.collar_outer_radius_m, spec.failure_film_m,
                   Y_MAX_M, float(tilt_fraction), (ny + 1) // 2, nr, na)  # fmt: skip
    states, index = unique_nodes(g)
    y_c = np.linspace(-Y_MAX_M, Y_MAX_M, int(damping_nodes))
    reused = None
    if static_from is not None:
        reused = reused_static(static_from, spec, float(speed_rad_s), g, y_c)
    chunks = []
    for lo in range(0, 0 if reused else len(states), STATES_PER_CHUNK):
        part = states[lo : lo + STATES_PER_CHUNK]
        chunks.append(Chunk(len(chunks), len(part), {"kind": "static", "states": part}))
    rates = None
    if rate_levels:
        rg = BarrelGrid(g.half_clearance_m, g.collar_radius_m, g.h_min_m, Y_MAX_M,
                        float(tilt_fraction), (rny + 1) // 2, rnr, rna)  # fmt: skip
        rates = RateAxis(int(rate_levels), YDOT_MAX_M_S, float(speed_rad_s), g.half_clearance_m)
        r_states, r_index = unique_nodes(rg)
        ydots = rates.ydot_levels(r_states[:, 0])
        for lo in range(0, len(r_states), NODES_PER_RATE_CHUNK):
            sl = slice(lo, lo + NODES_PER_RATE_CHUNK)
            part = r_states[sl]
            chunks.append(Chunk(len(chunks), len(part) * rates.n_levels,
                                {"kind": "rates", "states": part, "ydots": ydots[sl]}))  # fmt: skip
    for lo in range(0, 0 if reused else len(y_c), Y_PER_DAMPING_CHUNK):
        part = y_c[lo : lo + Y_PER_DAMPING_CHUNK]
        chunks.append(Chunk(len(chunks), len(part), {"kind": "damping", "y": part}))
    sha = bearing_sha256(spec)
    settings = solver_settings(spec)
    fingerprint = {
        "format": FORMAT, "version": VERSION, "bearing_sha256": sha, "solver": settings,
        "speed_rad_s": float(speed_rad_s), "grid": g.as_dict(), "damping_y_m": y_c.tolist(),
        "states_per_chunk": STATES_PER_CHUNK, "y_per_damping_chunk": Y_PER_DAMPING_CHUNK,
    }  # fmt: skip
    if rates is not None:
        fingerprint["rates"] = {"grid": rg.as_dict(), **rates.as_dict(),
                                "nodes_per_chunk": NODES_PER_RATE_CHUNK}  # fmt: skip
    if reused is not None:
        fingerprint["static_from"] = reused["source"]
    parts = parts_dir_of(out)
    t0 = time.perf_counter()
    run = run_chunks(
        functools.partial(work_chunk, spec, float(speed_rad_s)), chunks, parts, fingerprint,
        scheduler=SERIAL if workers <= 1 else None, workers=max(int(workers), 1),
        progress=progress, desc="interpolator", unit="state",
    )  # fmt: skip
    if run.status is not Status.OK:
        return BuildResult(run.status, run.message, None, len(states), len(y_c),
                           time.perf_counter() - t0, run.workers)  # fmt: skip
    a = read_chunks(parts, len(chunks))
    if reused is not None:
        a.update(reused["arrays"])
    bad = ~np.all(np.isfinite(a["forces"]), axis=1)
    if bad.any():
        where = states[bad]
        raise InterpolatorError(
            f"{int(bad.sum())} grid nodes have no converged Reynolds solution (y from "
            f"{where[:, 0].min() * 1e6:.1f} to {where[:, 0].max() * 1e6:.1f} µm, tilts up to "
            f"{np.hypot(where[:, 1], where[:, 2]).max():.3e} rad); build with a lower "
            f"--tilt-fraction than {tilt_fraction} (finished chunks are kept in {parts})"
        )
    if a["damping_failed"].any() or not np.all(np.isfinite(a["damping_C"])):
        ys = y_c[a["damping_failed"]] * 1e6
        raise InterpolatorError(f"the film failed while linearizing at y = {ys.tolist()} µm")
    rate_arrays, rate_meta = {}, None
    if rates is not None:
        rate_arrays, rate_meta = _rate_tables(a, rg, rates, r_states, r_index, parts)
    if reused is not None:
        values = reused["static_values"]
    else:
        node = np.concatenate([a["forces"], a["min_film_m"][:, None]], axis=1)
        values = node[index]  # (2, n_a, n_s, n_alpha, 4)
    loads = -a["damping_forces0"][:, 0]
    wall = time.perf_counter() - t0
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "model": "interpolator",
        "states": list(STATE),
        "outputs": list(FORCES),
        "output_units": list(FORCE_UNITS),
        "bearing": {"path": _repo_relative(spec.source), "sha256": sha},
        "solver": settings,
        "speed_rad_s": float(speed_rad_s),
        "speed_rpm": float(speed_rad_s) * 30.0 / math.pi,
        "grid": g.as_dict(),
        "scheme": {
            "kind": "tricubic Hermite, fourth-order FD node derivatives, alpha periodic",
            "limiter": bool(limiter),
            "limiter_axes": ["a", "s"] if limiter else [],
            "static_weight": f"(1 - (y/(cl/2))^2)^{STATIC_WEIGHT_POWER}",
            "channels": ["fy", "mx", "mz", "min_film_m"],
        },
        "damping": {
            "kind": "not-a-knot cubic spline of C(y) (1 - (y/(cl/2))^2)^"
            f"{DAMPING_WEIGHT_POWER} on the aligned load path",
            "load_path": "static equilibria at zero tilt (linearize at (y, 0, 0))",
            "y_m": y_c.tolist(),
            "loads_n": loads.tolist(),
            "load_range_n": [float(loads.min()), float(loads.max())],
        },
        "rates": rate_meta,
        "rate_limits": {"ydot_m_s": YDOT_MAX_M_S, "tilt_rate_rad_s": TILT_RATE_MAX_RAD_S},
        "reynolds": {
            "states": int(len(states)),
            "linearizations": int(len(y_c)),
            "rate_states": 0 if rates is None else int(len(r_states) * rates.n_levels),
            "film_failure_nodes": int((a["codes"] == FILM).sum()),
        },
        "static_from": None if reused is None else reused["source"],
        "command": command,
        "created_utc": utc_now(),
        "build_wall_s": wall,
        "workers": run.workers,
    }
    arrays = {
        "static_values": values,
        "damping_y_m": y_c,
        "damping_C": a["damping_C"],
        "damping_K": a["damping_K"],
        "damping_forces0": a["damping_forces0"],
        **rate_arrays,
    }
    path = write_interpolator(out, arrays, meta)
    shutil.rmtree(parts)
    n_rate = 0 if rates is None else len(r_states) * rates.n_levels
    return BuildResult(Status.OK, "", path, len(states), len(y_c), wall, run.workers, n_rate)


def reused_static(path: str | Path, spec, speed_rad_s: float, g: BarrelGrid, y_c) -> dict:
    """The static node values and load path of an existing interpolator file, for a build
    that computes only the rate tables (``--static-from``). The file must have been built
    for this bearing file (sha256), with the same solver settings, speed, grid (axes, tilt
    fraction) and load-path nodes: its static part is then what this build would compute
    (the build is deterministic), else :class:`InterpolatorError` names the difference."""
    from solver.doe.dataset import file_sha256, solver_settings

    path = Path(path)
    if not path.is_file():
        raise InterpolatorError(f"--static-from {path}: no such file")
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays.pop("metadata")))
    if meta.get("format") != FORMAT:
        raise InterpolatorError(f"--static-from {path}: not an interpolator file")
    checks = {
        "bearing sha256": (meta.get("bearing", {}).get("sha256"), bearing_sha256(spec)),
        "solver settings": (meta.get("solver"), solver_settings(spec)),
        "speed_rad_s": (meta.get("speed_rad_s"), float(speed_rad_s)),
        "grid": (meta.get("grid"), g.as_dict()),
        "damping y_m": (arrays.get("damping_y_m", np.zeros(0)).tolist(), list(y_c)),
    }
    for what, (theirs, ours) in checks.items():
        if theirs != ours:
            raise InterpolatorError(f"--static-from {path}: its {what} ({theirs}) differs "
                                    f"from this build's ({ours})")  # fmt: skip
    reyn = meta.get("reynolds", {})
    return {
        "static_values": arrays["static_values"],
        "arrays": {
            "forces": np.zeros((0, 3)), "min_film_m": np.zeros(0),
            "codes": np.full(int(reyn.get("film_failure_nodes", 0)), FILM, np.int8),
            **{k: arrays[k] for k in ("damping_C", "damping_K", "damping_forces0")},
            "damping_failed": np.zeros(len(y_c), bool),
        },
        "source": {"path": _repo_relative(str(path)), "sha256": file_sha256(path),
                   "created_utc": meta.get("created_utc"), "command": meta.get("command"),
                   "build_wall_s": meta.get("build_wall_s")},
    }  # fmt: skip


def _rate_tables(a, rg: BarrelGrid, rates: RateAxis, r_states, r_index, parts):
    """The rate tables' arrays and metadata from the runner's ``rate_*`` outputs: per node
    and level ``ΔF = F(q, ẏ_k) − F(q, 0)``, ``∂F/∂(ẏ, θ̇, ψ̇)`` and the change of the minimum
    film, float32 (rounding 6e-8 relative, far below the interpolation error). A level
    without a converged solution beyond a level whose film already failed (≤ h_min: no pad
    equilibrium as the film closes further) takes that level's values, flat in ẏ; any
    other unsolved level stops the build."""
    F, D, h, code = (a[f"rate_{k}"].copy() for k in ("F", "D", "h", "code"))
    code[~np.isfinite(F).all(axis=-1)] = NOT_CONVERGED  # a thin film with an unsolved pad
    mid = rates.n_levels // 2
    filled = 0
    for i, k in np.argwhere(code == NOT_CONVERGED):
        # a level beyond a film failure (the march stops there): the nearest solved level of
        # the node toward ẏ = 0, if its film already failed, continued flat in ẏ (the state
        # is flagged film_failure by the interpolated film either way)
        step = 1 if k < mid else -1
        j = k + step
        while j != mid and code[i, j] == NOT_CONVERGED:
            j += step
        if code[i, j] == NOT_CONVERGED or h[i, j] > rg.h_min_m:
            continue
        F[i, k], D[i, k], h[i, k], code[i, k] = F[i, j], D[i, j], h[i, j], FILM
        D[i, k, :, 0] = 0.0
        filled += 1
    bad = code == NOT_CONVERGED
    if bad.any():
        nodes = np.flatnonzero(bad.any(axis=1))
        where = r_states[nodes]
        raise InterpolatorError(
            f"{int(bad.sum())} squeeze-rate states at {len(nodes)} rate-grid nodes have no "
            f"converged Reynolds solution (y from {where[:, 0].min() * 1e6:.1f} to "
            f"{where[:, 0].max() * 1e6:.1f} µm, tilts up to "
            f"{np.hypot(where[:, 1], where[:, 2]).max():.3e} rad); build with a lower "
            f"--tilt-fraction or fewer --rate-levels (finished chunks are kept in {parts})"
        )
    dF = F - F[:, mid : mid + 1]
    dh = h - h[:, mid : mid + 1]
    arrays = {
        "rate_levels_u": rates.levels_u(),
        "rate_delta_forces": dF[r_index].astype(np.float32),
        "rate_gradient": D[r_index].astype(np.float32),
        "rate_delta_min_film_m": dh[r_index].astype(np.float32),
    }
    meta = {"grid": rg.as_dict(), **rates.as_dict(),
            "film_failure_states": int((code == FILM).sum()),
            "filled_beyond_film_failure": filled,
            "states": int(code.size)}  # fmt: skip
    return arrays, meta


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(
        prog="python -m solver.forces.interpolator",
        description="Build the interpolator force model's grid.",
    )
    sub = p.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="evaluate Reynolds on the grid and write the npz")
    b.add_argument(
        "--model",
        default=None,
        help="bearing TOML file or model directory (default: the shipped W501D)",
    )
    b.add_argument(
        "--out",
        default=None,
        help="output npz (default: surrogates/interpolator.npz beside the bearing)",
    )
    b.add_argument("--grid", nargs=3, type=int, metavar=("NY", "NR", "NA"),
                   default=list(DEFAULT_GRID),
                   help="levels in y (odd), in s = tilt/limit, in the tilt angle "
                   f"(default {' '.join(map(str, DEFAULT_GRID))})")  # fmt: skip
    b.add_argument("--workers", type=int, default=2, help="processes (1: this process)")
    b.add_argument(
        "--tilt-fraction",
        type=float,
        default=DEFAULT_TILT_FRACTION,
        help="grid's tilt limit as a fraction of the barrel's",
    )
    b.add_argument(
        "--damping-nodes",
        type=int,
        default=DEFAULT_DAMPING_NODES,
        help="linearizations on the aligned load path",
    )
    b.add_argument("--rate-grid", nargs=3, type=int, metavar=("NY", "NR", "NA"),
                   default=list(DEFAULT_RATE_GRID),
                   help="levels of the squeeze-rate tables in y (odd), s, tilt angle "
                   f"(default {' '.join(map(str, DEFAULT_RATE_GRID))})")  # fmt: skip
    b.add_argument("--rate-levels", type=int, default=DEFAULT_RATE_LEVELS,
                   help="squeeze-rate levels per sign of ydot (0: no rate tables; "
                   f"default {DEFAULT_RATE_LEVELS})")  # fmt: skip
    b.add_argument("--speed-rpm", type=float, default=SPEED_RPM)
    b.add_argument("--static-from", default=None, metavar="NPZ",
                   help="take the static nodes and the load path from this interpolator "
                   "file (same bearing, settings, speed and grid; checked) and compute only "
                   "the rate tables")  # fmt: skip
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    from solver.model.tomlread import ModelError
    from solver.paths import default_model_path
    from solver.thrust import load_thrust_bearing

    try:
        spec = load_thrust_bearing(args.model or default_model_path())
        res = build(
            spec, args.out, grid=tuple(args.grid), speed_rad_s=args.speed_rpm * math.pi / 30,
            tilt_fraction=args.tilt_fraction, damping_nodes=args.damping_nodes,
            rate_grid=tuple(args.rate_grid), rate_levels=args.rate_levels,
            static_from=args.static_from,
            workers=args.workers, progress=not args.quiet,
            command="python -m solver.forces.interpolator " + " ".join(argv),
        )  # fmt: skip
    except (ModelError, ValueError) as exc:  # InterpolatorError is a ValueError
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if res.status is Status.INTERRUPTED:
        print(res.message, file=sys.stderr)
        return 130
    size = res.path.stat().st_size
    rates = f"{res.n_rate_states} squeeze-rate states"
    if args.static_from:
        done = f"{rates} (static part and load path from {args.static_from})"
    else:
        done = (f"{res.n_states} Reynolds states, {rates} and {res.n_linearizations} "
                "linearizations")  # fmt: skip
    print(f"wrote {res.path} ({size / 1e3:.0f} kB): {done} in {res.wall_s:.1f} s on "
          f"{res.workers} worker(s)")  # fmt: skip
    return 0
