"""Design-of-experiment datasets of the collar forces (SPEC §7, issue 10): generation on
the parallel runner, the ``ssv-dataset`` file (``docs/dataset_format.md``) and its reader.

A dataset holds, per row, the state ``(y, θ, ψ, ẏ, θ̇, ψ̇)`` (SI), the speed, the forces
``(F_y, M_x, M_z)`` of the Reynolds bearing (NaN where not computable), the
:class:`solver.status.Status` of the evaluation, the minimum film and the design part that
made it; and, once, the provenance: the bearing file's path and sha256, the seed, the
design text, the solver settings, the creation command and timestamps. The reader refuses
a dataset made for another bearing file; :meth:`Dataset.training` is the subset of ``ok``
rows (FAILED states are kept in the file with their status, never in the training set).
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import platform
import shutil
import sys
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from solver.collar import FORCE_UNITS, FORCES, STATE
from solver.doe.designs import DesignPoints, DesignSpace
from solver.doe.runner import Chunk, RunResult, read_chunks, run_chunks, utc_now
from solver.forces import STATUS_CODES, BarrelDomain, ReynoldsForceModel
from solver.forces.base import OK, OUTSIDE
from solver.status import Status

FORMAT = "ssv-dataset"
VERSION = 1
#: States per chunk: a few hundred keeps the per-task overhead of Dask (~ms) and the
#: loss on an interruption (one chunk per worker) small against a chunk's ~5 s.
DEFAULT_CHUNK = 256
STATE_UNITS = ("m", "rad", "rad", "m/s", "rad/s", "rad/s")
#: the statuses a row can have (a force evaluation's outcomes)
ROW_STATUSES = (Status.OK, Status.OUTSIDE_DOMAIN, Status.FILM_FAILURE, Status.NOT_CONVERGED)
_ARRAYS = ("states", "speed_rad_s", "forces", "status", "status_vocabulary", "min_film_m",
           "design", "design_names")  # fmt: skip


class DatasetError(ValueError):
    """A dataset file that cannot be used: another bearing, another format, an existing
    output."""


def file_sha256(path: str | Path) -> str:
    """sha256 (hex) of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def bearing_file(spec) -> Path:
    """The TOML file a bearing spec was read from (its provenance)."""
    if not spec.source:
        raise DatasetError(
            "the bearing spec has no source file (spec.source is empty): a dataset needs "
            "the file's hash; load it with load_thrust_bearing"
        )
    return Path(spec.source)


def solver_settings(spec) -> dict:
    """What of the spec besides its file decides the forces (``with_grid``,
    ``with_viscosity`` variants)."""
    return {
        "model": "reynolds",
        "grid": {"n_radial": spec.grid.n_radial, "n_circumferential": spec.grid.n_circumferential},
        "temperature_mode": spec.oil.temperature_mode,
        "viscosity_override_pa_s": spec.oil.viscosity_override_pa_s,
        "mean_viscosity_pa_s": spec.oil.mean_viscosity_pa_s,
        "failure_film_m": spec.failure_film_m,
    }


# ----------------------------------------------------------------------- the dataset
@dataclass(frozen=True)
class Dataset:
    """Rows of a dataset (N rows). ``states`` (N, 6) SI in :data:`solver.collar.STATE`
    order; ``speed_rad_s`` (N,); ``forces`` (N, 3) ``(F_y, M_x, M_z)`` N, N m, NaN where not
    computed; ``codes`` (N,) int8 indices into :data:`solver.forces.STATUS_CODES`;
    ``min_film_m`` (N,) (NaN where not evaluated); ``design`` (N,) indices into
    ``design_names``; ``metadata`` the provenance (docs/dataset_format.md)."""

    states: np.ndarray
    speed_rad_s: np.ndarray
    forces: np.ndarray
    codes: np.ndarray
    min_film_m: np.ndarray
    design: np.ndarray
    design_names: tuple[str, ...]
    metadata: Mapping[str, Any]

    # the per-row arrays (N leading), in file order
    ROW_FIELDS = ("states", "speed_rad_s", "forces", "codes", "min_film_m", "design")

    def __len__(self) -> int:
        return self.states.shape[0]

    @property
    def status(self) -> tuple[Status, ...]:
        return tuple(STATUS_CODES[c] for c in self.codes)

    @property
    def ok(self) -> np.ndarray:
        """(N,) bool: rows evaluated without any flag."""
        return self.codes == OK

    def counts(self) -> dict[str, int]:
        """Rows per status of :data:`ROW_STATUSES` (zeros included: stable keys)."""
        return {str(s): int(np.count_nonzero(self.codes == STATUS_CODES.index(s)))
                for s in ROW_STATUSES}  # fmt: skip

    def content_sha256(self) -> str:
        """sha256 (hex) of the rows alone: states, speeds, forces, status codes, films,
        design indices (each as little-endian C-ordered bytes, with its dtype and shape) and
        the design part names. Unlike the file's hash it leaves out the metadata (time
        stamps, wall times, paths), so the same design, seed and solver give the same hash on
        every regeneration, serial or on Dask."""
        h = hashlib.sha256()
        for name in self.ROW_FIELDS:
            a = np.ascontiguousarray(getattr(self, name))
            a = a.astype(a.dtype.newbyteorder("<"), copy=False)
            h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
            h.update(a.tobytes())
        h.update("\n".join(self.design_names).encode())
        return h.hexdigest()

    def inputs(self, *, speed: bool = False) -> np.ndarray:
        """(N, 6) states, or (N, 7) with the speed (rad/s) appended."""
        return np.column_stack([self.states, self.speed_rad_s]) if speed else self.states

    def rows(self, mask) -> Dataset:
        """The dataset restricted to ``mask`` (bool (N,) or indices)."""
        return replace(self, **{k: getattr(self, k)[mask] for k in self.ROW_FIELDS})

    def training(self) -> Dataset:
        """The rows a surrogate may learn from: status ``ok`` (FAILED and outside-domain
        rows excluded; their forces are NaN or beyond the failure threshold)."""
        return self.rows(self.ok)

    def part(self, name: str) -> Dataset:
        """Rows made by the design part ``name`` (e.g. ``random:10000``, the test set)."""
        if name not in self.design_names:
            raise KeyError(f"no design part {name!r}; parts: {', '.join(self.design_names)}")
        return self.rows(self.design == self.design_names.index(name))


def write_dataset(path: str | Path, ds: Dataset) -> Path:
    """Write ``ds`` as an ``ssv-dataset`` npz, atomically (temporary file, then rename)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(
            fh,
            format=np.array(FORMAT),
            version=np.array(VERSION),
            states=np.asarray(ds.states, float),
            speed_rad_s=np.asarray(ds.speed_rad_s, float),
            forces=np.asarray(ds.forces, float),
            status=np.asarray(ds.codes, np.int8),
            status_vocabulary=np.array([str(s) for s in STATUS_CODES]),
            min_film_m=np.asarray(ds.min_film_m, float),
            design=np.asarray(ds.design, np.int16),
            design_names=np.array(ds.design_names, dtype=str),
            metadata_json=np.array(json.dumps(_jsonable(ds.metadata), sort_keys=True)),
        )
    os.replace(tmp, path)
    return path


def read_dataset(path: str | Path, spec) -> Dataset:
    """Read an ``ssv-dataset`` file made for the bearing ``spec``.

    Raises :class:`DatasetError` when the file is not a dataset, or when it was made for
    another bearing file (the sha256 of ``spec.source``'s bytes differs from the stored
    one; both hashes are named)."""
    path = Path(path)
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise DatasetError(f"{path}: not a readable npz file ({exc})") from None
    with z:
        if "format" not in z.files or str(z["format"]) != FORMAT:
            raise DatasetError(f"{path}: not an {FORMAT} file")
        if int(z["version"]) > VERSION:
            raise DatasetError(f"{path}: {FORMAT} version {int(z['version'])} is newer than "
                               f"this reader's {VERSION}")  # fmt: skip
        missing = [k for k in (*_ARRAYS, "metadata_json") if k not in z.files]
        if missing:
            raise DatasetError(f"{path}: missing arrays {missing}")
        a = {k: z[k] for k in (*_ARRAYS, "metadata_json")}
    meta = json.loads(str(a["metadata_json"]))
    stored = meta["bearing"]["sha256"]
    current = file_sha256(bearing_file(spec))
    if stored != current:
        raise DatasetError(
            f"{path} was made for the bearing file {meta['bearing']['path']} "
            f"(sha256 {stored}), not for {spec.source} (sha256 {current}); "
            "generate a dataset for this bearing (ssv dataset)"
        )
    # codes are stored against the vocabulary of the writer; map them by name
    vocab = [str(v) for v in a["status_vocabulary"]]
    remap = np.array([STATUS_CODES.index(Status(v)) for v in vocab], np.int8)
    return Dataset(
        states=a["states"],
        speed_rad_s=a["speed_rad_s"],
        forces=a["forces"],
        codes=remap[a["status"]],
        min_film_m=a["min_film_m"],
        design=a["design"].astype(np.int16),
        design_names=tuple(str(s) for s in a["design_names"]),
        metadata=meta,
    )


def _jsonable(x):
    from solver.records import to_jsonable

    return to_jsonable(x)


# ------------------------------------------------------------------------- generation
def evaluate_chunk(spec, domain: BarrelDomain, payload: Mapping[str, np.ndarray]) -> dict:
    """Forces of one chunk (the runner's pure function). ``payload``: ``states`` (M, 6),
    ``speed_rad_s`` (M,). States outside ``domain`` are not evaluated (status
    ``outside_domain``, forces and film NaN); the others go to the Reynolds model, one
    fresh model per speed so that no row depends on another's warm start.

    Returns ``forces`` (M, 3), ``codes`` (M,) int8, ``min_film_m`` (M,) and
    ``reynolds_solves`` (1,)."""
    q = np.asarray(payload["states"], float)
    speeds = np.asarray(payload["speed_rad_s"], float)
    m = q.shape[0]
    forces = np.full((m, 3), np.nan)
    codes = np.full(m, OUTSIDE, np.int8)
    hmin = np.full(m, np.nan)
    solves = 0
    for w in np.unique(speeds):
        rows = np.flatnonzero(speeds == w)
        inside = rows[domain.check(q[rows], float(w))[0] == OK]
        if inside.size == 0:
            continue
        fb = ReynoldsForceModel(spec).evaluate(q[inside], float(w))
        forces[inside] = fb.forces
        codes[inside] = fb.codes
        hmin[inside] = fb.min_film_m
        solves += int(fb.counters.get("reynolds_solves", 0))
    return {"forces": forces, "codes": codes, "min_film_m": hmin,
            "reynolds_solves": np.array([solves], np.int64)}  # fmt: skip


def _design_sha256(design: DesignPoints) -> str:
    h = hashlib.sha256()
    for a in (design.states, design.speed_rad_s, design.part):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class Generation:
    """Outcome of :func:`generate_dataset`: ``status`` ``ok`` (``path`` written, ``dataset``
    its rows) or ``interrupted`` (finished chunks kept in ``run.parts_dir``);
    ``computed_states``/``reused_states`` in this run / from an earlier one."""

    status: Status
    message: str
    path: Path | None
    dataset: Dataset | None
    n_states: int
    computed_states: int
    reused_states: int
    reynolds_solves: int
    wall_s: float
    run: RunResult
    design_text: str = ""
    seed: int | None = None
    bearing: Mapping[str, str] = field(default_factory=dict)

    @property
    def states_per_s(self) -> float:
        return self.computed_states / self.wall_s if self.wall_s > 0 else math.nan

    def summary(self) -> dict:
        """The JSON record of ``ssv dataset --json`` (keys in docs/dataset_format.md)."""
        counts = self.dataset.counts() if self.dataset is not None else None
        return {
            "status": str(self.status),
            "message": self.message,
            "out": str(self.path) if self.path else None,
            "parts_dir": str(self.run.parts_dir),
            "states": self.n_states,
            "ok": counts["ok"] if counts else None,
            "failed": {k: v for k, v in counts.items() if k != "ok"} if counts else None,
            "computed_states": self.computed_states,
            "reused_states": self.reused_states,
            "chunks": {
                "total": self.run.n_chunks,
                "computed": len(self.run.computed),
                "reused": len(self.run.reused),
            },  # fmt: skip
            "reynolds_solves": self.reynolds_solves,
            "wall_s": self.wall_s,
            "states_per_s": self.states_per_s,
            "scheduler": self.run.scheduler,
            "workers": self.run.workers,
            "design": self.design_text,
            "seed": self.seed,
            "bearing": dict(self.bearing),
        }


def parts_dir_of(out: str | Path) -> Path:
    """Where the finished chunks of ``out`` live until the file is assembled."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


def generate_dataset(
    spec,
    design: DesignPoints,
    out: str | Path,
    *,
    space: DesignSpace,
    chunk: int = DEFAULT_CHUNK,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    command: str | None = None,
    overwrite: bool = False,
    max_chunks: int | None = None,
    on_chunk: Callable[[int], None] | None = None,
) -> Generation:
    """Evaluate the Reynolds bearing ``spec`` at every state of ``design`` and write the
    dataset ``out`` (docs/dataset_format.md).

    Work goes through :func:`solver.doe.runner.run_chunks` in chunks of ``chunk`` states
    (``scheduler``/``workers`` as there: a local cluster by default); finished chunks live
    in ``<out>.parts/`` so that an interrupted run resumes where it stopped when called
    again with the same arguments (another design, seed, bearing or chunk size there is
    refused). The parts directory is removed once ``out`` is written. ``space`` is the
    domain the design was drawn in (recorded; states outside its barrel are stored as
    ``outside_domain`` without evaluation). ``max_chunks``/``on_chunk``: see
    :func:`run_chunks`.
    """
    out = Path(out)
    if out.exists() and not overwrite:
        raise DatasetError(f"{out} exists; remove it or pass overwrite (--overwrite)")
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1 state, got {chunk}")
    src = bearing_file(spec)
    bearing = {"path": str(src), "sha256": file_sha256(src)}
    settings = solver_settings(spec)
    domain = {**asdict(space.domain), "tilt_max_rad": space.tilt_max_rad,
              "edge_margin_m": space.edge_margin_m}  # fmt: skip
    n = len(design)
    fingerprint = {
        "product": FORMAT,
        "version": VERSION,
        "design": design.text,
        "design_sha256": _design_sha256(design),
        "seed": design.seed,
        "bearing_sha256": bearing["sha256"],
        "solver": settings,
        "domain": domain,
        "chunk_states": int(chunk),
        "n_states": n,
    }
    chunks = [
        Chunk(i, min(chunk, n - s), {"states": design.states[s : s + chunk],
                                     "speed_rad_s": design.speed_rad_s[s : s + chunk]})
        for i, s in enumerate(range(0, n, chunk))
    ]  # fmt: skip
    fn = functools.partial(evaluate_chunk, spec, space.domain)
    parts = parts_dir_of(out)
    run = run_chunks(
        fn, chunks, parts, fingerprint, scheduler=scheduler, workers=workers,
        progress=progress, desc=out.name, unit="state", max_chunks=max_chunks,
        on_chunk=on_chunk,
    )  # fmt: skip
    computed = sum(chunks[i].size for i in run.computed)
    reused = sum(chunks[i].size for i in run.reused)
    about = {"design_text": design.text, "seed": design.seed, "bearing": bearing}
    if not run.complete:
        return Generation(run.status, run.message, None, None, n, computed, reused, 0,
                          run.wall_s, run, **about)  # fmt: skip
    arrays = read_chunks(parts, len(chunks))
    metadata = {
        "format": FORMAT,
        "version": VERSION,
        "bearing": bearing,
        "seed": design.seed,
        "design": {
            "text": design.text,
            "parts": [
                {"name": nm, "rows": int(np.count_nonzero(design.part == i))}
                for i, nm in enumerate(design.part_names)
            ],  # fmt: skip
            "mapping": "barrel-normalized u in [-1, 1]^d mapped by "
            "solver.doe.designs.DesignSpace.to_states (docs/dataset_format.md)",
            "sha256": fingerprint["design_sha256"],
        },
        "domain": domain,
        "speed_range_rad_s": list(space.speed_rad_s),
        "inputs": list(STATE),
        "input_units": list(STATE_UNITS),
        "outputs": list(FORCES),
        "output_units": list(FORCE_UNITS),
        "solver": settings,
        "command": command if command is not None else _python_command(),
        "created_utc": run.manifest.get("created_utc"),
        "finished_utc": utc_now(),
        "chunk_states": int(chunk),
        "runner": {
            "scheduler": run.scheduler,
            "workers": run.workers,
            "wall_s_last_run": run.wall_s,
            "reused_chunks": len(run.reused),
        },  # fmt: skip
        "reynolds_solves": int(arrays["reynolds_solves"].sum()),
        "software": _software(),
    }
    ds = Dataset(
        states=design.states,
        speed_rad_s=design.speed_rad_s,
        forces=arrays["forces"],
        codes=arrays["codes"].astype(np.int8),
        min_film_m=arrays["min_film_m"],
        design=design.part.astype(np.int16),
        design_names=design.part_names,
        metadata=metadata,
    )
    ds = replace(ds, metadata={**metadata, "counts": ds.counts()})
    write_dataset(out, ds)
    shutil.rmtree(parts)
    solves = int(arrays["reynolds_solves"][list(run.computed)].sum())  # this run's only
    return Generation(Status.OK, f"wrote {out}", out, ds, n, computed, reused, solves,
                      run.wall_s, run, **about)  # fmt: skip


def _python_command() -> str:
    import shlex

    return shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else "python"


def _software() -> dict:
    from importlib import metadata as im

    def version(pkg: str) -> str | None:
        try:
            return im.version(pkg)
        except im.PackageNotFoundError:
            return None

    return {"ssv-rotordynamics": version("ssv-rotordynamics"), "numpy": np.__version__,
            "scipy": version("scipy"), "dask": version("dask"),
            "python": platform.python_version()}  # fmt: skip
