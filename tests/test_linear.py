"""Harmonic responses, mode-shape normalisation, MAC tracking."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import beam_toml

from solver.fe.assembly import linear_system, parse_dof
from solver.linear.harmonic import frf, unbalance_force, unbalance_response
from solver.linear.mac import mac, track
from solver.linear.modal import modal_analysis, normalize_per_direction
from solver.model.rotor import Unbalance, load_rotor
from solver.paths import ASSETS

DISK = """
[[disks]]
node = 5
mass_kg = 20.0
Id_kg_m2 = 0.6
Ip_kg_m2 = 1.2

[[unbalances]]
node = 5
me_kg_m = 1e-3
phase_deg = 0.0
"""


@pytest.fixture
def jeffcott(make_model):
    return make_model(beam_toml(10, 1.0, 0.05, disks=DISK, k_bearing=5e7, speed_rpm=3000.0))


def test_unbalance_orbit_is_circular_forward_on_isotropic_rotor(jeffcott):
    speeds = np.array([100.0, 200.0, 300.0])
    res = unbalance_response(jeffcott, speeds)
    for k in range(speeds.size):
        o = res.orbit(k, 5)
        assert o.forward
        assert o.minor_m == pytest.approx(o.major_m, rel=1e-9)


def test_unbalance_response_linear_and_phase_equivariant(jeffcott):
    speeds = np.linspace(50, 400, 7)
    base = unbalance_response(jeffcott, speeds)
    u2 = (Unbalance(5, 2e-3, 0.7),)
    res = unbalance_response(jeffcott, speeds, unbalances=u2)
    np.testing.assert_allclose(
        res.X, 2 * np.exp(0.7j) * base.X, rtol=1e-9, atol=1e-9 * np.abs(res.X).max()
    )


def test_unbalance_matches_direct_solution(jeffcott):
    w = 250.0
    res = unbalance_response(jeffcott, np.array([w]))
    s = linear_system(jeffcott, w)
    Z = s.K - w * w * s.M + 1j * w * s.C
    F = unbalance_force(s.n_dof, jeffcott.unbalances, w)
    np.testing.assert_allclose(Z @ res.X[0], F, atol=1e-9 * np.abs(F).max())


def test_frf_reciprocity_without_gyroscopics_and_peaks_at_modes(jeffcott):
    s = linear_system(jeffcott, 0.0)
    f = np.linspace(5, 200, 3000)
    i, j = parse_dof(jeffcott, "w@5"), parse_dof(jeffcott, "w@3")
    a = frf(s, i, j, f).H[:, 0]
    b = frf(s, j, i, f).H[:, 0]
    np.testing.assert_allclose(a, b, rtol=1e-8)
    # lightly damped: driving-point FRF peaks at the first damped frequency
    modes = modal_analysis(s, n_modes=2)
    h = np.abs(frf(s, i, i, f).H[:, 0])
    f_peak = f[np.argmax(h[f < 1.5 * modes.frequency_hz[0]])]
    assert f_peak == pytest.approx(modes.frequency_hz[0], abs=2 * (f[1] - f[0]))


def test_frf_static_limit_equals_compliance(jeffcott):
    s = linear_system(jeffcott, 0.0)
    i = parse_dof(jeffcott, "w@5")
    h0 = frf(s, i, i, np.array([1e-6])).H[0, 0]
    Kl = s.K[:-1, :-1]
    assert h0.real == pytest.approx(np.linalg.inv(Kl)[i, i], rel=1e-6)


def test_parse_dof_names(jeffcott):
    n = jeffcott.n_nodes
    assert parse_dof(jeffcott, "axial") == 4 * n
    assert parse_dof(jeffcott, "psi@B") == 4 * (n - 1) + 3
    with pytest.raises(ValueError, match="unknown node or station"):
        parse_dof(jeffcott, "w@nowhere")
    with pytest.raises(ValueError, match="COMPONENT@NODE"):
        parse_dof(jeffcott, "w5")


def test_normalisations():
    m = load_rotor(ASSETS / "examples" / "two_disk")
    modes = modal_analysis(linear_system(m), n_modes=4)
    for k in range(len(modes)):
        s = modes.shapes[k]
        t = np.concatenate([s[0:-1:4], s[1:-1:4], [s[-1]]])
        assert np.max(np.abs(t)) == pytest.approx(1.0)
        assert t[np.argmax(np.abs(t))] == pytest.approx(1.0)  # real positive reference
        d = normalize_per_direction(s, m.n_nodes)
        assert max(np.abs(d["w"]).max(), abs(d["axial_v"])) == pytest.approx(1.0)
        assert max(np.abs(d["u"]).max(), abs(d["axial_h"])) == pytest.approx(1.0)


def test_mac_properties_and_tracking():
    rng = np.random.default_rng(0)
    A = rng.standard_normal((5, 30)) + 1j * rng.standard_normal((5, 30))
    M = mac(A, (2 - 3j) * A)
    np.testing.assert_allclose(np.diag(M), 1.0)
    assert np.all((M >= 0) & (M <= 1 + 1e-12))
    e = np.eye(4)
    np.testing.assert_allclose(mac(e, e), e, atol=1e-15)
    # a permuted, slowly rotated sequence is tracked back to its identity
    seq = [A]
    perm = [2, 0, 4, 1, 3]
    B = A[perm] + 0.05 * rng.standard_normal((5, 30))
    seq.append(B)
    idx, vals = track(seq, 5)
    np.testing.assert_array_equal(idx[1], np.argsort(perm))
    assert vals[1].min() > 0.95


def test_a_degenerate_pair_changing_basis_keeps_its_tracks():
    """Planar (u, w) at 0 rpm → circular whirl (u ∓ i w)/√2 when spinning: every pairwise
    MAC is 1/2 — a hair below the threshold here — but each circular shape lies in the
    pair's span, so both tracks continue; a shape outside the span still opens a new one."""
    n = 12
    u, w, other = np.eye(n)[0], np.eye(n)[1], np.eye(n)[5]
    d = 1e-2 * np.eye(n)[7]  # a little of another DOF: every pairwise MAC 0.49995 < 0.5
    back = (u - 1j * w) / np.sqrt(2) + d
    fwd = (u + 1j * w) / np.sqrt(2) + 1j * d
    assert mac(np.array([back, fwd]), np.array([u, w])).max() < 0.5
    idx, vals = track([np.array([u, w]), np.array([back, fwd])], 2)
    assert idx.shape == (2, 2) and (idx[1] >= 0).all()  # no track closed, none opened
    assert sorted(idx[1]) == [0, 1] and vals[1].min() > 0.99
    idx, _ = track([np.array([u, w]), np.array([back, other])], 2)
    assert idx.shape[1] == 3  # the unrelated shape opens its own track; one pair track closes


def test_speed_outside_bearing_table_is_an_error():
    m = load_rotor(ASSETS / "examples" / "two_disk")  # bearing tables 0 .. 6000 rpm
    # the message names the bearing, the speed asked for and the table's range
    msg = (
        r"journal bearing left: speed 7000\.0 rpm is outside its coefficient table "
        r"\(0\.0 \.\. 6000\.0 rpm\)"
    )
    with pytest.raises(ValueError, match=msg):
        linear_system(m, 7000 * np.pi / 30)
    # a model edited in Python (bypassing the loader's check) is still validated at use
    m2 = replace(m, speed_rad_s=7000 * np.pi / 30)
    with pytest.raises(ValueError, match=msg):
        linear_system(m2)


def test_bearing_coefficients_interpolate_linearly_between_table_speeds(make_model):
    """k_xx given as 1e6 N/m at 0 rpm and 3e6 N/m at 2000 rpm is 2e6 N/m at 1000 rpm."""
    table = """
[[journal_bearings]]
name = "A"
node = 0
speed_rpm = [0.0, 2000.0]
kxx_n_m = [1.0e6, 3.0e6]
kzz_n_m = 5.0e6
cxx_n_s_m = [10.0, 30.0]
czz_n_s_m = 0.0
"""
    m = make_model(beam_toml(4, 1.0, 0.05, bearings="free", speed_rpm=1000.0, extra=table))
    free = linear_system(make_model(beam_toml(4, 1.0, 0.05, bearings="free")), 0.0)
    s = linear_system(m)  # the model's 1000 rpm
    assert s.K[0, 0] - free.K[0, 0] == pytest.approx(2.0e6, rel=1e-12)
    assert s.K[1, 1] - free.K[1, 1] == pytest.approx(5.0e6, rel=1e-12)
    assert s.C[0, 0] - free.C[0, 0] == pytest.approx(20.0, rel=1e-12)  # no G, D on u@0 alone


def test_arnoldi_subset_equals_dense_eigendecomposition():
    """The fast shift-invert path returns exactly the dense solution's lowest modes."""
    from solver.fe.assembly import assemble_structure
    from solver.linear.mac import mac
    from solver.paths import default_model_path

    m = load_rotor(default_model_path())
    st = assemble_structure(m)
    for rpm in (0.0, 1200.0, 3600.0):
        s = linear_system(m, rpm * np.pi / 30, st)
        fast = modal_analysis(s, n_modes=14)
        dense = modal_analysis(s)  # all modes: dense eig
        np.testing.assert_allclose(fast.eigenvalues, dense.eigenvalues[:14], rtol=1e-9)
        np.testing.assert_allclose(np.diag(mac(fast.shapes, dense.shapes[:14])), 1.0, atol=1e-9)
        sub = modal_analysis(s, fmax_hz=60.0)
        assert sub.frequency_hz.max() <= 60.0
        assert len(sub) == int(np.sum(dense.frequency_hz <= 60.0))
