"""Static equilibrium, linearization and the calibration targets (SPEC §3, issue 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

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
    assert huge.status in ("no_root", "failed")


def test_s_curve_is_monotone_and_stiffest_at_the_ends(spec):
    cur = load_curve(spec, OMEGA, np.linspace(-200e3, 50e3, 6))
    y = cur.array("y_m")
    assert np.all(np.diff(y) > 0)
    kyy = np.array([p.K[2, 2] for p in cur.points])
    assert kyy.argmin() not in (0, len(kyy) - 1)  # axial stiffness lowest near zero load
    assert all(p.status == "ok" for p in cur.points)


def test_linearization_reproduces_a_small_finite_motion(spec):
    """F(q0 + dq, qdot) ~ F0 - K dq - C qdot for a small displacement and velocity."""
    eq = static_equilibrium(spec, -50e3, OMEGA)
    lin = linearize(spec, eq.y_m, OMEGA)
    dq = np.array([2e-6, -1e-6, 0.3e-6])  # theta, psi, y
    qd = np.array([1e-3, 5e-4, 2e-4])
    st = [eq.y_m + dq[2], dq[0], dq[1], qd[2], qd[0], qd[1]]
    r = evaluate(spec, st, OMEGA)
    pred = lin.forces0 - lin.K @ dq - lin.C @ qd
    got = np.array([r.mx_nm, r.mz_nm, r.fy_n])
    scale = np.abs(lin.K @ dq) + np.abs(lin.C @ qd)
    assert np.all(np.abs(got - pred) < 0.02 * scale + 1e-6)


def test_axial_frequency_formula():
    fd, zeta, fn = axial_frequency(4 * math.pi**2 * 100.0, 0.0, 1.0)
    assert fn == pytest.approx(10.0)  # sqrt(k/m) = 20 pi rad/s
    assert fd == pytest.approx(fn) and zeta == 0.0
    fd, zeta, fn = axial_frequency(1.0, 2.0, 1.0)  # critically damped
    assert zeta == pytest.approx(1.0) and fd == 0.0


@pytest.mark.slow
def test_calibration_targets_of_issue_3(spec):
    """The reference values and acceptance bands come from SPEC §3 / issue 3."""
    rep = calibration_report(spec, OMEGA, tilt_minimum_loads_n=np.linspace(-40e3, 10e3, 6))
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
    assert lin.K[2, 2] == pytest.approx(k_film, rel=2e-3)
    f_film = axial_frequency(k_film, lin.C[2, 2])[0]
    assert rows["axial damped frequency at -200 kN"].model == pytest.approx(f_film, rel=2e-3)


@pytest.mark.xfail(
    strict=True,
    reason="rigid line pivots: K_yy = 2W/h_pivot; the reference's lower frequency needs the "
    "pivot/pad-support compliance in series with the film, not modelled",
)
def test_axial_frequency_at_minus_200_kn_in_the_issue_3_band(spec):
    eq = static_equilibrium(spec, -200e3, OMEGA)
    lin = linearize(spec, eq.y_m, OMEGA)
    fd = axial_frequency(lin.K[2, 2], lin.C[2, 2])[0]
    assert 0.85 * 47.0 <= fd <= 1.15 * 47.0
