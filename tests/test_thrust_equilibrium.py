"""Static equilibrium, linearization and the calibration targets (SPEC §3, issue 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.fe.assembly import assemble_structure
from solver.model.rotor import load_rotor
from solver.paths import default_model_path
from solver.thrust import (
    calibration_report,
    evaluate,
    linearize,
    load_curve,
    load_thrust_bearing,
    static_equilibrium,
)
from solver.thrust.equilibrium import axial_frequency

OMEGA = 3600 * 2 * math.pi / 60


@pytest.fixture(scope="module")
def spec():
    return load_thrust_bearing(default_model_path())


@pytest.fixture(scope="module")
def rotor_mass_kg():
    """The axial inertia of the rigid rotor on the film: the shipped model's total mass."""
    return assemble_structure(load_rotor(default_model_path())).total_mass_kg


@pytest.mark.parametrize("load", [-200e3, -15.8e3, 0.0, 50e3])
def test_equilibrium_balances_the_load(spec, load):
    eq = static_equilibrium(spec, load, OMEGA)
    assert eq.status == "ok"
    assert eq.result.fy_n + load == pytest.approx(0.0, abs=1e-3 * max(abs(load), 1e3))
    assert eq.evaluations < 20  # bracketed from the similarity estimate


def test_equilibrium_with_tilt_and_no_root(spec):
    eq = static_equilibrium(spec, -20e3, OMEGA, 1e-4, -5e-5)
    assert eq.status == "ok"
    assert eq.result.fy_n == pytest.approx(20e3, rel=1e-6)
    huge = static_equilibrium(spec, -1e8, OMEGA)  # far beyond capacity
    assert huge.status in ("no_root", "film_failure")


def test_s_curve_is_monotone_and_stiffest_at_the_ends(spec):
    cur = load_curve(spec, OMEGA, np.linspace(-200e3, 50e3, 6))
    y = cur.array("y_m")
    assert np.all(np.diff(y) > 0)
    kyy = np.array([p.K[0, 0] for p in cur.points])
    assert kyy.argmin() not in (0, len(kyy) - 1)  # axial stiffness lowest near zero load
    assert all(p.status == "ok" for p in cur.points)


def test_linearization_reproduces_a_small_finite_motion(spec):
    """F(q0 + dq, qdot) ~ F0 - K dq - C qdot for a small displacement and velocity."""
    eq = static_equilibrium(spec, -50e3, OMEGA)
    lin = linearize(spec, eq.y_m, OMEGA)
    dq = np.array([0.3e-6, 2e-6, -1e-6])  # y, theta, psi (solver.collar order)
    qd = np.array([2e-4, 1e-3, 5e-4])
    st = [eq.y_m + dq[0], dq[1], dq[2], qd[0], qd[1], qd[2]]
    r = evaluate(spec, st, OMEGA)
    pred = lin.forces0 - lin.K @ dq - lin.C @ qd
    got = np.array([r.fy_n, r.mx_nm, r.mz_nm])
    scale = np.abs(lin.K @ dq) + np.abs(lin.C @ qd)
    assert np.all(np.abs(got - pred) < 0.02 * scale + 1e-6)


def oscillator_damped_frequency_hz(k: float, c: float, m: float) -> float:
    """|Im λ| / 2π of ``m ÿ + c ẏ + k y = 0`` from the eigenvalues of its first-order form."""
    lam = np.linalg.eigvals(np.array([[0.0, 1.0], [-k / m, -c / m]]))
    return float(np.abs(lam.imag).max() / (2 * math.pi))


def test_axial_frequency_formula():
    """``m ÿ + c ẏ + k y = 0``: ω_n = √(k/m), ζ = c / (2 m ω_n), ω_d = ω_n √(1 − ζ²)."""
    # m = 2 kg, k = 800 N/m, c = 24 N s/m: ω_n = 20 rad/s, ζ = 24/80 = 0.3,
    # ω_d = 20 √0.91 = 19.078784028338912 rad/s
    fd, zeta, fn = axial_frequency(800.0, 24.0, 2.0)
    assert fn == pytest.approx(20.0 / (2 * math.pi), rel=1e-12)
    assert zeta == pytest.approx(0.3, rel=1e-12)
    assert fd == pytest.approx(19.078784028338912 / (2 * math.pi), rel=1e-12)
    assert fd == pytest.approx(oscillator_damped_frequency_hz(800.0, 24.0, 2.0), rel=1e-12)
    fd, zeta, fn = axial_frequency(4 * math.pi**2 * 100.0, 0.0, 1.0)  # undamped, 10 Hz
    assert fn == pytest.approx(10.0, rel=1e-12) and fd == fn and zeta == 0.0
    fd, zeta, fn = axial_frequency(1.0, 2.0, 1.0)  # critically damped: ζ = 2/(2·1·1)
    assert zeta == pytest.approx(1.0) and fd == 0.0
    fd, zeta, fn = axial_frequency(1.0, 3.0, 1.0)  # overdamped: real roots, no oscillation
    assert zeta == pytest.approx(1.5) and fd == 0.0 and fn == pytest.approx(1 / (2 * math.pi))
    assert oscillator_damped_frequency_hz(1.0, 3.0, 1.0) == 0.0


@pytest.mark.slow
def test_calibration_targets_of_issue_3(spec, rotor_mass_kg):
    """The reference values and acceptance bands come from SPEC §3 / issue 3."""
    rep = calibration_report(
        spec, OMEGA, mass_kg=rotor_mass_kg, tilt_minimum_loads_n=np.linspace(-40e3, 10e3, 6)
    )
    rows = {r.quantity: r for r in rep.rows}
    for name in (
        "y at -200 kN",
        "y at +50 kN",
        "y at zero force, tilt 1e-4 rad",
        "axial damped frequency at 0 kN",
    ):
        assert rows[name].ok, (name, rows[name].model)
    # Misses forced by physics (docs/thrust_bearing.md), nothing else may miss:
    missed = {r.quantity for r in rep.rows if r.ok is False}
    assert missed <= {"axial damped frequency at -200 kN", "mean specific load at -200 kN"}
    # - mean specific load: pads at r >= 140 mm (0.25 m shaft) on the 400 mm collar; even
    #   a full annulus would carry 200 kN at more than the 3 MPa guideline
    ri = min(s.r_inner_m for s in spec.sides)
    assert 200e3 / (math.pi * (spec.collar_outer_radius_m**2 - ri**2)) > 3.0e6
    # - axial frequency at -200 kN: rigid pivots, K_yy = sum 2 W / h_pivot exactly (film
    #   similarity), so with y(-200 kN) in its band the frequency follows from the film alone
    eq = static_equilibrium(spec, -200e3, OMEGA)
    lin = linearize(spec, eq.y_m, OMEGA)
    r = eq.result
    k_film = float(np.sum(2 * r.load_n / r.pivot_film_m))
    assert lin.k_yy == pytest.approx(k_film, rel=2e-3)
    f_film = oscillator_damped_frequency_hz(k_film, lin.c_yy, rotor_mass_kg)
    assert rows["axial damped frequency at -200 kN"].model == pytest.approx(f_film, rel=2e-3)


@pytest.mark.xfail(
    strict=True,
    reason="rigid line pivots: K_yy = 2W/h_pivot; the reference's lower frequency needs the "
    "pivot/pad-support compliance in series with the film, not modelled",
)
def test_axial_frequency_at_minus_200_kn_in_the_issue_3_band(spec, rotor_mass_kg):
    eq = static_equilibrium(spec, -200e3, OMEGA)
    lin = linearize(spec, eq.y_m, OMEGA)
    fd = axial_frequency(lin.k_yy, lin.c_yy, rotor_mass_kg)[0]
    assert 0.85 * 47.0 <= fd <= 1.15 * 47.0
