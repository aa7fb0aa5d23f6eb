"""``ssv explore``: the 3D browser explorer (viser) on a model.

The explorer owns its command line (:func:`explorer.cli.main`, also ``python -m explorer``);
this subcommand forwards every argument to it, ``--help`` included, so both spell the same
options. ``explorer`` is imported inside the handler only: ``solver`` stays importable
without viser, and the dependency goes one way (``solver.cli`` → ``explorer``).
"""

from __future__ import annotations

import argparse

PROG = "ssv explore"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "explore",
        help="3D browser explorer: mode shapes, axial load, plots, export",
        add_help=False,  # --help is the explorer's
        prefix_chars="\0",  # no options here: "--port 0" etc. reach the explorer's parser
    )
    p.add_argument("explorer_args", nargs=argparse.REMAINDER)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from explorer.cli import main  # lazy: the explorer and its UI stack

    return main(args.explorer_args, prog=PROG)
