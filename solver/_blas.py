"""The package's one BLAS-thread mechanism: pin OpenBLAS to one thread inside a kernel call.

SPEC §3 measured multi-threaded BLAS making the 20x30 banded Cholesky factorizations about
7x slower (thread start-up dominates a ~0.1 ms kernel); on the 2-core machines here the
measured factor was 7.3x (0.84 ms vs 0.116 ms per pad). Importing :mod:`solver` changes
nothing in the host process (a notebook with torch, a Dask worker keeps its thread pools);
the kernels that need it wrap their work in :func:`single_thread_blas` (a context manager)
or :func:`single_threaded` (a decorator) at the entry point of the call, never per pad.

``threadpoolctl`` enumerates the loaded libraries on every call (~0.1 ms); this module finds
the OpenBLAS libraries loaded in the process once (numpy's and scipy's wheels each ship
one) and calls their ``*_set_num_threads`` entry points through :mod:`ctypes` (~1 µs).
Outside Linux, or if no such library is loaded, pinning is a no-op and
:func:`pinning_available` is False (a performance, never a correctness, matter).
"""

from __future__ import annotations

import ctypes
import functools
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import lru_cache

# Symbol pairs (setter, getter) exported by the OpenBLAS builds numpy/scipy wheels bundle.
_SYMBOLS = (
    ("scipy_openblas_set_num_threads64_", "scipy_openblas_get_num_threads64_"),
    ("scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"),
    ("openblas_set_num_threads64_", "openblas_get_num_threads64_"),
    ("openblas_set_num_threads", "openblas_get_num_threads"),
)


@lru_cache(maxsize=1)
def _controls() -> tuple[tuple, ...]:
    import scipy.linalg  # noqa: F401  (make sure scipy's OpenBLAS is loaded)

    try:
        with open("/proc/self/maps") as fh:
            maps = fh.read()
    except OSError:
        return ()
    paths = sorted(set(re.findall(r"(/\S*openblas\S*\.so\S*)", maps)))
    out = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for set_name, get_name in _SYMBOLS:
            setter = getattr(lib, set_name, None)
            getter = getattr(lib, get_name, None)
            if setter is not None and getter is not None:
                setter.argtypes = [ctypes.c_int]
                setter.restype = None
                getter.restype = ctypes.c_int
                out.append((setter, getter))
                break
    return tuple(out)


def pinning_available() -> bool:
    """True when at least one loaded OpenBLAS could be pinned."""
    return bool(_controls())


@contextmanager
def single_thread_blas() -> Iterator[None]:
    """Run the enclosed block with every loaded OpenBLAS pinned to one thread.

    Restores the previous thread counts on exit. Re-entrant (nested use is cheap)."""
    ctl = _controls()
    saved = [getter() for _, getter in ctl]
    try:
        for setter, _ in ctl:
            setter(1)
        yield
    finally:
        for (setter, _), n in zip(ctl, saved, strict=True):
            setter(n)


def single_threaded(fn: Callable) -> Callable:
    """Decorator: run ``fn`` inside :func:`single_thread_blas`."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with single_thread_blas():
            return fn(*args, **kwargs)

    return wrapper
