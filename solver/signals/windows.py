"""Cosine-sum analysis windows with their amplitude scaling and exact spectral kernel.

A window is data: the coefficients ``a_m`` of the periodic (DFT-even) cosine sum

    w_j = sum_m a_m cos(2 pi m j / N),    j = 0 .. N-1,

(Heinzel, Rüdiger & Schilling 2002, "Spectrum and spectral density estimation by the
Discrete Fourier Transform (DFT), including a comprehensive list of window functions and
some new flat-top windows", AEI Hannover, §6 and appendix D). A sinusoid of amplitude A on
a bin reads ``|X_k| = A S1 / 2`` with ``S1 = sum_j w_j`` (Heinzel eq. 16), so the
single-sided amplitude spectrum is ``2 |X_k| / S1``. The normalized equivalent noise
bandwidth is ``NENBW = N S2 / S1^2`` bins with ``S2 = sum_j w_j^2`` (Heinzel eq. 21).

The DTFT of the window, evaluated off-bin, is what :func:`kernel` returns: it gives the
response of any bin to a tone ``nu`` bins away and is used to interpolate peak frequency and
amplitude exactly for an isolated tone (scalloping correction).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Window:
    """A periodic cosine-sum window.

    Attributes:
        name: registry key.
        coefficients: ``a_0, a_1, ...`` of ``w_j = sum_m a_m cos(2 pi m j / N)``.
        fit_half_width_bins: half-width (in DFT bins of the unpadded record) of the stretch of
            the main lobe fitted when interpolating a peak; inside the main lobe.
        reference: source of the coefficients and of the tabulated properties.
        nenbw_bins: published normalized equivalent noise bandwidth (bins), for checking.
        psll_db: published highest side-lobe level (dB), for checking.
    """

    name: str
    coefficients: tuple[float, ...]
    fit_half_width_bins: int
    reference: str
    nenbw_bins: float
    psll_db: float

    def samples(self, n: int) -> np.ndarray:
        """The window values ``w_j``, shape ``(n,)``."""
        if n < 1:
            raise ValueError(f"window length must be >= 1, got {n}")
        z = 2.0 * np.pi * np.arange(n) / n
        w = np.zeros(n)
        for m, a in enumerate(self.coefficients):
            w += a * np.cos(m * z)
        return w

    def kernel(self, nu: np.ndarray, n: int) -> np.ndarray:
        """Normalized window transfer magnitude ``|W(nu)| / W(0)``, ``nu`` in bins of ``n``.

        Exact DTFT of the length-``n`` window: ``W(nu) = sum_m c_m D_n(nu - m)`` with
        ``c_0 = a_0``, ``c_{+-m} = a_m / 2`` and the Dirichlet kernel
        ``D_n(nu) = exp(-i pi nu (n-1)/n) sin(pi nu) / sin(pi nu / n)`` (Heinzel §6).
        Shape of ``nu`` is kept.
        """
        nu = np.asarray(nu, dtype=float)
        total = np.zeros(nu.shape, dtype=complex)
        for m, a in enumerate(self.coefficients):
            shifts = (0.0,) if m == 0 else (float(m), -float(m))
            c = a if m == 0 else 0.5 * a
            for s in shifts:
                x = nu - s
                # sin(pi x)/sin(pi x/n) = n sinc(x)/sinc(x/n); np.sinc is finite at 0.
                d = n * np.sinc(x) / np.sinc(x / n)
                total += c * np.exp(-1j * np.pi * x * (n - 1) / n) * d
        return np.abs(total) / (self.coefficients[0] * n)


#: Windows by name. HFT95 (Heinzel table, appendix D.2) is the flat-top: amplitude flat to
#: 0.0044 dB within +-0.5 bin, side lobes -95 dB, at the price of a ~4-bin wide main lobe.
WINDOWS: dict[str, Window] = {
    "rectangular": Window(
        "rectangular", (1.0,), 1, "Heinzel et al. 2002, appendix C.1", 1.0, -13.3
    ),
    "hann": Window("hann", (0.5, -0.5), 1, "Heinzel et al. 2002, appendix C.3", 1.5, -31.5),
    "flattop": Window(
        "flattop",
        (1.0, -1.9383379, 1.3045202, -0.4028270, 0.0350665),
        3,
        "Heinzel et al. 2002, appendix D.2 (HFT95)",
        3.8112,
        -95.0,
    ),
}


def get_window(name: str | Window) -> Window:
    """Look a window up by name (``rectangular``, ``hann``, ``flattop``); errors list them."""
    if isinstance(name, Window):
        return name
    try:
        return WINDOWS[name]
    except KeyError:
        raise ValueError(
            f"unknown window {name!r}; choose one of {', '.join(sorted(WINDOWS))}"
        ) from None
