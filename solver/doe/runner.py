"""The one parallel runner (ARCHITECTURE: "Parallel work goes through one runner").

:func:`run_chunks` maps a pure function ``fn(payload) -> dict[str, ndarray]`` over chunks
of work on Dask (``dask.distributed``): a local cluster by default (one single-threaded
worker process per core: the kernels are single-threaded and pin BLAS themselves), an
existing cluster by address (``tcp://host:8786``), or this process (``"serial"``, no
Dask). Datasets are its first user; parameter studies of simulations (issue 11) are next.

Resumable by construction: each finished chunk is written atomically (temporary file, then
``os.replace``) as ``chunk-NNNNNN.npz`` into a parts directory whose ``manifest.json``
holds the run's **fingerprint** (everything that determines the results: inputs, seed,
bearing hash, settings). A rerun with the same fingerprint skips the finished chunks; a
different fingerprint in the same directory is refused (:class:`RunnerError` naming the
differing entries). Ctrl-C (KeyboardInterrupt) cancels what is queued, keeps every
finished chunk and returns a result with status ``interrupted``.

Workers of a remote cluster need this package installed (``pip install -e .``); ``fn``
and its payloads must pickle (module-level functions, ``functools.partial`` of them).
"""

from __future__ import annotations

import json
import logging
import os
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from solver.status import Outcome, Status

PARTS_FORMAT = "ssv-runner-parts"
MANIFEST = "manifest.json"
SERIAL = "serial"  #: scheduler value: run in this process, no Dask
#: seconds to wait for a cluster (or a worker) when closing after an interruption
CLOSE_TIMEOUT_S = 10.0
#: run in each local worker at start: ignore SIGINT (Ctrl-C is the driver's to handle)
WORKER_PRELOAD = "solver.doe._worker"


class RunnerError(ValueError):
    """A run that cannot start: a parts directory of another run, a bad scheduler."""


@dataclass(frozen=True)
class Chunk:
    """One unit of work: ``index`` (its place in the result), ``size`` (work items for
    the progress bar, e.g. states) and the ``payload`` handed to ``fn``."""

    index: int
    size: int
    payload: Any


@dataclass(frozen=True)
class RunResult:
    """Outcome of :func:`run_chunks`. ``computed``/``reused``: chunk indices computed in
    this run / found finished in ``parts_dir``; ``scheduler`` ``"serial"``, ``"local"`` or
    the address; ``wall_s`` includes starting and closing a local cluster."""

    status: Status
    message: str
    parts_dir: Path
    n_chunks: int
    computed: tuple[int, ...]
    reused: tuple[int, ...]
    wall_s: float
    scheduler: str
    workers: int
    manifest: Mapping[str, Any] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        return len(self.computed) + len(self.reused) == self.n_chunks

    @property
    def outcome(self) -> Outcome:
        return Outcome(self.status, self.message, {
            "chunks": self.n_chunks, "chunks_computed": len(self.computed),
            "chunks_reused": len(self.reused)})  # fmt: skip


def chunk_path(parts_dir: Path, index: int) -> Path:
    return Path(parts_dir) / f"chunk-{index:06d}.npz"


def _normalized(obj) -> Any:
    return json.loads(json.dumps(obj, sort_keys=True))


def open_parts(parts_dir: Path, fingerprint: Mapping[str, Any], n_chunks: int) -> dict:
    """Create the parts directory with its manifest, or check an existing one against
    ``fingerprint``; returns the manifest (``created_utc`` of the first run)."""
    parts_dir = Path(parts_dir)
    fp = _normalized({**fingerprint, "n_chunks": n_chunks})
    mpath = parts_dir / MANIFEST
    if mpath.is_file():
        manifest = json.loads(mpath.read_text())
        old = manifest.get("fingerprint", {})
        if manifest.get("format") != PARTS_FORMAT or old != fp:
            diff = [
                f"{k}: {old.get(k)!r} here, {fp.get(k)!r} asked"
                for k in sorted(set(old) | set(fp))
                if old.get(k) != fp.get(k)
            ]
            raise RunnerError(
                f"{parts_dir} holds the finished chunks of another run "
                f"({'; '.join(diff) or 'not an ' + PARTS_FORMAT + ' directory'}); "
                "rerun with the same arguments, or remove it / choose another output"
            )
        for stale in parts_dir.glob(".chunk-*.tmp"):  # a write cut short by a kill
            stale.unlink()
        return manifest
    if parts_dir.exists() and any(parts_dir.iterdir()):
        raise RunnerError(f"{parts_dir} exists and is not a parts directory of this runner")
    parts_dir.mkdir(parents=True, exist_ok=True)
    manifest = {  # a parts directory serves one run at a time
        "format": PARTS_FORMAT,
        "created_utc": utc_now(),
        "fingerprint": fp,
    }
    _atomic_write_text(mpath, json.dumps(manifest, indent=1, sort_keys=True))
    return manifest


def utc_now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_chunk(parts_dir: Path, index: int, arrays: Mapping[str, np.ndarray]) -> Path:
    """Write one chunk's arrays atomically (a reader never sees a partial file)."""
    path = chunk_path(parts_dir, index)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        np.savez(fh, **{k: np.asarray(v) for k, v in arrays.items()})
    os.replace(tmp, path)
    return path


def read_chunks(parts_dir: Path, n_chunks: int) -> dict[str, np.ndarray]:
    """The chunks' arrays concatenated along axis 0, in chunk order."""
    pieces: dict[str, list[np.ndarray]] = {}
    for i in range(n_chunks):
        with np.load(chunk_path(parts_dir, i), allow_pickle=False) as z:
            for k in z.files:
                pieces.setdefault(k, []).append(z[k])
    return {k: np.concatenate(v) for k, v in pieces.items()}


def finished_chunks(parts_dir: Path, n_chunks: int) -> set[int]:
    return {i for i in range(n_chunks) if chunk_path(parts_dir, i).is_file()}


def local_workers() -> int:
    """Cores available to this process (the default number of local workers)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def local_cluster_options(n_workers: int) -> dict:
    """``LocalCluster`` options of the runner: single-threaded worker processes, no
    dashboard, the scheduler's HTTP endpoint on a free local port (several clusters on one
    machine do not collide on 8787)."""
    return {
        "n_workers": n_workers, "threads_per_worker": 1, "processes": True,
        "dashboard_address": None, "scheduler_kwargs": {"dashboard_address": "127.0.0.1:0"},
        "silence_logs": logging.ERROR,
    }  # fmt: skip


class _Dask:
    """A Dask client on a new local cluster or an existing scheduler; closes what it
    started."""

    def __init__(self, scheduler: str | None, workers: int | None):
        import dask
        from dask.distributed import Client, LocalCluster

        self.cluster = None
        if scheduler is None:
            n = workers or local_workers()
            # no statistical profiler in the workers (a stack sample every 10 ms of kernels
            # that gain nothing from it)
            config = {"distributed.worker.preload": [WORKER_PRELOAD],
                      "distributed.worker.profile.enabled": False}  # fmt: skip
            with dask.config.set(config):
                self.cluster = LocalCluster(**local_cluster_options(n))
            self.client = Client(self.cluster)
            self.label = "local"
        else:
            self.client = Client(scheduler, timeout=30)
            self.label = scheduler
        self.workers = len(self.client.nthreads())

    def close(self) -> None:
        self.client.close(timeout=CLOSE_TIMEOUT_S)
        if self.cluster is not None:
            self.cluster.close(timeout=CLOSE_TIMEOUT_S)


def run_chunks(
    fn: Callable[[Any], Mapping[str, np.ndarray]],
    chunks: Sequence[Chunk],
    parts_dir: str | Path,
    fingerprint: Mapping[str, Any],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    desc: str = "chunks",
    unit: str = "item",
    max_chunks: int | None = None,
    on_chunk: Callable[[int], None] | None = None,
) -> RunResult:
    """Compute ``fn(chunk.payload)`` for every chunk not yet finished in ``parts_dir``.

    Parameters
    ----------
    fn : pure function of a payload returning named arrays (first axis: the chunk's rows).
    chunks : the work, indices ``0 .. n-1``.
    parts_dir : where finished chunks live (created with a manifest of ``fingerprint``).
    fingerprint : JSON-able description of everything that determines the results.
    scheduler : None (a new local cluster of ``workers`` processes, default one per core),
        ``"serial"`` (this process, no Dask) or a scheduler address (an existing cluster).
    progress : a tqdm bar over the chunks' sizes (stderr).
    max_chunks : stop after computing this many chunks (a bounded session; the rest is
        done by a rerun); the result is then ``interrupted``.
    on_chunk : called with the index of each chunk once it is written.

    Returns a :class:`RunResult`; ``status`` ``ok`` when every chunk is finished,
    ``interrupted`` after Ctrl-C or ``max_chunks`` (finished chunks are kept). An exception
    raised by ``fn`` propagates after the finished chunks are written and the cluster is
    closed.
    """
    from tqdm import tqdm

    t0 = time.perf_counter()
    if workers is not None and scheduler not in (None, SERIAL):
        raise RunnerError(
            f"workers = {workers} applies to a new local cluster; "
            f"scheduler {scheduler!r} has its own workers"
        )
    if scheduler == SERIAL and workers not in (None, 1):
        raise RunnerError(f"a serial run has one worker (this process), not {workers}")
    parts_dir = Path(parts_dir)
    n = len(chunks)
    if [c.index for c in chunks] != list(range(n)):
        raise ValueError("chunks must be indexed 0 .. n-1 in order")
    manifest = open_parts(parts_dir, fingerprint, n)
    done = finished_chunks(parts_dir, n)
    todo = [c for c in chunks if c.index not in done]
    if max_chunks is not None:
        todo_run = todo[: max(int(max_chunks), 0)]
    else:
        todo_run = todo
    computed: list[int] = []
    status, message = Status.OK, ""
    label = SERIAL if scheduler == SERIAL else (scheduler or "local")
    n_workers = {SERIAL: 1, None: int(workers or local_workers())}.get(scheduler, 0)
    bar = tqdm(
        total=sum(c.size for c in chunks), initial=sum(chunks[i].size for i in done),
        unit=unit, desc=desc, disable=not progress, dynamic_ncols=True,
    )  # fmt: skip

    def finish(index: int, arrays) -> None:
        write_chunk(parts_dir, index, arrays)
        computed.append(index)
        bar.update(chunks[index].size)
        if on_chunk is not None:
            on_chunk(index)

    dask = None
    try:
        if todo_run and scheduler == SERIAL:
            for c in todo_run:
                finish(c.index, fn(c.payload))
        elif todo_run:
            from dask.distributed import as_completed

            dask = _Dask(scheduler, workers)
            label, n_workers = dask.label, dask.workers
            tag = f"{desc}-{uuid.uuid4().hex[:8]}"
            futures = [
                dask.client.submit(fn, c.payload, key=f"{tag}-{c.index}", pure=False)
                for c in todo_run
            ]
            index_of = {f.key: c.index for f, c in zip(futures, todo_run, strict=True)}
            try:
                for fut in as_completed(futures):
                    finish(index_of[fut.key], fut.result())
                    fut.release()
            finally:
                pending = [f for f in futures if not f.done()]
                if pending:
                    dask.client.cancel(pending)
    except KeyboardInterrupt:
        status = Status.INTERRUPTED
        message = "interrupted (Ctrl-C)"
    finally:
        bar.close()
        if dask is not None:
            dask.close()
    left = n - len(done) - len(computed)
    if status is Status.OK and left:
        status, message = Status.INTERRUPTED, f"stopped after max_chunks = {max_chunks}"
    if status is Status.INTERRUPTED:
        message += (
            f": {len(done) + len(computed)} of {n} chunks finished and kept in {parts_dir}, "
            f"{left} left; rerun the same command to resume"
        )
    return RunResult(
        status=status,
        message=message,
        parts_dir=parts_dir,
        n_chunks=n,
        computed=tuple(sorted(computed)),
        reused=tuple(sorted(done)),
        wall_s=time.perf_counter() - t0,
        scheduler=label,
        workers=n_workers,
        manifest=manifest,
    )
