"""Bring your own data: an uploaded time history, read and analysed like ``ssv spectrum``.

:func:`read_upload` takes the uploaded file's name and bytes (``docs/time_history_format.md``,
``.npz`` or ``.csv``) and returns a :class:`solver.signals.TimeHistory`, or raises
:class:`UploadError` whose message names the file and what was wrong (the reader's own
checks: entry and problem). :func:`analyse` gives one channel's labelled amplitude spectrum,
spectrogram and time trace as :mod:`explorer.figures` specs, with the peak table the page
shows. Nothing here imports viser; the panel is :class:`explorer.linear_panels.UploadUI`.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path, PurePath

from explorer import figures
from solver.model.tomlread import ModelError
from solver.signals.intermod import parse_excitations as _parse_excitations

MAX_UPLOAD_BYTES = 256 * 1024 * 1024  # larger records: analyse with `ssv spectrum`
SUFFIXES = (".npz", ".csv")


class UploadError(ValueError):
    """An uploaded file that is not a readable time history (message names the file)."""


def read_upload(name: str, data: bytes):
    """The time history in an uploaded file (``name`` as the browser sent it)."""
    from solver.signals import read_time_history

    base = PurePath(str(name).replace("\\", "/")).name or "upload"
    suffix = Path(base).suffix.lower()
    if suffix not in SUFFIXES:
        raise UploadError(
            f"{base}: unknown file type {Path(base).suffix or '(none)'!r}; expected a time "
            f"history .npz or .csv (docs/time_history_format.md)"
        )
    if len(data) == 0:
        raise UploadError(f"{base}: the file is empty")
    if len(data) > MAX_UPLOAD_BYTES:
        raise UploadError(
            f"{base}: {len(data) / 2**20:.0f} MiB is over the explorer's "
            f"{MAX_UPLOAD_BYTES / 2**20:.0f} MiB limit; analyse it with `ssv spectrum`"
        )
    with tempfile.TemporaryDirectory(prefix="ssv-upload-") as d:
        path = Path(d) / base
        path.write_bytes(data)
        try:
            rec = read_time_history(path)
        except ModelError as exc:  # the reader's entry and problem, under the user's name
            where = f"{base}: {exc.entry}" if exc.entry else base
            raise UploadError(f"{where}: {exc.problem}") from None
        except (ValueError, OSError, UnicodeDecodeError) as exc:
            raise UploadError(f"{base}: not a readable time history: {exc}") from None
    return _renamed(rec, base)


def _renamed(rec, source: str):
    from dataclasses import replace

    return replace(rec, source=source)


def parse_excitations(text: str) -> dict[str, float] | None:
    """``axial=16,unbalance=60`` or ``16,60`` (Hz; :func:`solver.signals.parse_excitations`,
    the syntax of ``ssv spectrum --excitation-hz``); blank → None (the file's
    ``excitation_hz`` metadata). ``ValueError`` naming the bad item."""
    if not text or not text.strip():
        return None
    try:
        return _parse_excitations(text)
    except ValueError as exc:
        raise ValueError(f"excitations: {exc}") from None


@dataclass(frozen=True)
class UploadAnalysis:
    """One channel of an uploaded record: the figures and the peak table."""

    channel: str
    spectrum: figures.FigureSpec
    spectrogram: figures.FigureSpec
    time: figures.FigureSpec
    result: object  # solver.signals.LabelledSpectrum, or Peaks without excitations
    excitation_hz: dict[str, float]
    table_md: str


def analyse(rec, channel: str, excitation_hz: dict[str, float] | None = None) -> UploadAnalysis:
    """Labelled spectrum (flat-top window, the whole record; labels from ``excitation_hz`` or
    the file's metadata), spectrogram and time trace of ``channel``."""
    if channel not in rec.channel_names:
        raise ValueError(f"no channel {channel!r}; channels: {', '.join(rec.channel_names)}")
    exc = rec.excitation_hz if excitation_hz is None else dict(excitation_hz)
    spec, res = figures.record_spectrum(rec, channel, excitation_hz=exc)
    sg = figures.record_spectrogram(rec, channel)
    tt = figures.time_traces(rec, [channel])
    return UploadAnalysis(channel, spec, sg, tt, res, exc, peak_markdown(res, spec, rec, exc))


def peak_markdown(res, spec: figures.FigureSpec, rec, exc: dict[str, float]) -> str:
    """The peaks as a table (frequency, amplitude in the screen unit, label, kind)."""
    from solver.signals import LabelledSpectrum

    unit = spec.y.label.split("[", 1)[-1].rstrip("]")
    f = spec.meta.get("unit_factor", 1.0)
    head = (
        f"**{rec.source or 'record'}**: {rec.time_s.size} samples at {rec.fs_hz:.6g} Hz "
        f"({rec.time_s[-1] - rec.time_s[0]:.4g} s), "
        f"resolution {spec.meta['resolution_hz']:.3g} Hz; "
        + (
            "excitations " + ", ".join(f"{n} = {v:g} Hz" for n, v in exc.items())
            if exc else "no excitations given (peaks unlabelled)"
        )
    )  # fmt: skip
    if isinstance(res, LabelledSpectrum):
        rows = [(lb.freq_hz, lb.amplitude * f, lb.label, str(lb.kind)) for lb in res.labels]
    else:
        rows = [(fr, a * f, "", "") for fr, a in zip(res.freq_hz, res.amplitude, strict=True)]
    if not rows:
        return head + "  \nno significant peak (15 dB over the noise floor)"
    lines = [head, "", f"| f [Hz] | amplitude [{unit}] | label | kind |", "|---|---|---|---|"]
    for fr, a, lab, kind in rows[:40]:
        lines.append(f"| {fr:.4g} | {a:.4g} | {lab} | {kind} |")
    if len(rows) > 40:
        lines.append(f"| … | {len(rows) - 40} more in the CSV | | |")
    return "\n".join(lines)


def nearest_peak(res, freq_hz: float):
    """(frequency, amplitude SI, label) of the peak nearest ``freq_hz`` (tests, scripts)."""
    from solver.signals import LabelledSpectrum

    if isinstance(res, LabelledSpectrum):
        pts = [(lb.freq_hz, lb.amplitude, lb.label) for lb in res.labels]
    else:
        pts = [(fr, a, "") for fr, a in zip(res.freq_hz, res.amplitude, strict=True)]
    if not pts:
        return (math.nan, math.nan, "")
    return min(pts, key=lambda p: abs(p[0] - freq_hz))
