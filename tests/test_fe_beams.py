"""Beam element against analytic Euler–Bernoulli and Timoshenko solutions."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import STEEL, beam_toml
from scipy.optimize import brentq

from solver.fe.assembly import assemble_structure, linear_system
from solver.fe.elements import shear_coefficient
from solver.fe.static import static_deflection
from solver.linear.modal import modal_analysis

E, G, RHO = STEEL["E"], STEEL["G"], STEEL["rho"]
NU = 0.3  # STEEL: G = E / 2.6 = E / (2 (1 + ν))
# Shear coefficient of a solid circular section, the one the element implements: Cowper
# (1966), J. Appl. Mech. 33, Table 1, κ = 6(1 + ν)/(7 + 6ν); ν = 0.3: 7.8/8.8. (Hutchinson
# 2001, J. Appl. Mech. 68, gives 6(1 + ν)²/(7 + 12ν + 4ν²) = 0.9252 instead.)
KAPPA_SOLID = 0.8863636363636364


def section(d):
    return np.pi * d**2 / 4, np.pi * d**4 / 64


def distinct(freqs, tol=1e-4):
    """Collapse the degenerate (u, w) pairs of an isotropic beam to one value each."""
    out = []
    for f in np.sort(freqs):
        if not out or f > out[-1] * (1 + tol):
            out.append(f)
    return np.array(out)


def standstill_hz(model, n_modes=8):
    """Distinct damped natural frequencies at zero speed, Hz."""
    return distinct(modal_analysis(linear_system(model, 0.0), n_modes=n_modes).frequency_hz)


def euler_bernoulli_pinned(n, L, d):
    """Pinned-pinned Euler–Bernoulli frequency (nπ/L)² sqrt(EI/ρA) / 2π of a solid shaft, Hz."""
    A, I = section(d)
    return (n * np.pi / L) ** 2 * np.sqrt(E * I / (RHO * A)) / (2 * np.pi)


def disk_toml(node, mass_kg, Id_kg_m2, Ip_kg_m2):
    return f"""
[[disks]]
node = {node}
mass_kg = {mass_kg}
Id_kg_m2 = {Id_kg_m2}
Ip_kg_m2 = {Ip_kg_m2}
"""


DISK_20KG = disk_toml(6, 20.0, 0.6, 1.2)  # the disc of the gyroscopic tests, node 6


def test_shear_coefficient_is_cowpers():
    """Cowper (1966) Table 1 at ν = 0.3: solid circle 6(1+ν)/(7+6ν) = 7.8/8.8; thin-walled
    tube (id → od) 2(1+ν)/(4+3ν) = 2.6/4.9; hollow circle, m = id/od = 0.5:
    6(1+ν)(1+m²)²/((7+6ν)(1+m²)² + (20+12ν)m²) = 12.1875/19.65."""
    assert E / (2 * G) - 1 == pytest.approx(NU, rel=1e-12)
    assert shear_coefficient(1.0, 0.0, NU) == pytest.approx(KAPPA_SOLID, rel=1e-14)
    assert shear_coefficient(1.0, 1.0, NU) == pytest.approx(2.6 / 4.9, rel=1e-14)
    assert shear_coefficient(0.2, 0.1, NU) == pytest.approx(12.1875 / 19.65, rel=1e-14)


def test_pinned_slender_beam_matches_euler_bernoulli(make_model):
    L, d = 2.0, 0.02  # L/d = 100: shear and rotary inertia negligible
    f = standstill_hz(make_model(beam_toml(40, L, d, speed_rpm=1.0)))
    exact = [euler_bernoulli_pinned(n, L, d) for n in (1, 2, 3, 4)]
    np.testing.assert_allclose(f[:4], exact, rtol=2e-3)


def timoshenko_pinned(n, L, d):
    """Exact pinned-pinned Timoshenko frequency (lower branch), Hz.

    EI k⁴ − ρA ω² − ρI (1 + E/(κG)) k² ω² + ρ² I ω⁴ / (κG) = 0 with k = nπ/L.
    """
    A, I = section(d)
    kap = KAPPA_SOLID
    k = n * np.pi / L
    a = RHO**2 * I / (kap * G)
    b = -(RHO * A + RHO * I * (1 + E / (kap * G)) * k**2)
    c = E * I * k**4
    w2 = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    return np.sqrt(w2) / (2 * np.pi)


def test_thick_pinned_beam_matches_timoshenko_theory(make_model):
    L, d = 1.0, 0.2  # L/d = 5: the Timoshenko correction is ~10 % on mode 2
    f = standstill_hz(make_model(beam_toml(60, L, d, speed_rpm=1.0)))
    exact = [timoshenko_pinned(n, L, d) for n in (1, 2, 3)]
    assert exact[1] < 0.93 * euler_bernoulli_pinned(2, L, d)  # a real correction, no rounding
    np.testing.assert_allclose(f[:3], exact, rtol=2e-3)


def test_free_free_beam_and_rigid_modes(make_model):
    L, d = 2.0, 0.01  # L/d = 200: Euler–Bernoulli limit
    m = make_model(beam_toml(40, L, d, bearings="free", speed_rpm=1.0))
    res = modal_analysis(linear_system(m, 0.0), n_modes=6)
    f = distinct(res.frequency_hz)
    A, I = section(d)
    betaL = np.array([4.730041, 7.853205, 10.995608])
    exact = betaL**2 / L**2 * np.sqrt(E * I / (RHO * A)) / (2 * np.pi)
    np.testing.assert_allclose(f[:3], exact, rtol=2e-3)
    assert res.n_rigid >= 8  # 2 translations + 2 tilts, each a double root at λ = 0


def test_mesh_convergence_rate_is_fourth_order(make_model):
    L, d = 2.0, 0.02
    exact = timoshenko_pinned(3, L, d)
    hs, errs = [], []
    for n in (4, 6, 8, 12):
        f = standstill_hz(make_model(beam_toml(n, L, d, speed_rpm=1.0)))
        hs.append(L / n)
        errs.append(abs(f[2] - exact) / exact)
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert abs(slope - 4.0) < 0.3, slope


def test_static_self_weight_of_pinned_beam(make_model):
    """Midspan deflection 5qL⁴/(384 EI) + qL²/(8 κ G A) (bending + shear)."""
    L, d, n = 3.0, 0.1, 40
    m = make_model(beam_toml(n, L, d, speed_rpm=1.0, extra=""))
    r = static_deflection(m)
    A, I = section(d)
    q = RHO * A * 9.81
    exact = 5 * q * L**4 / (384 * E * I) + q * L**2 / (8 * KAPPA_SOLID * G * A)
    assert r.w_m[n // 2] == pytest.approx(-exact, rel=1e-6)
    np.testing.assert_allclose(r.reactions_n[:, 1], [q * L / 2, q * L / 2], rtol=1e-9)
    # end slope of a simply supported beam under uniform load: q L³ / (24 E I)
    assert r.theta_rad[0] == pytest.approx(-q * L**3 / (24 * E * I), rel=1e-6)


def test_matrix_properties(make_model):
    disk = disk_toml(5, 12.0, 0.3, 0.55)
    m = make_model(beam_toml(10, 1.0, 0.05, bearings="free", disks=disk, d_in=0.02))
    st = assemble_structure(m)
    np.testing.assert_allclose(st.M, st.M.T, atol=1e-12)
    np.testing.assert_allclose(st.K, st.K.T, rtol=0, atol=1e-6 * np.abs(st.K).max())
    np.testing.assert_allclose(st.G, -st.G.T, atol=1e-14)
    assert np.all(np.linalg.eigvalsh(st.M) > 0)
    ev = np.linalg.eigvalsh(st.K)
    # free-free: 4 lateral rigid-body modes + the (stiffness-free) axial DOF
    assert np.sum(np.abs(ev) < 1e-8 * ev.max()) == 5
    assert ev.min() > -1e-8 * ev.max()
    A = np.pi / 4 * (0.05**2 - 0.02**2)
    mass = RHO * A * 1.0 + 12.0
    assert st.total_mass_kg == pytest.approx(mass, rel=1e-12)
    one = np.zeros(st.n_dof)
    one[0 : 4 * m.n_nodes : 4] = 1.0  # rigid translation along x
    assert one @ st.M @ one == pytest.approx(mass, rel=1e-12)
    assert st.M[-1, -1] == pytest.approx(mass, rel=1e-12)  # axial DOF carries the whole rotor
    # polar inertia: a rigid spin-axis tilt rate gives the gyroscopic moment Ip_total
    y = m.node_y_m
    tilt = np.zeros(st.n_dof)  # rigid tilt about x: θ = 1, w = y
    tilt[2 : 4 * m.n_nodes : 4] = 1.0
    tilt[1 : 4 * m.n_nodes : 4] = y
    psi = np.zeros(st.n_dof)  # rigid tilt about z: ψ = 1, u = −y
    psi[3 : 4 * m.n_nodes : 4] = 1.0
    psi[0 : 4 * m.n_nodes : 4] = -y
    Ip = RHO * np.pi / 32 * (0.05**4 - 0.02**4) * 1.0 + 0.55
    assert psi @ st.G @ tilt == pytest.approx(Ip, rel=1e-12)


def test_gyroscopic_split_grows_with_speed(make_model):
    m = make_model(beam_toml(12, 1.2, 0.05, disks=DISK_20KG, speed_rpm=1.0))
    splits = []
    for rpm in (0.0, 3000.0, 6000.0, 9000.0):
        r = modal_analysis(linear_system(m, rpm * np.pi / 30), n_modes=4)
        # the disc's conical pair (modes 3, 4): backward below, forward above
        if rpm > 0:
            assert r.whirl[2] == "backward" and r.whirl[3] == "forward"
        splits.append(r.frequency_hz[3] - r.frequency_hz[2])
    assert splits[0] == pytest.approx(0.0, abs=1e-6)
    assert np.all(np.diff(splits) > 0)


def test_critical_speed_from_campbell_matches_direct_root(make_model):
    from solver.linear.campbell import campbell

    m = make_model(beam_toml(12, 1.2, 0.05, disks=DISK_20KG, speed_rpm=1.0, k_bearing=1e7))
    speeds = np.linspace(1.0, 700.0, 40)
    res = campbell(m, speeds, n_modes=2)
    fw = [j for j in range(2) if res.whirl[-1, j] > 0][0]
    crit = res.critical_speeds_rad_s[fw][0]

    def g(w):
        r = modal_analysis(linear_system(m, w), n_modes=2)
        return r.frequency_hz[list(r.whirl).index("forward")] - w / (2 * np.pi)

    exact = brentq(g, speeds[0], speeds[-1], xtol=1e-8)
    assert crit == pytest.approx(exact, rel=2e-3)
