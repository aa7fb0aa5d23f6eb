"""Nonlinear time integration (SPEC §8; issue 11): integrators, problem, excitations, stops.

The references are independent of the integrators: exact solutions, scipy's DOP853 at a
tight tolerance, energy, the linear harmonic solution ``steady_response`` / ``frf`` of the
coupled linearized system, the record format reader, and ``ssv spectrum``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest
from conftest import beam_toml
from scipy.integrate import solve_ivp
from scipy.linalg import eigh

from solver.cli.main import main
from solver.collar import as_states
from solver.coupled import bearing_linearization, coupled_equilibrium, load_machine
from solver.fe.assembly import linear_system
from solver.forces import BarrelDomain, ForceBatch, LinearForceModel, linear_force_model
from solver.linear.harmonic import dynamic_stiffness, frf, steady_response, unbalance_force
from solver.paths import default_model_path
from solver.signals.records import read_time_history, write_time_history
from solver.status import Status
from solver.thrust import linearize
from solver.transient import (
    DOPRI5,
    ETD2,
    ETD2I,
    ETD4,
    ETD4I,
    AxialSine,
    LoadRamp,
    Noise,
    Unbalance,
    exponential_setup,
    force_model_options,
    integrate,
    machine_problem,
    reduced_operator,
    simulate,
    solve_exponential,
    solve_rk,
    transient_problem,
)


def slope(h, err) -> float:
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


# ------------------------------------------------------------------ integrators alone
def test_dormand_prince_tableau_satisfies_its_order_conditions():
    a, b, c, P = DOPRI5.a, DOPRI5.b, DOPRI5.c, DOPRI5.P
    np.testing.assert_allclose(a.sum(axis=1), c, atol=1e-15)
    for k in range(5):  # bushy-tree conditions Σ b c^k = 1/(k+1) up to order 5
        assert b @ c**k == pytest.approx(1 / (k + 1), abs=1e-14)
    assert b @ (a @ c) == pytest.approx(1 / 6, abs=1e-14)
    # the continuous extension ends on the propagated solution and starts with slope f(x0)
    np.testing.assert_allclose(P.sum(axis=1), np.append(b, 0.0), atol=1e-14)
    np.testing.assert_allclose(P[:, 0], np.eye(7)[0], atol=0)
    # embedded weights b̂ = b − e sum to one as well
    assert np.append(b, 0.0) @ np.ones(7) - DOPRI5.e.sum() == pytest.approx(1.0, abs=1e-14)


def _oscillator(omega):
    A = np.array([[0.0, 1.0], [-(omega**2), 0.0]])
    exact = lambda t: np.stack([np.cos(omega * t), -omega * np.sin(omega * t)], axis=-1)
    return (lambda t, x: A @ x), exact


def test_rk45_fixed_step_order_five_and_dense_output_on_a_linear_oscillator():
    fun, exact = _oscillator(2 * np.pi)
    hs = np.array([1 / 20, 1 / 40, 1 / 80, 1 / 160])
    end_err, dense_err = [], []
    for h in hs:
        t_eval = np.arange(0.0, 1.0 + 1e-12, h / 2)  # every other sample is mid-step
        sol = solve_rk(fun, [1.0, 0.0], t_eval, fixed_step=h)
        assert sol.status is Status.OK and sol.work.steps == round(1 / h)
        assert sol.work.rhs_evaluations == 6 * sol.work.steps + 1  # FSAL: 6 per step
        err = np.abs(sol.y - exact(sol.t))[:, 0]
        end_err.append(err[-1])
        dense_err.append(err[1::2].max())
    assert slope(hs, end_err) == pytest.approx(5.0, abs=0.25)
    assert slope(hs, dense_err) > 4.5  # 4th-order interpolant: local O(h^5)
    assert max(dense_err) < 1e-4


def test_rk45_adaptive_error_follows_the_tolerance():
    fun, exact = _oscillator(2 * np.pi)
    t_eval = np.linspace(0.0, 2.0, 401)
    rtols = np.array([1e-5, 1e-7, 1e-9])
    errs, work = [], []
    for rtol in rtols:
        sol = solve_rk(fun, [1.0, 0.0], t_eval, rtol=rtol, atol=rtol)
        errs.append(np.abs(sol.y - exact(sol.t)).max())
        work.append(sol.work.rhs_evaluations)
    # tolerance-proportional (within a decade), and work ∝ tol^(-1/5)
    assert 0.6 < slope(rtols, errs) < 1.3
    assert slope(rtols, work) == pytest.approx(-0.2, abs=0.05)
    assert work[1] < 600  # 2 periods at rtol 1e-7


def _duffing_problem():
    """``q̈ + 0.4 q̇ + 25 q = −40 q³ + 3 cos(3t)`` as ``ẋ = A x + B_n N(x) + B_s s(t)``."""
    A = np.array([[0.0, 1.0], [-25.0, -0.4]])
    Bn = np.array([[0.0], [1.0]])
    nonlinear = lambda c, jac: (
        np.array([-40.0 * c[0] ** 3]),
        np.array([[-120.0 * c[0] ** 2]]) if jac else None,
        np.zeros(0),
    )
    signals = lambda t: 3.0 * np.cos(3.0 * np.atleast_1d(t))[None, :]

    def full(t, x):
        return A @ x + Bn[:, 0] * (-40.0 * x[0] ** 3 + 3.0 * np.cos(3.0 * t))

    return A, Bn, nonlinear, signals, full


@pytest.mark.parametrize("method, order", [(ETD2, 2), (ETD4, 4), (ETD2I, 2), (ETD4I, 4)])
def test_exponential_adams_order_on_a_forced_duffing_oscillator(method, order):
    A, Bn, nonlinear, signals, full = _duffing_problem()
    x0 = np.zeros(2)  # at rest (the multistep start assumes rest before t = 0)
    T = 2.0
    ref = solve_ivp(full, (0, T), x0, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    hs = np.array([1 / 100, 1 / 200, 1 / 400, 1 / 800])
    errs = []
    for h in hs:
        setup = exponential_setup(A, Bn, Bn, h, method)
        n = round(T / h)
        sol = solve_exponential(setup, nonlinear, signals, x0, n, Cn=np.eye(2)[:1], stride=n)
        assert sol.work.rhs_evaluations == n + 1  # one nonlinear evaluation per step
        errs.append(abs(sol.y[-1, 0] - ref[0]))
    assert slope(hs, errs) == pytest.approx(order, abs=0.3)


# ------------------------------------------------------------------ energy
def test_energy_is_conserved_without_damping_and_spin(make_model):
    model = make_model(beam_toml(4, 1.0, 0.05, k_bearing=1e7))
    op = linear_system(model, 0.0)
    assert not np.any(op.C)  # no bearing damping, no Rayleigh, no spin
    prob = transient_problem(op)
    n = op.n_dof
    lam, phi = eigh(op.K, op.M)
    low = phi[:, lam > 1.0][:, :4]  # the four lowest bending modes (smooth, ≤ 300 Hz)
    x0 = np.concatenate([1e-4 * low @ [1.0, 0.5, 0.0, 0.0], 1e-2 * low @ [0.0, 0.0, 1.0, 0.3]])

    def energy(X):
        q, v = X[:, :n], X[:, n:]
        return 0.5 * np.einsum("ki,ij,kj->k", v, op.M, v) + 0.5 * np.einsum(
            "ki,ij,kj->k", q, op.K, q
        )

    for method, tol in (("rk45", 1e-6), ("etd4", 1e-10)):
        run = integrate(prob, 0.05, method=method, max_step_s=1e-4, rtol=1e-9,
                        atol=1e-12, output_hz=10000.0, x0=x0)  # fmt: skip
        E = energy(run.solution.y)
        assert run.solution.status is Status.OK
        assert np.abs(E / E[0] - 1).max() < tol, method


# ------------------------------------------------------------------ the machine
@pytest.fixture(scope="module")
def machine():
    return load_machine(default_model_path())


@pytest.fixture(scope="module")
def linear_fm(machine):
    """The product's linear model (film linearized at its 0 kN bearing equilibrium)."""
    return linear_force_model(machine.thrust, 0.0, machine.rotor.speed_rad_s)


@pytest.fixture(scope="module")
def coupled_linear(machine, linear_fm):
    """A linear film model linearized (Reynolds, :func:`solver.thrust.linearize`) at the
    coupled equilibrium state — tilted, so that the film couples tilt and axial motion —
    and its 3 x 3 Linearization: the time integration and the harmonic solution of the
    coupled linearized system then use the same linear model."""
    eq0 = coupled_equilibrium(machine, 0.0, force_model=linear_fm)
    W = machine.rotor.speed_rad_s
    lin = linearize(machine.thrust, eq0.y_m, W, eq0.theta_rad, eq0.psi_rad)
    fm = LinearForceModel(lin.q0, lin.forces0, lin.K, lin.C, BarrelDomain.of(machine.thrust))
    return fm, lin


def with_film(op, machine, lin):
    """The coupled linearized operator: the film's K, C on the collar rows of any operator."""
    R = op.rows(machine.thrust_dofs)
    return op.add(K=R.T @ lin.K @ R, C=R.T @ lin.C @ R)


def harmonic_fit(t, x, omega):
    """Complex amplitude X of ``x ≈ c + Re(X e^{iωt})`` by least squares."""
    A = np.column_stack([np.ones_like(t), np.cos(omega * t), np.sin(omega * t)])
    c = np.linalg.lstsq(A, x, rcond=None)[0]
    return c[1] - 1j * c[2]


def test_unbalance_steady_state_equals_the_coupled_harmonic_response(machine, coupled_linear):
    fm, lin = coupled_linear
    W = machine.rotor.speed_rad_s
    full = with_film(linear_system(machine.rotor), machine, lin)
    X = steady_response(dynamic_stiffness(full, W),
                        unbalance_force(full.n_dof, machine.rotor.unbalances, W))  # fmt: skip
    T = 2.5  # the slowest lateral mode (h ≈ 0.03 at 20 Hz) has decayed to ~1e-4
    res = simulate(machine, 0.0, T, force_model=fm, reduction="full",
                   excitations=(Unbalance(),), max_step_s=2.5e-4)  # fmt: skip
    assert res.ok, res.message
    rec = res.record
    sel = rec.time_s >= T - 0.25
    dofs = full.dofs
    checks = {f"{c}_{b.name.lower()}": dofs.index(c, b.node)
              for b in machine.rotor.bearings for c in ("u", "w")}  # fmt: skip
    checks.update(zip(("y_collar", "theta_collar", "psi_collar"), machine.thrust_dofs,
                      strict=True))  # fmt: skip
    for ch, dof in checks.items():
        Xt = harmonic_fit(rec.time_s[sel], rec.channel(ch)[sel], W)
        assert abs(Xt) / abs(X[dof]) == pytest.approx(1.0, abs=5e-3), ch
        assert abs(np.degrees(np.angle(Xt / X[dof]))) < 1.0, ch
    # the kept coordinates (full model: every physical DOF) are the whole steady shape,
    # mid-spans and overhangs included, not just the recorded stations
    x = res.physical()
    assert x.shape == (rec.time_s.size, full.n_dof) and res.coordinates.shape == x.shape
    lateral = [dofs.index(c, n) for n in range(len(machine.rotor.elements) + 1)
               for c in ("u", "w")]  # fmt: skip
    Xt = harmonic_fit(rec.time_s[sel], x[sel][:, lateral], W)
    peak = np.abs(X[lateral]).max()
    assert np.abs(Xt - X[lateral]).max() <= 5e-3 * peak


def test_rk45_holds_the_harmonic_steady_state_of_the_reduced_model(machine, coupled_linear):
    """Started on the CB-40 model's own harmonic solution, the adaptive Dormand–Prince run
    stays on it (phasor convention, projection of the unbalance, film coupling)."""
    fm, lin = coupled_linear
    W = machine.rotor.speed_rad_s
    prob, _ = machine_problem(machine, 0.0, force_model=fm, reduction="cb:40",
                              excitations=(Unbalance(),))  # fmt: skip
    red = with_film(prob.operator, machine, lin)
    F = red.project(unbalance_force(red.n_physical, machine.rotor.unbalances, W))
    Xr = steady_response(dynamic_stiffness(red, W), F)
    x0 = np.concatenate([Xr.real, (1j * W * Xr).real])
    rows = red.rows([red.dofs.index("u", "BRG1"), red.dofs.index("w", "BRG3")])
    O = np.hstack([rows, np.zeros_like(rows)])
    run = integrate(prob, 0.05, method="rk45", observe=O, x0=x0)
    t = run.solution.t
    expect = np.real((rows @ Xr)[None, :] * np.exp(1j * W * t)[:, None])
    err = np.abs(run.solution.y - expect).max(axis=0) / np.abs(rows @ Xr)
    assert err.max() < 5e-3
    assert run.solution.work.rejected_steps <= 2
    assert 500 <= run.solution.work.steps < 1000  # max step 1e-4 s, or the tolerance


@dataclass(frozen=True)
class CubicFilm:
    """A hardening film: the linear model plus ``−k3 (y − y₀)³`` on F_y and ``−kt3 (θ −
    θ_c)³``, ``−kt3 ψ³`` on the moments (a nonlinear model behind the same protocol, with
    its exact Jacobian, cheap enough for tests)."""

    base: LinearForceModel
    k3: float
    kt3: float = 0.0
    theta_c: float = 0.0
    name: str = "cubic"
    analytic_jacobian: bool = True

    def evaluate(self, states, speed_rad_s, *, jacobian=False):
        q = as_states(states)
        fb = self.base.evaluate(q, speed_rad_s, jacobian=jacobian)
        d = q[:, :3] - np.array([self.base.q0[0], self.theta_c, 0.0])
        k = np.array([self.k3, self.kt3, self.kt3])
        F = fb.forces - k * d**3
        J = None
        if jacobian:
            J = fb.jacobian.copy()
            J[:, [0, 1, 2], [0, 1, 2]] -= 3 * k * d**2
        return ForceBatch(F, fb.codes, fb.messages, fb.counters, J)


@pytest.fixture(scope="module")
def cubic_fm(linear_fm):
    # 1 % stiffening at 2 µm: k3 (2 µm)² = 0.01 k_yy
    return CubicFilm(linear_fm, 0.01 * linear_fm.K[0, 0] / (2e-6) ** 2)


def _axial_steady(machine, fm, reduction, amplitude_n, f_hz, duration_s, max_step_s):
    """Run from the linearized harmonic steady state of a small axial sine; returns the
    fitted and the FRF complex amplitudes of y."""
    prob, eq = machine_problem(machine, 0.0, force_model=fm, reduction=reduction,
                               excitations=(AxialSine(amplitude_n, f_hz, 0.0),))  # fmt: skip
    lin = bearing_linearization(machine, eq, force_model=fm)
    sys_r = with_film(prob.operator, machine, lin)
    w = 2 * np.pi * f_hz
    H = frf(sys_r, machine.axial_dof, machine.axial_dof, [f_hz]).H[0, 0]
    e = np.zeros(sys_r.n_physical)
    e[machine.axial_dof] = 1.0
    Xr = steady_response(dynamic_stiffness(sys_r, w), -1j * amplitude_n * sys_r.project(e))
    x0 = np.concatenate([Xr.real, (1j * w * Xr).real])
    run = integrate(prob, duration_s, method="etd4", max_step_s=max_step_s,
                    observe=prob.Cc[:1], x0=x0)  # fmt: skip
    assert run.solution.status is Status.OK, run.solution.message
    t = run.solution.t
    sel = t >= duration_s - 2.0 / f_hz  # the last two periods
    Xt = harmonic_fit(t[sel], run.solution.y[sel, 0], w)
    return Xt, -1j * amplitude_n * H, run


def test_small_axial_sine_on_a_nonlinear_film_matches_the_axial_frf(machine, cubic_fm):
    Xt, Xf, run = _axial_steady(machine, cubic_fm, "cb:40", 300.0, 16.0, 0.5, 1e-4)
    assert 1e-6 < abs(Xf) < 4e-6  # small: ~1 % nonlinear stiffening
    assert abs(Xt) / abs(Xf) == pytest.approx(1.0, abs=0.02)
    assert abs(np.degrees(np.angle(Xt / Xf))) < 2.0
    assert run.solution.work.rhs_evaluations == 5001  # etd4: one force call per step


@pytest.mark.slow
def test_small_axial_sine_with_the_reynolds_film_matches_the_axial_frf(machine):
    from solver.forces import ReynoldsForceModel

    fm = ReynoldsForceModel(machine.thrust)
    Xt, Xf, _ = _axial_steady(machine, fm, "cb:40", 300.0, 16.0, 0.2, 5e-4)
    assert abs(Xt) / abs(Xf) == pytest.approx(1.0, abs=0.02)
    assert abs(np.degrees(np.angle(Xt / Xf))) < 2.0


def test_linearly_implicit_exponential_method_holds_a_stiffening_film(machine, linear_fm,
                                                                      coupled_linear):  # fmt: skip
    """A film whose tilt stiffness grows ~1000-fold over the orbit (as near the clearance):
    the explicit exponential Adams method goes unstable at 1e-4 s, the linearly implicit one
    (the default) follows the adaptive Dormand–Prince reference."""
    eq = coupled_equilibrium(machine, 0.0, force_model=linear_fm)
    fm = CubicFilm(linear_fm, 0.01 * linear_fm.K[0, 0] / (2e-6) ** 2, 1.5e19, eq.theta_rad)
    exc = (Unbalance(), AxialSine(8e3, 16.0, 0.0))
    runs = {m: simulate(machine, 0.0, 0.05, force_model=fm, excitations=exc, method=m)
            for m in ("rk45", "etd4i", "etd4")}  # fmt: skip
    ref = runs["rk45"].record
    assert runs["rk45"].ok and runs["etd4i"].ok
    for ch in ("y_collar", "theta_collar", "psi_collar", "u_brg1", "fy_thrust"):
        x, y = ref.channel(ch), runs["etd4i"].record.channel(ch)
        assert np.abs(x - y).max() < 1e-2 * np.ptp(x), ch
    assert runs["etd4i"].counters["force_evaluations"] == 501  # one per step, Jacobian incl.
    explicit = runs["etd4"]
    th = explicit.record.channel("theta_collar")
    n = th.size
    assert not explicit.ok or np.abs(th - ref.channel("theta_collar")[:n]).max() > 0.1 * np.ptp(
        ref.channel("theta_collar")
    )


def _significant_peaks(record, t_start_s):
    """{(channel, label): (f, amplitude)} of the peaks ≥ 1 % of each channel's largest."""
    from solver.transient.analysis import analyse_record

    an = analyse_record(record, t_start_s=t_start_s,
                        channels=["y_collar", "theta_collar", "u_brg3", "w_brg1"])  # fmt: skip
    out = {}
    for ch, ls in an.spectra.items():
        top = max(lb.amplitude for lb in ls.labels)
        for lb in ls.labels:
            if lb.amplitude >= 0.01 * top and lb.freq_hz > 1.0:
                out[ch, lb.label] = (lb.freq_hz, lb.amplitude)
    return out


def _peak_changes(a, b):
    assert a.keys() == b.keys()
    return max(max(abs(b[k][1] / a[k][1] - 1), abs(b[k][0] / a[k][0] - 1)) for k in a)


def test_spectral_peaks_converge_under_halving_of_step_and_tolerances(machine, cubic_fm):
    """Issue 11 item 3 on a short nonlinear case: a hardening film driven near the axial
    resonance (harmonics 2ω, 3ω and intermodulation with the unbalance line). Halving the
    etd4i step or the rk45 tolerances moves every significant peak (≥ 1 % of its channel's
    largest) by < 0.5 % in amplitude and frequency, and the two independent integrators
    agree to the same 0.5 %."""
    exc = (Unbalance(), AxialSine(1.5e3, 16.0, 0.0))
    T, t0 = 0.3, 0.05  # a 4 Hz resolution window (start-up transient included: still a
    # deterministic spectrum whose peaks must converge)

    def peaks(**kw):
        res = simulate(machine, 0.0, T, force_model=cubic_fm, excitations=exc, **kw)
        assert res.ok, res.message
        return _significant_peaks(res.record, t0)

    ref = peaks(max_step_s=1e-4)
    labels = {lab for _, lab in ref}
    assert {"axial", "unbalance", "2axial"} <= labels  # a genuinely nonlinear response
    assert _peak_changes(ref, peaks(max_step_s=5e-5)) < 5e-3
    rk = peaks(method="rk45", rtol=1e-6, atol_m=1e-10)
    assert _peak_changes(rk, peaks(method="rk45", rtol=5e-7, atol_m=5e-11)) < 5e-3
    assert _peak_changes(ref, rk) < 5e-3


def test_craig_bampton_with_every_mode_integrates_as_the_full_model(machine, linear_fm):
    """CB with all 162 fixed-interface modes is an exact change of coordinates: the same
    run (unbalance + axial sine, linear film) on it and on the full 169-DOF model gives the
    same record."""
    from solver.reduction import craig_bampton, default_masters

    op = linear_system(machine.rotor, machine.rotor.speed_rad_s)
    masters = default_masters(machine)
    red = craig_bampton(op, masters, op.n_dof - len(masters))
    exc = (Unbalance(), AxialSine(2e3, 20.0, 0.0))
    runs = [simulate(machine, 0.0, 0.05, force_model=linear_fm, reduction=r, excitations=exc)
            for r in ("full", red)]  # fmt: skip
    assert all(r.ok for r in runs)
    assert runs[1].problem.static_residual < 1e-9  # no reduction error of the static line
    a, b = (r.record for r in runs)
    for ch in ("y_collar", "theta_collar", "psi_collar", "u_brg1", "w_brg3",
               "u_turbine_unbalance", "fy_thrust"):  # fmt: skip
        x, y = a.channel(ch), b.channel(ch)
        dyn = x - x[0]
        assert np.abs(y - x).max() <= 1e-6 * np.abs(dyn).max(), ch
    # the CB run's coordinates expand to the full run's physical DOFs (every node)
    xa, xb = runs[0].physical(), runs[1].physical()
    assert runs[1].coordinates.shape == (b.time_s.size, red.n_dof)
    dyn = xa - xa[0]
    assert np.abs((xb - xb[0]) - dyn).max() <= 1e-6 * np.abs(dyn).max()


# ------------------------------------------------------------------ stops, rest, records
def test_run_into_the_clearance_stops_with_the_domain_message_and_keeps_the_record(
    machine, linear_fm, tmp_path
):
    # a small sine at the axial natural frequency grows into the wall in a few periods
    mass = linear_system(machine.rotor).M[-1, -1]  # the axial DOF carries the whole rotor
    f_axial = math.sqrt(linear_fm.K[0, 0] / mass) / (2 * math.pi)
    res = simulate(machine, 0.0, 2.0, force_model=linear_fm,
                   excitations=(AxialSine(2e3, f_axial, 0.0),))  # fmt: skip
    assert res.status is Status.OUTSIDE_DOMAIN
    assert "outside the domain" in res.message and "t = " in res.message
    assert "collar y = " in res.message
    rec = res.record
    assert rec is not None and 3 / f_axial < rec.time_s[-1] <= res.t_final_s < 2.0
    y = rec.channel("y_collar")
    half = 0.5 * machine.thrust.clearance_m
    assert 100e-6 < np.abs(y).max() < half  # it got close to the wall and stopped there
    back = read_time_history(write_time_history(tmp_path / "stop.npz", rec))
    assert back.metadata["status"] == "outside_domain"
    np.testing.assert_array_equal(back.channel("y_collar"), y)


@pytest.mark.parametrize("reduction, correction", [("full", False), ("cb:40", True)])
def test_a_run_without_excitation_stays_at_its_equilibrium(machine, linear_fm, reduction,
                                                           correction):  # fmt: skip
    res = simulate(machine, 0.0, 0.2, force_model=linear_fm, reduction=reduction,
                   static_correction=correction)  # fmt: skip
    assert res.ok
    rec, eq = res.record, res.equilibrium
    assert rec.channel("y_collar")[0] == pytest.approx(eq.y_m, abs=1e-12)
    for ch in rec.channel_names:
        if ch.startswith(("u_", "w_", "y_")):
            x = rec.channel(ch)
            assert np.abs(x - x[0]).max() < 1e-11, ch  # m
    fy = rec.channel("fy_thrust")
    assert np.abs(fy + eq.load_n).max() < 1e-3  # N: F_s + F_y = 0 throughout


def test_interrupt_keeps_the_record_up_to_the_interrupt(machine, linear_fm):
    @dataclass
    class Interrupting:
        base: LinearForceModel
        after: int
        calls: int = 0
        name: str = "linear"

        def evaluate(self, states, speed_rad_s, *, jacobian=False):
            self.calls += 1
            if self.calls > self.after:
                raise KeyboardInterrupt
            return self.base.evaluate(states, speed_rad_s, jacobian=jacobian)

    fm = Interrupting(linear_fm, after=10**9)
    prob, _ = machine_problem(machine, 0.0, force_model=fm, excitations=(Unbalance(),))
    fm.after = fm.calls + 1 + 1000  # the Jacobian at s0, then 1000 steps
    run = integrate(prob, 1.0, method="etd4", observe=prob.Cc[:3])
    assert run.solution.status is Status.INTERRUPTED
    assert run.solution.t[-1] == pytest.approx(0.0995, abs=1e-4)
    assert run.solution.t.size == 200  # every 5th step of the 1000 at 1e-4 s


@pytest.mark.parametrize("method", ["etd4i", "rk45"])
def test_cancel_ends_the_run_as_interrupted_and_keeps_the_record(machine, linear_fm, method):
    """A cancel request set from outside (here by a callable counting its checks, and a
    threading.Event set from another thread) ends the run at that step: INTERRUPTED,
    'cancelled', and the samples up to there equal those of the uncancelled run."""
    import threading

    exc = (Unbalance(), AxialSine(2e3, 16.0, 0.0))
    full = simulate(machine, 0.0, 0.1, force_model=linear_fm, excitations=exc, method=method)
    assert full.ok
    checks = {"n": 0}

    def after_300_steps():
        checks["n"] += 1
        return checks["n"] > 300

    res = simulate(machine, 0.0, 0.1, force_model=linear_fm, excitations=exc, method=method,
                   cancel=after_300_steps)  # fmt: skip
    assert res.status is Status.INTERRUPTED and "cancelled at t = " in res.message
    rec = res.record
    assert rec is not None  # checked before every step try, rejected ones included
    assert res.counters["steps"] + res.counters["rejected_steps"] == 300
    # max step 1e-4 s: ≤ 300 steps reach ≤ 0.03 s (etd4i exactly 0.03 s)
    assert 0.02 < rec.time_s[-1] <= 0.03 + 1e-9
    n = rec.time_s.size
    np.testing.assert_allclose(rec.channel("y_collar"), full.record.channel("y_collar")[:n],
                               rtol=0, atol=1e-12)  # fmt: skip
    event = threading.Event()
    event.set()  # set before the start: nothing integrated, status still INTERRUPTED
    res0 = simulate(machine, 0.0, 0.1, force_model=linear_fm, excitations=exc, method=method,
                    cancel=event)  # fmt: skip
    assert res0.status is Status.INTERRUPTED and res0.t_final_s == 0.0
    with pytest.raises(TypeError, match="is_set"):
        simulate(machine, 0.0, 0.1, force_model=linear_fm, cancel=3)


def test_cancel_from_another_thread_stops_a_long_run(machine, linear_fm):
    import threading

    event = threading.Event()
    started = threading.Event()

    def progress(t):
        started.set()

    out = {}
    worker = threading.Thread(target=lambda: out.setdefault("res", simulate(
        machine, 0.0, 1000.0, force_model=linear_fm, excitations=(Unbalance(),),
        progress=progress, cancel=event)))  # fmt: skip
    worker.start()
    assert started.wait(300)  # the integration runs (busy machine: generous)
    event.set()
    worker.join(300)
    assert not worker.is_alive()
    res = out["res"]
    assert res.status is Status.INTERRUPTED and 0 < res.t_final_s < 1000.0
    assert res.record.time_s[-1] == pytest.approx(res.t_final_s, abs=1e-3)


# ------------------------------------------------------------------ excitations
def test_unbalance_loads_follow_the_harmonic_phasor_convention(machine):
    rotor = machine.rotor
    W = rotor.speed_rad_s
    op = linear_system(rotor)
    loads = Unbalance().loads(rotor, op.dofs, W, 1.0)
    t = np.linspace(0.0, 0.05, 17)
    F = unbalance_force(op.n_dof, rotor.unbalances, W)
    total = sum(np.outer(ld.vector, ld.signal(t)) for ld in loads)
    np.testing.assert_allclose(total, np.real(F[:, None] * np.exp(1j * W * t)[None, :]),
                               atol=1e-9 * np.abs(F).max())  # fmt: skip


def test_band_limited_noise_has_its_rms_band_and_seed():
    n = Noise(1e3, start_s=0.0, band_hz=(5.0, 120.0), seed=3, fade_s=0.0)
    op_dofs = linear_system(load_machine(default_model_path()).rotor).dofs
    (ld,) = n.loads(None, op_dofs, 377.0, 4.0)
    fs = 2000.0
    t = np.arange(int(4.0 * fs)) / fs
    s = ld.signal(t)
    assert math.sqrt(np.mean(s**2)) == pytest.approx(1e3, rel=0.02)
    P = np.abs(np.fft.rfft(s)) ** 2
    f = np.fft.rfftfreq(t.size, 1 / fs)
    outside = P[(f < 4.0) | (f > 125.0)].sum() / P.sum()
    assert outside < 1e-3
    (again,) = n.loads(None, op_dofs, 377.0, 4.0)
    np.testing.assert_array_equal(again.signal(t), s)
    assert np.all(AxialSine(1.0, 10.0, 0.3).loads(None, op_dofs, 0, 1)[0].signal(t[t < 0.3]) == 0)


def test_load_ramp_moves_the_collar_toward_the_new_load(machine, linear_fm):
    ramp = LoadRamp(0.0, -20e3, 0.02, 0.1)
    res = simulate(machine, 0.0, 0.15, force_model=linear_fm, excitations=(ramp,))
    assert res.ok
    rec = res.record
    sl = rec.channel("static_load")
    assert sl[0] == 0.0 and sl[-1] == pytest.approx(-20e3)
    y = rec.channel("y_collar")
    # the load pushes toward −y: the collar moves by about F / k_yy
    assert y[-1] - y[0] < -0.3 * 20e3 / linear_fm.K[0, 0]
    assert rec.metadata["static_load_n"] == 0.0
    with pytest.raises(ValueError, match="ramp starts"):
        simulate(machine, -5e3, 0.1, force_model=linear_fm, excitations=(ramp,))


def test_thrust_damping_switch_is_refused_by_models_without_it(machine):
    with pytest.raises(ValueError, match="cannot switch off the thrust damping"):
        force_model_options("linear", damping=False)
    assert force_model_options("linear", damping=True) == {}
    assert force_model_options("interpolator", damping=False) == {"damping": False}


def test_reduced_operator_names_and_errors(machine):
    assert reduced_operator(machine, "full", machine.rotor.speed_rad_s).name == "full"
    assert reduced_operator(machine, "cb:20", machine.rotor.speed_rad_s).name == "cb:20"
    with pytest.raises(ValueError, match="unknown reduction"):
        reduced_operator(machine, "guyan", machine.rotor.speed_rad_s)


# ------------------------------------------------------------------ CLI
def test_cli_simulate_writes_a_record_that_ssv_spectrum_labels(tmp_path, capsys):
    out = tmp_path / "run.npz"
    rc = main(["simulate", "--load-kn", "0", "--duration-s", "1.0", "--force-model", "linear",
               "--reduction", "cb:40", "--axial-sine", "2.5@20@0", "--out", str(out),
               "--json", "--no-progress"])  # fmt: skip
    assert rc == 0
    js = json.loads(capsys.readouterr().out)
    assert js["status"] == "ok" and js["file"] == str(out)
    assert js["simulated_s"] == pytest.approx(1.0)
    assert js["steps"] == 10000 and js["rejected_steps"] == 0
    assert js["force_evaluations"] == 10001
    for ch in (
        "y_collar",
        "theta_collar",
        "psi_collar",
        "u_brg1",
        "w_brg4",
        "u_turbine_unbalance",
        "fy_thrust",
        "mx_thrust",
        "mz_thrust",
        "f_axial",
    ):
        assert ch in js["channels"]  # fmt: skip
    rec = read_time_history(out)
    assert rec.fs_hz == pytest.approx(2000.0)
    assert rec.metadata["excitation_hz"] == {"unbalance": pytest.approx(60.0), "axial": 20.0}
    assert rec.metadata["reduction"] == "cb:40" and rec.metadata["force_model"] == "linear"
    rc = main(["spectrum", str(out), "--channel", "u_brg1", "--channel", "y_collar",
               "--t-start", "0.5", "--json"])  # fmt: skip
    assert rc == 0
    spec = json.loads(capsys.readouterr().out)
    labels = {ch["name"]: {p["label"] for p in ch["peaks"]} for ch in spec["channels"]}
    assert "unbalance" in labels["u_brg1"]
    assert "axial" in labels["y_collar"]


def test_cli_simulate_defaults_to_the_similarity_surrogate_and_plots_the_figure_set(
    tmp_path, capsys, monkeypatch
):
    """The default force model is the fast similarity surrogate (not Reynolds in the loop);
    --plot writes the figure set of docs/reference_cases.md (here with the linear film)."""
    from solver.cli.main import build_parser

    args = build_parser().parse_args(["simulate", "--load-kn", "0", "--duration-s", "1"])
    assert args.force_model == "similarity"
    out, figs = tmp_path / "run.npz", tmp_path / "figs"
    rc = main(["simulate", "--load-kn", "0", "--duration-s", "1.1", "--force-model", "linear",
               "--axial-sine", "2.5@20@0.1", "--out", str(out), "--plot", str(figs),
               "--json", "--no-progress"])  # fmt: skip
    assert rc == 0
    js = json.loads(capsys.readouterr().out)
    names = {p.rsplit("/", 1)[-1] for p in js["plots"]}
    assert names == {
        f"simulate_{n}.png"
        for n in (
            "collar",
            "journals",
            "orbits",
            "spectrum_y_collar",
            "spectrum_u_brg3",
            "spectrogram",
        )
    }
    for p in js["plots"]:
        assert 5e3 < (tmp_path / "figs" / p.rsplit("/", 1)[-1]).stat().st_size < 400e3


def test_record_analysis_reads_tones_and_noise_frf_of_a_synthetic_record():
    """analyse_record on a record with known content: the steady window opens 1 s after the
    last excitation start, the flat-top spectrum reads each tone's amplitude (< 0.1 %), the
    labels name them, and the H1 of a known linear filter of the noise input is recovered."""
    from scipy.signal import lfilter

    from solver.signals import TimeHistory
    from solver.transient.analysis import analyse_record

    fs, T = 2000.0, 5.5
    t = np.arange(int(T * fs) + 1) / fs
    y = 3e-6 * np.sin(2 * np.pi * 16 * t) + 1e-6 * np.cos(2 * np.pi * 60 * t) \
        + 2e-7 * np.sin(2 * np.pi * 32 * t)  # fmt: skip
    meta = {
        "excitation_hz": {"axial": 16.0, "unbalance": 60.0},
        "excitations": ["unbalance (model)", "axial sine 1 kN at 16 Hz from 0.5 s"],
    }
    rec = TimeHistory.from_channels(t, {"y_collar": y}, {"y_collar": "m"}, meta)
    an = analyse_record(rec)
    assert an.t_start_s == pytest.approx(1.5)
    for label, amp in (("axial", 3e-6), ("unbalance", 1e-6), ("2axial", 2e-7)):
        f, a = an.peak("y_collar", label)
        assert a == pytest.approx(amp, rel=1e-3), label
    rng = np.random.default_rng(0)
    x = rng.standard_normal(t.size) * (t >= 1.0)
    b, a_ = [0.5, 0.3], [1.0, -0.2]  # y = H(z) x, H known
    yn = lfilter(b, a_, x) * 1e-9
    meta = {"excitations": ["axial noise 5 kN RMS, 5-120 Hz, from 1 s, seed 0"]}
    rec = TimeHistory.from_channels(t, {"f_axial": x, "y_collar": yn},
                                    {"f_axial": "N", "y_collar": "m"}, meta)  # fmt: skip
    an = analyse_record(rec)
    assert an.frf_input == "f_axial" and an.spectra == {}
    z = np.exp(-2j * np.pi * an.frf.freq_hz / fs)
    H = 1e-9 * (b[0] + b[1] * z) / (a_[0] + a_[1] * z)
    sel = (an.frf.freq_hz > 5) & (an.frf.freq_hz < 120)
    k = an.frf_outputs.index("y_collar")
    assert np.abs(an.frf.h[k, sel] / H[sel] - 1).max() < 0.02


def test_cli_simulate_option_errors(tmp_path, capsys):
    from solver.cli.simulate import METHOD_NAMES
    from solver.transient import METHODS

    assert set(METHOD_NAMES) == {"auto", *METHODS}
    base = ["simulate", "--duration-s", "0.1", "--force-model", "linear", "--no-progress",
            "--out", str(tmp_path / "x.npz")]  # fmt: skip
    assert main([*base, "--load-kn", "0", "--no-thrust-damping"]) == 2
    assert "cannot switch off the thrust damping" in capsys.readouterr().err
    assert main(base) == 2
    assert "--load-kn is required" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([*base, "--load-kn", "0", "--axial-sine", "14"])


def test_the_python_example_of_docs_simulation_runs(tmp_path, monkeypatch):
    from pathlib import Path

    text = (Path(__file__).parents[1] / "docs" / "simulation.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs/simulation.md", "exec"), {})
    rec = read_time_history(tmp_path / "run.npz")
    assert rec.metadata["excitation_hz"]["axial"] == 20.0


def test_interpolator_run_records_the_film_and_switches_its_damping_off(machine):
    from solver.forces import make_force_model

    try:
        fm = make_force_model("interpolator", machine.thrust,
                              **force_model_options("interpolator", damping=False))  # fmt: skip
    except (ValueError, OSError) as exc:  # the surrogate file is built offline
        pytest.skip(f"no interpolator file: {exc}")
    assert fm.damping is None
    res = simulate(machine, 0.0, 0.1, force_model=fm, excitations=(AxialSine(7e3, 30.0, 0.0),),
                   metadata={"thrust_damping": False})  # fmt: skip
    assert res.ok, res.message
    rec = res.record
    h = rec.channel("min_film")
    assert np.all((h > machine.thrust.failure_film_m) & (h < machine.thrust.clearance_m))
    assert rec.metadata["thrust_damping"] is False
