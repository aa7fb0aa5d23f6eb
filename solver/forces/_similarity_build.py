"""Building the similarity tables: the pad solver at every table node (deterministic).

Private helper of :mod:`solver.forces.similarity`; the command line is
``python -m solver.forces.similarity build`` (``docs/similarity.md``).
"""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver.forces._similarity_table import (
    AXES,
    AXIS_SYMBOLS,
    H_REF_M,
    OUTPUTS,
    Axis,
    PadTable,
    barrel_ranges,
    canonical_planes,
    table_values,
)
from solver.forces.base import BarrelDomain

FORMAT_VERSION = 1
#: Default nodes per axis (slope, squeeze, slope_rate_xi, slope_rate_eta); docs/similarity.md
#: gives the measured interpolation error of this choice.
DEFAULT_RESOLUTION = (28, 48, 7, 13)
#: sinh-map scales of the axes (node spacing ~ scale * dv near zero)
AXIS_SCALES = (1.5, 0.5, 0.3, 0.3)
DEFAULT_MIN_SPEED_RPM = 1800.0  # rates of the whole barrel are tabulated down to this speed
RANGE_MARGIN = 1.02  # tables reach 2 % beyond the barrel's closed-form bounds
BUILD_SPEED_RAD_S = 100.0  # speed of the canonical pad solves (any value: exact similarity)
CHUNK_NODES = 512  # pads per solve_pads call


def bearing_hash(spec) -> str:
    """sha256 of the bearing TOML file's bytes (``spec.source``)."""
    from solver.doe.dataset import bearing_file, file_sha256

    return file_sha256(bearing_file(spec))


def reference_viscosity(spec) -> float:
    """μ_ref (Pa s): the viscosity at mid-arc of the spec's viscosity profile."""
    return float(spec.oil.viscosity_along_arc(np.array([0.5]))[0])


def start_tilt_factors(spec) -> dict[str, float]:
    """``b0`` per side: the pad solver's start tilt is ``b0 h_p / r_o`` (pad frame); an
    unloaded pad keeps it (:mod:`solver.thrust.pad`)."""
    from solver.thrust import pad
    from solver.thrust.bearing import side_grid

    mu = spec.oil.viscosity_along_arc
    return {s.side: float(pad.aligned_tilt_factor(side_grid(spec, s), mu)) for s in spec.sides}


def table_axes(spec, side, resolution, min_speed_rad_s: float, ranges=None) -> tuple[Axis, ...]:
    """Axes of one side: the barrel's ranges (:func:`barrel_ranges`, 2 % wider), or
    ``ranges`` ({axis name: (lo, hi)}) where given."""
    rng = barrel_ranges(spec, side, BarrelDomain.of(spec), min_speed_rad_s)
    rng.update(ranges or {})
    unknown = set(ranges or {}) - set(AXES)
    if unknown:
        raise ValueError(f"unknown table axes {sorted(unknown)}; expected {AXES}")
    axes = []
    for name, n, scale in zip(AXES, resolution, AXIS_SCALES, strict=True):
        lo, hi = rng[name]
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * RANGE_MARGIN
        axes.append(Axis(name, mid - half, mid + half, int(n), scale))
    return tuple(axes)


def _solve_chunk(args):
    spec, side_name, x = args
    from solver._blas import single_thread_blas
    from solver.thrust import pad
    from solver.thrust.bearing import side_grid

    side = getattr(spec, side_name)
    planes = canonical_planes(side, x, BUILD_SPEED_RAD_S)
    with single_thread_blas():
        sol = pad.solve_pads(side_grid(spec, side), planes, BUILD_SPEED_RAD_S,
                             spec.oil.viscosity_along_arc)  # fmt: skip
    return table_values(sol, side, reference_viscosity(spec), BUILD_SPEED_RAD_S), sol.solves


def solve_table(spec, side, axes, *, workers: int = 1, progress=None) -> tuple[np.ndarray, int]:
    """Pad solutions at every node of ``axes`` (values (n0, n1, n2, n3, 4)) and the solves."""
    grids = np.meshgrid(*(a.nodes for a in axes), indexing="ij")
    x = np.stack([g.ravel() for g in grids])  # (4, M)
    M = x.shape[1]
    chunks = [(spec, side.side, x[:, i : i + CHUNK_NODES]) for i in range(0, M, CHUNK_NODES)]
    out, solves = [], 0
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            for v, s in ex.map(_solve_chunk, chunks):
                out.append(v)
                solves += s
                if progress is not None:
                    progress.update(len(v))
    else:
        for c in chunks:
            v, s = _solve_chunk(c)
            out.append(v)
            solves += s
            if progress is not None:
                progress.update(len(v))
    vals = np.concatenate(out).reshape(tuple(a.n for a in axes) + (len(OUTPUTS),))
    return vals, solves


def _git_commit() -> str:
    try:
        r = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                           cwd=Path(__file__).parent, timeout=10, check=False)  # fmt: skip
    except OSError:
        return ""
    return r.stdout.strip()


def _solver_fingerprint() -> str:
    """sha256 over the pad-solver sources that produced the tables."""
    import solver.thrust.pad as pad_mod
    import solver.thrust.reynolds as rey_mod

    h = hashlib.sha256()
    for m in (pad_mod, rey_mod):
        h.update(Path(m.__file__).read_bytes())
    return h.hexdigest()


@dataclass(frozen=True)
class BuiltTables:
    tables: tuple[PadTable, PadTable]
    metadata: dict


def build_tables(
    spec,
    resolution=DEFAULT_RESOLUTION,
    *,
    min_speed_rpm: float = DEFAULT_MIN_SPEED_RPM,
    workers: int = 1,
    command: str = "",
    show_progress: bool = True,
    ranges=None,
) -> BuiltTables:
    """The tables of both pad shapes of ``spec`` and their metadata (``ranges``: optional
    {axis name: (lo, hi)} replacing the barrel's, e.g. small tables for tests)."""
    from tqdm import tqdm

    from solver.doe.dataset import solver_settings

    min_speed = min_speed_rpm * 2.0 * math.pi / 60.0
    axes = {s.side: table_axes(spec, s, resolution, min_speed, ranges) for s in spec.sides}
    total = sum(math.prod(a.n for a in ax) for ax in axes.values())
    t0 = time.perf_counter()
    tables, solves, nonconv = [], 0, {}
    with tqdm(total=total, desc="similarity tables (pad solves)", unit="pad",
              disable=not show_progress) as bar:  # fmt: skip
        for side in spec.sides:
            vals, s = solve_table(spec, side, axes[side.side], workers=workers, progress=bar)
            tables.append(PadTable(side.side, axes[side.side], vals))
            solves += s
            nonconv[side.side] = int(np.isnan(vals[..., 0]).sum())
    seconds = time.perf_counter() - t0
    meta = {
        "format_version": FORMAT_VERSION,
        "model": "similarity",
        "bearing_sha256": bearing_hash(spec),
        "bearing_source": str(spec.source),
        "solver": solver_settings(spec),
        "axes": list(AXES),
        "axis_symbols": AXIS_SYMBOLS,
        "outputs": list(OUTPUTS),
        "output_definitions": {
            "load": "W h_p^2 / (mu_ref Omega r_o^4)",
            "moment_xi": "(integral p xi dA) h_p^2 / (mu_ref Omega r_o^5)",
            "min_film": "min film / h_p",
            "tilt": "(beta + g_eta) r_o / h_p",
        },
        "sides": {s: [a.as_dict() for a in axes[s]] for s in axes},
        "resolution": [int(n) for n in resolution],
        "min_speed_rpm": float(min_speed_rpm),
        "mu_ref_pa_s": reference_viscosity(spec),
        "h_ref_m": H_REF_M,
        "build_speed_rad_s": BUILD_SPEED_RAD_S,
        "pad_grid": {
            "radial_intervals": spec.grid.n_radial,
            "circumferential_intervals": spec.grid.n_circumferential,
        },  # fmt: skip
        "nodes_without_equilibrium": nonconv,
        "start_tilt_factor": start_tilt_factors(spec),
        "pad_solves": int(solves),
        "build_seconds": round(seconds, 1),
        "workers": int(workers),
        "command": command,
        "git_commit": _git_commit(),
        "pad_solver_sha256": _solver_fingerprint(),
        "package_version": _package_version(),
    }
    return BuiltTables(tuple(tables), meta)


def _package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ssv-rotordynamics")
    except PackageNotFoundError:
        return ""


def save_tables(built: BuiltTables, path: Path) -> Path:
    """Write the npz (float32 tables + metadata JSON) and its JSON sidecar."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {f"{t.side}_values": t.values.astype(np.float32) for t in built.tables}
    meta = json.dumps(built.metadata, indent=1, sort_keys=True)
    np.savez_compressed(path, metadata=np.array(meta), **arrays)
    path.with_suffix(".json").write_text(meta + "\n")
    return path


def read_tables(path: Path) -> tuple[dict, dict[str, PadTable]]:
    """Metadata and tables of an npz written by :func:`save_tables`."""
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["metadata"]))
        if meta.get("format_version") != FORMAT_VERSION or meta.get("model") != "similarity":
            raise ValueError(f"{path}: not a similarity table file of format {FORMAT_VERSION}")
        tables = {}
        for side, axes in meta["sides"].items():
            ax = tuple(Axis(a["name"], a["lo"], a["hi"], a["n"], a["scale"]) for a in axes)
            tables[side] = PadTable(side, ax, np.asarray(z[f"{side}_values"], dtype=np.float32))
    return meta, tables
