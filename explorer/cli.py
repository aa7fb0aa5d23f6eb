"""The explorer's command line: ``python -m explorer`` and ``ssv explore`` are this.

:func:`main` owns the options (model, interface, port, export folder, sweep size) and the
serving; ``ssv explore`` (:mod:`solver.cli.explore`) forwards its arguments here. The
dependency goes one way, ``solver.cli`` → ``explorer``: nothing in ``explorer`` imports
``solver.cli``. viser and trimesh load only once a server starts, so ``--help`` is fast.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from pathlib import Path

from solver.model.tomlread import ModelError
from solver.paths import default_model_path

PROG = "python -m explorer"
DEFAULT_HOST = "127.0.0.1"  # viser's own default is 0.0.0.0 (all interfaces): never that
DEFAULT_PORT = 8080
DEFAULT_EXPORT_DIR = Path("explorer-export")


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    from explorer.compute import SWEEP_POINTS  # the solver adapter: numpy/scipy, no viser

    p = argparse.ArgumentParser(
        prog=prog,
        description="Serve the explorer (viser) on the model and print its URL; Ctrl-C stops it.",
    )
    p.add_argument(
        "--model",
        type=Path,
        default=None,
        help=f"model directory or rotor TOML file (default: {default_model_path()})",
    )
    p.add_argument(
        "--host", default=DEFAULT_HOST, help=f"interface to bind (default {DEFAULT_HOST})"
    )
    p.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        help=f"port (default {DEFAULT_PORT}; 0 picks a free one)",
    )
    p.add_argument(
        "--export-dir",
        type=Path,
        default=DEFAULT_EXPORT_DIR,
        help="folder for the server copies of screenshots and exported data (each file also "
        f"downloads in the browser; default ./{DEFAULT_EXPORT_DIR}, printed at start)",
    )
    p.add_argument(
        "--sweep-points",
        type=int,
        default=SWEEP_POINTS,
        help=f"loads in the background sweep (default {SWEEP_POINTS})",
    )
    return p


#: after Ctrl-C the process exits within this many seconds even if a worker is still inside
#: a computation it cannot abandon (a numba call, a viser callback): the server has stopped
#: and every result is in memory only, so nothing is lost by not waiting for it
EXIT_DEADLINE_S = 10.0


def _interrupt_with_deadline(prog: str):
    """SIGINT handler: a daemon watchdog ends the process after :data:`EXIT_DEADLINE_S`,
    then the usual KeyboardInterrupt stops the app cleanly (normally well within it)."""

    def handler(signum, frame):
        def watchdog() -> None:
            time.sleep(EXIT_DEADLINE_S)
            print(f"{prog}: stopped (workers still busy after {EXIT_DEADLINE_S:g} s: "
                  "not waited for)", file=sys.stderr, flush=True)  # fmt: skip
            os._exit(0)

        threading.Thread(target=watchdog, name="exit-deadline", daemon=True).start()
        signal.signal(signal.SIGINT, signal.default_int_handler)  # a second Ctrl-C: as usual
        raise KeyboardInterrupt

    return handler


def serve(args: argparse.Namespace, prog: str = PROG) -> int:
    """Start the app on the parsed options, print its URL, block until Ctrl-C; exit status."""
    from explorer.app import ExplorerApp  # lazy: viser, trimesh
    from solver import _jit

    _jit.warm_in_background()  # a cold kernel cache compiles aside (python -m explorer too)

    app = ExplorerApp(
        args.model if args.model is not None else default_model_path(),
        host=args.host,
        port=args.port,
        export_dir=args.export_dir,
        sweep_points=args.sweep_points,
    )
    print(f"{prog}: {app.am.rotor.name}", flush=True)
    print(f"{prog}: exports: server copies in {app.export_dir}", flush=True)
    print(f"{prog}: serving at {app.url}  (Ctrl-C to stop)", flush=True)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _interrupt_with_deadline(prog))
    app.serve_forever()
    print(f"{prog}: stopped", file=sys.stderr, flush=True)
    return 0


def main(argv: list[str] | None = None, *, prog: str = PROG) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``) and serve; exit status (2: bad model file)."""
    args = build_parser(prog).parse_args(argv)
    try:
        return serve(args, prog)
    except ModelError as exc:  # raised before any server starts
        print(f"{prog}: model error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C while loading; once serving, serve_forever stops
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
