"""Numerical engine: rotor finite elements, thrust bearing, linear and nonlinear analyses.

Importing :mod:`solver` limits BLAS/LAPACK to ``SSV_BLAS_THREADS`` threads (default 1):
our kernels are many small dense and banded factorizations, for which multi-threaded BLAS
was measured several times slower (SPEC §3). Set ``SSV_BLAS_THREADS=0`` to leave the BLAS
thread pool alone.
"""

import os as _os

from threadpoolctl import threadpool_limits as _threadpool_limits

_n = int(_os.environ.get("SSV_BLAS_THREADS", "1"))
if _n > 0:
    _blas_limits = _threadpool_limits(limits=_n, user_api="blas")
