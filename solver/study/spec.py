"""Study files: a list or a grid of ``ssv simulate`` cases written as TOML (docs/studies.md).

A *case* is one ``ssv simulate`` command line: its fields are the command's options without
the leading dashes (``load_kn``, ``duration_s``, ``force_model``, ``reduction``,
``unbalance``, ``axial_sine``, ``axial_noise``, ``radial_noise``, ``load_ramp``,
``no_thrust_damping``, ``method``, ``max_step_s``, ...). The field set, the value syntax and
the defaults are those of the ``ssv simulate`` parser itself (:mod:`.fields`,
:func:`~solver.study.fields.simulate_parser`, built by
:func:`solver.cli.simulate.register`): a case is turned into that command's words
(:attr:`Case.argv`) and parsed by it, so a study case and ``ssv simulate`` with the same
options run the same simulation, and every error message of the command applies.

The options whose command-line value is a joined tuple (``KN@HZ[@START_S]``, ...) also take
a TOML table with named parts (:data:`~solver.study.fields.STRUCTURED`), so that a grid can
sweep one part::

    [defaults]
    axial_sine = { kn = 2, hz = 16, start_s = 0.5 }   # the same as "2@16@0.5"
    [grid]
    "axial_sine.kn" = [2, 4, 6, 8, 10, 12, 14]

Cases = (the ``[[case]]`` entries, or one empty case) x (every point of ``[grid]``), each
``[defaults]`` overridden by the case, then by the grid point. :func:`read_study` validates
everything it can before any simulation starts; every error names the file, the section or
case, and the field (:class:`StudyError`).
"""

from __future__ import annotations

import argparse
import copy
import functools
import hashlib
import itertools
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from solver.model.tomlread import ModelError, Table, read_toml
from solver.study.fields import (
    STRUCTURED,
    ParseError,
    StudyError,
    argv_of,
    check_field,
    check_part,
    flat_fields,
    fmt_number,
    parse_error_entry,
    simulate_parser,
)

FORMAT = "ssv-study"
VERSION = 1
_REDUCTION = re.compile(r"^(full|cb|cb:[1-9][0-9]*)$")
#: channel names of every record (``solver.transient.simulate``); stations add u_/w_
FIXED_CHANNELS = ("y_collar", "theta_collar", "psi_collar", "fy_thrust", "mx_thrust",
                  "mz_thrust", "min_film")  # fmt: skip
EXCITATION_CHANNEL = re.compile(r"^(f_axial|static_load|fu_\w+|fw_\w+)$")


# ------------------------------------------------------------------------ the study
@dataclass(frozen=True)
class Analysis:
    """How each record is read (``[analysis]``): the labelled spectra of ``channels`` by
    :func:`solver.transient.analysis.analyse_record` (what ``ssv simulate --plot`` shows: a
    flat-top spectrum of the steady window from ``t_start_s`` to the end of the record —
    default :func:`solver.transient.analysis.steady_start_s` — its significant peaks
    labelled with the record's ``excitation_hz`` up to ``max_order``, default that
    function's); ``labels`` the table's peak labels (default: every label found),
    ``table_labels`` the most per channel in the printed table."""

    channels: tuple[str, ...] = ("y_collar",)
    t_start_s: float | None = None
    max_order: int | None = None
    labels: tuple[str, ...] | None = None
    table_labels: int = 4

    def as_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v)
                for k, v in self.__dict__.items()}  # fmt: skip


@dataclass(frozen=True)
class Case:
    """One simulation of a study: ``index`` (its place), ``name``, ``fields`` (the merged
    TOML values), ``argv`` (the ``ssv simulate`` options it stands for), ``parameters``
    (the values of the study's swept parameters), ``model`` (the resolved model path) and
    the record's file name."""

    index: int
    name: str
    fields: Mapping[str, Any] = field(repr=False)
    argv: tuple[str, ...]
    parameters: Mapping[str, Any]
    model: Path
    collar_node: int | None

    @property
    def file_name(self) -> str:
        slug = re.sub(r"[^A-Za-z0-9_.=+-]+", "_", self.name).strip("_") or "case"
        return f"{self.index:03d}_{slug}.npz"

    @property
    def command(self) -> str:
        """The ``ssv simulate`` command line of the case (without ``--out``)."""
        import shlex

        return shlex.join(["ssv", "simulate", *self.argv])

    def args(self) -> argparse.Namespace:
        """The parsed ``ssv simulate`` options (raises ``ValueError`` on a bad one)."""
        try:
            return simulate_parser().parse_args(list(self.argv))
        except ParseError as exc:
            raise ValueError(str(exc)) from None


@dataclass(frozen=True)
class Study:
    """A validated study file: ``name``, ``cases``, ``analysis``, ``parameters`` (the
    swept fields, dotted for table parts, in file order), ``source`` (the file)."""

    name: str
    description: str
    cases: tuple[Case, ...]
    analysis: Analysis
    parameters: tuple[str, ...]
    source: Path

    def __len__(self) -> int:
        return len(self.cases)


def _grid(file, table: Table | None) -> list[tuple[str, list]]:
    """``[grid]``: (field or ``field.part``, values) in file order."""
    if table is None:
        return []
    axes = []
    for key, values in table.data.items():
        table._seen.add(key)
        where = f"grid.{key}"
        if not isinstance(values, list) or not values:
            raise StudyError(file, where, f"expected a non-empty list of values, got {values!r}")
        base, dot, part = key.partition(".")
        if dot:
            if base not in STRUCTURED:
                raise StudyError(file, where, "only the parts of "
                                 f"{', '.join(STRUCTURED)} can be swept alone")  # fmt: skip
            known = [p for p, _, _ in STRUCTURED[base]]
            if part not in known:
                raise StudyError(file, where, f"unknown part {part!r} of {base} "
                                 f"(parts: {', '.join(known)})")  # fmt: skip
            for i, v in enumerate(values):
                check_part(file, f"{where}[{i}]", part, v)
        else:
            for i, v in enumerate(values):
                check_field(file, f"{where}[{i}]", key, v)
        if len(set(map(repr, values))) != len(values):
            raise StudyError(file, where, f"repeated values {values!r}")
        axes.append((key, values))
    return axes


def _grid_name(point: Sequence[tuple[str, Any]]) -> str:
    def text(v) -> str:
        if isinstance(v, bool):
            return str(v).lower()
        if isinstance(v, (int, float)):
            return fmt_number(v)
        return str(v)

    return ",".join(f"{k}={text(v)}" for k, v in point)


def _analysis(file, table: Table | None) -> Analysis:
    if table is None:
        return Analysis()
    d = Analysis()
    chans = table.data.get("channels", list(d.channels))
    table._seen.add("channels")
    if isinstance(chans, str):
        chans = [chans]
    if not isinstance(chans, list) or not chans or not all(isinstance(c, str) for c in chans):
        raise StudyError(file, "analysis.channels", f"expected a list of channel names, got "
                         f"{chans!r}")  # fmt: skip
    labels = table.data.get("labels")
    table._seen.add("labels")
    if labels is not None and (not isinstance(labels, list)
                               or not all(isinstance(x, str) for x in labels)):  # fmt: skip
        raise StudyError(file, "analysis.labels", f"expected a list of peak labels (e.g. "
                         f"['axial', 'unbalance - axial']), got {labels!r}")  # fmt: skip
    table._seen.add("t_start_s")
    t_start = table.float("t_start_s", nonneg=True, unit="s") if table.has("t_start_s") else None
    table._seen.add("max_order")
    max_order = table.int("max_order", min=1, max=9) if table.has("max_order") else None
    a = Analysis(
        channels=tuple(chans),
        t_start_s=t_start,
        max_order=max_order,
        labels=None if labels is None else tuple(labels),
        table_labels=table.int("table_labels", d.table_labels, min=1),
    )
    table.finish()
    return a


def read_study(path: str | Path) -> Study:
    """Read and validate a study file (module docstring, docs/studies.md).

    Checks, before anything runs: the sections and their keys, each field's type where it
    is written, the cases' ``ssv simulate`` options (the command's own parser and its
    checks: a static load or a ramp, a positive duration, the ramp starting at the static
    load, the reduction, thrust damping only with a model that has the option), the radial
    noise stations and collar node against the model, the analysis channels and window
    against the case durations. Raises :class:`StudyError` naming file, case and field."""
    path = Path(path)
    if path.suffix.lower() != ".toml":
        raise StudyError(path, "", f"a study file is TOML (.toml), got {path.suffix!r}")
    try:
        root = read_toml(path)
    except ModelError as exc:
        raise StudyError(exc.file, exc.entry, exc.problem) from None
    file = root.file
    head = root.table("study", required=False)
    name = path.stem
    description = ""
    if head is not None:
        try:
            name = head.str("name", name)
            description = head.str("description", "")
            fmt = head.int("version", VERSION, min=1)
            head.finish()
        except ModelError as exc:
            raise StudyError(exc.file, exc.entry, exc.problem) from None
        if fmt > VERSION:
            raise StudyError(file, "study.version", f"version {fmt} is newer than this "
                             f"reader's {VERSION}")  # fmt: skip
    defaults = root.table("defaults", required=False)
    base: dict[str, Any] = {}
    if defaults is not None:
        for key, value in defaults.data.items():
            check_field(file, f"defaults.{key}", key, value)
            base[key] = value
        defaults._seen.update(defaults.data)
    try:
        listed = root.tables("case", required=False)
    except ModelError as exc:
        raise StudyError(exc.file, exc.entry, exc.problem) from None
    explicit: list[tuple[str, dict]] = []
    for i, t in enumerate(listed):
        fields = {}
        for key, value in t.data.items():
            if key == "name":
                if not isinstance(value, str) or not value.strip():
                    raise StudyError(file, f"case[{i}].name", f"expected a non-empty string, "
                                     f"got {value!r}")  # fmt: skip
                continue
            check_field(file, f"case[{i}].{key}", key, value)
            fields[key] = value
        explicit.append((str(t.data.get("name", "")).strip(), fields))
    grid_table = root.table("grid", required=False)
    axes = _grid(file, grid_table)
    try:
        analysis = _analysis(file, root.table("analysis", required=False))
        root.finish()
    except ModelError as exc:
        if isinstance(exc, StudyError):
            raise
        raise StudyError(exc.file, exc.entry, exc.problem) from None
    if not explicit:
        explicit = [("", {})]
    points = list(itertools.product(*[[(k, v) for v in vals] for k, vals in axes]))
    raw: list[tuple[str, dict, tuple]] = []
    for k, (cname, fields) in enumerate(explicit):
        for point in points:
            merged = copy.deepcopy(base)
            merged.update(copy.deepcopy(fields))
            where = f"case[{k}]" if listed else "defaults"
            for key, value in point:
                top, dot, part = key.partition(".")
                if dot:
                    if not isinstance(merged.get(top), dict):
                        raise StudyError(file, f"grid.{key}", f"sweeps a part of {top}, but "
                                         f"{where} gives no {top} table (e.g. {top} = "
                                         f"{{ ... }} in [defaults])")  # fmt: skip
                    merged[top][part] = value
                else:
                    merged[key] = copy.deepcopy(value)
            gname = _grid_name(point)
            label = "/".join(s for s in (cname, gname) if s)
            raw.append((label, merged, point))
    names = [label or f"case{i}" for i, (label, _, _) in enumerate(raw)]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise StudyError(file, "case", f"case names must be unique; repeated: {', '.join(dup)} "
                         "(give each [[case]] a distinct name)")  # fmt: skip
    swept = _swept(axes, [m for _, m, _ in raw])
    cases = []
    for i, ((_, merged, _), cname) in enumerate(zip(raw, names, strict=True)):
        cases.append(_case(file, path.parent, i, cname, merged, swept))
    study = Study(name, description, tuple(cases), analysis, swept, Path(path))
    _check_against_models(study)
    return study


def _swept(axes, merged: list[dict]) -> tuple[str, ...]:
    """Grid keys, then every other (dotted) field whose value differs between cases."""
    out = [k for k, _ in axes]
    flats = [flat_fields(m) for m in merged]
    keys: list[str] = []
    for f in flats:
        keys += [k for k in f if k not in keys]
    for k in keys:
        vals = {repr(f.get(k)) for f in flats}
        if len(vals) > 1 and k not in out:
            out.append(k)
    return tuple(out)


def _case(file, base_dir: Path, index: int, name: str, fields: dict, swept) -> Case:
    """Build and check one case (the ``ssv simulate`` parser and its option checks)."""
    from solver.paths import default_model_path

    where = f"case {index} ({name})"
    fields = dict(fields)
    if "model" in fields:
        model = Path(fields["model"])
        model = model if model.is_absolute() else (base_dir / model).resolve()
        fields["model"] = str(model)
    else:
        model = default_model_path()
    argv = argv_of(file, where, fields)
    try:
        args = simulate_parser().parse_args(list(argv))
    except ParseError as exc:
        raise StudyError(file, *parse_error_entry(where, str(exc))) from None
    if not args.duration_s > 0:
        raise StudyError(file, f"{where}.duration_s", f"must be > 0 s, got {args.duration_s:g}")
    for key in ("max_step_s", "output_hz", "rtol"):
        v = getattr(args, key, None)
        if v is not None and not v > 0:
            raise StudyError(file, f"{where}.{key}", f"must be > 0, got {v:g}")
    ramp = getattr(args, "load_ramp", None)
    if args.load_kn is None and ramp is None:
        raise StudyError(file, f"{where}.load_kn", "missing: give load_kn (kN) or load_ramp "
                         "(which starts at its from_kn)")  # fmt: skip
    if ramp is not None and args.load_kn is not None and ramp.from_n != args.load_kn * 1e3:
        raise StudyError(file, f"{where}.load_ramp", f"starts at {ramp.from_n / 1e3:g} kN but "
                         f"load_kn is {args.load_kn:g} kN")  # fmt: skip
    if not _REDUCTION.match(str(args.reduction).strip().lower()):
        raise StudyError(file, f"{where}.reduction", "expected full, cb or cb:N (N >= 1 "
                         f"fixed-interface modes, e.g. cb:40), got {args.reduction!r}")  # fmt: skip
    if getattr(args, "no_thrust_damping", False):
        from solver.transient import force_model_options

        try:
            force_model_options(args.force_model, damping=False)
        except ValueError as exc:
            raise StudyError(file, f"{where}.no_thrust_damping", str(exc)) from None
    flat = flat_fields(fields)
    params = {k: flat.get(k) for k in swept}
    if "model" in params and params["model"] is not None:
        params["model"] = str(Path(params["model"]).name)
    return Case(index, name, fields, argv, params, model, getattr(args, "collar_node", None))


# ------------------------------------------------------------------ models of the cases
@functools.lru_cache(maxsize=16)
def _machine(model: Path, collar_node: int | None):
    from solver.coupled import load_machine

    return load_machine(model, collar_node=collar_node)


def machine_of(case: Case):
    """The :class:`solver.coupled.Machine` of a case (loaded once per model and collar)."""
    return _machine(case.model, case.collar_node)


def _check_against_models(study: Study) -> None:
    """Model files load; radial-noise stations and analysis channels exist; the analysis
    window fits every case."""
    from solver.fe.dofs import DofMap
    from solver.transient.simulate import output_stations

    file = study.source
    a = study.analysis
    for case in study.cases:
        where = f"case {case.index} ({case.name})"
        try:
            machine = machine_of(case)
        except ModelError as exc:
            raise StudyError(file, f"{where}.model", str(exc)) from None
        except ValueError as exc:
            raise StudyError(file, f"{where}.collar_node", str(exc)) from None
        args = case.args()
        dofs = DofMap.of(machine.rotor)
        for k, rn in enumerate(getattr(args, "radial_noise", None) or []):
            try:
                dofs.node(rn.station)
            except ValueError as exc:
                raise StudyError(file, f"{where}.radial_noise[{k}].station", str(exc)) from None
        known = set(FIXED_CHANNELS)
        for st, _ in output_stations(machine):
            known |= {f"u_{st}", f"w_{st}"}
        for ch in a.channels:
            if ch not in known and not EXCITATION_CHANNEL.match(ch):
                listed = ", ".join(sorted(known))
                raise StudyError(file, "analysis.channels", f"no channel {ch!r} in the records "
                                 f"of {where} (channels: {listed}, and the excitation "
                                 "channels f_axial, fu_*, fw_*, static_load)")  # fmt: skip
        if a.t_start_s is not None and not a.t_start_s < args.duration_s:
            raise StudyError(file, f"{where}.duration_s", f"the analysis window starts at "
                             f"t_start_s = {a.t_start_s:g} s, after the end of the record "
                             f"({args.duration_s:g} s)")  # fmt: skip


def file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def fingerprint(study: Study) -> dict:
    """Everything that decides the records (the runner refuses to mix two studies in one
    output): per case its name and ``ssv simulate`` options (model paths as written), the
    sha256 of every model file used (rotor, thrust bearing) and of the surrogate files of the
    force models used. The analysis is not in it: it is redone from the records."""
    import importlib

    fp: dict[str, Any] = {"product": FORMAT, "version": VERSION}
    files: dict[str, str] = {}
    for case in study.cases:
        machine = machine_of(case)
        for p in (machine.rotor.source, machine.thrust.source):
            files[str(p)] = file_sha256(p)
        fm = case.args().force_model
        try:
            module = importlib.import_module(f"solver.forces.{fm}")
        except ImportError:
            module = None
        default = getattr(module, "default_path", None)
        if default is not None:
            p = Path(default(machine.thrust))
            if p.is_file():
                files[str(p)] = file_sha256(p)
        argv = [w for w in case.argv if not w.startswith("--model=")]
        fp[f"case {case.index:03d}"] = {
            "name": case.name,
            "argv": argv,
            "model_sha256": file_sha256(machine.rotor.source),
        }
    fp["files_sha256"] = dict(sorted(files.items()))
    return fp
