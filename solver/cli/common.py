"""Shared pieces of the CLI: model option, output options, speed, plots, JSON emission."""

from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path
from typing import Any

from solver.model.rotor import RPM
from solver.paths import default_model_path
from solver.records import to_jsonable


def add_command(sub: argparse._SubParsersAction, name: str, func, **parser_kw):
    """A sub-command on a model: ``--model``, ``--json`` and ``--plot``, run by ``func``.

    ``parser_kw`` (``help``, ``description``, ...) go to ``add_parser``; the command's own
    options are added to the returned parser after these three.
    """
    p = sub.add_parser(name, **parser_kw)
    add_model_arg(p)
    add_output_args(p)
    p.set_defaults(func=func)
    return p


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


def add_speed_arg(p: argparse.ArgumentParser, help: str = "speed (default: model's)") -> None:
    p.add_argument("--speed-rpm", type=float, default=None, help=help)


def model_path(args: argparse.Namespace) -> Path:
    return args.model if args.model is not None else default_model_path()


def machine_from_args(args: argparse.Namespace):
    """The rotor + thrust-bearing machine of ``--model``, its collar moved by
    ``--collar-node`` where given (:func:`solver.coupled.load_machine`)."""
    from solver.coupled import load_machine

    return load_machine(model_path(args), collar_node=getattr(args, "collar_node", None))


def speed_rad_s(args: argparse.Namespace, rotor) -> float:
    """``--speed-rpm`` in rad/s, else the operating speed of ``rotor`` (a RotorModel)."""
    rpm = getattr(args, "speed_rpm", None)
    return rotor.speed_rad_s if rpm is None else rpm * RPM


def progress_bar(args: argparse.Namespace, total: int, desc: str, unit: str):
    """A tqdm bar that clears itself when done and stays silent under ``--json``."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=args.json, leave=False)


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


def write_plots(args: argparse.Namespace, figure: str, *a, **kw) -> None:
    """With ``--plot DIR``: call ``figure`` (``MODULE.FUNCTION`` of :mod:`solver.plots`) as
    ``FUNCTION(*a, DIR, **kw)`` and print ``wrote PATH`` for the file or each of the files it
    returns. The module is imported only then (matplotlib is slow to import)."""
    if (d := plot_dir(args)) is None:
        return
    module, name = figure.rsplit(".", 1)
    written = getattr(importlib.import_module(f"solver.plots.{module}"), name)(*a, d, **kw)
    for f in [written] if isinstance(written, (str, Path)) else written:
        print(f"wrote {f}")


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
