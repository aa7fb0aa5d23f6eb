"""Intermodulation labelling: two-tone cubic nonlinearity, ambiguity, sub-harmonics."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from solver.signals import (
    PeakKind,
    amplitude_spectrum,
    combinations,
    label_frequencies,
    label_spectrum,
)

FS = 2000.0
A1, A2, a1, a3 = 1.0, 0.5, 1.0, 0.1


def cubic_lines(w1, w2):
    """y = a1 x + a3 x^3, x = A1 cos w1 t + A2 cos w2 t: (freq, amplitude, label, order, kind)
    from the trigonometric expansion of x^3."""
    im = PeakKind.INTERMODULATION
    return sorted(
        [
            (w1, a1 * A1 + a3 * (0.75 * A1**3 + 1.5 * A1 * A2**2), "w", 1, PeakKind.FUNDAMENTAL),
            (w2, a1 * A2 + a3 * (0.75 * A2**3 + 1.5 * A1**2 * A2), "W", 1, PeakKind.FUNDAMENTAL),
            (3 * w1, a3 * A1**3 / 4, "3w", 3, PeakKind.HARMONIC),
            (3 * w2, a3 * A2**3 / 4, "3W", 3, PeakKind.HARMONIC),
            (2 * w1 + w2, 0.75 * a3 * A1**2 * A2, "2w + W", 3, im),
            (w2 - 2 * w1, 0.75 * a3 * A1**2 * A2, "W - 2w", 3, im),
            (2 * w2 + w1, 0.75 * a3 * A1 * A2**2, "w + 2W", 3, im),
            (2 * w2 - w1, 0.75 * a3 * A1 * A2**2, "2W - w", 3, im),
        ]
    )


def cubic_signal(w1, w2, n):
    t = np.arange(n) / FS
    x = A1 * np.cos(2 * np.pi * w1 * t) + A2 * np.cos(2 * np.pi * w2 * t + 0.7)
    return a1 * x + a3 * x**3


def check_labels(ls, lines, amp_rtol, f_atol):
    assert len(ls.labels) == len(lines)
    for lb, (f, a, text, order, kind) in zip(ls.labels, lines, strict=True):
        assert lb.freq_hz == pytest.approx(f, abs=f_atol)
        assert lb.amplitude == pytest.approx(a, rel=amp_rtol)
        assert (lb.label, lb.order, lb.kind, lb.ambiguous) == (text, order, kind, False)


def test_cubic_two_tone_on_bins_gives_exactly_the_predicted_lines():
    y = cubic_signal(16.0, 60.0, 20_000)
    ls = label_spectrum(
        amplitude_spectrum(y, FS, window="rectangular"), [16.0, 60.0], names=["w", "W"]
    )
    check_labels(ls, cubic_lines(16.0, 60.0), amp_rtol=1e-10, f_atol=1e-9)


@pytest.mark.parametrize("pad", [1, 2])
def test_cubic_two_tone_between_bins_flattop(pad):
    w1, w2 = 16.0137, 60.0711  # off-bin for T = 10 s
    y = cubic_signal(w1, w2, 20_000)
    sp = amplitude_spectrum(y, FS, window="flattop", pad_factor=pad)
    ls = label_spectrum(sp, [w1, w2], names=["w", "W"])
    check_labels(ls, cubic_lines(w1, w2), amp_rtol=1e-3, f_atol=1e-3)
    # the raw (uninterpolated) flat-top bins are within 0.5 % too
    lines = cubic_lines(w1, w2)
    np.testing.assert_allclose(ls.peaks.bin_amplitude, [a for _, a, *_ in lines], rtol=5e-3)


def test_equal_order_combinations_in_one_bin_are_ambiguous_until_resolved():
    # quadratic response: lines at 2w, 2W, W - w, W + w; with W = 60, w = 20.02 the lines
    # 2w = 40.04 and W - w = 39.98 (both order 2) are 0.06 Hz apart.
    w, W = 20.02, 60.0

    def spectrum(seconds):
        t = np.arange(int(seconds * FS)) / FS
        x = np.cos(2 * np.pi * w * t) + np.cos(2 * np.pi * W * t)
        return amplitude_spectrum(x + 0.2 * x**2, FS, window="hann")

    short = label_spectrum(spectrum(10.0), [w, W], names=["w", "W"])  # resolution 0.1 Hz
    near40 = [lb for lb in short.labels if abs(lb.freq_hz - 40.0) < 0.2]
    assert len(near40) == 1
    lb = near40[0]
    assert lb.ambiguous and lb.kind == PeakKind.AMBIGUOUS and lb.order == 2
    assert {c.label(["w", "W"]) for c in lb.alternatives} == {"2w", "W - w"}
    assert "2w" in lb.label and "W - w" in lb.label

    long = label_spectrum(spectrum(100.0), [w, W], names=["w", "W"])  # resolution 0.01 Hz
    near40 = [lb for lb in long.labels if abs(lb.freq_hz - 40.0) < 0.2]
    assert [(lb.label, lb.ambiguous) for lb in near40] == [("W - w", False), ("2w", False)]
    assert near40[0].freq_hz == pytest.approx(W - w, abs=1e-3)
    assert near40[1].freq_hz == pytest.approx(2 * w, abs=1e-3)


def test_lowest_order_wins_over_an_exact_higher_order_coincidence():
    # w = 20, W = 60: 60 Hz is W (order 1) and also 3w (order 3): not ambiguous.
    # 40 Hz is 2w and W - w, both order 2: ambiguous.
    labels = label_frequencies([60.0, 40.0], [20.0, 60.0], tol_hz=0.1, names=["w", "W"])
    assert (labels[0].label, labels[0].kind, labels[0].ambiguous) == ("W", "fundamental", False)
    assert labels[1].ambiguous and set(labels[1].label.split(" | ")) == {"2w", "W - w"}


def test_subharmonics_and_unexplained_peaks():
    w, W = 16.0, 60.0
    f = [w / 2, 3 * w / 2, W - w / 2, 7.3, 0.0]
    labels = label_frequencies(f, [w, W], tol_hz=0.05, names=["w", "W"])
    got = [(lb.label, lb.kind, lb.order) for lb in labels]
    assert got == [
        ("w/2", PeakKind.SUBHARMONIC, 1),
        ("3w/2", PeakKind.ULTRA_SUBHARMONIC, 3),
        ("(2W - w)/2", PeakKind.SUBHARMONIC_INTERMODULATION, 3),
        ("?", PeakKind.UNEXPLAINED, None),
        ("0", PeakKind.DC, 0),
    ]
    assert math.isnan(labels[3].error_hz)
    # without sub-harmonic candidates w/2 is unexplained
    only_int = label_frequencies([w / 2], [w, W], tol_hz=0.05, max_denominator=1)
    assert only_int[0].kind == PeakKind.UNEXPLAINED


def test_subharmonic_line_in_a_spectrum():
    t = np.arange(20_000) / FS
    x = np.cos(2 * np.pi * 16 * t) + 0.05 * np.cos(2 * np.pi * 8 * t)
    ls = label_spectrum(amplitude_spectrum(x, FS), [16.0, 60.0], names=["w", "W"])
    assert [(lb.label, lb.kind) for lb in ls.labels] == [
        ("w/2", PeakKind.SUBHARMONIC),
        ("w", PeakKind.FUNDAMENTAL),
    ]


def test_candidate_count_matches_the_lattice_count():
    # incommensurate pair, q = 1: 1 (DC) + L^2 + L lines; q = 2 adds the half of the
    # 2L^2 + 2L nonzero vectors that are not both even: L = 5 -> 31 + 24.
    assert len(combinations([16.0, 60.3], max_order=5, max_denominator=1)) == 31
    assert len(combinations([16.0, 60.3], max_order=5, max_denominator=2)) == 55


@settings(max_examples=60, deadline=None)
@given(
    st.floats(5.0, 40.0),
    st.floats(41.0, 97.0),
    st.integers(-3, 3),
    st.integers(-3, 3),
)
def test_label_is_a_lowest_order_explanation(f1, f2, k1, k2):
    f = k1 * f1 + k2 * f2
    if abs(k1) + abs(k2) == 0 or f <= 0:
        return
    (lb,) = label_frequencies([f], [f1, f2], tol_hz=1e-3, max_order=6, max_denominator=1)
    assert lb.combination is not None
    assert abs(lb.combination.freq_hz - f) <= 1e-3
    assert lb.order <= abs(k1) + abs(k2)
    assert all(c.order == lb.order for c in lb.alternatives)


def test_bad_excitations_raise():
    with pytest.raises(ValueError, match="positive"):
        combinations([16.0, -60.0])
    with pytest.raises(ValueError, match="1 to 5"):
        combinations([])
    with pytest.raises(ValueError, match="names"):
        label_frequencies([16.0], [16.0, 60.0], tol_hz=0.1, names=["w"])
