"""Amplitude spectra, windows, peaks and noise floor against analytic values."""

import numpy as np
import pytest

from solver.signals import WINDOWS, amplitude_spectrum, noise_floor, spectrum_peaks

FS = 2000.0


def tones(t, freqs, amps, phases=None):
    phases = np.zeros(len(freqs)) if phases is None else phases
    return sum(
        a * np.cos(2 * np.pi * f * t + p) for f, a, p in zip(freqs, amps, phases, strict=True)
    )


@pytest.mark.parametrize("name", sorted(WINDOWS))
def test_window_nenbw_matches_heinzel_table(name):
    win = WINDOWS[name]
    w = win.samples(4096)
    assert 4096 * (w @ w) / w.sum() ** 2 == pytest.approx(win.nenbw_bins, rel=2e-4)


@pytest.mark.parametrize("name", sorted(WINDOWS))
def test_window_kernel_is_the_dtft_of_the_samples(name):
    win, n = WINDOWS[name], 257
    w = win.samples(n)
    nu = np.array([0.0, 0.3, 0.5, 1.0, 1.7, 4.5, 11.2])
    direct = np.abs(np.exp(-2j * np.pi * np.outer(nu, np.arange(n)) / n) @ w) / w.sum()
    np.testing.assert_allclose(win.kernel(nu, n), direct, rtol=1e-10, atol=1e-14)


def test_flattop_flatness_and_sidelobes():
    win = WINDOWS["flattop"]
    top = win.kernel(np.linspace(-0.5, 0.5, 1001), 10_000)
    assert np.max(np.abs(20 * np.log10(top))) < 0.0045  # Heinzel: 0.0044 dB
    side = win.kernel(np.linspace(5.0, 200.0, 20_000), 10_000)
    assert 20 * np.log10(side.max()) < -94.9  # Heinzel: -95 dB


@pytest.mark.parametrize("offset_bins", [0.0, 0.13, 0.25, 0.37, 0.5])
def test_flattop_reads_summed_sinusoids_within_half_percent_at_and_between_bins(offset_bins):
    t = np.arange(20_000) / FS  # T = 10 s, bins of 0.1 Hz
    freqs = np.array([16.0, 60.0, 123.0]) + 0.1 * offset_bins
    amps = np.array([1.0, 0.5, 0.02])
    sp = amplitude_spectrum(tones(t, freqs, amps, [0.3, 1.1, -2.0]), FS, window="flattop")
    for f, a in zip(freqs, amps, strict=True):
        k = np.argmin(np.abs(sp.freq_hz - f))
        # the largest bin near the tone reads its amplitude (scalloping < 0.05 %)
        assert sp.amplitude[k - 1 : k + 2].max() == pytest.approx(a, rel=5e-3)
    pk = spectrum_peaks(sp)
    np.testing.assert_allclose(pk.freq_hz, freqs, atol=1e-4)
    np.testing.assert_allclose(pk.amplitude, amps, rtol=1e-4)


@pytest.mark.parametrize("window", ["hann", "flattop"])
@pytest.mark.parametrize("pad", [1, 4])
def test_interpolated_peaks_are_exact_for_isolated_tones(window, pad):
    t = np.arange(20_000) / FS
    freqs, amps = np.array([16.037, 60.0, 123.45]), np.array([1.0, 0.5, 0.01])
    sp = amplitude_spectrum(tones(t, freqs, amps), FS, window=window, pad_factor=pad)
    pk = spectrum_peaks(sp)
    np.testing.assert_allclose(pk.freq_hz, freqs, atol=2e-5)
    # residual: the stronger tones' leakage (side lobes -95 dB flat-top, far Hann lobes)
    np.testing.assert_allclose(pk.amplitude, amps, rtol=1e-4)


def test_rectangular_window_on_bins_is_exact_and_scallops_between():
    t = np.arange(20_000) / FS
    sp = amplitude_spectrum(tones(t, [16.0, 60.0], [1.0, 0.5]), FS, window="rectangular")
    k16, k60 = 160, 600
    assert sp.amplitude[k16] == pytest.approx(1.0, abs=1e-12)
    assert sp.amplitude[k60] == pytest.approx(0.5, abs=1e-12)
    off = amplitude_spectrum(np.cos(2 * np.pi * 16.05 * t), FS, window="rectangular")
    # half a bin off: |sinc(1/2)| = 2/pi (the 36 % scalloping loss)
    assert off.amplitude[160] == pytest.approx(2 / np.pi, rel=2e-3)


def test_zero_padding_interpolates_and_keeps_the_original_bins():
    t = np.arange(4000) / FS
    x = tones(t, [16.3, 61.7], [1.0, 0.2])
    sp1 = amplitude_spectrum(x, FS, window="hann")
    sp4 = amplitude_spectrum(x, FS, window="hann", pad_factor=4)
    assert sp4.n_fft == 4 * sp1.n_fft and sp4.resolution_hz == sp1.resolution_hz
    np.testing.assert_allclose(sp4.amplitude[::4], sp1.amplitude, rtol=1e-10, atol=1e-15)


def test_dc_and_nyquist_scaling():
    n = 1000
    x = 0.7 + 0.3 * np.cos(np.pi * np.arange(n))  # DC and a Nyquist tone
    sp = amplitude_spectrum(x, FS, window="rectangular", detrend="none")
    assert sp.amplitude[0] == pytest.approx(0.7, rel=1e-12)
    assert sp.amplitude[-1] == pytest.approx(0.3, rel=1e-12)
    assert sp.freq_hz[-1] == pytest.approx(FS / 2)


def test_steady_window_selection_and_phase():
    t = np.arange(40_000) / FS + 5.0  # record from 5 s to 25 s
    x = np.cos(2 * np.pi * 16 * t + 0.4)
    sp = amplitude_spectrum(x, FS, window="hann", t0_s=5.0, t_start_s=10.0, t_end_s=20.0)
    assert (sp.n_samples, sp.t_start_s, sp.t_end_s) == (20_000, 10.0, 20.0)
    assert sp.resolution_hz == pytest.approx(0.1)
    k = 160
    # phase relative to the window start t = 10 s: 2 pi 16 * 10 + 0.4 = 0.4 (mod 2 pi)
    assert sp.amplitude[k] == pytest.approx(1.0, rel=1e-10)
    assert sp.phase_rad[k] == pytest.approx(0.4, abs=1e-9)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"t_start_s": -1.0}, "before the record start"),
        ({"t_end_s": 10.5}, "after the record end"),
        ({"t_start_s": 3.0, "t_end_s": 3.0}, "need >= 2"),
        ({"window": "blackman"}, "unknown window"),
        ({"pad_factor": 1.5}, "pad_factor"),
        ({"detrend": "quadratic"}, "unknown detrend"),
    ],
)
def test_bad_arguments_raise_instead_of_clipping(kw, match):
    with pytest.raises(ValueError, match=match):
        amplitude_spectrum(np.zeros(20_000), FS, **kw)


def test_multichannel_spectrum_and_channel_selection():
    t = np.arange(2000) / FS
    x = np.stack([np.cos(2 * np.pi * 20 * t), 2 * np.cos(2 * np.pi * 30 * t)])
    sp = amplitude_spectrum(x, FS, window="hann", channel_names=("a", "b"), units=("m", "N"))
    b = sp.channel("b")
    assert b.amplitude.shape == sp.freq_hz.shape and b.units == ("N",)
    assert b.amplitude[30] == pytest.approx(2.0, rel=1e-12)
    with pytest.raises(ValueError, match="no channel"):
        sp.channel("c")


@pytest.mark.parametrize("window", ["rectangular", "hann", "flattop"])
def test_noise_floor_is_the_rayleigh_median_of_white_noise(window):
    rng = np.random.default_rng(1)
    sigma, n = 0.3, 100_000
    sp = amplitude_spectrum(rng.normal(0, sigma, n), FS, window=window)
    w = WINDOWS[window].samples(n)
    expected = 2 * sigma * np.sqrt(np.log(2) * (w @ w)) / w.sum()
    floor = noise_floor(sp.amplitude)
    assert np.median(floor) == pytest.approx(expected, rel=0.03)


def test_peaks_in_noise_only_the_tone_and_no_false_alarms():
    rng = np.random.default_rng(2)
    n = 200_000
    t = np.arange(n) / FS
    noise = rng.normal(0, 1.0, n)
    assert len(spectrum_peaks(amplitude_spectrum(noise, FS, window="hann"))) == 0
    x = noise + 0.1 * np.cos(2 * np.pi * 37.3 * t)
    pk = spectrum_peaks(amplitude_spectrum(x, FS, window="hann"))
    assert len(pk) == 1
    assert pk.freq_hz[0] == pytest.approx(37.3, abs=0.005)
    assert pk.amplitude[0] == pytest.approx(0.1, rel=0.1)
    assert pk.n_local_maxima > 1000  # every local maximum was examined
