"""Shared pieces of the CLI: model option, output options, JSON emission."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from solver.paths import default_model_path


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


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, complex):
        return {"re": x.real, "im": x.imag}
    if isinstance(x, Path):
        return str(x)
    return x


def emit_json(obj: dict) -> None:
    print(json.dumps(_jsonable(obj), indent=1))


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
