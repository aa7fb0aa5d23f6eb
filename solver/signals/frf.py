"""Frequency response from excitation and response records: H1 with Welch averaging.

The records are cut into ``n_d`` segments of ``nperseg`` samples (overlap ``r``), each
mean-removed and windowed; with ``X_s``, ``Y_s`` their DFTs the one-sided auto and cross
spectral densities are (Welch 1967; Heinzel et al. 2002 eq. 24 for the scaling)

    G_xx = 2 / (fs S2 n_d) sum_s |X_s|^2,   G_xy = 2 / (fs S2 n_d) sum_s conj(X_s) Y_s,

(not doubled at DC and Nyquist), and the H1 estimator and the ordinary coherence are
(Bendat & Piersol 2010, "Random Data", 4th ed., §6.1.4 eqs. 6.37-6.38 and §9.3)

    H1 = G_xy / G_xx,    gamma^2 = |G_xy|^2 / (G_xx G_yy).

H1 is unbiased by noise on the response; noise on the excitation biases it low. With
``e^{+i omega t}`` phasors a response ``|H| cos(omega t + phi)`` to ``cos(omega t)`` gives
``H1 = |H| e^{i phi}``.

Natural frequencies (the reference study reads them both ways):

* ``peak``: local maxima of ``|H|`` refined by a parabola through ``log|H|``; damping from
  the half-power points, ``zeta ~ (f_b - f_a) / (2 f_r)``. For a single-DOF receptance the
  peak lies at ``f_n sqrt(1 - 2 zeta^2)``.
* ``phase_slope``: maxima of ``s = -d phi / d f`` (unwrapped phase); for a single-DOF
  receptance ``s`` peaks at ``f_n (2 sqrt(1 - zeta^2) - 1)^(1/2)`` with
  ``s_max ~ 1 / (zeta f_n)``, which gives the damping ``zeta ~ 1 / (f s_max)``.
  (Ewins 2000, "Modal Testing", §4.3 for both single-DOF identifications.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from solver.signals.spectrum import detrended, one_sided_scale, window_indices
from solver.signals.windows import Window, get_window

MODE_METHODS = ("peak", "phase_slope")


@dataclass(frozen=True)
class FRF:
    """H1 frequency response estimate.

    Attributes:
        freq_hz: frequencies, shape ``(n_freq,)``, Hz.
        h: H1 estimate, shape ``(..., n_freq)``, response unit per excitation unit.
        coherence: ordinary coherence ``gamma^2`` in [0, 1], shape ``(..., n_freq)``.
        gxx: excitation PSD, shape ``(n_freq,)``, unit^2/Hz.
        gyy: response PSD, shape ``(..., n_freq)``, unit^2/Hz.
        gxy: cross PSD, shape ``(..., n_freq)``.
        n_averages: segments averaged ``n_d``.
        nperseg: samples per segment; overlap: fraction overlapped; window: its name.
        fs_hz: sampling rate, Hz. resolution_hz: ``fs / nperseg``, Hz.
    """

    freq_hz: np.ndarray
    h: np.ndarray
    coherence: np.ndarray
    gxx: np.ndarray
    gyy: np.ndarray
    gxy: np.ndarray
    n_averages: int
    nperseg: int
    overlap: float
    window: str
    fs_hz: float
    resolution_hz: float

    @property
    def amplitude(self) -> np.ndarray:
        """``|H1|``, shape ``(..., n_freq)``."""
        return np.abs(self.h)

    @property
    def phase_rad(self) -> np.ndarray:
        """Phase of H1 unwrapped along frequency, shape ``(..., n_freq)``, rad."""
        return np.unwrap(np.angle(self.h), axis=-1)


def segment_spectra(
    x: np.ndarray, nperseg: int, step: int, window: np.ndarray, detrend: str
) -> np.ndarray:
    """DFTs of windowed, detrended segments: ``(..., n)`` -> ``(..., n_seg, nperseg//2+1)``."""
    segs = np.lib.stride_tricks.sliding_window_view(x, nperseg, axis=-1)[..., ::step, :]
    return np.fft.rfft(detrended(segs, detrend) * window, axis=-1)


def welch_segments(
    n_total: int,
    fs_hz: float,
    t0_s: float,
    t_start_s: float | None,
    t_end_s: float | None,
    nperseg: int,
    overlap: float,
    window: str | Window,
) -> tuple[int, int, Window, np.ndarray, int]:
    """How a record of ``n_total`` samples is cut into overlapping segments (Welch 1967).

    Returns ``(i0, i1, window, w, step)``: the analysed samples ``[i0, i1)``
    (:func:`~solver.signals.spectrum.window_indices`), the window and its ``nperseg``
    samples ``w``, and the segment step ``nperseg - round(overlap * nperseg)`` (>= 1).
    Raises ``ValueError`` for an overlap outside [0, 1) or ``nperseg`` outside
    ``[2, i1 - i0]``.
    """
    if not 0.0 <= overlap < 1.0:
        raise ValueError(f"overlap must be in [0, 1), got {overlap}")
    i0, i1 = window_indices(n_total, fs_hz, t0_s, t_start_s, t_end_s)
    if not 2 <= nperseg <= i1 - i0:
        raise ValueError(f"nperseg = {nperseg} must be in [2, {i1 - i0}] (samples analysed)")
    win = get_window(window)
    return i0, i1, win, win.samples(nperseg), max(1, nperseg - int(round(overlap * nperseg)))


def h1_frf(
    x: np.ndarray,
    y: np.ndarray,
    fs_hz: float,
    *,
    nperseg: int,
    overlap: float = 0.5,
    window: str | Window = "hann",
    t_start_s: float | None = None,
    t_end_s: float | None = None,
    t0_s: float = 0.0,
    detrend: str = "mean",
) -> FRF:
    """H1 estimate of the response ``y`` to the excitation ``x`` (module docstring).

    Args:
        x: excitation, shape ``(n,)``; y: responses, shape ``(..., n)``.
        fs_hz: sampling rate, Hz.
        nperseg: segment length (resolution ``fs / nperseg``).
        overlap: segment overlap fraction in [0, 1).
        window: segment window (default Hann).
        t_start_s, t_end_s: analysed part of the records, s (errors outside the record).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 1 or y.shape[-1] != x.shape[0]:
        raise ValueError(f"x must be (n,) and y (..., n); got {x.shape} and {y.shape}")
    i0, i1, win, w, step = welch_segments(
        x.size, fs_hz, t0_s, t_start_s, t_end_s, nperseg, overlap, window
    )
    xs = x[i0:i1]
    ys = y[..., i0:i1]
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))):
        raise ValueError("records hold non-finite samples in the analysed window")
    X = segment_spectra(xs, nperseg, step, w, detrend)
    Y = segment_spectra(ys, nperseg, step, w, detrend)
    n_d = X.shape[0]
    scale = one_sided_scale(nperseg, 2.0 / (fs_hz * float(w @ w) * n_d))
    gxx = scale * np.sum(np.abs(X) ** 2, axis=0)
    gyy = scale * np.sum(np.abs(Y) ** 2, axis=-2)
    gxy = scale * np.sum(np.conj(X) * Y, axis=-2)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.where(gxx > 0, gxy / gxx, np.nan + 0j)
        coh = np.where((gxx > 0) & (gyy > 0), np.abs(gxy) ** 2 / (gxx * gyy), np.nan)
    return FRF(
        freq_hz=np.fft.rfftfreq(nperseg, d=1.0 / fs_hz),
        h=h,
        coherence=coh,
        gxx=gxx,
        gyy=gyy,
        gxy=gxy,
        n_averages=n_d,
        nperseg=nperseg,
        overlap=overlap,
        window=win.name,
        fs_hz=float(fs_hz),
        resolution_hz=fs_hz / nperseg,
    )


@dataclass(frozen=True)
class NaturalFrequencies:
    """Natural frequencies identified from an FRF.

    Attributes:
        freq_hz: identified frequencies, ``(m,)``, Hz.
        damping_ratio: damping estimates ``zeta``, ``(m,)`` (NaN where not measurable).
        amplitude: ``|H|`` at the identified bins, ``(m,)``.
        method: ``peak`` or ``phase_slope``.
    """

    freq_hz: np.ndarray
    damping_ratio: np.ndarray
    amplitude: np.ndarray
    method: str


def _parabola_vertex(y0: np.ndarray, y1: np.ndarray, y2: np.ndarray) -> np.ndarray:
    """Offset in samples of the vertex of the parabola through (-1, y0), (0, y1), (1, y2)."""
    d = y0 - 2.0 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.where(d < 0, 0.5 * (y0 - y2) / d, 0.0)
    return np.clip(off, -0.5, 0.5)


def _half_power_damping(f: np.ndarray, a: np.ndarray, i: int, fr: float) -> float:
    """``(f_b - f_a) / (2 f_r)`` from the half-power crossings around bin ``i``; NaN if open."""
    half = a[i] / np.sqrt(2.0)
    lo = np.flatnonzero(a[:i] < half)
    hi = np.flatnonzero(a[i:] < half)
    if lo.size == 0 or hi.size == 0:
        return np.nan
    j, k = lo[-1], i + hi[0]
    fa = np.interp(half, [a[j], a[j + 1]], [f[j], f[j + 1]])
    fb = np.interp(half, [a[k], a[k - 1]], [f[k], f[k - 1]])
    return float((fb - fa) / (2.0 * fr))


def natural_frequencies(
    freq_hz: np.ndarray,
    h: np.ndarray,
    *,
    method: str = "peak",
    coherence: np.ndarray | None = None,
    min_coherence: float = 0.8,
    min_prominence_db: float = 3.0,
    min_relative_slope: float = 0.1,
    slope_window_bins: int = 5,
    fmin_hz: float = 0.0,
    fmax_hz: float = np.inf,
) -> NaturalFrequencies:
    """Identify natural frequencies from one FRF (module docstring).

    Args:
        freq_hz: shape ``(n,)``, uniform, Hz; h: complex FRF, shape ``(n,)``.
        method: ``peak`` or ``phase_slope``.
        coherence: ``gamma^2``, shape ``(n,)``; bins below ``min_coherence`` are ignored.
        min_prominence_db: ``peak``: minimum prominence of ``20 log10 |H|``, dB.
        min_relative_slope: ``phase_slope``: minimum prominence of ``s`` as a fraction of
            its maximum.
        slope_window_bins: ``phase_slope``: bins of the local quadratic (Savitzky-Golay)
            fit giving the slope of an estimated, noisy phase; 1 = central differences.
        fmin_hz, fmax_hz: band searched, Hz.
    """
    f = np.asarray(freq_hz, dtype=float)
    h = np.asarray(h)
    if h.shape != f.shape or f.ndim != 1:
        raise ValueError(f"freq_hz and h must be 1-D of equal length, got {f.shape}, {h.shape}")
    ok = (f >= fmin_hz) & (f <= fmax_hz) & np.isfinite(h)
    if coherence is not None:
        ok &= np.nan_to_num(np.asarray(coherence, dtype=float)) >= min_coherence
    df = f[1] - f[0]
    a = np.abs(np.nan_to_num(h))
    if method == "peak":
        db = np.where(ok, 20.0 * np.log10(np.maximum(a, 1e-300)), -600.0)
        idx, _ = scipy.signal.find_peaks(db, prominence=min_prominence_db)
        idx = idx[ok[idx]]
        off = _parabola_vertex(db[idx - 1], db[idx], db[idx + 1])
        fr = f[idx] + off * df
        zeta = np.array([_half_power_damping(f, a, i, r) for i, r in zip(idx, fr, strict=True)])
    elif method == "phase_slope":
        phase = np.unwrap(np.angle(np.nan_to_num(h)))
        if slope_window_bins > 2:
            # local quadratic fit (Savitzky-Golay) so that estimate noise does not split peaks
            win = slope_window_bins + (slope_window_bins + 1) % 2
            slope = scipy.signal.savgol_filter(phase, win, 2, deriv=1, delta=df)
        else:
            slope = np.gradient(phase, df)
        s = np.where(ok, -slope, 0.0)
        smax = s.max() if s.size else 0.0
        idx, _ = scipy.signal.find_peaks(s, prominence=min_relative_slope * smax)
        idx = idx[ok[idx] & ok[idx - 1] & ok[np.minimum(idx + 1, f.size - 1)]]
        off = _parabola_vertex(s[idx - 1], s[idx], s[idx + 1])
        fr = f[idx] + off * df
        peak_s = s[idx] - 0.25 * (s[idx - 1] - s[idx + 1]) * off
        zeta = 1.0 / (fr * peak_s)
    else:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(MODE_METHODS)}")
    return NaturalFrequencies(
        freq_hz=fr, damping_ratio=np.asarray(zeta, float), amplitude=a[idx], method=method
    )
