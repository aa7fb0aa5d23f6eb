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
    bearing_sha256,
    default_path,
    write_interpolator,
)
from solver.status import Status

DEFAULT_GRID = (41, 17, 24)  #: NY (y levels, odd), NR (s levels), NA (alpha levels)
DEFAULT_TILT_FRACTION = 0.97  #: of the barrel's tilt limit (the direct pads reach the rim)
DEFAULT_DAMPING_NODES = 65  #: equilibria on the aligned load path (5 µm apart)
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


def work_chunk(spec, speed_rad_s: float, payload: dict) -> dict:
    """The runner's pure function: Reynolds at static states, or linearizations at y."""
    from solver.thrust import evaluate_many, linearize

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
    limiter: bool = True,
    workers: int = 2,
    progress: bool = True,
    command: str = "",
) -> BuildResult:
    """Evaluate the nodes and the load path and write the interpolator file ``out``."""
    from solver.doe.dataset import solver_settings
    from solver.doe.runner import SERIAL, Chunk, read_chunks, run_chunks, utc_now

    ny, nr, na = (int(v) for v in grid)
    if ny < 3 or ny % 2 == 0 or nr < 2 or na < 4:
        raise ValueError(f"--grid NY NR NA needs an odd NY >= 3, NR >= 2, NA >= 4; got {grid}")
    if not 0.0 < tilt_fraction < 1.0:
        raise ValueError(f"tilt fraction must lie in (0, 1), got {tilt_fraction}")
    if damping_nodes < 4:
        raise ValueError(f"need at least 4 damping nodes, got {damping_nodes}")
    out = Path(out) if out is not None else default_path(spec)
    g = BarrelGrid(0.5 * spec.clearance_m, spec.collar_outer_radius_m, spec.failure_film_m,
                   Y_MAX_M, float(tilt_fraction), (ny + 1) // 2, nr, na)  # fmt: skip
    states, index = unique_nodes(g)
    y_c = np.linspace(-Y_MAX_M, Y_MAX_M, int(damping_nodes))
    chunks = []
    for lo in range(0, len(states), STATES_PER_CHUNK):
        part = states[lo : lo + STATES_PER_CHUNK]
        chunks.append(Chunk(len(chunks), len(part), {"kind": "static", "states": part}))
    for lo in range(0, len(y_c), Y_PER_DAMPING_CHUNK):
        part = y_c[lo : lo + Y_PER_DAMPING_CHUNK]
        chunks.append(Chunk(len(chunks), len(part), {"kind": "damping", "y": part}))
    sha = bearing_sha256(spec)
    settings = solver_settings(spec)
    fingerprint = {
        "format": FORMAT, "version": VERSION, "bearing_sha256": sha, "solver": settings,
        "speed_rad_s": float(speed_rad_s), "grid": g.as_dict(), "damping_y_m": y_c.tolist(),
        "states_per_chunk": STATES_PER_CHUNK, "y_per_damping_chunk": Y_PER_DAMPING_CHUNK,
    }  # fmt: skip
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
        "rate_limits": {"ydot_m_s": YDOT_MAX_M_S, "tilt_rate_rad_s": TILT_RATE_MAX_RAD_S},
        "reynolds": {
            "states": int(len(states)),
            "linearizations": int(len(y_c)),
            "film_failure_nodes": int((a["codes"] == FILM).sum()),
        },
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
    }
    path = write_interpolator(out, arrays, meta)
    shutil.rmtree(parts)
    return BuildResult(Status.OK, "", path, len(states), len(y_c), wall, run.workers)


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
    b.add_argument("--speed-rpm", type=float, default=SPEED_RPM)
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
            workers=args.workers, progress=not args.quiet,
            command="python -m solver.forces.interpolator " + " ".join(argv),
        )  # fmt: skip
    except (ModelError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if res.status is Status.INTERRUPTED:
        print(res.message, file=sys.stderr)
        return 130
    size = res.path.stat().st_size
    print(f"wrote {res.path} ({size / 1e3:.0f} kB): {res.n_states} Reynolds states and "
          f"{res.n_linearizations} linearizations in {res.wall_s:.1f} s on {res.workers} "
          "worker(s)")  # fmt: skip
    return 0
