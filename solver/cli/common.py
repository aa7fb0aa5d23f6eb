"""Shared pieces of the CLI: model option, output options, JSON emission."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from solver.paths import default_model_path
from solver.records import to_jsonable


def add_model_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--model",
        type=Path,
        default=None,
        help=f"model directory or rotor TOML file (default: {default_model_path()})",
    )


def add_output_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print results as JSON (SI units)")
    p.add_argument("--plot", type=Path, metavar="DIR", default=None, help="write PNG plots to DIR")


def model_path(args: argparse.Namespace) -> Path:
    return args.model if args.model is not None else default_model_path()


def emit_json(obj: dict) -> None:
    print(json.dumps(to_jsonable(obj), indent=1))


def format_table(headers: list[str], rows: list[list[Any]], floatfmt: str = ".4g") -> str:
    """A plain fixed-width text table."""
    cells = [[h for h in headers]]
    for r in rows:
        cells.append([format(v, floatfmt) if isinstance(v, float) else str(v) for v in r])
    widths = [max(len(row[i]) for row in cells) for i in range(len(headers))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) for row in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def plot_dir(args: argparse.Namespace) -> Path | None:
    if args.plot is None:
        return None
    args.plot.mkdir(parents=True, exist_ok=True)
    return args.plot


def add_force_model_arg(p: argparse.ArgumentParser) -> None:
    """``--force-model NAME`` (and ``--linear-load-kn`` for the linear model)."""
    from solver.forces import FORCE_MODELS

    p.add_argument(
        "--force-model",
        choices=FORCE_MODELS,
        default="reynolds",
        help="thrust-film force model (default reynolds: the Reynolds solver itself)",
    )
    p.add_argument(
        "--linear-load-kn",
        type=float,
        default=None,
        help="static load at whose bearing equilibrium the 'linear' model is linearized "
        "(default: the analysed load, else 0)",
    )


def force_model_from_args(args, spec, speed_rad_s: float, load_n: float | None = None):
    """The force model the options ask for (solver.forces.make_force_model)."""
    from solver.forces import make_force_model

    lin_load = args.linear_load_kn * 1e3 if args.linear_load_kn is not None else (load_n or 0.0)
    return make_force_model(args.force_model, spec, speed_rad_s=speed_rad_s, load_n=lin_load)
