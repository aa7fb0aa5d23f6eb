"""Plots of signal-analysis results: labelled spectra, FRF, spectrogram, waterfall.

Each function reads a result object from :mod:`solver.signals`, draws on a new
:class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot global state, safe in
threads and servers), writes a PNG when ``path`` is given and returns the figure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from solver.signals.frf import FRF, NaturalFrequencies
from solver.signals.intermod import LabelledSpectrum, PeakKind
from solver.signals.spectrogram import Spectrogram, Waterfall
from solver.signals.spectrum import Spectrum

#: Marker colour per peak kind.
KIND_COLOURS = {
    PeakKind.FUNDAMENTAL: "tab:red",
    PeakKind.HARMONIC: "tab:orange",
    PeakKind.SUBHARMONIC: "tab:purple",
    PeakKind.ULTRA_SUBHARMONIC: "tab:pink",
    PeakKind.INTERMODULATION: "tab:green",
    PeakKind.SUBHARMONIC_INTERMODULATION: "tab:olive",
    PeakKind.AMBIGUOUS: "black",
    PeakKind.UNEXPLAINED: "tab:gray",
    PeakKind.DC: "tab:brown",
}


def _figure(nrows: int = 1, height: float = 4.5) -> tuple[Figure, list]:
    fig = Figure(figsize=(9.0, height * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(nrows, 1, i + 1) for i in range(nrows)]
    return fig, axes


def _save(fig: Figure, path: str | Path | None) -> Figure:
    if path is not None:
        fig.savefig(Path(path), dpi=120)
    return fig


def _unit(spectrum: Spectrum) -> str:
    return spectrum.units[0] if spectrum.units else "signal unit"


def plot_spectrum(
    spectrum: Spectrum, path: str | Path | None = None, *, fmax_hz: float | None = None
) -> Figure:
    """Amplitude spectrum of a one-channel :class:`Spectrum`, log amplitude axis."""
    if spectrum.amplitude.ndim != 1:
        raise ValueError("plot one channel: spectrum.channel(name)")
    fig, (ax,) = _figure()
    ax.semilogy(spectrum.freq_hz, np.maximum(spectrum.amplitude, 1e-300), lw=0.8)
    _decorate(ax, spectrum, fmax_hz)
    return _save(fig, path)


def _decorate(ax, spectrum: Spectrum, fmax_hz: float | None) -> None:
    name = spectrum.channel_names[0] if spectrum.channel_names else "signal"
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"amplitude [{_unit(spectrum)}]")
    ax.set_title(
        f"{name}: {spectrum.window} window, {spectrum.t_start_s:g}-{spectrum.t_end_s:g} s, "
        f"resolution {spectrum.resolution_hz:.3g} Hz"
    )
    ax.set_xlim(0.0, fmax_hz if fmax_hz is not None else spectrum.freq_hz[-1])
    ax.grid(True, which="both", alpha=0.3)


def plot_labelled_spectrum(
    ls: LabelledSpectrum, path: str | Path | None = None, *, fmax_hz: float | None = None
) -> Figure:
    """Spectrum with each significant peak marked and annotated with its label."""
    sp = ls.spectrum
    fig, (ax,) = _figure()
    floor = np.maximum(sp.amplitude[sp.amplitude > 0].min(initial=1.0) * 0.1, 1e-300)
    ax.semilogy(sp.freq_hz, np.maximum(sp.amplitude, floor), lw=0.8, color="tab:blue")
    if fmax_hz is None and len(ls.labels):
        fmax_hz = min(sp.freq_hz[-1], 1.15 * max(lb.freq_hz for lb in ls.labels))
    for lb in ls.labels:
        c = KIND_COLOURS[lb.kind]
        ax.plot(lb.freq_hz, lb.amplitude, "v", color=c, ms=5)
        ax.annotate(
            lb.label,
            (lb.freq_hz, lb.amplitude),
            xytext=(0, 6),
            textcoords="offset points",
            rotation=90,
            ha="center",
            va="bottom",
            fontsize=7,
            color=c,
        )
    names = ", ".join(
        f"{n} = {f:g} Hz" for n, f in zip(ls.excitation_names, ls.excitation_hz, strict=True)
    )
    _decorate(ax, sp, fmax_hz)
    ax.set_title(ax.get_title() + f"\nexcitations {names}", fontsize=9)
    ax.set_ylim(top=ax.get_ylim()[1] * 30.0)
    return _save(fig, path)


def plot_frf(
    frf: FRF,
    path: str | Path | None = None,
    *,
    modes: NaturalFrequencies | None = None,
    index: int | None = None,
    fmax_hz: float | None = None,
) -> Figure:
    """|H1|, unwrapped phase and coherence; ``index`` picks a response if ``h`` is 2-D."""
    h = frf.h if index is None else frf.h[index]
    coh = frf.coherence if index is None else frf.coherence[index]
    if h.ndim != 1:
        raise ValueError("several responses: pass index=")
    fig, axes = _figure(3, 2.6)
    f = frf.freq_hz
    axes[0].semilogy(f, np.abs(h))
    axes[0].set_ylabel("|H1|")
    axes[1].plot(f, np.degrees(np.unwrap(np.angle(h))))
    axes[1].set_ylabel("phase [deg]")
    axes[2].plot(f, coh)
    axes[2].set_ylabel("coherence")
    axes[2].set_ylim(0.0, 1.05)
    axes[2].set_xlabel("frequency [Hz]")
    if modes is not None:
        for fr in modes.freq_hz:
            for ax in axes:
                ax.axvline(fr, color="tab:red", lw=0.8, ls="--")
    for ax in axes:
        ax.set_xlim(0.0, fmax_hz if fmax_hz is not None else f[-1])
        ax.grid(True, alpha=0.3)
    axes[0].set_title(f"H1, {frf.n_averages} averages, resolution {frf.resolution_hz:.3g} Hz")
    return _save(fig, path)


def plot_spectrogram(
    sg: Spectrogram,
    path: str | Path | None = None,
    *,
    axis: str = "time",
    index: int | None = None,
    fmax_hz: float | None = None,
    dynamic_range_db: float = 80.0,
) -> Figure:
    """Spectrogram in dB re the largest amplitude, ``axis`` ``time`` or ``parameter``."""
    amp = sg.amplitude if index is None else sg.amplitude[index]
    if amp.ndim != 2:
        raise ValueError("several channels: pass index=")
    if axis == "time":
        y, ylabel = sg.time_s, "time [s]"
    elif axis == "parameter" and sg.parameter is not None:
        y, ylabel = sg.parameter, sg.parameter_name or "parameter"
    else:
        raise ValueError("axis must be 'time', or 'parameter' for a spectrogram carrying one")
    db = 20.0 * np.log10(np.maximum(amp, 1e-300) / max(amp.max(), 1e-300))
    fig, (ax,) = _figure()
    mesh = ax.pcolormesh(
        sg.freq_hz, y, db, shading="nearest", vmin=-dynamic_range_db, vmax=0.0, cmap="viridis"
    )
    fig.colorbar(mesh, ax=ax, label="amplitude [dB re max]")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(ylabel)
    ax.set_xlim(0.0, fmax_hz if fmax_hz is not None else sg.freq_hz[-1])
    ax.set_title(f"{sg.window} window, {sg.nperseg} samples, {sg.resolution_hz:.3g} Hz")
    return _save(fig, path)


def plot_waterfall(
    wf: Waterfall,
    path: str | Path | None = None,
    *,
    index: int | None = None,
    fmax_hz: float | None = None,
) -> Figure:
    """Waterfall: one spectrum per line, stacked along the time/parameter axis (3-D)."""
    amp = wf.amplitude if index is None else wf.amplitude[index]
    if amp.ndim != 2:
        raise ValueError("several channels: pass index=")
    fig = Figure(figsize=(9.0, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    fsel = wf.freq_hz <= (fmax_hz if fmax_hz is not None else wf.freq_hz[-1])
    for v, line in zip(wf.axis_values, amp, strict=True):
        if np.all(np.isnan(line)):
            continue
        ax.plot(wf.freq_hz[fsel], np.full(fsel.sum(), v), line[fsel], lw=0.7, color="tab:blue")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(wf.axis_name)
    ax.set_zlabel("amplitude")
    return _save(fig, path)
