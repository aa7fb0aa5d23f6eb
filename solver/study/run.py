"""Running a study: each case on the parallel runner (:mod:`solver.doe.runner`), one record
per case, resumable.

The runner maps :func:`run_case` over the cases, one case per chunk, on a new local Dask
cluster (single-threaded worker processes), an existing cluster by address, or this process
(``"serial"``). A worker returns the case's record as arrays and its outcome as JSON; the
driver writes the record in the ``ssv-time-history`` format
(:func:`solver.signals.write_time_history`, docs/time_history_format.md) as
``OUT/NNN_<case>.npz`` and keeps only the outcome in the runner's chunk
``OUT/parts/chunk-NNNNNN.npz`` — the mark of a finished case. A rerun with the same study
skips the finished cases (another study in the same ``OUT`` is refused, naming the cases
that differ); a chunk whose record was not yet moved out (a kill in between) is completed,
one whose record file was removed is computed again.

A case that stops early (film failure, outside the force model's domain) or cannot start
(no equilibrium, a speed outside a surrogate's table) is a finished case with that status
and message; it never stops the study. Ctrl-C stops the study, keeps the finished cases,
and the same command resumes.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from solver._blas import single_thread_blas
from solver.doe.runner import (
    Chunk,
    RunResult,
    chunk_path,
    finished_chunks,
    open_parts,
    run_chunks,
    write_chunk,
)
from solver.status import SolverError, Status
from solver.study.spec import Case, Study, fingerprint, machine_of

PARTS = "parts"
ERROR = "error"  #: status of a case whose simulation raised (message: the exception)
RECORD_KEYS = ("time_s", "data", "channel_names", "units", "metadata_json")
#: exceptions of a case that are its result (a computation without a physical answer, a
#: bad value met only at run time); anything else is a bug and stops the study loudly
CASE_ERRORS = (SolverError, ValueError, ArithmeticError, np.linalg.LinAlgError)


@contextmanager
def one_kernel_path() -> Iterator[None]:
    """Run the enclosed case on one path of the compiled kernels (:mod:`solver._jit`):
    ``$SSV_JIT`` if set, else ``compiled``. The entry points switch their process to
    ``auto`` (the numpy twins until the compiled kernels are ready, equal to ~1e-12 only),
    so without this a case's record would depend on where it ran and on the state of numba's
    cache; with it a serial run, a cluster run and a resumed run write the same bits."""
    try:
        from solver import _jit
    except ImportError:  # no compiled kernels in this installation: one path already
        yield
        return
    state = getattr(_jit, "_state", {})
    saved = state.get("mode")
    _jit.set_mode(os.environ.get(_jit.ENV, "").strip().lower() or "compiled")
    try:
        yield
    finally:
        _jit.set_mode(saved)


def run_case(payload: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The runner's function: simulate one case (BLAS pinned to one thread), with the
    arguments ``ssv simulate`` builds from the same options
    (:func:`solver.cli.simulate.simulate_arguments`).

    ``payload``: ``case`` (:class:`Case`), ``machine``, ``study`` (its name); the kernels on
    :func:`one_kernel_path`. Returns the
    record's arrays (:data:`RECORD_KEYS`, absent when there is no record) and
    ``outcome_json``: status, message, the simulation's counters, wall and CPU time of
    the case. A run stopped by Ctrl-C (serial runs) raises ``KeyboardInterrupt``: an
    interrupted case is not a finished one."""
    from solver.cli.simulate import simulate_arguments
    from solver.transient import simulate

    case: Case = payload["case"]
    clock, cpu = time.perf_counter(), time.process_time()
    record, counters = None, {}
    with single_thread_blas(), one_kernel_path():
        try:
            kwargs = simulate_arguments(case.args(), payload["machine"])
            kwargs["metadata"].update({"study": payload["study"], "case": case.name,
                                       "command": case.command})  # fmt: skip
            res = simulate(**kwargs)
        except CASE_ERRORS as exc:
            status = exc.status if isinstance(exc, SolverError) else ERROR
            message = f"{type(exc).__name__}: {exc}"
        else:
            if res.status is Status.INTERRUPTED:
                raise KeyboardInterrupt
            status, message, record = res.status, res.message, res.record
            counters = dict(res.counters)
    outcome = {
        "status": str(status), "message": message, "counters": counters,
        "wall_s": time.perf_counter() - clock, "cpu_s": time.process_time() - cpu,
        "worker_pid": os.getpid(),
    }  # fmt: skip
    out = {"outcome_json": np.array(json.dumps(outcome, allow_nan=True))}
    if record is not None:
        out.update(
            time_s=record.time_s, data=record.data,
            channel_names=np.array(record.channel_names, dtype=str),
            units=np.array(record.units, dtype=str),
            metadata_json=np.array(json.dumps(dict(record.metadata), allow_nan=False)),
        )  # fmt: skip
    return out


def _write_record(path: Path, arrays: Mapping[str, np.ndarray]) -> Path:
    """The record arrays as an ``ssv-time-history`` file, atomically (temporary name)."""
    from solver.signals.records import TimeHistory, write_time_history

    rec = TimeHistory(
        np.asarray(arrays["time_s"], float), np.asarray(arrays["data"], float),
        tuple(str(s) for s in np.atleast_1d(arrays["channel_names"])),
        tuple(str(s) for s in np.atleast_1d(arrays["units"])),
        json.loads(str(arrays["metadata_json"])),
    )  # fmt: skip
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
    write_time_history(tmp, rec)
    os.replace(tmp, path)
    return path


def _read_chunk(parts: Path, index: int) -> dict[str, np.ndarray]:
    with np.load(chunk_path(parts, index), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def store_case(out: Path, parts: Path, case: Case) -> None:
    """Move a finished chunk's record into ``out`` and keep only its outcome in the chunk
    (idempotent: a chunk already reduced is left as it is)."""
    arrays = _read_chunk(parts, case.index)
    if "data" not in arrays:
        return
    _write_record(out / case.file_name, arrays)
    outcome = json.loads(str(arrays["outcome_json"]))
    outcome["record"] = case.file_name
    write_chunk(parts, case.index, {"outcome_json": np.array(json.dumps(outcome))})


def case_outcome(parts: Path, index: int) -> dict | None:
    """The outcome of a finished case (None: not finished)."""
    if not chunk_path(parts, index).is_file():
        return None
    return json.loads(str(_read_chunk(parts, index)["outcome_json"]))


def _reconcile(out: Path, parts: Path, study: Study) -> None:
    """Finish what a kill interrupted: records still in their chunk are written; a case
    whose record file is gone is computed again."""
    for i in sorted(finished_chunks(parts, len(study))):
        case = study.cases[i]
        store_case(out, parts, case)
        outcome = case_outcome(parts, i)
        if outcome.get("record") and not (out / case.file_name).is_file():
            chunk_path(parts, i).unlink()


@dataclass(frozen=True)
class StudyRun:
    """What :func:`run_study` did: the runner's :class:`RunResult` (``computed``/``reused``
    case indices, scheduler, workers, wall time), the output directory and every case's
    outcome (None for a case not yet run)."""

    study: Study
    out: Path
    run: RunResult
    outcomes: tuple[dict | None, ...]

    @property
    def status(self) -> Status:
        return self.run.status

    @property
    def complete(self) -> bool:
        return self.run.complete


def run_study(
    study: Study,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    max_cases: int | None = None,
) -> StudyRun:
    """Run every case of ``study`` not yet finished in ``out`` (module docstring).

    ``scheduler``/``workers`` as in :func:`solver.doe.runner.run_chunks` (None: a new
    local cluster, one single-threaded process per core; an address; ``"serial"``);
    ``max_cases``: compute at most this many cases in this call (the rest by a rerun)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    parts = out / PARTS
    fp = fingerprint(study)
    open_parts(parts, fp, len(study))  # refuses another study before anything is touched
    _reconcile(out, parts, study)
    chunks = [
        Chunk(c.index, 1, {"case": c, "machine": machine_of(c), "study": study.name})
        for c in study.cases
    ]
    run = run_chunks(
        run_case, chunks, parts, fp, scheduler=scheduler, workers=workers,
        progress=progress, desc=study.name, unit="case", max_chunks=max_cases,
        on_chunk=lambda i: store_case(out, parts, study.cases[i]),
    )  # fmt: skip
    outcomes = tuple(case_outcome(parts, i) for i in range(len(study)))
    return StudyRun(study, out, run, outcomes)
