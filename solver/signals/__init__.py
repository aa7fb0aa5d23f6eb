"""Signal analysis of sampled records: spectra, FRF, spectrograms, intermodulation labels.

Pure functions on arrays returning frozen result objects (SPEC.md §9); plots live in
:mod:`solver.plots.signals`, the ``ssv spectrum`` command in :mod:`solver.cli.signals`.
"""

from solver.signals.frf import FRF, NaturalFrequencies, h1_frf, natural_frequencies
from solver.signals.intermod import (
    Combination,
    LabelledSpectrum,
    PeakKind,
    PeakLabel,
    combinations,
    label_frequencies,
    label_spectrum,
    parse_excitations,
)
from solver.signals.peaks import Peaks, find_peaks, interpolate_peaks, spectrum_peaks
from solver.signals.records import (
    SI_UNITS,
    TimeHistory,
    read_time_history,
    write_time_history,
)
from solver.signals.spectrogram import Spectrogram, Waterfall, spectrogram, waterfall
from solver.signals.spectrum import Spectrum, amplitude_spectrum, noise_floor
from solver.signals.windows import WINDOWS, Window, get_window

__all__ = [
    "parse_excitations",
    "FRF",
    "SI_UNITS",
    "WINDOWS",
    "Combination",
    "LabelledSpectrum",
    "NaturalFrequencies",
    "PeakKind",
    "PeakLabel",
    "Peaks",
    "Spectrogram",
    "Spectrum",
    "TimeHistory",
    "Waterfall",
    "Window",
    "amplitude_spectrum",
    "combinations",
    "find_peaks",
    "get_window",
    "h1_frf",
    "interpolate_peaks",
    "label_frequencies",
    "label_spectrum",
    "natural_frequencies",
    "noise_floor",
    "read_time_history",
    "spectrogram",
    "spectrum_peaks",
    "waterfall",
    "write_time_history",
]
