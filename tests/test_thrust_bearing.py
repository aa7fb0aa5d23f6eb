"""Whole-bearing invariants: similarity, tilt-relaxed stiffness, linearity in mu and
Omega, symmetries, restoring signs, FAILED states, batched API, pad dynamics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.paths import default_model_path
from solver.thrust import (
    bearing,
    evaluate,
    evaluate_many,
    linearize,
    load_thrust_bearing,
    pad_moments,
)
from solver.thrust import pad as padmod
from solver.thrust.bearing import side_grid

OMEGA = 3600 * 2 * math.pi / 60


@pytest.fixture(scope="module")
def spec():
    return load_thrust_bearing(default_model_path())


def side_sums(r, side):
    sel = np.array([s == side for s in r.pad_side])
    return r.load_n[sel], r.pivot_film_m[sel]


def test_exact_similarity_pad_load_scales_as_inverse_square_film(spec):
    """Isoviscous planar film: W = mu Omega r_o^4 / h_p^2 * f(g_xi r_o / h_p). Scaling the
    film plane by lambda divides the equilibrated load by lambda^2 and multiplies beta by
    lambda."""
    g = side_grid(spec, spec.direct)
    mu = spec.oil.viscosity_along_arc
    z = np.zeros(1)
    base = padmod.solve_pads(g, (np.array([60e-6]), np.array([2e-4]), z, z, z, z), OMEGA, mu)
    for lam in (0.5, 1.7, 3.0):
        s = padmod.solve_pads(
            g, (np.array([60e-6 * lam]), np.array([2e-4 * lam]), z, z, z, z), OMEGA, mu
        )
        assert s.converged[0]
        assert s.load_n[0] * lam**2 == pytest.approx(base.load_n[0], rel=1e-7)
        assert s.beta[0] == pytest.approx(lam * base.beta[0], rel=1e-7)


def test_tilt_relaxed_axial_stiffness_is_2W_over_h(spec):
    """Aligned pads in tilt equilibrium: K_yy = sum over pads of 2 W / h_pivot."""
    for y in (-100e-6, 0.0, 78e-6):
        r = evaluate(spec, [y, 0, 0], OMEGA)
        k_expected = float(np.sum(2 * r.load_n / r.pivot_film_m))
        lin = linearize(spec, y, OMEGA)
        assert lin.k_yy == pytest.approx(k_expected, rel=2e-4)


def test_forces_linear_in_viscosity_and_speed(spec):
    state = [30e-6, 8e-5, -5e-5]
    iso = spec.with_viscosity(spec.oil.mean_viscosity_pa_s)  # mode 1 (shipped oil: mode 2)
    r1 = evaluate(iso, state, OMEGA)
    r2 = evaluate(iso.with_viscosity(2 * spec.oil.mean_viscosity_pa_s), state, OMEGA)
    r3 = evaluate(iso, state, 2.5 * OMEGA)
    assert np.allclose(r2.forces, 2 * r1.forces, rtol=1e-6)
    assert np.allclose(r3.forces, 2.5 * r1.forces, rtol=1e-6)
    # with squeeze: scaling speed and rates together scales the forces (no cavitation change)
    dyn = np.array([30e-6, 8e-5, -5e-5, 1e-3, 2e-3, 0.0])
    r4 = evaluate(spec, dyn, OMEGA)
    dyn2 = dyn.copy()
    dyn2[3:] *= 2
    r5 = evaluate(spec, dyn2, 2 * OMEGA)
    assert np.allclose(r5.forces, 2 * r4.forces, rtol=1e-6)


@pytest.mark.parametrize("y", [-100e-6, 0.0, 78e-6])
def test_moment_odd_force_even_in_tilt(spec, y):
    a = evaluate(spec, [y, 1e-4, 0], OMEGA)
    b = evaluate(spec, [y, -1e-4, 0], OMEGA)
    c = evaluate(spec, [y, 0, 0], OMEGA)
    assert a.mx_nm < 0  # restoring
    assert b.mx_nm == pytest.approx(-a.mx_nm, rel=1e-5)
    assert b.fy_n == pytest.approx(a.fy_n, abs=1e-6 * abs(a.fy_n - c.fy_n) + 1e-6)
    # a tilt creates a net axial force (the sides are asymmetric)
    assert abs(a.fy_n - c.fy_n) > 100.0


def test_rotating_the_tilt_rotates_the_moment(spec):
    ref = evaluate(spec, [20e-6, 1e-4, 0], OMEGA)
    m0 = np.array([ref.mx_nm, ref.mz_nm])
    for chi in np.linspace(0, 2 * math.pi, 5)[1:-1]:
        r = evaluate(spec, [20e-6, 1e-4 * math.cos(chi), 1e-4 * math.sin(chi)], OMEGA)
        rot = np.array([[math.cos(chi), -math.sin(chi)], [math.sin(chi), math.cos(chi)]])
        m = np.array([r.mx_nm, r.mz_nm])
        assert np.linalg.norm(m - rot @ m0) < 1e-2 * np.linalg.norm(m0)


def test_restoring_signs_and_coefficient_structure(spec):
    """SPEC §3 signs: +theta -> M_x < 0, +psi -> M_z < 0, +y -> F_y falls; the linearized
    K and C have positive diagonals; K over the tilts is axisymmetric (K_thth = K_psps)."""
    r = evaluate(spec, [0, 0, 1e-4], OMEGA)
    assert r.mz_nm < 0
    r0 = evaluate(spec, [0, 0, 0], OMEGA)
    r1 = evaluate(spec, [1e-6, 0, 0], OMEGA)
    assert r1.fy_n < r0.fy_n
    lin = linearize(spec, 10e-6, OMEGA)
    assert np.all(np.diag(lin.K) > 0) and np.all(np.diag(lin.C) > 0)
    assert lin.K[1, 1] == pytest.approx(lin.K[2, 2], rel=1e-4)  # rows/cols (y, θ, ψ)
    assert lin.C[1, 1] == pytest.approx(lin.C[2, 2], rel=1e-4)
    # gyroscopic-like skew damping between the tilts from the runner motion
    assert lin.C[1, 2] == pytest.approx(-lin.C[2, 1], rel=1e-3)
    assert not lin.failed


@pytest.mark.parametrize(
    "state,status,finite",
    [
        ([-172e-6, 0, 0], "film_failure", True),  # direct pivot film 3 um
        ([172e-6, 0, 0], "film_failure", True),  # reverse pivot film 3 um
        ([-100e-6, 3.6e-4, 0], "film_failure", False),  # collar edge 3 um: a pad finds no tilt
        ([-180e-6, 0, 0], "outside_domain", False),  # beyond the clearance
        ([0, 1e-3, 0], "film_failure", False),  # collar edge beyond the pads
    ],
)
def test_failed_near_the_clearance_ends(spec, state, status, finite):
    """FAILED, with a status and message, never a silent number: forces are NaN unless
    every pad converged."""
    r = evaluate(spec, state, OMEGA)
    assert r.failed and r.status == status and r.message
    assert np.isfinite(r.fy_n) == finite
    if status == "film_failure":
        assert r.min_film_m <= spec.failure_film_m


def test_a_healthy_state_is_ok_and_counts_its_work(spec):
    r = evaluate(spec, [0, 0, 0], OMEGA)
    assert r.status == "ok" and not r.failed
    # aligned pads: the similarity start is the exact tilt, one factorization per pad
    assert r.reynolds_solves == spec.n_pads
    r = evaluate(spec, [50e-6, 1e-4, 5e-5, 0.05, 0.05, -0.05], OMEGA)
    assert r.status == "ok"
    assert r.reynolds_solves <= 6 * spec.n_pads
    assert np.all(np.abs(r.pivot_moment_nm) < 1e-6 * r.load_n * 0.1 + 1e-9)


def test_batched_evaluation_matches_single_states(spec):
    rng = np.random.default_rng(3)
    n = 11
    states = np.column_stack(
        [
            rng.uniform(-120e-6, 120e-6, n),
            rng.uniform(-1e-4, 1e-4, n),
            rng.uniform(-1e-4, 1e-4, n),
            rng.uniform(-0.05, 0.05, n),
            rng.uniform(-0.1, 0.1, n),
            rng.uniform(-0.1, 0.1, n),
        ]
    )
    states[3] = [-172e-6, 0, 0, 0, 0, 0]  # a FAILED one inside the batch
    batch = evaluate_many(spec, states, OMEGA, chunk=4)
    for k in range(n):
        r = evaluate(spec, states[k], OMEGA)
        assert batch.failed[k] == r.failed
        assert np.allclose(batch.forces[k], r.forces, rtol=1e-9, atol=1e-6)
    par = evaluate_many(spec, states[:6], OMEGA, workers=2, chunk=3)
    assert np.allclose(par.forces, batch.forces[:6], rtol=1e-12, atol=1e-9)
    pool = bearing._POOLS[2]  # kept for the next call, which gives the same answers
    again = evaluate_many(spec, states[6:], OMEGA, workers=2, chunk=3)
    assert bearing._POOLS[2] is pool
    assert np.allclose(again.forces, batch.forces[6:], rtol=1e-12, atol=1e-9, equal_nan=True)


def test_pad_dynamics_entry_point(spec):
    state = [-50e-6, 5e-5, 0]
    eq = evaluate(spec, state, OMEGA)
    pm = pad_moments(spec, state, eq.tilt_rad, np.zeros(spec.n_pads), OMEGA)
    assert np.allclose(pm.fy_n, eq.fy_n, rtol=1e-6)
    assert np.all(np.abs(pm.pivot_moment_nm) < 1e-5 * eq.load_n * 0.1)
    # stable pads: opening the wedge (beta up) gives a restoring (negative) moment
    up = pad_moments(spec, state, eq.tilt_rad * 1.05, np.zeros(spec.n_pads), OMEGA)
    assert np.all(up.pivot_moment_nm < 0)
    # a tilt rate opening the leading edge is resisted by squeeze (moment against it)
    rate = pad_moments(spec, state, eq.tilt_rad, np.full(spec.n_pads, 0.05), OMEGA)
    assert np.all(rate.pivot_moment_nm < 0)


def test_linear_temperature_mode(spec):
    """Mode 2 with equal inlet and exit temperature is mode 1; a hotter exit lies between
    the isothermal bearings at the inlet and at the exit viscosity."""
    from dataclasses import replace

    state = [-60e-6, 0, 0]
    iso_spec = replace(spec, oil=replace(spec.oil, temperature_mode="isothermal"))
    iso = evaluate(iso_spec, state, OMEGA)
    oil = replace(
        spec.oil, temperature_mode="linear", inlet_temperature_c=60.0, exit_temperature_c=60.0
    )
    flat = replace(spec, oil=oil)
    assert evaluate(flat, state, OMEGA).fy_n == pytest.approx(iso.fy_n, rel=1e-9)
    hot = replace(spec, oil=replace(spec.oil, temperature_mode="linear"))
    f_lin = evaluate(hot, state, OMEGA).fy_n
    mu_in = spec.oil.viscosity_pa_s(spec.oil.inlet_temperature_c)
    mu_out = spec.oil.viscosity_pa_s(spec.oil.exit_temperature_c)
    f_in = evaluate(spec.with_viscosity(float(mu_in)), state, OMEGA).fy_n
    f_out = evaluate(spec.with_viscosity(float(mu_out)), state, OMEGA).fy_n
    assert f_out < f_lin < f_in
