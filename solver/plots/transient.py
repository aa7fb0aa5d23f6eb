"""Plots of simulation records: time traces, journal orbits, and the figure set of a run.

Each function reads a :class:`solver.signals.TimeHistory` (and, for the frequency-domain
figures, its :class:`solver.transient.analysis.RecordAnalysis`), draws on a new
:class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot state), writes a PNG when
``path`` is given and returns the figure. :func:`plot_simulation` writes the whole set —
what ``ssv simulate --plot DIR`` and ``benchmarks/reference_cases.py`` produce.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from solver.plots.signals import plot_frf, plot_labelled_spectrum, plot_spectrogram
from solver.signals.records import TimeHistory

DPI = 80  # small PNGs (~20-100 kB) for docs/figures
PALETTE_COLOURS = 64
SCALE = {"m": (1e6, "µm"), "rad": (1e6, "µrad"), "N": (1e-3, "kN"), "N*m": (1e-3, "kN·m")}


def _figure(nrows: int, height: float, width: float = 8.0) -> tuple[Figure, list]:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, 1, sharex=True, squeeze=False)[:, 0].tolist()


def _save(fig: Figure, path: str | Path | None, dpi: int = DPI) -> Figure:
    """Write a PNG with a 64-colour palette (line plots need no more; ~3x smaller files
    for docs/figures)."""
    if path is not None:
        import io

        from PIL import Image

        buf = io.BytesIO()
        fig.savefig(buf, dpi=dpi, format="png")
        buf.seek(0)
        with Image.open(buf) as im:
            im.convert("RGB").quantize(colors=PALETTE_COLOURS).save(Path(path), optimize=True)
    return fig


def _scaled(record: TimeHistory, ch: str) -> tuple[np.ndarray, str]:
    unit = record.units[record.index(ch)]
    k, shown = SCALE.get(unit, (1.0, unit))
    return record.channel(ch) * k, shown


def plot_time_traces(
    record: TimeHistory,
    channels: list[str],
    path: str | Path | None = None,
    *,
    t_range: tuple[float, float] | None = None,
    title: str | None = None,
) -> Figure:
    """One panel per channel against time (µm, µrad, kN shown), optionally a time window."""
    chans = [c for c in channels if c in record.channel_names]
    if not chans:
        raise ValueError(f"none of {channels} in the record ({', '.join(record.channel_names)})")
    t = record.time_s
    sel = slice(None) if t_range is None else (t >= t_range[0]) & (t <= t_range[1])
    fig, axes = _figure(len(chans), 1.25 * len(chans) + 0.9)
    for ax, ch in zip(axes, chans, strict=True):
        v, unit = _scaled(record, ch)
        ax.plot(t[sel], v[sel], lw=0.6)
        ax.set_ylabel(f"{ch}\n[{unit}]", fontsize=8)
        ax.tick_params(labelsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(title or _title(record), fontsize=9)
    return _save(fig, path)


def _title(record: TimeHistory) -> str:
    md = record.metadata
    exc = "; ".join(md.get("excitations", [])) or "no excitation"
    return (f"{md.get('force_model', '?')}, {md.get('reduction', '?')}, static "
            f"{md.get('static_load_n', 0.0) / 1e3:g} kN: {exc}")  # fmt: skip


def orbit_stations(record: TimeHistory) -> list[str]:
    """Stations with both ``u_`` and ``w_`` channels, in record order."""
    names = record.channel_names
    return [n[2:] for n in names if n.startswith("u_") and f"w_{n[2:]}" in names]


def plot_orbits(
    record: TimeHistory,
    path: str | Path | None = None,
    *,
    stations: list[str] | None = None,
    t_start_s: float | None = None,
) -> Figure:
    """Journal/station orbits (w against u, about their mean) over ``t ≥ t_start_s``."""
    st = orbit_stations(record) if stations is None else stations
    if not st:
        raise ValueError("the record has no u_/w_ station channels")
    t = record.time_s
    sel = t >= (t[0] if t_start_s is None else t_start_s)
    ncol = min(len(st), 3)
    nrow = -(-len(st) // ncol)
    fig = Figure(figsize=(2.7 * ncol + 0.4, 2.7 * nrow + 0.5), layout="constrained")
    FigureCanvasAgg(fig)
    for k, s in enumerate(st):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        u = record.channel(f"u_{s}")[sel] * 1e6
        w = record.channel(f"w_{s}")[sel] * 1e6
        ax.plot(u - u.mean(), w - w.mean(), lw=0.5)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(s, fontsize=9)
        ax.set_xlabel("u [µm]", fontsize=8)
        ax.set_ylabel("w [µm]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(f"orbits about the static line, t ≥ {t[sel][0]:.2f} s", fontsize=9)
    return _save(fig, path)


def plot_frf_overlay(
    freq_hz: np.ndarray,
    measured: np.ndarray,
    coherence: np.ndarray,
    predicted: list[tuple[str, np.ndarray, np.ndarray]],
    path: str | Path | None = None,
    *,
    title: str = "",
    ylabel: str = "|H| [m/N]",
    fmax_hz: float = 120.0,
) -> Figure:
    """An H1 estimate (|H| and coherence) against linear predictions ``(label, f, H)``."""
    fig, (ax, axc) = _figure(2, 4.6)
    ax.semilogy(freq_hz, np.abs(measured), lw=0.9, label="H1 of the run")
    for label, f, H in predicted:
        ax.semilogy(f, np.abs(H), lw=0.8, ls="--", label=label)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title(title, fontsize=9)
    axc.plot(freq_hz, coherence, lw=0.8)
    axc.set_ylim(0, 1.05)
    axc.set_ylabel("coherence")
    axc.set_xlabel("frequency [Hz]")
    axc.grid(alpha=0.3)
    for a in (ax, axc):
        a.set_xlim(0, fmax_hz)
    return _save(fig, path)


def plot_simulation(
    record: TimeHistory,
    analysis,
    out_dir: str | Path,
    *,
    prefix: str = "simulate",
    spectrum_channels: tuple[str, ...] = ("y_collar", "u_brg3"),
    fmax_hz: float = 200.0,
    which: set[str] | None = None,
) -> list[Path]:
    """The figure set of a run into ``out_dir``: ``<prefix>_collar.png`` (y, θ, ψ and the
    film forces), ``_journals.png`` (u traces of the journal bearings), ``_orbits.png``,
    ``_spectrum_<ch>.png`` (labelled spectra of ``spectrum_channels`` over the steady
    window), ``_spectrogram.png`` (of y) and, for a noise run, ``_frf.png`` (H1 of the first
    spectrum channel present).
    ``analysis`` a :class:`solver.transient.analysis.RecordAnalysis` of the record;
    ``which`` a subset of the names (``collar``, ``journals``, ``orbits``, ``spectrum_<ch>``,
    ``spectrogram``, ``frf``; default all)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []

    def add(name: str, fig_fn) -> None:
        if which is not None and name not in which:
            return
        p = out / f"{prefix}_{name}.png"
        fig_fn(p)
        paths.append(p)

    collar = ["y_collar", "theta_collar", "psi_collar", "fy_thrust", "mx_thrust", "mz_thrust",
              "min_film"]  # fmt: skip
    add("collar", lambda p: plot_time_traces(record, collar, p))
    journals = [n for n in record.channel_names if n.startswith("u_brg")] or [
        n for n in record.channel_names if n[:2] in ("u_", "w_")]  # fmt: skip
    if journals:
        add("journals", lambda p: plot_time_traces(record, journals, p))
        add("orbits", lambda p: plot_orbits(record, p, t_start_s=analysis.t_start_s))
    for ch in spectrum_channels:
        if ch in analysis.spectra:
            add(f"spectrum_{ch}", lambda p, ch=ch: _save(
                plot_labelled_spectrum(analysis.spectra[ch], fmax_hz=fmax_hz), p))  # fmt: skip
    if analysis.spectrogram is not None:
        add("spectrogram", lambda p: _save(plot_spectrogram(
            analysis.spectrogram, fmax_hz=fmax_hz, dynamic_range_db=60.0), p))  # fmt: skip
    if analysis.frf is not None:
        outs = analysis.frf_outputs
        ch = next((c for c in spectrum_channels if c in outs), outs[0])
        add("frf", lambda p: _save(plot_frf(analysis.frf, index=outs.index(ch),
                                            fmax_hz=130.0), p))  # fmt: skip
    return paths


__all__ = ["orbit_stations", "plot_frf_overlay", "plot_orbits", "plot_simulation",
           "plot_time_traces"]  # fmt: skip
