"""Spectrogram and waterfall of long records against analytic tones and chirps."""

import numpy as np
import pytest

from solver.signals import spectrogram, waterfall

FS = 2000.0


def test_steady_tone_reads_its_amplitude_in_every_segment():
    n, nperseg = 120_000, 4096
    t = np.arange(n) / FS
    x = 0.8 * np.cos(2 * np.pi * 23.37 * t)
    sg = spectrogram(x, FS, nperseg=nperseg, overlap=0.5, window="flattop")
    assert sg.time_s.size == (n - nperseg) // 2048 + 1
    np.testing.assert_allclose(sg.time_s, (np.arange(sg.time_s.size) * 2048 + nperseg / 2) / FS)
    np.testing.assert_allclose(sg.amplitude.max(axis=1), 0.8, rtol=5e-3)
    assert sg.resolution_hz == pytest.approx(FS / nperseg)


def test_chirp_ridge_follows_the_instantaneous_frequency():
    n = 240_000  # 120 s
    t = np.arange(n) / FS
    f0, rate = 5.0, 0.5  # 5 Hz -> 65 Hz
    x = np.cos(2 * np.pi * (f0 * t + 0.5 * rate * t**2))
    sg = spectrogram(x, FS, nperseg=2048, window="hann")
    ridge = sg.freq_hz[np.argmax(sg.amplitude, axis=1)]
    np.testing.assert_allclose(ridge, f0 + rate * sg.time_s, atol=sg.resolution_hz)


def test_waterfall_against_a_swept_parameter():
    n = 240_000
    t = np.arange(n) / FS
    load_n = -200e3 + 250e3 * t / t[-1]  # ramp -200 kN -> +50 kN
    freq = 45.0 - 30.0 * (load_n + 200e3) / 250e3  # a mode drifting 45 -> 15 Hz with load
    phase = 2 * np.pi * np.cumsum(freq) / FS
    x = np.stack([np.cos(phase), 3.0 * np.cos(phase)])
    sg = spectrogram(x, FS, nperseg=4096, window="flattop", parameter=load_n,
                     parameter_name="static_load_n")  # fmt: skip
    np.testing.assert_allclose(
        sg.parameter, -200e3 + 250e3 * (sg.time_s - 0.5 / FS) / t[-1], rtol=0, atol=1.0
    )
    wf = waterfall(sg, 10, axis="parameter")
    assert wf.amplitude.shape == (2, 10, sg.freq_hz.size)
    assert wf.n_segments.sum() == sg.time_s.size and wf.axis_name == "static_load_n"
    ridge = wf.freq_hz[np.argmax(wf.amplitude[0], axis=1)]
    np.testing.assert_allclose(ridge, 45.0 - 30.0 * (wf.axis_values + 200e3) / 250e3, atol=1.0)
    np.testing.assert_allclose(wf.amplitude[1], 3.0 * wf.amplitude[0], rtol=1e-10)
    by_time = waterfall(sg, 5)
    assert by_time.axis_name == "time_s" and by_time.amplitude.shape == (2, 5, sg.freq_hz.size)


def test_waterfall_rms_average_of_a_steady_tone_is_its_amplitude():
    t = np.arange(60_000) / FS
    sg = spectrogram(0.5 * np.cos(2 * np.pi * 40.0 * t), FS, nperseg=2000, window="rectangular")
    wf = waterfall(sg, 3)
    np.testing.assert_allclose(wf.amplitude[:, 40], 0.5, rtol=1e-10)  # 40 Hz on bin 40


def test_errors():
    x = np.zeros(10_000)
    with pytest.raises(ValueError, match="nperseg"):
        spectrogram(x, FS, nperseg=20_000)
    with pytest.raises(ValueError, match="parameter must have shape"):
        spectrogram(x, FS, nperseg=1000, parameter=np.zeros(5))
    with pytest.raises(ValueError, match="no swept parameter"):
        waterfall(spectrogram(x, FS, nperseg=1000), 4, axis="parameter")


@pytest.mark.parametrize("nperseg", [512, 511])  # even: a Nyquist bin; odd: none
def test_spectrogram_segments_are_the_welch_segments_of_h1(nperseg):
    """Both cut the record the same way (solver.signals.frf.welch_segments), so the H1
    input PSD is the segment average of the spectrogram's power: with S1 = sum w,
    S2 = sum w^2, G_xx = mean(A^2) S1^2 / (2 fs S2), and twice that at DC and Nyquist,
    which the one-sided amplitude and PSD each leave unfolded."""
    from solver.signals import h1_frf
    from solver.signals.windows import get_window

    rng = np.random.default_rng(7)
    x = rng.standard_normal(20_000)
    kw = dict(nperseg=nperseg, overlap=0.3, window="hann", t_start_s=0.75, t_end_s=9.1)
    sg = spectrogram(x, FS, **kw)
    g = h1_frf(x, x, FS, **kw)
    assert sg.time_s.size == g.n_averages
    w = get_window("hann").samples(nperseg)
    fold = np.full(sg.freq_hz.size, 0.5)
    fold[0] = 1.0
    if nperseg % 2 == 0:
        fold[-1] = 1.0
    expected = np.mean(sg.amplitude**2, axis=0) * fold * w.sum() ** 2 / (FS * (w @ w))
    np.testing.assert_allclose(g.gxx, expected, rtol=1e-10)
    for bad in (dict(overlap=1.0), dict(nperseg=10**6), dict(t_start_s=-1.0)):
        with pytest.raises(ValueError) as a:
            spectrogram(x, FS, **{**kw, **bad})
        with pytest.raises(ValueError) as b:
            h1_frf(x, x, FS, **{**kw, **bad})
        assert str(a.value) == str(b.value)
