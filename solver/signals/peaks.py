"""Significant peaks of an amplitude spectrum, with frequency and amplitude interpolated.

A local maximum is *significant* when it stands ``snr_db`` above the noise floor
(:func:`solver.signals.spectrum.noise_floor`), lies within ``dynamic_range_db`` of the
largest line and exceeds ``min_amplitude``. Local maxima closer than one DFT bin of the
unpadded record (the resolution ``1/T``) are one peak: they cannot be separated, and the
flat-top window's slightly convex top (+0.004 dB at +-0.3 bin) makes two of them when the
spectrum is zero padded. Side lobes are local maxima too once the spectrum is zero padded;
processing maxima from the strongest down, one that does not stand ``_LEAKAGE_MARGIN_DB``
above the summed kernel leakage ``sum_l A_l |K(k - f_l)|`` of the lines already accepted is
leakage, not a line. Maxima inside the main lobe of DC (``fit_half_width_bins``) are
ignored: their level depends on the detrending, not on the signal's lines.

Interpolation (scalloping correction): for an isolated tone at ``k + delta`` bins the bins
around the peak read ``A |K(j - delta)|`` with ``K`` the window kernel
(:meth:`solver.signals.windows.Window.kernel`, Heinzel et al. 2002 §6). ``delta`` maximizes
the least-squares fit of ``|K|`` to the ``2J + 1`` bins around the peak,

    delta = argmax_d  (sum_j |X_j| |K(j - d)|)^2 / sum_j |K(j - d)|^2,

searched on a coarse then a fine grid and refined by a parabola; the amplitude is then
``A = |X_k| / |K(-delta)|``. For an isolated tone both are exact to round-off; nearby lines
and noise bias them by their leakage into the fitted bins.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from solver.signals.spectrum import Spectrum, noise_floor
from solver.signals.windows import Window, get_window

#: Half-range of the offset search around the peak bin, in bins of the unpadded record;
#: > 0.5 because the flat-top's maximum response sits 0.3 bin off the tone.
_SEARCH_HALF_RANGE_BINS = 0.75
#: Points of the coarse and the fine offset grids.
_COARSE_POINTS = 61
_FINE_POINTS = 21
#: A local maximum is a line only if it stands this far above the summed leakage (window
#: kernel) of the stronger lines already accepted; side lobes sit at 0 dB.
_LEAKAGE_MARGIN_DB = 3.0


@dataclass(frozen=True)
class Peaks:
    """Significant peaks of one amplitude spectrum, sorted by frequency.

    Attributes:
        freq_hz: interpolated peak frequencies, shape ``(n_peaks,)``, Hz.
        amplitude: interpolated (scalloping-corrected) amplitudes, ``(n_peaks,)``, signal units.
        bin_index: index of the local-maximum bin, ``(n_peaks,)``.
        bin_amplitude: amplitude read at that bin, ``(n_peaks,)``.
        floor: noise floor at the peak, ``(n_peaks,)``.
        snr_db: ``20 log10(bin_amplitude / floor)``, ``(n_peaks,)``.
        n_local_maxima: local maxima examined (work counter).
    """

    freq_hz: np.ndarray
    amplitude: np.ndarray
    bin_index: np.ndarray
    bin_amplitude: np.ndarray
    floor: np.ndarray
    snr_db: np.ndarray
    n_local_maxima: int

    def __len__(self) -> int:
        return int(self.freq_hz.size)


def _fit_objective(vals: np.ndarray, kern: np.ndarray) -> np.ndarray:
    """``(sum_j v_j K_j)^2 / sum_j K_j^2``; vals ``(p, m)``, kern ``(p or 1, g, m)``."""
    num = np.einsum("pm,pgm->pg", vals, kern) ** 2
    return num / np.maximum(np.einsum("pgm,pgm->pg", kern, kern), 1e-300)


def interpolate_peaks(
    amplitude: np.ndarray, bins: np.ndarray, window: str | Window, n_samples: int, n_fft: int
) -> tuple[np.ndarray, np.ndarray]:
    """Kernel-fit interpolation of peaks (module docstring).

    Args:
        amplitude: amplitude spectrum, shape ``(n_bins,)``.
        bins: indices of local maxima, shape ``(p,)``.
        window: the window used for the spectrum.
        n_samples: record length ``N``; n_fft: DFT length (``N_fft >= N``).

    Returns:
        ``(bin_position, amplitude)``: fractional bin positions (bins of ``N_fft``) and
        corrected amplitudes, shapes ``(p,)``.
    """
    win = get_window(window)
    a = np.asarray(amplitude, dtype=float)
    k = np.asarray(bins, dtype=int)
    if k.size == 0:
        return np.zeros(0), np.zeros(0)
    pad = n_fft / n_samples
    half = int(np.ceil(win.fit_half_width_bins * pad))
    offs = np.arange(-half, half + 1)
    idx = k[:, None] + offs[None, :]
    last = a.size - 1
    # The spectrum of a real signal mirrors about DC and about N_fft/2.
    mirror_top = 2 * last if n_fft % 2 == 0 else 2 * last + 1
    idx = np.abs(idx)
    idx = np.where(idx > last, mirror_top - idx, idx)
    vals = a[np.clip(idx, 0, last)]

    def kern(d: np.ndarray) -> np.ndarray:  # d: (p or 1, g) offsets in padded bins
        return win.kernel((offs[None, None, :] - d[..., None]) / pad, n_samples)

    r = _SEARCH_HALF_RANGE_BINS * pad
    coarse = np.linspace(-r, r, _COARSE_POINTS)
    obj = _fit_objective(vals, kern(coarse[None, :]))
    best = coarse[np.argmax(obj, axis=1)]
    step = coarse[1] - coarse[0]
    fine = best[:, None] + np.linspace(-step, step, _FINE_POINTS)[None, :]
    obj = _fit_objective(vals, kern(fine))
    i = np.clip(np.argmax(obj, axis=1), 1, _FINE_POINTS - 2)
    rows = np.arange(k.size)
    y0, y1, y2 = obj[rows, i - 1], obj[rows, i], obj[rows, i + 1]
    h = fine[0, 1] - fine[0, 0]
    denom = y0 - 2.0 * y1 + y2
    shift = np.where(denom < 0, 0.5 * h * (y0 - y2) / np.where(denom < 0, denom, -1.0), 0.0)
    delta = fine[rows, i] + np.clip(shift, -h, h)
    k0 = win.kernel(-delta / pad, n_samples)
    return k + delta, a[k] / k0


def find_peaks(
    amplitude: np.ndarray,
    freq_hz: np.ndarray,
    *,
    window: str | Window,
    n_samples: int,
    n_fft: int,
    snr_db: float = 15.0,
    dynamic_range_db: float = 80.0,
    min_amplitude: float = 0.0,
    floor_block_bins: int = 64,
    fmin_hz: float = 0.0,
    fmax_hz: float = np.inf,
) -> Peaks:
    """Significant, interpolated peaks of one amplitude spectrum (module docstring).

    Args:
        amplitude: shape ``(n_bins,)``; freq_hz: shape ``(n_bins,)``, Hz, uniform.
        window, n_samples, n_fft: how the spectrum was made (for the kernel fit).
        snr_db: minimum height over the noise floor, dB (15 dB: Rayleigh noise exceeds it
            with probability 3e-10 per bin).
        dynamic_range_db: peaks more than this below the largest are dropped, dB.
        min_amplitude: absolute minimum, signal units.
        floor_block_bins: block length of the noise-floor median, bins of ``N``.
        fmin_hz, fmax_hz: band searched, Hz.
    """
    a = np.asarray(amplitude, dtype=float)
    f = np.asarray(freq_hz, dtype=float)
    if a.ndim != 1 or a.shape != f.shape:
        raise ValueError(f"amplitude and freq_hz must be 1-D of equal length, got {a.shape}")
    pad = n_fft / n_samples
    floor = noise_floor(a, max(1, int(round(floor_block_bins * pad))))
    band = (f >= fmin_hz) & (f <= fmax_hz)
    top = a[band].max() if band.any() else 0.0
    height = np.maximum.reduce(
        [
            floor * 10.0 ** (snr_db / 20.0),
            np.full_like(a, top * 10.0 ** (-dynamic_range_db / 20.0)),
            np.full_like(a, min_amplitude),
        ]
    )
    cand, _ = scipy.signal.find_peaks(a)
    n_local = int(cand.size)
    win = get_window(window)
    dc_lobe = win.fit_half_width_bins * pad
    cand = cand[band[cand] & (a[cand] > height[cand]) & (cand > dc_lobe)]
    pos_all, amp_all = interpolate_peaks(a, cand, win, n_samples, n_fft)
    margin = 10.0 ** (_LEAKAGE_MARGIN_DB / 20.0)
    kept: list[int] = []
    for i in np.argsort(-a[cand], kind="stable"):
        if kept:
            d = (cand[i] - pos_all[kept]) / pad  # unpadded bins from stronger lines
            if np.min(np.abs(d)) < 1.0:
                continue
            leak = amp_all[kept] @ win.kernel(d, n_samples)
            if a[cand[i]] < margin * leak:
                continue
        kept.append(int(i))
    sel = np.sort(np.array(kept, dtype=int))
    cand, pos, amp = cand[sel], pos_all[sel], amp_all[sel]
    df = f[1] - f[0] if f.size > 1 else 0.0
    return Peaks(
        freq_hz=f[0] + pos * df,
        amplitude=amp,
        bin_index=cand,
        bin_amplitude=a[cand],
        floor=floor[cand],
        snr_db=20.0 * np.log10(np.maximum(a[cand], 1e-300) / np.maximum(floor[cand], 1e-300)),
        n_local_maxima=n_local,
    )


def spectrum_peaks(
    spectrum: Spectrum,
    *,
    snr_db: float = 15.0,
    dynamic_range_db: float = 80.0,
    min_amplitude: float = 0.0,
    fmin_hz: float = 0.0,
    fmax_hz: float = np.inf,
) -> Peaks:
    """:func:`find_peaks` on a one-channel :class:`Spectrum`."""
    if spectrum.amplitude.ndim != 1:
        raise ValueError(
            f"spectrum has {spectrum.amplitude.shape[0]} channels; pick one with .channel(name)"
        )
    return find_peaks(
        spectrum.amplitude,
        spectrum.freq_hz,
        window=spectrum.window,
        n_samples=spectrum.n_samples,
        n_fft=spectrum.n_fft,
        snr_db=snr_db,
        dynamic_range_db=dynamic_range_db,
        min_amplitude=min_amplitude,
        fmin_hz=fmin_hz,
        fmax_hz=fmax_hz,
    )
