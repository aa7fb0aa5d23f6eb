"""H1 / coherence on a known 2-DOF filter driven by band-limited noise; mode identification."""

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from solver.signals import h1_frf, natural_frequencies

FS = 500.0
# 2-DOF chain: ground -k1- m1 -k2- m2, force on m1, response x1 (receptance, m/N).
M = np.diag([10.0, 5.0])
K = np.array([[3.0e5 + 1.5e5, -1.5e5], [-1.5e5, 1.5e5]])
C = 2e-4 * K + 0.5 * M  # Rayleigh damping


def state_space():
    n = 2
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.concatenate([np.zeros((n, 1)), Minv[:, :1]])
    Cout = np.array([[1.0, 0, 0, 0]])
    return A, B, Cout, np.zeros((1, 1))


def discrete_filter():
    """Zero-order-hold discretization of the receptance as a transfer function (b, a)."""
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete(state_space(), 1 / FS, method="zoh")
    b, a = scipy.signal.ss2tf(Ad, Bd, Cd, Dd)
    return b[0], a


def exact_discrete_frf(f_hz):
    return scipy.signal.freqz(*discrete_filter(), worN=f_hz, fs=FS)[1]


def exact_continuous_frf(f_hz):
    w = 2 * np.pi * np.asarray(f_hz)[:, None, None]
    rhs = np.broadcast_to(np.array([1.0, 0.0])[:, None], (w.shape[0], 2, 1))
    return np.linalg.solve(K - w**2 * M + 1j * w * C, rhs)[:, 0, 0]


def simulate(n, seed=0, output_noise=0.0):
    rng = np.random.default_rng(seed)
    sos = scipy.signal.butter(4, [5.0, 120.0], btype="bandpass", fs=FS, output="sos")
    force = scipy.signal.sosfilt(sos, rng.normal(0.0, 1000.0, n))
    y = scipy.signal.lfilter(*discrete_filter(), force)
    return force, y + output_noise * rng.normal(0.0, 1.0, n)


def modal_frequencies():
    lam = scipy.linalg.eigvals(state_space()[0])
    lam = lam[lam.imag > 0]
    return np.sort(np.abs(lam) / (2 * np.pi)), np.sort(-lam.real / np.abs(lam))


@pytest.fixture(scope="module")
def record():
    return simulate(400_000)


@pytest.fixture(scope="module")
def frf(record):
    x, y = record
    return h1_frf(x, y, FS, nperseg=8192)


def band(f):
    return (f >= 8.0) & (f <= 100.0)


def test_h1_matches_the_exact_filter_response_with_coherence_near_one(frf):
    f = frf.freq_hz
    sel = band(f)
    exact = exact_discrete_frf(f[sel])
    rel = np.abs(frf.h[sel] - exact) / np.abs(exact)
    assert np.median(rel) < 0.005
    assert rel.max() < 0.03
    assert frf.coherence[sel].min() > 0.97
    assert np.median(frf.coherence[sel]) > 0.999
    assert frf.n_averages == (400_000 - 8192) // 4096 + 1
    # unwrapped phase of a 2-DOF receptance: 0 -> -pi -> -2 pi, continuous
    ph = frf.phase_rad[sel]
    assert np.max(np.abs(np.diff(ph))) < 0.5
    assert ph[-1] == pytest.approx(np.unwrap(np.angle(exact))[-1], abs=0.05)


def test_h1_is_unbiased_by_response_noise_and_coherence_drops_as_predicted():
    sigma_n = 2e-4
    x, y = simulate(400_000, seed=3, output_noise=sigma_n)
    est = h1_frf(x, y, FS, nperseg=4096)
    sel = band(est.freq_hz)
    exact = exact_discrete_frf(est.freq_hz[sel])
    rel = np.abs(est.h[sel] - exact) / np.abs(exact)
    assert np.median(rel) < 0.02
    # gamma^2 = S / (S + G_nn), S = |H|^2 G_xx, white noise G_nn = 2 sigma^2 / fs
    s = np.abs(exact) ** 2 * est.gxx[sel]
    expected = s / (s + 2 * sigma_n**2 / FS)
    assert expected.min() < 0.7  # the noise matters somewhere in the band
    assert np.mean(np.abs(est.coherence[sel] - expected)) < 0.015


def test_sdof_identification_by_peak_and_phase_slope():
    fn, zeta = 20.0, 0.02
    f = np.linspace(0.0, 60.0, 60_001)
    r = f / fn
    h = 1.0 / (1.0 - r**2 + 2j * zeta * r)
    peak = natural_frequencies(f, h, method="peak")
    slope = natural_frequencies(f, h, method="phase_slope")
    assert peak.freq_hz == pytest.approx([fn * np.sqrt(1 - 2 * zeta**2)], abs=1e-4)
    assert slope.freq_hz == pytest.approx([fn * np.sqrt(2 * np.sqrt(1 - zeta**2) - 1)], abs=1e-4)
    assert peak.damping_ratio == pytest.approx([zeta], rel=0.01)
    assert slope.damping_ratio == pytest.approx([zeta], rel=0.01)


def test_natural_frequencies_of_the_2dof_from_the_noise_run(frf):
    fn, zeta = modal_frequencies()
    f_fine = np.linspace(1.0, 120.0, 119_001)
    exact = exact_continuous_frf(f_fine)
    ref_peak = natural_frequencies(f_fine, exact, method="peak").freq_hz
    ref_slope = natural_frequencies(f_fine, exact, method="phase_slope").freq_hz
    np.testing.assert_allclose(ref_peak, fn, rtol=0.02)  # lightly damped: peaks ~ modes
    for method, ref in (("peak", ref_peak), ("phase_slope", ref_slope)):
        nf = natural_frequencies(
            frf.freq_hz, frf.h, method=method, coherence=frf.coherence, fmin_hz=5, fmax_hz=120
        )
        np.testing.assert_allclose(nf.freq_hz, ref, atol=frf.resolution_hz)
        np.testing.assert_allclose(nf.damping_ratio, zeta, rtol=0.15)


def test_several_responses_and_argument_errors(record):
    x, y = record
    est = h1_frf(x[:50_000], np.stack([y[:50_000], 2 * y[:50_000]]), FS, nperseg=2048)
    np.testing.assert_allclose(est.h[1], 2 * est.h[0], rtol=1e-12)
    np.testing.assert_allclose(est.coherence[1], est.coherence[0], rtol=1e-10)
    with pytest.raises(ValueError, match="nperseg"):
        h1_frf(x[:1000], y[:1000], FS, nperseg=2048)
    with pytest.raises(ValueError, match="overlap"):
        h1_frf(x, y, FS, nperseg=256, overlap=1.0)
    with pytest.raises(ValueError, match="unknown method"):
        natural_frequencies(est.freq_hz, est.h[0], method="circle")
