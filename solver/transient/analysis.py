"""Reading a simulation record in the frequency domain (what ``ssv simulate --plot`` shows).

A run's record (:class:`solver.signals.TimeHistory`) carries its excitations in the
metadata (``excitation_hz``: the running speed ``unbalance`` and the axial sine ``axial``;
``excitations``: descriptions, noise included). :func:`analyse_record` picks the steady
window, the labelled spectra of the collar and journal channels
(:func:`solver.signals.label_spectrum` on a flat-top spectrum, so a line reads its amplitude
within 0.05 %), a spectrogram of the axial motion over the whole run and, for a noise run,
the H1 FRF of every response against the noise input (:func:`solver.signals.h1_frf`). The
result is data: :mod:`solver.plots.transient` draws it, the reference-case script tabulates
it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from solver.signals.frf import FRF, h1_frf
from solver.signals.intermod import LabelledSpectrum, label_spectrum
from solver.signals.records import TimeHistory
from solver.signals.spectrogram import Spectrogram, spectrogram
from solver.signals.spectrum import amplitude_spectrum

SETTLE_S = 1.0  # s after the last excitation start before the steady window opens
MIN_WINDOW_S = 0.5  # the steady window is at least this long (else: the second half)
FRF_SEGMENT_S = 1.0  # H1 segment length: 1 Hz resolution, 50 % overlap
SPECTROGRAM_SEGMENT_S = 0.5  # 2 Hz resolution, fine enough to follow a 16 Hz line


@dataclass(frozen=True)
class RecordAnalysis:
    """The frequency-domain reading of one record: ``t_start_s`` the steady window's start,
    ``spectra`` (channel → :class:`LabelledSpectrum`, empty without tonal excitations),
    ``spectrogram`` of ``spectrogram_channel``, ``frf`` (H1 of ``frf_outputs`` against
    ``frf_input``; None without noise)."""

    t_start_s: float
    spectra: dict[str, LabelledSpectrum]
    spectrogram: Spectrogram | None = field(repr=False)
    spectrogram_channel: str | None
    frf: FRF | None = field(repr=False)
    frf_input: str | None = None
    frf_outputs: tuple[str, ...] = ()

    def peak(self, channel: str, label: str) -> tuple[float, float]:
        """(frequency Hz, amplitude) of the peak labelled ``label`` in a channel's spectrum
        (NaN, 0.0) when the spectrum has no such peak."""
        for lb in self.spectra[channel].labels:
            if lb.label == label:
                return lb.freq_hz, lb.amplitude
        return math.nan, 0.0


def excitation_starts(record: TimeHistory) -> list[float]:
    """Start times of the record's excitations (``from S s`` in their descriptions)."""
    out = []
    for text in record.metadata.get("excitations", []):
        words = str(text).split()
        for i, w in enumerate(words[:-1]):
            if w == "from":
                try:
                    out.append(float(words[i + 1]))
                except ValueError:
                    pass
    return out


def steady_start_s(record: TimeHistory) -> float:
    """Start of the steady window: :data:`SETTLE_S` after the last excitation start when that
    leaves :data:`MIN_WINDOW_S`, else the second half of the record."""
    t0, t1 = float(record.time_s[0]), float(record.time_s[-1])
    start = max([t0, *excitation_starts(record)]) + SETTLE_S
    return start if t1 - start >= MIN_WINDOW_S else 0.5 * (t0 + t1)


def noise_input(record: TimeHistory) -> str | None:
    """The noise input channel of a record: ``f_axial`` for axial noise, ``fu_<station>``
    for radial noise (the first), None without noise."""
    for text in record.metadata.get("excitations", []):
        text = str(text)
        if "noise" not in text:
            continue
        if text.startswith("axial"):
            return "f_axial" if "f_axial" in record.channel_names else None
        if text.startswith("radial at "):
            st = text.split()[2]
            name = "fu_" + "".join(c if c.isalnum() else "_" for c in st.lower())
            if name in record.channel_names:
                return name
    return None


def response_channels(record: TimeHistory) -> list[str]:
    """The motion channels: the collar's y, θ, ψ and every station's u, w."""
    return [n for n in record.channel_names
            if n.endswith("_collar") or n.startswith(("u_", "w_"))]  # fmt: skip


def analyse_record(
    record: TimeHistory,
    *,
    t_start_s: float | None = None,
    channels: list[str] | None = None,
    max_order: int = 7,
) -> RecordAnalysis:
    """Labelled spectra, spectrogram and (noise runs) H1 FRFs of a simulation record.

    ``t_start_s`` the steady window's start (default :func:`steady_start_s`); ``channels``
    the spectra's channels (default every motion channel); ``max_order`` of the labels
    (7: the axial harmonics of a stiffening film reach 6–7 ω above the noise floor)."""
    t_start = steady_start_s(record) if t_start_s is None else float(t_start_s)
    fs = record.fs_hz
    chans = response_channels(record) if channels is None else list(channels)
    exc = record.excitation_hz
    spectra: dict[str, LabelledSpectrum] = {}
    if exc:
        for ch in chans:
            sp = amplitude_spectrum(record.channel(ch)[None, :], fs, window="flattop",
                                    t_start_s=t_start, t0_s=record.t0_s, channel_names=(ch,),
                                    units=(record.units[record.index(ch)],))  # fmt: skip
            spectra[ch] = label_spectrum(sp.channel(ch), list(exc.values()), names=list(exc),
                                         max_order=max_order)  # fmt: skip
    sg = None
    sg_ch = "y_collar" if "y_collar" in record.channel_names else (chans[0] if chans else None)
    n_seg = int(round(SPECTROGRAM_SEGMENT_S * fs))
    if sg_ch is not None and record.time_s.size >= 2 * n_seg:
        sg = spectrogram(record.channel(sg_ch), fs, nperseg=n_seg, overlap=0.75,
                         t0_s=record.t0_s)  # fmt: skip
    frf = None
    inp = noise_input(record)
    outs: tuple[str, ...] = ()
    if inp is not None:
        n_seg = int(round(FRF_SEGMENT_S * fs))
        noise_from = max([float(record.time_s[0]), *excitation_starts(record)])
        start = min(noise_from + 0.1, float(record.time_s[-1]) - 2 * FRF_SEGMENT_S)
        if start >= record.time_s[0]:
            outs = tuple(chans)
            y = np.vstack([record.channel(c) for c in outs])
            frf = h1_frf(record.channel(inp), y, fs, nperseg=n_seg, t_start_s=start,
                         t0_s=record.t0_s)  # fmt: skip
    return RecordAnalysis(t_start, spectra, sg, sg_ch, frf, inp, outs)


__all__ = [
    "RecordAnalysis",
    "analyse_record",
    "excitation_starts",
    "noise_input",
    "response_channels",
    "steady_start_s",
]
