"""Entry point of the ``ssv`` console command.

Subcommands live in sibling modules (``solver/cli/<topic>.py``), each exposing
``register(subparsers)`` that adds its parsers with ``set_defaults(func=handler)``;
a handler takes the parsed ``argparse.Namespace`` and returns an exit status.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

import numpy as np

import solver.cli as _pkg
from solver.model.tomlread import ModelError
from solver.status import SolverError

_SKIP = {"main", "common"}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ssv",
        description="Coupled axial-lateral rotordynamics of large turbomachines "
        "(SI units in JSON; kN, um, Hz, rpm only in option names and tables).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(_pkg.__path__), key=lambda m: m.name):
        if info.name in _SKIP or info.name.startswith("_"):
            continue
        module = importlib.import_module(f"solver.cli.{info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    from solver import _jit

    _jit.warm_in_background()  # a cold kernel cache compiles aside; numpy meanwhile
    try:
        return int(args.func(args) or 0)
    except ModelError as exc:
        print(f"ssv: model error: {exc}", file=sys.stderr)
        return 2
    except SolverError as exc:  # a computation with no physical result: one clear line
        print(f"ssv: {args.command}: {exc.status}: {exc}", file=sys.stderr)
        return 2
    except np.linalg.LinAlgError as exc:  # a numerical failure not yet typed by its kernel
        print(f"ssv: {args.command}: numerical failure: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # bad option values (unknown DOF, speed outside a table, ...)
        print(f"ssv: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and closed: not an error
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the interpreter's flush
        return 0
    except KeyboardInterrupt:
        print("ssv: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
