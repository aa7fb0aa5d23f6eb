"""Compiled kernels without a compile stall at first use (issue 10).

The Reynolds pad kernels (:mod:`solver.thrust.pad`, :mod:`solver.thrust.reynolds`) are
numba functions with ``cache=True``: compiled once per installation (about 20-30 s of CPU)
into numba's on-disk cache (``solver/thrust/__pycache__``, or ``NUMBA_CACHE_DIR``, or the
user cache when the tree is read-only), loaded in ~0.3 s by every later process. This
module decides, per kernel call, whether to run the compiled kernels or their numpy twin
(:mod:`solver.thrust._pad_numpy`: the same algorithm, the same answers to ~1e-12, about 3-5x
slower per state), so that the first use of a fresh installation never waits for the
compiler.

Modes (:func:`mode`; the environment variable ``SSV_JIT`` overrides the default):

- ``compiled`` (the library default): always the compiled kernels. A process that finds
  the cache cold compiles them at first use, under a file lock: a second process waiting
  for the same compilation (e.g. the other Dask worker) loads the result instead of
  compiling again.
- ``auto``: the compiled kernels once they are ready (loaded in this process, or the disk
  cache is warm), the numpy path until then, for calls of at most :data:`NUMPY_MAX_PADS`
  pads (one or two states: the CLI, the explorer, an integrator's step); larger batches
  (dataset chunks, ``evaluate_many``) wait for the compiled kernels, whose throughput
  matters more than the wait, and which keeps a batch run on one path.
  :func:`warm_in_background` switches a process to this mode.
- ``numpy``: always the numpy path (no numba compilation at all).

The background precompile: :func:`warm_in_background` (the one-line hook of the entry
points, ``ssv`` and the explorer) starts ``python -m solver._jit warm`` in a subprocess
unless the cache is already warm, and returns at once. The subprocess compiles every
kernel signature the solver uses on a tiny problem, filling numba's cache, then writes a
stamp file beside the cache; the calling process keeps computing on the numpy path and
switches to the compiled kernels at its first call after the stamp appears (loading them
costs ~0.3 s once). The stamp records numba's version, the Python version, the CPU and the
size and modification time of the kernel sources (what numba's cache index keys on), so a
changed source or another machine reads as a cold cache. ``python -m solver._jit status``
prints the state. Where no cache location is writable nothing is started and the kernels
are compiled in the process at first use (the only case with a stall).

``import solver`` stays free of side effects: nothing here runs at import time; numba is
imported only by the kernel modules.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

ENV = "SSV_JIT"
MODES = ("compiled", "auto", "numpy")
NUMPY_MAX_PADS = 64  # auto mode: calls of at most this many pads run on numpy while cold
STAMP_NAME = "ssv-jit-stamp.json"
LOCK_NAME = "ssv-jit.lock"
KERNEL_SOURCES = ("solver/thrust/reynolds.py", "solver/thrust/pad.py",
                  "solver/forces/_similarity_kernel.py",
                  "solver/forces/_interp_kernel.py", "solver/forces/_ann_kernel.py")  # fmt: skip

_state: dict = {"mode": None, "warm_ok": False, "child": None, "ensured": False}
_lock = threading.Lock()


def mode() -> str:
    """The current mode: :func:`set_mode`'s, else ``$SSV_JIT``, else ``compiled``."""
    if _state["mode"] is not None:
        return _state["mode"]
    env = os.environ.get(ENV, "").strip().lower()
    if env and env not in MODES:
        raise ValueError(f"{ENV}={env!r}: expected one of {', '.join(MODES)}")
    return env or "compiled"


def set_mode(value: str | None) -> None:
    """Set the mode of this process (``None``: back to ``$SSV_JIT`` or the default)."""
    if value is not None and value not in MODES:
        raise ValueError(f"jit mode must be one of {MODES} or None, got {value!r}")
    _state["mode"] = value


def _root() -> Path:
    return Path(__file__).resolve().parents[1]


def cache_dir() -> Path | None:
    """numba's cache directory of the pad kernels, or None where nothing can be cached."""
    from solver.thrust import pad

    path = getattr(getattr(pad._newton_kernel, "_cache", None), "_cache_path", None)
    return Path(path) if path else None


def _key() -> dict:
    import llvmlite.binding as ll
    import numba

    files = {}
    for rel in KERNEL_SOURCES:
        try:
            st = (_root() / rel).stat()
        except OSError:  # a kernel module this installation does not ship
            files[rel] = None
            continue
        files[rel] = [st.st_mtime, st.st_size]
    return {
        "numba": numba.__version__,
        "python": sys.version,
        "cpu": numba.config.CPU_NAME or ll.get_host_cpu_name(),
        "features": numba.config.CPU_FEATURES or "",
        "sources": files,
    }


def cache_warm() -> bool:
    """Whether the on-disk cache holds every pad kernel for this installation (the stamp
    written by :func:`warm` matches the sources, numba, Python and CPU)."""
    if _state["warm_ok"]:
        return True
    d = cache_dir()
    if d is None:
        return False
    try:
        ok = json.loads((d / STAMP_NAME).read_text()) == _key()
    except (OSError, ValueError):
        return False
    _state["warm_ok"] = ok
    return ok


def loaded() -> bool:
    """Whether the main pad kernel is compiled or loaded in this process."""
    from solver.thrust import pad

    return bool(pad._newton_kernel.overloads)  # (not .signatures: 18 µs a call, this 0.2)


@contextlib.contextmanager
def _file_lock(blocking: bool = True):
    """An exclusive lock on the cache directory (yields False if not acquired)."""
    d = cache_dir()
    if d is None:
        yield True
        return
    try:
        import fcntl
    except ImportError:  # not POSIX: no cross-process lock, numba's writes are atomic
        yield True
        return
    d.mkdir(parents=True, exist_ok=True)
    with open(d / LOCK_NAME, "a+") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _ensure_compiled() -> None:
    """Compiled mode, first call: load the kernels, or compile them under the lock (a
    process that waited for another one's compilation then loads its result)."""
    if _state["ensured"]:
        return
    with _lock:
        if _state["ensured"]:
            return
        if not loaded() and cache_dir() is not None and not cache_warm():
            with _file_lock():
                _state["warm_ok"] = False
                if not cache_warm():
                    warm()
        _state["ensured"] = True


def _child_running() -> bool:
    child = _state["child"]
    return child is not None and child.poll() is None


def use_compiled(n_pads: int) -> bool:
    """The path of a kernel call on ``n_pads`` pads: True for the compiled kernels."""
    m = mode()
    if m == "numpy":
        return False
    if m == "auto" and not loaded() and cache_dir() is not None and not cache_warm():
        child = _state["child"]
        if child is None:
            warm_in_background()
            child = _state["child"]
        # numpy while the compilation runs; if it ended without a warm cache (it failed),
        # compile here as the compiled mode does
        if n_pads <= NUMPY_MAX_PADS and child is not None and child.poll() is None:
            return False
    _ensure_compiled()
    return True


class KernelSwitch:
    """The compiled-or-numpy choice of one compiled kernel outside the pad kernels (the
    similarity and interpolator force models), one mechanism for both.

    ``flag`` (:meth:`set`): ``True`` the compiled kernel (compiled, or loaded from numba's
    on-disk cache, at the next call if it is not ready: blocking); ``False`` numpy only;
    ``None`` (the default) as this module's :func:`mode`: ``compiled`` as True, ``numpy`` as
    False, ``auto`` the kernel once it is loaded or the cache is warm (its stamp covers the
    kernel's source) and, until then, numpy for calls of at most :data:`NUMPY_MAX_PADS`
    units (pads or states) while :func:`warm_in_background`'s process fills the cache, or a
    daemon thread runs :meth:`precompile` where no process can start; larger calls wait
    for the kernel. ``ready`` and ``warm`` are the kernel module's "loaded in this
    process" test (it runs at every call: a dispatcher's ``overloads``, not its
    ``signatures`` property, which costs 18 µs on the 2.0 GHz machines) and its
    compile-or-load call."""

    def __init__(self, name: str, ready, warm) -> None:
        self.name = name
        self.flag: bool | None = None
        self.ready = ready  # () -> bool: loaded in this process (calls cost no compilation)
        self._warm = warm
        self.warming: list[threading.Thread] = []  # the background compile, at most once
        self.errors: list[BaseException] = []
        if hasattr(os, "register_at_fork"):
            os.register_at_fork(before=self._join)

    def set(self, flag: bool | None) -> None:
        if flag not in (True, False, None):
            raise ValueError(f"use_compiled: flag must be True, False or None, got {flag!r}")
        self.flag = flag

    def precompile(self) -> float:
        """Compile the kernel, or load it from numba's cache, in this thread; the seconds it
        took (≈ 0 when it was ready)."""
        t0 = time.perf_counter()
        self._warm()
        return time.perf_counter() - t0

    def _background(self) -> None:
        try:
            self.precompile()
        except Exception as exc:  # kept: small calls stay on numpy, batches compile and raise
            self.errors.append(exc)

    def _join(self) -> None:
        """Before a fork: let a running background compile finish (a child forked while the
        thread holds numba's compiler lock would wait for it forever)."""
        for th in self.warming:
            th.join()

    def _start(self) -> None:
        if self.warming or self.errors:
            return
        th = threading.Thread(target=self._background, name=f"{self.name}-precompile",
                              daemon=True)  # fmt: skip
        self.warming.append(th)
        th.start()

    def now(self, n_units: int) -> bool:
        """The path of a call on ``n_units`` pads or states: True for the compiled kernel."""
        if self.flag is not None:
            return self.flag
        if self.ready():
            return True
        m = mode()
        if m == "numpy":
            return False
        if m == "compiled" or n_units > NUMPY_MAX_PADS or self.errors:
            return True  # compile, or load from the cache, now
        # auto: a warm cache loads in a fraction of a second; else numpy while the
        # background precompile process fills it, or a thread where none can be started
        if self.warming:  # the thread runs (ready() once it is done)
            return False
        if cache_warm():
            return True
        child = _state.get("child")
        if child is not None:  # running: numpy; ended without a warm cache: compile here
            return child.poll() is not None
        if not warm_in_background():
            self._start()
        return False


def warm_in_background() -> bool:
    """Start the background precompile unless the kernels are ready, and then switch this
    process to ``auto`` (numpy until the compiled kernels are ready; an explicit
    ``$SSV_JIT`` or :func:`set_mode` wins). Returns at once; True when a subprocess runs.
    The hook of the entry points: call it first thing in a command or server."""
    if mode() == "numpy" or cache_dir() is None or cache_warm() or loaded():
        return False
    with _lock:
        if _child_running():
            return True
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(
            [str(_root())] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
        )
        env[ENV] = "compiled"
        try:
            _state["child"] = subprocess.Popen(
                [sys.executable, "-m", "solver._jit", "warm", "--quiet"],
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                env=env, close_fds=True, start_new_session=True,
            )  # fmt: skip
        except OSError:  # no subprocess: the kernels compile at first use, as before
            return False
        if _state["mode"] is None and not os.environ.get(ENV):
            _state["mode"] = "auto"
    return True


def wait(timeout_s: float | None = None) -> bool:
    """Wait for this process's background precompile; True when the cache is warm."""
    child = _state["child"]
    if child is not None:
        try:
            child.wait(timeout_s)
        except subprocess.TimeoutExpired:
            return False
    return cache_warm()


KERNEL_MODULES = ("solver.thrust.reynolds", "solver.thrust.pad",
                  "solver.forces._similarity_kernel", "solver.forces._interp_kernel",
                  "solver.forces._ann_kernel")  # fmt: skip


def _clear_cache() -> int:
    """Remove the kernel modules' numba cache files before a warm-up; returns how many.

    numba keys a cached kernel on its own source file only: a kernel of ``pad.py`` that
    inlines a function of ``reynolds.py`` would load stale (old machine code, old answers)
    after an edit of ``reynolds.py`` alone. The stamp covers every kernel source, so a
    warm-up (run only when the stamp does not match) starts from an empty cache."""
    import importlib

    removed = 0
    for name in KERNEL_MODULES:
        try:
            module = importlib.import_module(name)
        except ImportError:  # a kernel module this installation does not ship
            continue
        stem = name.rsplit(".", 1)[1]
        dirs = {
            Path(path)
            for obj in vars(module).values()
            if (path := getattr(getattr(obj, "_cache", None), "_cache_path", None))
        }
        for d in dirs:
            for f in list(d.glob(f"{stem}.*.nbi")) + list(d.glob(f"{stem}.*.nbc")):
                with contextlib.suppress(OSError):
                    f.unlink()
                    removed += 1
    return removed


def warm() -> dict[str, float]:
    """Compile (or load) every kernel signature the solver uses, in this process, and write
    the stamp. Returns the seconds per step. The work is tiny: the signatures depend on
    the array types only, not on the grid size."""
    from solver.thrust import pad

    key = _key()  # the sources as compiled: one edited meanwhile reads as cold afterwards
    if not loaded():  # this process compiles or loads them now: from an empty cache
        _clear_cache()
    prev = _state["mode"]
    _state["mode"] = "compiled"
    _state["ensured"] = True  # this is the compilation the lock protects
    try:
        times = pad.warm_kernels()
        from solver.forces import similarity  # its kernel: solver.forces._similarity_kernel

        times["similarity kernel"] = similarity.precompile()
        from solver.forces import interpolator  # its kernel: solver.forces._interp_kernel

        times["interpolator kernel"] = interpolator.precompile()
        from solver.forces import ann  # its kernels: solver.forces._ann_kernel

        times["ann kernels"] = ann.precompile()
    finally:
        _state["mode"] = prev
    d = cache_dir()
    if d is not None:
        d.mkdir(parents=True, exist_ok=True)
        tmp = d / f"{STAMP_NAME}.{os.getpid()}"
        tmp.write_text(json.dumps(key))
        os.replace(tmp, d / STAMP_NAME)
        _state["warm_ok"] = True
    return times


def status() -> dict:
    """Mode, cache directory, whether the cache is warm and the kernels loaded."""
    d = cache_dir()
    return {"mode": mode(), "cache_dir": None if d is None else str(d),
            "cache_warm": cache_warm(), "loaded": loaded(),
            "background": _child_running()}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """``python -m solver._jit warm [--quiet]`` or ``python -m solver._jit status``."""
    args = sys.argv[1:] if argv is None else list(argv)
    if not args or args[0] not in ("warm", "status"):
        print("usage: python -m solver._jit warm [--quiet] | status", file=sys.stderr)
        return 2
    if args[0] == "status":
        print(json.dumps(status(), indent=2))
        return 0
    quiet = "--quiet" in args[1:]
    t0 = time.process_time()
    if cache_dir() is None:
        print("no writable numba cache location: kernels compile in each process",
              file=sys.stderr)  # fmt: skip
        return 1
    with _file_lock():
        _state["warm_ok"] = False
        if cache_warm():
            if not quiet:
                print("cache already warm:", cache_dir())
            return 0
        times = warm()
    if not quiet:
        for name, s in times.items():
            print(f"{name:<32} {s:7.2f} s")
        print(f"kernels compiled into {cache_dir()} in {time.process_time() - t0:.1f} s CPU")
    return 0


if __name__ == "__main__":  # run as solver._jit, not as a second copy named __main__
    from solver._jit import main as _main

    sys.exit(_main())
