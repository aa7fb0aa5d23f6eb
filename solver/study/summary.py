"""The summary of a study: per case its parameters, status and the labelled spectral peaks
of the chosen channels; the table of each labelled peak's amplitude versus the parameters.

Each finished record is read in the driver, so a changed ``[analysis]`` needs no new
simulation. The reading is the one of ``ssv simulate --plot``
(:func:`solver.transient.analysis.analyse_record`): the flat-top amplitude spectrum of the
steady window (amplitudes within 0.05 % between bins, peaks interpolated by the
window-kernel fit of :mod:`solver.signals.peaks`), its significant peaks labelled as
combinations of the record's excitation frequencies (:func:`solver.signals.label_spectrum`:
``axial``, ``unbalance``, ``unbalance - axial``, ``2axial``, ``axial/2``, ...; the lowest
order wins, ties are reported as ambiguous). A case that did not reach its end keeps its
status and message and has no peaks (its record holds no steady window).

Files (in the study's output directory):

- ``summary.csv``: one row per case: index, name, parameters, status, simulated time, wall
  and CPU time, then the amplitude (SI) of every labelled peak as ``CHANNEL[LABEL] (UNIT)``;
- ``peaks.csv``: one row per peak (case, channel, frequency, amplitude, label, kind, order);
- ``summary.json``: :func:`summary_dict` (docs/studies.md).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from solver.records import to_jsonable
from solver.study.run import StudyRun
from solver.study.spec import Analysis

#: display scale and unit of the printed table per SI unit (SPEC: non-SI only in tables)
DISPLAY = {"m": (1e6, "um"), "rad": (1e6, "urad"), "N": (1e-3, "kN"), "N*m": (1e-3, "kN*m")}
PENDING = "pending"  #: status of a case not run yet (an interrupted study)


def analyse_case_record(record, analysis: Analysis) -> dict[str, Any]:
    """Labelled peaks of ``analysis.channels`` of one record (JSON-able): ``{"window_s":
    [t0, t1], "excitation_hz", "channels": {name: {"unit", "resolution_hz", "peaks":
    [{"freq_hz", "amplitude", "label", "order", "kind", "error_hz", "snr_db"}]}}}``. A
    channel missing from the record (``min_film`` of a model that does not know it) has
    ``"missing": message``; a record without tonal excitations (noise only) has no peaks."""
    from solver.transient.analysis import analyse_record

    names = [c for c in analysis.channels if c in record.channel_names]
    kw: dict[str, Any] = {"channels": names}
    if analysis.t_start_s is not None:
        kw["t_start_s"] = analysis.t_start_s
    if analysis.max_order is not None:
        kw["max_order"] = analysis.max_order
    ra = analyse_record(record, **kw)
    out: dict[str, Any] = {
        "window_s": [ra.t_start_s, float(record.time_s[-1])],
        "excitation_hz": record.excitation_hz,
        "channels": {},
    }  # fmt: skip
    keys = ("freq_hz", "amplitude", "label", "order", "kind", "error_hz", "snr_db")
    for ch in analysis.channels:
        if ch not in names:
            out["channels"][ch] = {"missing": f"no channel {ch!r} in this record"}
            continue
        entry: dict[str, Any] = {"unit": record.units[record.index(ch)], "peaks": []}
        ls = ra.spectra.get(ch)
        if ls is not None:
            entry["resolution_hz"] = ls.spectrum.resolution_hz
            entry["peaks"] = [{k: r[k] for k in keys} for r in ls.rows()]
        out["channels"][ch] = entry
    return out


def label_amplitudes(peaks: list[dict]) -> dict[str, float]:
    """Amplitude of each labelled peak (``?`` left out; the largest of a repeated label)."""
    out: dict[str, float] = {}
    for p in peaks:
        if p["label"] != "?" and p["amplitude"] > out.get(p["label"], -1.0):
            out[p["label"]] = float(p["amplitude"])
    return out


def case_rows(run: StudyRun) -> list[dict[str, Any]]:
    """One dict per case: index, name, file, command, parameters, status, message, times,
    counters, analysis (peaks) and ``amplitudes`` {channel: {label: amplitude}}."""
    from solver.signals.records import read_time_history

    study = run.study
    rows = []
    for case, outcome in zip(study.cases, run.outcomes, strict=True):
        row: dict[str, Any] = {
            "index": case.index, "name": case.name, "parameters": dict(case.parameters),
            "command": case.command, "file": None,
        }  # fmt: skip
        if outcome is None:
            row.update(status=PENDING, message="not run yet (rerun the study to resume)")
            rows.append(row)
            continue
        c = outcome.get("counters", {})
        row.update(status=outcome["status"], message=outcome["message"],
                   simulated_s=c.get("simulated_s"), wall_s=outcome["wall_s"],
                   cpu_s=outcome["cpu_s"], counters=c)  # fmt: skip
        if outcome.get("record"):
            path = run.out / outcome["record"]
            row["file"] = str(path)
            if outcome["status"] == "ok":
                a = analyse_case_record(read_time_history(path), study.analysis)
                row["analysis"] = a
                row["amplitudes"] = {ch: label_amplitudes(v.get("peaks", []))
                                     for ch, v in a["channels"].items()}  # fmt: skip
        rows.append(row)
    return rows


def _order_of(label: str, rows: list[dict], ch: str) -> int:
    for r in rows:
        for p in r.get("analysis", {}).get("channels", {}).get(ch, {}).get("peaks", []):
            if p["label"] == label and p["order"] is not None:
                return int(p["order"])
    return 99


def label_columns(rows: list[dict], analysis: Analysis) -> list[tuple[str, str]]:
    """(channel, label) columns: ``analysis.labels`` if given, else every label found, by
    order then by the largest amplitude over the cases."""
    cols = []
    for ch in analysis.channels:
        found: dict[str, float] = {}
        for r in rows:
            for lab, a in r.get("amplitudes", {}).get(ch, {}).items():
                found[lab] = max(found.get(lab, 0.0), a)
        if analysis.labels is not None:
            labels = list(analysis.labels)
        else:
            labels = sorted(found, key=lambda lb: (_order_of(lb, rows, ch), -found[lb]))
        cols += [(ch, lab) for lab in labels]
    return cols


def _unit(rows: list[dict], ch: str) -> str:
    for r in rows:
        u = r.get("analysis", {}).get("channels", {}).get(ch, {}).get("unit")
        if u:
            return u
    return ""


def summary_dict(run: StudyRun, rows: list[dict] | None = None) -> dict[str, Any]:
    """The study's JSON summary (``ssv study --json``, ``summary.json``; docs/studies.md)."""
    rows = case_rows(run) if rows is None else rows
    study, r = run.study, run.run
    cols = label_columns(rows, study.analysis)
    counts: dict[str, int] = {}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    return {
        "format": "ssv-study-summary",
        "study": study.name,
        "description": study.description,
        "file": str(study.source),
        "out": str(run.out),
        "status": str(r.status),
        "message": r.message or f"{len(study)} cases finished",
        "cases": len(study),
        "statuses": counts,
        "computed": list(r.computed),
        "reused": list(r.reused),
        "scheduler": r.scheduler,
        "workers": r.workers,
        "wall_s": r.wall_s,
        "parameters": list(study.parameters),
        "analysis": study.analysis.as_dict(),
        "columns": [{"channel": ch, "label": lab, "unit": _unit(rows, ch)} for ch, lab in cols],
        "case_results": rows,
    }


def _cell(v) -> Any:
    if v is None:
        return ""
    if isinstance(v, tuple):
        return json.dumps(to_jsonable(list(v)))
    return v


def summary_csv(summary: dict) -> str:
    """``summary.csv``: one row per case, amplitudes in SI (``CHANNEL[LABEL] (UNIT)``)."""
    params = summary["parameters"]
    cols = summary["columns"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["index", "name", *params, "status", "simulated_s", "wall_s", "cpu_s",
                *[f"{c['channel']}[{c['label']}] ({c['unit']})" for c in cols],
                "message"])  # fmt: skip
    for r in summary["case_results"]:
        amps = r.get("amplitudes", {})
        w.writerow([r["index"], r["name"], *[_cell(r["parameters"].get(p)) for p in params],
                    r["status"], _cell(r.get("simulated_s")), _cell(r.get("wall_s")),
                    _cell(r.get("cpu_s")),
                    *[_cell(amps.get(c["channel"], {}).get(c["label"])) for c in cols],
                    "" if r["status"] == "ok" else r["message"]])  # fmt: skip
    return buf.getvalue()


def peaks_csv(summary: dict) -> str:
    """``peaks.csv``: one row per significant peak of every analysed channel."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    params = summary["parameters"]
    w.writerow(["index", "name", *params, "channel", "unit", "freq_hz", "amplitude", "label",
                "kind", "order", "snr_db"])  # fmt: skip
    for r in summary["case_results"]:
        for ch, v in r.get("analysis", {}).get("channels", {}).items():
            for p in v.get("peaks", []):
                w.writerow([r["index"], r["name"], *[_cell(r["parameters"].get(q)) for q in params],
                            ch, v["unit"], p["freq_hz"], p["amplitude"], p["label"], p["kind"],
                            _cell(p["order"]), p["snr_db"]])  # fmt: skip
    return buf.getvalue()


def write_summary(summary: dict, out: Path) -> dict[str, Path]:
    """Write ``summary.json``, ``summary.csv`` and ``peaks.csv`` into ``out``."""
    files = {"json": out / "summary.json", "csv": out / "summary.csv",
             "peaks": out / "peaks.csv"}  # fmt: skip
    files["json"].write_text(json.dumps(to_jsonable(summary), indent=1) + "\n")
    files["csv"].write_text(summary_csv(summary))
    files["peaks"].write_text(peaks_csv(summary))
    return files


def _short(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def summary_table(summary: dict, max_labels: int | None = None) -> str:
    """The printed table: a row per case, the parameters, status, and the amplitude of the
    labelled peaks in display units (um, urad, kN) — at most ``max_labels`` per channel (the
    lowest orders; all of them are in ``summary.csv``)."""
    from solver.cli.common import format_table

    params = summary["parameters"]
    cols = summary["columns"]
    if max_labels is not None:
        kept, per = [], {}
        for c in cols:
            per[c["channel"]] = per.get(c["channel"], 0) + 1
            if per[c["channel"]] <= max_labels:
                kept.append(c)
        cols = kept
    heads = ["#", "case", *params, "status"]
    for c in cols:
        scale, unit = DISPLAY.get(c["unit"], (1.0, c["unit"]))
        heads.append(f"{c['channel']}[{c['label']}] {unit}")
    table = []
    for r in summary["case_results"]:
        amps = r.get("amplitudes", {})
        line = [r["index"], r["name"], *[_short(r["parameters"].get(p)) for p in params],
                r["status"]]  # fmt: skip
        for c in cols:
            scale = DISPLAY.get(c["unit"], (1.0, ""))[0]
            a = amps.get(c["channel"], {}).get(c["label"])
            line.append("-" if a is None else f"{a * scale:.4g}")
        table.append(line)
    text = format_table(heads, table)
    notes = [f"  case {r['index']} ({r['name']}): {r['status']}: {r['message']}"
             for r in summary["case_results"] if r["status"] not in ("ok", PENDING)]  # fmt: skip
    return text + ("\n" + "\n".join(notes) if notes else "")


def numeric_parameter(summary: dict) -> str | None:
    """The first swept parameter whose values are all numbers (the x axis of a plot)."""
    for p in summary["parameters"]:
        vals = [r["parameters"].get(p) for r in summary["case_results"]]
        if vals and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            return p
    return None


__all__ = [
    "analyse_case_record",
    "case_rows",
    "label_amplitudes",
    "label_columns",
    "numeric_parameter",
    "peaks_csv",
    "summary_csv",
    "summary_dict",
    "summary_table",
    "write_summary",
]
