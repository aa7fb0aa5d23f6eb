"""Single-sided amplitude spectrum of a steady window of a sampled record.

For samples ``x_j`` (``j = 0 .. N-1``, rate ``fs``) and window ``w_j`` the DFT
``X_k = sum_j w_j x_j exp(-2 pi i j k / N_fft)`` (zero-padded to ``N_fft >= N``) gives the
single-sided amplitude spectrum (Heinzel, Rüdiger & Schilling 2002, eqs. 16-17)

    A_k = 2 |X_k| / S1   (0 < k < N_fft/2),    A_0 = |X_0| / S1,    A_{N_fft/2} = |X| / S1,

with ``S1 = sum_j w_j``: a sinusoid ``A cos(2 pi f t + phi)`` with ``f`` on a bin reads
``A_k = A``; between bins the rectangular and Hann windows read low by up to 36 % and 15 %
(scalloping), the flat-top window by at most 0.05 %. :mod:`solver.signals.peaks` removes the
scalloping for any window by fitting the window kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from solver.signals.windows import Window, get_window

#: Relative slack when converting window times to sample indices, so that a time that is
#: an exact multiple of the sample step in decimal does not lose a sample to rounding.
_INDEX_SLACK = 1e-9

DETRENDS = ("none", "mean", "linear")


@dataclass(frozen=True)
class Spectrum:
    """Single-sided amplitude spectrum of one or several channels.

    Attributes:
        freq_hz: bin frequencies, shape ``(n_bins,)``, Hz.
        amplitude: amplitude spectrum, shape ``(..., n_bins)``, units of the signal.
        phase_rad: phase of ``X_k`` relative to the window start ``t_start_s`` (cosine
            phase for a tone on a bin), shape ``(..., n_bins)``, rad.
        window: window name.
        fs_hz: sampling rate, Hz.
        n_samples: samples in the analysed window ``N``.
        n_fft: DFT length after zero padding.
        t_start_s, t_end_s: analysed window ``[t_start, t_end)``, s.
        resolution_hz: ``fs / N = 1 / T``, the Rayleigh resolution of the record, Hz.
        bin_hz: bin spacing ``fs / N_fft``, Hz.
        nenbw_bins: normalized equivalent noise bandwidth of the window, bins of ``N``.
        detrend: what was removed before windowing (``none``, ``mean``, ``linear``).
        channel_names: names of the leading-axis channels, or ``None``.
        units: unit of each channel (SI), or ``None``.
    """

    freq_hz: np.ndarray
    amplitude: np.ndarray
    phase_rad: np.ndarray
    window: str
    fs_hz: float
    n_samples: int
    n_fft: int
    t_start_s: float
    t_end_s: float
    resolution_hz: float
    bin_hz: float
    nenbw_bins: float
    detrend: str
    channel_names: tuple[str, ...] | None = None
    units: tuple[str, ...] | None = None

    @property
    def pad_factor(self) -> float:
        """``N_fft / N``."""
        return self.n_fft / self.n_samples

    def channel(self, name: str) -> Spectrum:
        """The spectrum of one named channel (amplitude shape ``(n_bins,)``)."""
        if self.channel_names is None or name not in self.channel_names:
            raise ValueError(f"no channel {name!r}; channels: {self.channel_names}")
        i = self.channel_names.index(name)
        return replace(
            self,
            amplitude=self.amplitude[i],
            phase_rad=self.phase_rad[i],
            channel_names=(name,),
            units=None if self.units is None else (self.units[i],),
        )


def window_indices(
    n_total: int, fs_hz: float, t0_s: float, t_start_s: float | None, t_end_s: float | None
) -> tuple[int, int]:
    """Sample range ``[i0, i1)`` of the times ``t0 + i/fs`` in ``[t_start, t_end)``.

    Raises ``ValueError`` if the window reaches outside the record (never clipped) or holds
    fewer than 2 samples.
    """
    t_rec_end = t0_s + n_total / fs_hz
    ts = t0_s if t_start_s is None else float(t_start_s)
    te = t_rec_end if t_end_s is None else float(t_end_s)
    slack = _INDEX_SLACK * max(1.0, abs(ts), abs(te)) * fs_hz
    i0 = math.ceil((ts - t0_s) * fs_hz - slack)
    i1 = math.ceil((te - t0_s) * fs_hz - slack)
    if i0 < 0:
        raise ValueError(f"t_start = {ts:g} s is before the record start {t0_s:g} s")
    if i1 > n_total:
        raise ValueError(f"t_end = {te:g} s is after the record end {t_rec_end:g} s")
    if i1 - i0 < 2:
        raise ValueError(f"window [{ts:g}, {te:g}) s holds {max(i1 - i0, 0)} samples, need >= 2")
    return i0, i1


def detrended(x: np.ndarray, mode: str) -> np.ndarray:
    """Remove nothing, the mean, or the least-squares line along the last axis."""
    if mode == "none":
        return x
    if mode == "mean":
        return x - x.mean(axis=-1, keepdims=True)
    if mode == "linear":
        n = x.shape[-1]
        s = np.linspace(-1.0, 1.0, n)
        slope = (x @ s) / (s @ s)
        return x - x.mean(axis=-1, keepdims=True) - slope[..., None] * s
    raise ValueError(f"unknown detrend {mode!r}; choose one of {', '.join(DETRENDS)}")


def one_sided_scale(n_fft: int, interior: float) -> np.ndarray:
    """Per-bin factors ``(n_fft // 2 + 1,)`` of a one-sided spectrum of an ``n_fft``-point
    real DFT: ``interior`` at the bins folded with their negative-frequency twins, half of
    it at DC and, for even ``n_fft``, at Nyquist, which have no twin."""
    scale = np.full(n_fft // 2 + 1, interior)
    scale[0] *= 0.5
    if n_fft % 2 == 0:
        scale[-1] *= 0.5
    return scale


def amplitude_spectrum(
    x: np.ndarray,
    fs_hz: float,
    *,
    window: str | Window = "flattop",
    t_start_s: float | None = None,
    t_end_s: float | None = None,
    t0_s: float = 0.0,
    pad_factor: int = 1,
    detrend: str = "mean",
    channel_names: tuple[str, ...] | None = None,
    units: tuple[str, ...] | None = None,
) -> Spectrum:
    """Single-sided amplitude spectrum of ``x`` over the steady window ``[t_start, t_end)``.

    Args:
        x: samples, shape ``(..., n)``; the last axis is time, sample ``i`` at ``t0 + i/fs``.
        fs_hz: sampling rate, Hz.
        window: ``rectangular``, ``hann`` or ``flattop`` (HFT95), or a :class:`Window`.
        t_start_s, t_end_s: analysed window, s (default: the whole record). A window
            outside the record is an error.
        pad_factor: zero padding, ``N_fft = pad_factor * N`` (integer >= 1). Padding
            interpolates the spectrum; it does not improve the resolution ``1/T``.
        detrend: ``mean`` (default), ``linear`` or ``none``, removed before windowing.

    Returns:
        :class:`Spectrum` with amplitude ``A_k = 2 |X_k| / S1`` (module docstring).
    """
    x = np.asarray(x, dtype=float)
    if x.ndim < 1:
        raise ValueError("x must have a time axis")
    if not (fs_hz > 0 and math.isfinite(fs_hz)):
        raise ValueError(f"fs_hz must be positive and finite, got {fs_hz}")
    if int(pad_factor) != pad_factor or pad_factor < 1:
        raise ValueError(f"pad_factor must be an integer >= 1, got {pad_factor}")
    win = get_window(window)
    i0, i1 = window_indices(x.shape[-1], fs_hz, t0_s, t_start_s, t_end_s)
    seg = x[..., i0:i1]
    if not np.all(np.isfinite(seg)):
        raise ValueError("x holds non-finite samples in the analysed window")
    n = i1 - i0
    w = win.samples(n)
    n_fft = int(pad_factor) * n
    X = np.fft.rfft(detrended(seg, detrend) * w, n=n_fft, axis=-1)
    s1 = w.sum()
    scale = one_sided_scale(n_fft, 2.0 / s1)
    return Spectrum(
        freq_hz=np.fft.rfftfreq(n_fft, d=1.0 / fs_hz),
        amplitude=np.abs(X) * scale,
        phase_rad=np.angle(X),
        window=win.name,
        fs_hz=float(fs_hz),
        n_samples=n,
        n_fft=n_fft,
        t_start_s=t0_s + i0 / fs_hz,
        t_end_s=t0_s + i1 / fs_hz,
        resolution_hz=fs_hz / n,
        bin_hz=fs_hz / n_fft,
        nenbw_bins=n * float(w @ w) / s1**2,
        detrend=detrend,
        channel_names=None if channel_names is None else tuple(channel_names),
        units=None if units is None else tuple(units),
    )


def noise_floor(amplitude: np.ndarray, block_bins: int = 64) -> np.ndarray:
    """Noise-floor estimate of an amplitude spectrum: running block median.

    The bins are split into consecutive blocks of ``block_bins``; each block's median is
    placed at the block centre and interpolated log-linearly to every bin (medians ignore
    the few bins a line occupies). For Gaussian white noise of standard deviation ``sigma``
    the bin amplitudes are Rayleigh distributed and the median is
    ``2 sigma sqrt(ln 2 * S2) / S1`` (``= 2 sigma sqrt(ln 2 / N)`` for the rectangular
    window). Shape ``(..., n_bins)`` in, same shape out.
    """
    a = np.asarray(amplitude, dtype=float)
    n = a.shape[-1]
    if block_bins < 1:
        raise ValueError(f"block_bins must be >= 1, got {block_bins}")
    nb = max(1, n // block_bins)
    used = nb * block_bins if nb * block_bins <= n else n
    blocks = a[..., :used].reshape(*a.shape[:-1], nb, -1)
    med = np.median(blocks, axis=-1)
    tiny = np.finfo(float).tiny
    logmed = np.log(np.maximum(med, tiny))
    centres = (np.arange(nb) + 0.5) * (used / nb) - 0.5
    bins = np.arange(n)
    flat = logmed.reshape(-1, nb)
    out = np.stack([np.interp(bins, centres, row) for row in flat]).reshape(a.shape)
    return np.exp(out)
