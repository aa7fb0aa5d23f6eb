"""Spectrogram (short-time amplitude spectra) and waterfall of long records.

Segments of ``nperseg`` samples, stepped by ``nperseg - overlap * nperseg``, are each
detrended, windowed and transformed with the amplitude scaling of
:mod:`solver.signals.spectrum` (``A_k = 2 |X_k| / S1``, Heinzel et al. 2002 eq. 16), so a
steady tone reads its amplitude in every segment (exactly on a bin, within 0.05 % anywhere
with the flat-top window). Each segment is stamped with its centre time and, when a swept
parameter is given (static load, speed, ...), with that parameter's mean over the segment.

The waterfall groups segments by time or by the swept parameter into ``n_lines`` equal bins
and averages their power (``sqrt(mean(A^2))``), so that a 120 s load ramp becomes e.g.
25 spectra against load.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.signals.frf import segment_spectra, welch_segments
from solver.signals.spectrum import one_sided_scale
from solver.signals.windows import Window


@dataclass(frozen=True)
class Spectrogram:
    """Short-time amplitude spectra.

    Attributes:
        time_s: segment centre times, shape ``(n_seg,)``, s.
        freq_hz: frequencies, shape ``(n_freq,)``, Hz.
        amplitude: shape ``(..., n_seg, n_freq)``, signal units.
        parameter: swept-parameter mean per segment, ``(n_seg,)``, or ``None``.
        parameter_name: its name with unit (e.g. ``static_load_n``), or ``None``.
        nperseg, overlap, window, fs_hz: how it was made. resolution_hz: ``fs / nperseg``.
    """

    time_s: np.ndarray
    freq_hz: np.ndarray
    amplitude: np.ndarray
    parameter: np.ndarray | None
    parameter_name: str | None
    nperseg: int
    overlap: float
    window: str
    fs_hz: float
    resolution_hz: float


def spectrogram(
    x: np.ndarray,
    fs_hz: float,
    *,
    nperseg: int,
    overlap: float = 0.5,
    window: str | Window = "hann",
    t0_s: float = 0.0,
    t_start_s: float | None = None,
    t_end_s: float | None = None,
    parameter: np.ndarray | None = None,
    parameter_name: str | None = None,
    detrend: str = "mean",
) -> Spectrogram:
    """Amplitude spectrogram of ``x`` (module docstring).

    Args:
        x: samples, shape ``(..., n)``, sample ``i`` at ``t0 + i/fs``.
        fs_hz: sampling rate, Hz. nperseg: samples per segment. overlap: in [0, 1).
        window: ``rectangular``, ``hann`` (default) or ``flattop``.
        parameter: swept parameter sampled with ``x``, shape ``(n,)`` (e.g. static load, N).
    """
    x = np.asarray(x, dtype=float)
    i0, i1, win, w, step = welch_segments(
        x.shape[-1], fs_hz, t0_s, t_start_s, t_end_s, nperseg, overlap, window
    )
    seg = x[..., i0:i1]
    if not np.all(np.isfinite(seg)):
        raise ValueError("x holds non-finite samples in the analysed window")
    X = segment_spectra(seg, nperseg, step, w, detrend)
    n_seg = X.shape[-2]
    scale = one_sided_scale(nperseg, 2.0 / w.sum())
    starts = i0 + step * np.arange(n_seg)
    par = None
    if parameter is not None:
        p = np.asarray(parameter, dtype=float)
        if p.shape != (x.shape[-1],):
            raise ValueError(f"parameter must have shape ({x.shape[-1]},), got {p.shape}")
        c = np.concatenate([[0.0], np.cumsum(p)])
        par = (c[starts + nperseg] - c[starts]) / nperseg
    return Spectrogram(
        time_s=t0_s + (starts + 0.5 * nperseg) / fs_hz,
        freq_hz=np.fft.rfftfreq(nperseg, d=1.0 / fs_hz),
        amplitude=np.abs(X) * scale,
        parameter=par,
        parameter_name=parameter_name if parameter is not None else None,
        nperseg=nperseg,
        overlap=overlap,
        window=win.name,
        fs_hz=float(fs_hz),
        resolution_hz=fs_hz / nperseg,
    )


@dataclass(frozen=True)
class Waterfall:
    """Spectra against time or a swept parameter.

    Attributes:
        axis_values: centre of each line's bin, ``(n_lines,)`` (s, or the parameter's unit).
        axis_name: ``time_s`` or the parameter's name.
        freq_hz: ``(n_freq,)``, Hz.
        amplitude: rms-averaged amplitudes, ``(..., n_lines, n_freq)``; NaN for an empty bin.
        n_segments: segments averaged in each line, ``(n_lines,)``.
    """

    axis_values: np.ndarray
    axis_name: str
    freq_hz: np.ndarray
    amplitude: np.ndarray
    n_segments: np.ndarray


def waterfall(sg: Spectrogram, n_lines: int, *, axis: str = "time") -> Waterfall:
    """Group the segments of ``sg`` into ``n_lines`` equal bins of ``axis``.

    ``axis`` is ``time`` or ``parameter`` (then ``sg`` must carry one).
    """
    if axis == "time":
        v, name = sg.time_s, "time_s"
    elif axis == "parameter":
        if sg.parameter is None:
            raise ValueError("spectrogram has no swept parameter; pass parameter= to spectrogram")
        v, name = sg.parameter, sg.parameter_name or "parameter"
    else:
        raise ValueError(f"axis must be 'time' or 'parameter', got {axis!r}")
    if n_lines < 1:
        raise ValueError(f"n_lines must be >= 1, got {n_lines}")
    lo, hi = float(v.min()), float(v.max())
    edges = np.linspace(lo, hi, n_lines + 1)
    which = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, n_lines - 1)
    counts = np.bincount(which, minlength=n_lines)
    power = np.zeros((*sg.amplitude.shape[:-2], n_lines, sg.freq_hz.size))
    np.add.at(power, (..., which, slice(None)), sg.amplitude**2)
    with np.errstate(invalid="ignore", divide="ignore"):
        amp = np.sqrt(power / counts[:, None])
    amp[..., counts == 0, :] = np.nan
    return Waterfall(
        axis_values=0.5 * (edges[:-1] + edges[1:]),
        axis_name=name,
        freq_hz=sg.freq_hz,
        amplitude=amp,
        n_segments=counts,
    )
