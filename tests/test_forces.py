"""The collar-force protocol (issue 10): contract of every model, statuses, and analyses
that run on any model."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from solver.coupled import coupled_equilibrium, hinged_context, load_machine
from solver.forces import (
    BarrelDomain,
    ForceModel,
    LinearForceModel,
    ReynoldsForceModel,
    fd_jacobian,
    fd_steps,
    make_force_model,
)
from solver.paths import default_model_path
from solver.status import Status
from solver.thrust import evaluate, linearize

SPEED = 3600 * np.pi / 30


@pytest.fixture(scope="module")
def machine():
    return load_machine(default_model_path())


@pytest.fixture(scope="module")
def linear(machine):
    return make_force_model("linear", machine.thrust, speed_rad_s=SPEED, load_n=-100e3)


def _states():
    return np.array([
        [-80e-6, 5e-5, -2e-5, 0.01, 0.02, -0.01],  # inside the barrel
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [170e-6, 0.0, 0.0, 0.0, 0.0, 0.0],  # beyond |y| = 160 µm / at the reverse wall
    ])  # fmt: skip


def test_every_model_answers_the_same_call(machine, linear):
    for model in (ReynoldsForceModel(machine.thrust), linear):
        assert isinstance(model, ForceModel)
        fb = model.evaluate(_states(), SPEED)
        assert fb.forces.shape == (3, 3) and fb.codes.shape == (3,) and len(fb.messages) == 3
        assert fb.ok[:2].all() and not fb.ok[2]
        assert fb.status[2] in (Status.FILM_FAILURE, Status.OUTSIDE_DOMAIN) and fb.messages[2]
        one = model.evaluate(_states()[0], SPEED)  # a single (6,) state
        np.testing.assert_allclose(one.forces[0], fb.forces[0], rtol=1e-9)


def test_reynolds_model_is_the_solver_in_the_documented_order(machine):
    q = _states()[0]
    r = evaluate(machine.thrust, q, SPEED)
    fb = ReynoldsForceModel(machine.thrust).evaluate(q, SPEED)
    np.testing.assert_allclose(fb.forces[0], [r.fy_n, r.mx_nm, r.mz_nm], rtol=1e-9)
    # restoring signs (SPEC §3): +θ gives M_x < 0, a higher y lowers F_y
    a = ReynoldsForceModel(machine.thrust).evaluate([[0, 1e-4, 0], [1e-6, 0, 0], [0, 0, 0]], SPEED)
    assert a.forces[0, 1] < 0 and a.forces[1, 0] < a.forces[2, 0]


def test_linear_model_is_the_tangent_of_reynolds(machine, linear):
    """Small motions about the linearization point: linear = Reynolds to second order."""
    rey = ReynoldsForceModel(machine.thrust)
    d = np.array([0.2e-6, 1e-6, -1e-6, 1e-4, 2e-4, 1e-4])
    q = np.concatenate([linear.q0, np.zeros(3)]) + d
    F_r = rey.evaluate(q, SPEED).forces[0]
    F_l = linear.evaluate(q, SPEED).forces[0]
    scale = np.abs(linear.K @ d[:3]) + np.abs(linear.C @ d[3:])
    assert np.all(np.abs(F_r - F_l) < 0.02 * scale + 1e-6)
    # the linearization's static force balances the load it was built for
    assert linear.f0[0] == pytest.approx(100e3, rel=1e-6)


def test_domain_flags_are_explicit():
    dom = BarrelDomain(175e-6, 0.2, 5e-6, speed_min_rad_s=SPEED, speed_max_rad_s=SPEED)
    q = np.array([
        [0, 0, 0, 0, 0, 0],
        [165e-6, 0, 0, 0, 0, 0],
        [100e-6, 3.6e-4, 0, 0, 0, 0],  # collar edge film 175-100-72 = 3 µm
        [0, 0, 0, 0.5, 0, 0],
        [0, 0, 0, 0, 0.2, 0],
    ])  # fmt: skip
    codes, msgs = dom.check(q, SPEED)
    assert list(codes) == [0, 1, 1, 1, 1]
    assert "|y|" in msgs[1] and "collar-edge film" in msgs[2] and "ydot" in msgs[3]
    assert "tilt rate" in msgs[4]
    codes, msgs = dom.check(q[:1], 0.9 * SPEED)
    assert codes[0] == 1 and "speed" in msgs[0]
    # rounding is not another speed (float32 of 3600 rpm, 2.5e-8 off); 3600.5 rpm is
    codes, _ = dom.check(q[:1], float(np.float32(SPEED)))
    assert codes[0] == 0
    codes, msgs = dom.check(q[:1], SPEED * 3600.5 / 3600)
    assert codes[0] == 1 and "3600.5000 rpm" in msgs[0]
    # a bound computed another way is inside; 1e-7 beyond it is outside, with the digits
    codes, _ = dom.check([[160 * 1e-6 * (1 + 1e-12), 0, 0, 0, 0, 0]], SPEED)
    assert codes[0] == 0
    codes, msgs = dom.check([[160e-6 * (1 + 1e-7), 0, 0, 0, 0, 0]], SPEED)
    assert codes[0] == 1 and "160 µm" in msgs[0] and "160.000016 µm" in msgs[0]


def test_fd_jacobian_of_the_linear_model_is_exact(linear):
    J, codes, n = fd_jacobian(linear, np.concatenate([linear.q0, np.zeros(3)]), SPEED,
                              fd_steps(0.2))  # fmt: skip
    exact = linear.evaluate(linear.q0, SPEED, jacobian=True).jacobian[0]
    np.testing.assert_allclose(J[0], exact, rtol=1e-6, atol=1e-6 * np.abs(exact).max())
    assert codes[0] == 0 and n == 12


def test_coupled_equilibrium_on_a_linear_model_through_its_own_point(machine):
    """A linear film built at the Reynolds coupled equilibrium (y, θ, ψ) has the same forces
    there, so the coupled equilibrium on it must be that very state (any model, one solver)."""
    ctx = hinged_context(machine)
    ref = coupled_equilibrium(machine, -60e3, context=ctx)
    lin = linearize(machine.thrust, ref.y_m, SPEED, ref.theta_rad, ref.psi_rad)
    dom = BarrelDomain.of(machine.thrust)
    model = LinearForceModel(lin.q0, lin.forces0, lin.K, lin.C, dom)
    eq = coupled_equilibrium(machine, -60e3, context=ctx, force_model=model)
    assert eq.force_model == "linear" and eq.bearing is None
    assert eq.y_m == pytest.approx(ref.y_m, abs=1e-10)
    assert eq.theta_rad == pytest.approx(ref.theta_rad, abs=1e-11)
    assert eq.iterations <= 4  # a linear film: Newton converges at once


def test_unknown_model_and_missing_options_are_clear_errors(machine):
    with pytest.raises(ValueError, match="unknown force model 'neural'"):
        make_force_model("neural", machine.thrust)
    with pytest.raises(ValueError, match="needs speed_rad_s and load_n"):
        make_force_model("linear", machine.thrust)


def test_cli_states_file(tmp_path):
    f = tmp_path / "states.csv"
    f.write_text("y,theta,psi,ydot,thetadot,psidot\n-8e-5,5e-5,0,0,0,0\n1.7e-4,0,0,0,0,0\n")
    out = subprocess.run(
        [sys.executable, "-m", "solver.cli.main", "thrust", "--states", str(f), "--force-model",
         "linear", "--linear-load-kn", "-100", "--json"], capture_output=True, text=True,
        check=True,
    )  # fmt: skip
    d = json.loads(out.stdout)
    assert set(d) >= {"states", "seconds"} and len(d["states"]) == 2
    assert set(d["states"][0]) == {"fy_n", "mx_nm", "mz_nm", "status"}
    assert d["states"][0]["status"] == "ok" and d["states"][1]["status"] == "outside_domain"
    assert d["states"][1]["fy_n"] is None
    bad = tmp_path / "bad.csv"
    bad.write_text("y,theta\n0,0\n")
    out = subprocess.run(
        [sys.executable, "-m", "solver.cli.main", "thrust", "--states", str(bad)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert out.returncode == 2 and "bad.csv: header" in out.stderr


def test_static_curve_on_the_protocol_matches_the_thrust_solver(machine):
    """The model-agnostic S-curve (bracketed root on any model, frequency from its Jacobian)
    against the bearing module's own equilibrium and central-difference K, C."""
    from solver.forces.report import static_curve
    from solver.thrust import static_equilibrium
    from solver.thrust.equilibrium import axial_frequency

    spec = machine.thrust
    c = static_curve(ReynoldsForceModel(spec), spec, SPEED, [-150e3, 20e3], 48_758.0, 1e-4)
    for k, load in enumerate((-150e3, 20e3)):
        e = static_equilibrium(spec, load, SPEED, 1e-4, 0.0)
        assert c.y_m[k] == pytest.approx(e.y_m, abs=2e-10)
        lin = linearize(spec, e.y_m, SPEED, 1e-4, 0.0)
        f = axial_frequency(lin.k_yy, lin.c_yy, 48_758.0)[0]
        assert c.axial_frequency_hz[k] == pytest.approx(f, rel=2e-3)
