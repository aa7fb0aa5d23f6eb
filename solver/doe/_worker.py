"""Dask worker preload of the local cluster (:mod:`solver.doe.runner`): the workers ignore
SIGINT, so a Ctrl-C in the terminal reaches only the driver, which keeps the finished
chunks, cancels the rest and closes the cluster (instead of every worker dying with a
KeyboardInterrupt traceback)."""

from __future__ import annotations

import signal
import threading


def dask_setup(worker) -> None:  # the preload entry point Dask calls in each worker
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
