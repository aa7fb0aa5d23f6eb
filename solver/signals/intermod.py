"""Intermodulation labelling: name each spectral line as a combination of excitations.

A system driven at the excitation frequencies ``f_1 .. f_n`` (e.g. ``omega = 16 Hz`` axial,
``Omega = 60 Hz`` unbalance) responds, through its nonlinearities, at the combination
frequencies (Worden & Tomlinson 2001, "Nonlinearity in Structural Dynamics", §8;
Nayfeh & Mook 1979, "Nonlinear Oscillations", §4.3-4.4 for sub- and ultra-harmonics)

    f = (1/q) sum_i k_i f_i,    k_i integers,   q >= 1,   order = sum_i |k_i|.

Each candidate is irreducible (``gcd(k_1, .., k_n, q) = 1``) and the single-sided spectrum
makes ``k`` and ``-k`` the same line, so only ``f >= 0`` is kept. A peak at ``f_p`` is
explained by the candidates with ``|f - f_p| <= tol`` (default: the record's resolution
``1/T``). Among them the lowest rank ``(q, order)`` wins: whole-number combinations before
sub-harmonic ones, then the lowest order. Two or more winners of equal rank make the peak
**ambiguous**: it is reported so, with every tied combination, never silently resolved.

Kinds: ``dc``; ``fundamental`` (``f_i``); ``harmonic`` (``k f_i``, ``k >= 2``);
``subharmonic`` (``f_i / q``); ``ultra-subharmonic`` (``k f_i / q``, ``k >= 2``);
``intermodulation`` (two or more excitations, ``q = 1``); ``subharmonic intermodulation``
(two or more, ``q > 1``); ``ambiguous``; ``unexplained`` (no candidate within ``tol``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from solver.signals.peaks import Peaks, spectrum_peaks
from solver.signals.spectrum import Spectrum

#: More excitations than this make the candidate enumeration ``(2 L + 1)^n`` too large.
MAX_EXCITATIONS = 5


class PeakKind(StrEnum):
    DC = "dc"
    FUNDAMENTAL = "fundamental"
    HARMONIC = "harmonic"
    SUBHARMONIC = "subharmonic"
    ULTRA_SUBHARMONIC = "ultra-subharmonic"
    INTERMODULATION = "intermodulation"
    SUBHARMONIC_INTERMODULATION = "subharmonic intermodulation"
    AMBIGUOUS = "ambiguous"
    UNEXPLAINED = "unexplained"


@dataclass(frozen=True)
class Combination:
    """The line ``(1/q) sum_i k_i f_i``.

    Attributes: ``coefficients`` (the integers ``k_i``), ``denominator`` (``q``),
    ``freq_hz`` (its frequency, Hz).
    """

    coefficients: tuple[int, ...]
    denominator: int
    freq_hz: float

    @property
    def order(self) -> int:
        """``sum_i |k_i|``."""
        return sum(abs(k) for k in self.coefficients)

    @property
    def rank(self) -> tuple[int, int]:
        """Sort key of the lowest-order rule: ``(q, order)``."""
        return (self.denominator, self.order)

    @property
    def kind(self) -> PeakKind:
        nonzero = [k for k in self.coefficients if k != 0]
        if not nonzero:
            return PeakKind.DC
        if len(nonzero) > 1:
            return (
                PeakKind.INTERMODULATION
                if self.denominator == 1
                else PeakKind.SUBHARMONIC_INTERMODULATION
            )
        k = abs(nonzero[0])
        if self.denominator == 1:
            return PeakKind.FUNDAMENTAL if k == 1 else PeakKind.HARMONIC
        return PeakKind.SUBHARMONIC if k == 1 else PeakKind.ULTRA_SUBHARMONIC

    def label(self, names: Sequence[str]) -> str:
        """Readable form, e.g. ``2f1 - f2``, ``f1/2``, ``(f2 - f1)/2``; ``0`` for DC."""
        terms = [(k, n) for k, n in zip(self.coefficients, names, strict=True) if k != 0]
        if not terms:
            return "0"
        terms.sort(key=lambda t: t[0] < 0)  # positive terms first, in excitation order
        parts = []
        for i, (k, n) in enumerate(terms):
            mag = "" if abs(k) == 1 else str(abs(k))
            if i == 0:
                parts.append(("-" if k < 0 else "") + mag + n)
            else:
                parts.append(("- " if k < 0 else "+ ") + mag + n)
        text = " ".join(parts)
        if self.denominator == 1:
            return text
        return f"{text}/{self.denominator}" if len(terms) == 1 else f"({text})/{self.denominator}"


@dataclass(frozen=True)
class PeakLabel:
    """One peak and what explains it.

    Attributes:
        freq_hz, amplitude: the peak (Hz, signal units).
        combination: the lowest-rank combination within ``tol`` (the closest one if tied),
            or ``None`` if unexplained.
        alternatives: every combination tied at that rank (``len > 1`` iff ambiguous).
        label: ``combination.label`` or, if ambiguous, the tied labels joined by ``" | "``;
            ``"?"`` if unexplained.
        kind: :class:`PeakKind`.
        error_hz: ``f_peak - combination.freq_hz`` (NaN if unexplained), Hz.
    """

    freq_hz: float
    amplitude: float
    combination: Combination | None
    alternatives: tuple[Combination, ...]
    label: str
    kind: PeakKind
    error_hz: float

    @property
    def ambiguous(self) -> bool:
        return len(self.alternatives) > 1

    @property
    def order(self) -> int | None:
        return None if self.combination is None else self.combination.order


def combinations(
    excitation_hz: Sequence[float], max_order: int = 5, max_denominator: int = 2
) -> list[Combination]:
    """All irreducible candidates ``(1/q) sum k_i f_i >= 0`` with ``order <= max_order``,
    ``q <= max_denominator``, sorted by rank ``(q, order)`` then frequency."""
    f = np.asarray(excitation_hz, dtype=float)
    n = f.size
    if n < 1 or n > MAX_EXCITATIONS:
        raise ValueError(f"need 1 to {MAX_EXCITATIONS} excitation frequencies, got {n}")
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ValueError(f"excitation frequencies must be positive, got {list(f)}")
    if max_order < 1 or max_denominator < 1:
        raise ValueError("max_order and max_denominator must be >= 1")
    scale = float(f.max())
    out = [Combination((0,) * n, 1, 0.0)]
    for q in range(1, max_denominator + 1):
        for k in itertools.product(range(-max_order, max_order + 1), repeat=n):
            order = sum(abs(c) for c in k)
            if order == 0 or order > max_order or math.gcd(q, *k) != 1:
                continue
            fk = float(np.dot(k, f)) / q
            if fk < -1e-12 * scale:
                continue
            if abs(fk) <= 1e-12 * scale and next(c for c in k if c != 0) < 0:
                continue  # the same zero line as -k
            out.append(Combination(tuple(int(c) for c in k), q, max(fk, 0.0)))
    out.sort(key=lambda c: (c.rank, c.freq_hz))
    return out


def label_frequencies(
    freq_hz: Sequence[float],
    excitation_hz: Sequence[float],
    *,
    tol_hz: float,
    names: Sequence[str] | None = None,
    amplitude: Sequence[float] | None = None,
    max_order: int = 5,
    max_denominator: int = 2,
) -> tuple[PeakLabel, ...]:
    """Label each frequency with its lowest-rank combination within ``tol_hz`` (module doc).

    Args:
        freq_hz: peak frequencies, shape ``(p,)``, Hz.
        excitation_hz: the excitation frequencies ``f_i``, Hz.
        tol_hz: match tolerance, Hz (the frequency resolution of the spectrum).
        names: excitation names for the labels (default ``f1, f2, ...``).
        amplitude: peak amplitudes carried into the labels, shape ``(p,)`` (default NaN).
    """
    fp = np.atleast_1d(np.asarray(freq_hz, dtype=float))
    if not tol_hz > 0:
        raise ValueError(f"tol_hz must be positive, got {tol_hz}")
    names = (
        tuple(names) if names is not None else tuple(f"f{i + 1}" for i in range(len(excitation_hz)))
    )
    if len(names) != len(excitation_hz):
        raise ValueError(f"{len(names)} names for {len(excitation_hz)} excitation frequencies")
    amp = np.full(fp.shape, np.nan) if amplitude is None else np.asarray(amplitude, float)
    cands = combinations(excitation_hz, max_order, max_denominator)
    cf = np.array([c.freq_hz for c in cands])
    ranks = np.array([c.denominator * (max_order + 1) + c.order for c in cands])
    labels = []
    for f, a in zip(fp, amp, strict=True):
        hit = np.flatnonzero(np.abs(cf - f) <= tol_hz)
        if hit.size == 0:
            labels.append(
                PeakLabel(float(f), float(a), None, (), "?", PeakKind.UNEXPLAINED, math.nan)
            )
            continue
        tied = hit[ranks[hit] == ranks[hit].min()]
        tied = tied[np.argsort(np.abs(cf[tied] - f), kind="stable")]
        best = cands[tied[0]]
        alts = tuple(cands[i] for i in tied)
        if len(alts) > 1:
            text, kind = " | ".join(c.label(names) for c in alts), PeakKind.AMBIGUOUS
        else:
            text, kind = best.label(names), best.kind
        labels.append(
            PeakLabel(float(f), float(a), best, alts, text, kind, float(f - best.freq_hz))
        )
    return tuple(labels)


@dataclass(frozen=True)
class LabelledSpectrum:
    """A one-channel spectrum with its significant peaks labelled.

    Attributes:
        spectrum: the :class:`Spectrum` (amplitude shape ``(n_bins,)``).
        peaks: the significant :class:`Peaks`.
        labels: one :class:`PeakLabel` per peak, in frequency order.
        excitation_hz, excitation_names: the excitations, Hz.
        tol_hz: match tolerance used, Hz.
        max_order, max_denominator: candidate limits.
        n_candidates: combinations examined (work counter).
    """

    spectrum: Spectrum
    peaks: Peaks
    labels: tuple[PeakLabel, ...]
    excitation_hz: tuple[float, ...]
    excitation_names: tuple[str, ...]
    tol_hz: float
    max_order: int
    max_denominator: int
    n_candidates: int

    def rows(self) -> list[dict]:
        """One dict per peak (SI / Hz), for tables and JSON."""
        return [
            {
                "freq_hz": lb.freq_hz,
                "amplitude": lb.amplitude,
                "label": lb.label,
                "order": lb.order,
                "kind": str(lb.kind),
                "ambiguous": lb.ambiguous,
                "error_hz": lb.error_hz,
                "snr_db": float(s),
                "alternatives": [
                    {
                        "label": c.label(self.excitation_names),
                        "coefficients": list(c.coefficients),
                        "denominator": c.denominator,
                        "freq_hz": c.freq_hz,
                    }
                    for c in lb.alternatives
                ],
            }
            for lb, s in zip(self.labels, self.peaks.snr_db, strict=True)
        ]


def label_spectrum(
    spectrum: Spectrum,
    excitation_hz: Sequence[float],
    *,
    names: Sequence[str] | None = None,
    tol_hz: float | None = None,
    max_order: int = 5,
    max_denominator: int = 2,
    snr_db: float = 15.0,
    dynamic_range_db: float = 80.0,
    min_amplitude: float = 0.0,
    fmin_hz: float = 0.0,
    fmax_hz: float = np.inf,
) -> LabelledSpectrum:
    """Find the significant peaks of a one-channel spectrum and label them.

    ``tol_hz`` defaults to the resolution ``1/T`` of the analysed window; the peak options are
    those of :func:`solver.signals.peaks.find_peaks`.
    """
    peaks = spectrum_peaks(
        spectrum,
        snr_db=snr_db,
        dynamic_range_db=dynamic_range_db,
        min_amplitude=min_amplitude,
        fmin_hz=fmin_hz,
        fmax_hz=fmax_hz,
    )
    tol = spectrum.resolution_hz if tol_hz is None else float(tol_hz)
    names_t = (
        tuple(names) if names is not None else tuple(f"f{i + 1}" for i in range(len(excitation_hz)))
    )
    labels = label_frequencies(
        peaks.freq_hz,
        excitation_hz,
        tol_hz=tol,
        names=names_t,
        amplitude=peaks.amplitude,
        max_order=max_order,
        max_denominator=max_denominator,
    )
    return LabelledSpectrum(
        spectrum=spectrum,
        peaks=peaks,
        labels=labels,
        excitation_hz=tuple(float(f) for f in excitation_hz),
        excitation_names=names_t,
        tol_hz=tol,
        max_order=max_order,
        max_denominator=max_denominator,
        n_candidates=len(combinations(excitation_hz, max_order, max_denominator)),
    )


def parse_excitations(text: str) -> dict[str, float]:
    """Excitation frequencies written ``16,60`` (unnamed: ``f1, f2 …``) or
    ``axial=16,unbalance=60`` (Hz) → ``{name: Hz}``; ``ValueError`` naming the bad item
    (not a number, not positive and finite, a name given twice). The syntax of
    ``ssv spectrum --excitation-hz`` and of the explorer's "Your data" panel."""
    out: dict[str, float] = {}
    for i, item in enumerate(p.strip() for p in text.split(",")):
        name, _, value = item.rpartition("=")
        name = name.strip() or f"f{i + 1}"
        try:
            f = float(value)
        except ValueError:
            raise ValueError(f"not a frequency in Hz: {item!r}") from None
        if not (math.isfinite(f) and f > 0):
            raise ValueError(f"frequency must be positive: {item!r}")
        if name in out:
            raise ValueError(f"excitation {name!r} given twice")
        out[name] = f
    return out
