"""``ssv explore``: the 3D browser explorer (viser) on a model.

viser is imported inside the handler only, so ``solver`` stays importable without it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from solver.cli.common import add_model_arg, model_path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "explore",
        help="3D browser explorer: mode shapes, axial load, plots, export",
        description="Serve the explorer (viser) on the model and print its URL; Ctrl-C stops it.",
    )
    add_model_arg(p)
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; 0 picks a free one)")
    p.add_argument(
        "--export-dir",
        type=Path,
        default=Path("explorer-export"),
        help="folder for screenshots and exported data (default ./explorer-export)",
    )
    p.add_argument(
        "--sweep-points", type=int, default=None, help="loads in the background sweep (default 26)"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from explorer.app import ExplorerApp  # lazy: viser, trimesh
    from explorer.compute import SWEEP_POINTS

    app = ExplorerApp(
        model_path(args),
        host=args.host,
        port=args.port,
        export_dir=args.export_dir,
        sweep_points=SWEEP_POINTS if args.sweep_points is None else args.sweep_points,
    )
    print(f"ssv explorer: {app.am.rotor.name}", flush=True)
    print(f"ssv explorer: serving at {app.url}  (Ctrl-C to stop)", flush=True)
    app.serve_forever()
    print("ssv explorer: stopped", file=sys.stderr, flush=True)
    return 0
