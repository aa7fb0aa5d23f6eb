"""Case fields: the ``ssv simulate`` options as TOML values (docs/studies.md).

The options, their kinds, types and choices are read from the ``ssv simulate`` parser itself
(:func:`simulate_parser`, built by :func:`solver.cli.simulate.register`), so that a new
option of the command is a new case field with no change here. A value is checked where it
is written (``defaults.load_kn``, ``case[2].axial_sine.kn``, ``grid.load_kn[1]``) and turned
into the command's words (:func:`argv_of`); the parser then checks the words as the command
does (:func:`parse_error_entry` maps its message back to the field).
"""

from __future__ import annotations

import argparse
import functools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from solver.model.tomlread import ModelError

#: ``ssv simulate`` options a study sets itself (output file, progress, printing, plots)
STUDY_OWNED = frozenset({"help", "out", "json", "plot", "no_progress"})
#: Table forms of the options whose value is a separator-joined tuple: (part, separator
#: written before it, required). ``{kn = 2, hz = 16}`` -> ``"2@16"``.
STRUCTURED: dict[str, tuple[tuple[str, str, bool], ...]] = {
    "axial_sine": (("kn", "", True), ("hz", "@", True), ("start_s", "@", False)),
    "axial_noise": (("kn_rms", "", True), ("start_s", "@", False)),
    "radial_noise": (("station", "", True), ("kn_rms", ":", True), ("start_s", "@", False)),
    "load_ramp": (("from_kn", "", True), ("to_kn", ":", True), ("t0_s", ":", True),
                  ("t1_s", ":", True)),
}  # fmt: skip
_TEXT_PARTS = frozenset({"station"})  # parts that are names, not numbers


class StudyError(ModelError):
    """A study file that cannot run: ``file``, ``entry`` (section or case, then field) and
    ``problem``, as for model files."""


# ------------------------------------------------------------------- the simulate parser
class ParseError(Exception):
    """A message of the ``ssv simulate`` parser (turned into a :class:`StudyError`)."""


class _RaisingParser(argparse.ArgumentParser):
    """An ArgumentParser that raises instead of printing usage and exiting."""

    def error(self, message: str):
        raise ParseError(message)

    def exit(self, status: int = 0, message: str | None = None):
        raise ParseError(message or f"exit status {status}")


@functools.lru_cache(maxsize=1)
def simulate_parser() -> argparse.ArgumentParser:
    """The ``ssv simulate`` argument parser (built by :func:`solver.cli.simulate.register`,
    raising on errors)."""
    from solver.cli.simulate import register

    sub = _RaisingParser(prog="ssv", add_help=False).add_subparsers(dest="command")
    register(sub)
    return sub.choices["simulate"]


@dataclass(frozen=True)
class Option:
    """One ``ssv simulate`` option as a case field. ``kind``: ``flag`` (``--x``: true or
    false), ``bool`` (``--x/--no-x``), ``value`` or ``list`` (repeatable); ``number``: the
    Python type of a numeric option."""

    field: str
    flag: str
    kind: str
    number: type | None = None
    required: bool = False
    choices: tuple[str, ...] | None = None


@functools.lru_cache(maxsize=1)
def case_options() -> dict[str, Option]:
    """The case fields: every option of :func:`simulate_parser` but :data:`STUDY_OWNED`,
    in the parser's order."""
    out: dict[str, Option] = {}
    for act in simulate_parser()._actions:
        if not act.option_strings or act.dest in STUDY_OWNED:
            continue
        flag = next(s for s in act.option_strings if s.startswith("--"))
        if isinstance(act, argparse.BooleanOptionalAction):
            kind = "bool"
        elif isinstance(act, argparse._StoreTrueAction):
            kind = "flag"
        elif isinstance(act, argparse._AppendAction):
            kind = "list"
        else:
            kind = "value"
        number = act.type if act.type in (int, float) else None
        choices = tuple(str(c) for c in act.choices) if act.choices else None
        out[act.dest] = Option(act.dest, flag, kind, number, bool(act.required), choices)
    return out


def fmt_number(v: float | int) -> str:
    """Shortest text that parses back to the same float (``repr``); integers plain."""
    if isinstance(v, int):
        return str(v)
    return str(int(v)) if float(v).is_integer() and abs(v) < 1e15 else repr(float(v))


def check_part(file, where: str, part: str, value) -> str:
    if part in _TEXT_PARTS:
        if isinstance(value, bool) or not isinstance(value, (str, int)):
            raise StudyError(file, where, f"expected a station name or node number, got {value!r}")
        return str(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise StudyError(file, where, f"expected a number, got {value!r}")
    if not math.isfinite(value):
        raise StudyError(file, where, f"must be finite, got {value!r}")
    return fmt_number(value)


def _structured_text(file, where: str, name: str, value) -> str:
    """A table ``{part = value, ...}`` of :data:`STRUCTURED` as the option's text."""
    parts = STRUCTURED[name]
    known = [p for p, _, _ in parts]
    unknown = sorted(set(value) - set(known))
    if unknown:
        raise StudyError(file, f"{where}.{unknown[0]}",
                         f"unknown part (allowed: {', '.join(known)})")  # fmt: skip
    text = ""
    for part, sep, required in parts:
        if part not in value:
            if required:
                raise StudyError(file, f"{where}.{part}", "missing required part")
            continue
        text += sep + check_part(file, f"{where}.{part}", part, value[part])
    return text


def _value_text(file, where: str, opt: Option, value) -> str:
    """One option value (a TOML scalar, or a table for :data:`STRUCTURED`) as its text."""
    if isinstance(value, dict):
        if opt.field not in STRUCTURED:
            raise StudyError(file, where, f"expected a {_expected(opt)}, got a table")
        return _structured_text(file, where, opt.field, value)
    if opt.number is not None:
        bad = isinstance(value, bool) or not isinstance(value, (int, float))
        if opt.number is int and isinstance(value, float):
            bad = True
        if bad:
            raise StudyError(file, where, f"expected {_expected(opt)}, got {value!r}")
        if not math.isfinite(value):
            raise StudyError(file, where, f"must be finite, got {value!r}")
        return fmt_number(value)
    if not isinstance(value, str):
        raise StudyError(file, where, f"expected {_expected(opt)}, got {value!r}")
    if opt.choices is not None and value not in opt.choices:
        raise StudyError(file, where, f"must be one of {', '.join(opt.choices)}; got {value!r}")
    return value


def _expected(opt: Option) -> str:
    if opt.kind in ("flag", "bool"):
        return "true or false"
    if opt.number is int:
        return "an integer"
    if opt.number is float:
        return "a number"
    if opt.field in STRUCTURED:
        parts = ", ".join(p for p, _, _ in STRUCTURED[opt.field])
        return f"a string as for {opt.flag} or a table of {parts}"
    return "a string"


def check_field(file, where: str, key: str, value) -> None:
    """Type check of one field where it is written (``defaults``, a case, a grid value)."""
    opts = case_options()
    if key not in opts:
        raise StudyError(file, where, "unknown field (allowed: the ssv simulate options "
                         f"{', '.join(opts)}; see docs/studies.md)")  # fmt: skip
    opt = opts[key]
    if opt.kind in ("flag", "bool"):
        if not isinstance(value, bool):
            raise StudyError(file, where, f"expected true or false, got {value!r}")
    elif opt.kind == "list":
        items = value if isinstance(value, list) else [value]
        for i, item in enumerate(items):
            _value_text(file, f"{where}[{i}]", opt, item)
    else:
        _value_text(file, where, opt, value)


def argv_of(file, where: str, fields: Mapping[str, Any]) -> tuple[str, ...]:
    """The ``ssv simulate`` words of a case's fields, in the parser's option order."""
    words: list[str] = []
    for name, opt in case_options().items():
        if name not in fields:
            continue
        value, at = fields[name], f"{where}.{name}"
        if opt.kind == "flag":
            words += [opt.flag] if value else []
        elif opt.kind == "bool":
            words.append(opt.flag if value else "--no-" + opt.flag[2:])
        elif opt.kind == "list":
            items = value if isinstance(value, list) else [value]
            words += [f"{opt.flag}={_value_text(file, f'{at}[{i}]', opt, v)}"
                      for i, v in enumerate(items)]  # fmt: skip
        else:  # --opt=VALUE: a value starting with '-' is not taken for an option
            words.append(f"{opt.flag}={_value_text(file, at, opt, value)}")
    return tuple(words)


def flat_fields(fields: Mapping[str, Any]) -> dict[str, Any]:
    """Fields with table parts as dotted keys (``axial_sine.kn``); lists as tuples."""
    out: dict[str, Any] = {}
    for k, v in fields.items():
        if isinstance(v, dict):
            out.update({f"{k}.{p}": x for p, x in v.items()})
        elif isinstance(v, list):
            out[k] = tuple(tuple(sorted(x.items())) if isinstance(x, dict) else x for x in v)
        else:
            out[k] = v
    return out


def parse_error_entry(where: str, message: str) -> tuple[str, str]:
    """(entry, problem) of an ``ssv simulate`` parser message: the field it names."""
    flags = {o.flag: o.field for o in case_options().values()}
    flags.update({"--no-" + o.flag[2:]: o.field for o in case_options().values()
                  if o.kind == "bool"})  # fmt: skip
    m = re.match(r"argument (--[\w-]+)(?:/--[\w-]+)?: (.*)", message, re.S)
    if m and m.group(1) in flags:
        return f"{where}.{flags[m.group(1)]}", m.group(2)
    m = re.match(r"the following arguments are required: (.*)", message)
    if m:
        first = m.group(1).split(",")[0].strip()
        return f"{where}.{flags.get(first, first)}", "missing required field"
    return where, message
