"""Fast Reynolds (issue 10): the lane kernels give the answers of the previous (LAPACK, one
pad at a time) solver; warm starts along a trajectory give the cold answers with less work;
the exact linearization agrees with the central differences; the kernels work without a
writable cache."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import lapack

from solver import _jit
from solver._blas import single_thread_blas
from solver.paths import default_model_path
from solver.thrust import evaluate, film, linearize, load_thrust_bearing, pad, static_equilibrium
from solver.thrust import reynolds as rey
from solver.thrust.bearing import TILT_GRADIENT_REUSE, WarmStart, side_grid

OMEGA = 3600 * 2 * math.pi / 60
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def spec():
    return load_thrust_bearing(default_model_path())


def barrel_states(n, seed):
    """Random states of the feasible barrel (SPEC §3), velocities over their full ranges."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        y = rng.uniform(-160e-6, 160e-6)
        th, ps = rng.uniform(-2e-4, 2e-4, 2)
        if 175e-6 - abs(y) - 0.2 * math.hypot(th, ps) <= 5e-6:
            continue
        rates = rng.uniform(-1, 1, 3) * [0.4, 0.15, 0.15]
        out.append([y, th, ps, *rates])
    return np.array(out)


def whirl(n, dt=1e-4, y0=-50e-6, a=10e-6, f_axial=15.0, tilt=5e-5):
    """A smooth trajectory: axial oscillation at f_axial plus a forward tilt whirl at the
    running speed, sampled every dt (rates consistent with the positions)."""
    t = np.arange(n) * dt
    wa = 2 * math.pi * f_axial
    c, s = np.cos(OMEGA * t), np.sin(OMEGA * t)
    return np.column_stack(
        [y0 + a * np.sin(wa * t), tilt * c, tilt * s,
         a * wa * np.cos(wa * t), -tilt * OMEGA * s, tilt * OMEGA * c]
    )  # fmt: skip


# ---------------------------------------------------------------------------------------
# Frozen copy of the previous solver (solver/thrust/pad.py and reynolds.py before issue 10:
# numpy assembly, one LAPACK dpbtrf/dpbtrs per pad), for the equality check only.
_LCP_TOL, _BETA_TOL, _FREEZE_TOL, _UNLOADED = 1e-12, 1e-5, 1e-3, 1e-12


def _ref_plane(h0, g_xi, g_eta, xi, eta):
    e = (slice(None),) + (None,) * np.ndim(xi)
    return h0[e] + g_xi[e] * xi + g_eta[e] * eta


def _ref_apply(a_r, a_t, p):
    pp = np.pad(p, ((0, 0), (1, 1), (1, 1)))
    fr = a_r * (pp[:, 1:-1, 1:] - pp[:, 1:-1, :-1])
    ft = a_t * (pp[:, 1:, 1:-1] - pp[:, :-1, 1:-1])
    return -(fr[:, :, 1:] - fr[:, :, :-1]) - (ft[:, 1:, :] - ft[:, :-1, :])


def _ref_factor_solve(a_r, a_t, act, rhs_list):
    P, m, q = a_r.shape[0], a_r.shape[1], a_t.shape[2]
    ab = np.zeros((P, m, q, q + 1))
    diag = a_r[:, :, :-1] + a_r[:, :, 1:] + a_t[:, :-1, :] + a_t[:, 1:, :]
    ab[:, :, 1:, q - 1] = -a_r[:, :, 1:-1]
    ab[:, 1:, :, 0] = -a_t[:, 1:-1, :]
    ab[..., q] = np.where(act, 1.0, diag)
    left, up = act.copy(), act.copy()
    left[:, :, 1:] |= act[:, :, :-1]
    up[:, 1:, :] |= act[:, :-1, :]
    ab[..., q - 1] *= ~left
    ab[..., 0] *= ~up
    ab = ab.reshape(P, m * q, q + 1)
    outs = [np.empty((P, m * q)) for _ in rhs_list]
    for k in range(P):
        c, info = lapack.dpbtrf(ab[k].T, lower=0)
        assert info == 0
        for rhs, out in zip(rhs_list, outs, strict=True):
            out[k] = lapack.dpbtrs(c, np.where(act[k], 0.0, rhs[k]).ravel(), lower=0)[0]
    return [o.reshape(P, m, q) for o in outs]


def ref_solve_pads(grid, planes, omega, mu_of_frac, beta=None):
    """The previous ``pad.solve_pads`` (tilt equilibrium, no fields), verbatim in logic."""
    h0, g_xi, g_eta, h0d, g_xid, g_etad = (np.asarray(a, dtype=float) for a in planes)
    P = h0.shape[0]
    mu_rf, mu_tf = (np.asarray(mu_of_frac(f)) for f in (grid.theta_frac_rf, grid.theta_frac_tf))
    hc = _ref_plane(h0, g_xi, g_eta, grid.xi, grid.eta).reshape(P, -1)
    eta = grid.eta.ravel()
    r_m = 0.5 * (grid.r_inner_m + grid.r_outer_m)
    h_piv = h0 + g_xi * r_m
    room = hc - 0.01 * np.abs(h_piv)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        hi = np.where(eta < 0, room / -eta, np.inf).min(axis=1)
        lo = np.where(eta > 0, -room / eta, -np.inf).max(axis=1)
    on_line = np.abs(eta) < 1e-14 * grid.r_outer_m
    ok = (room[:, on_line] > 0).all(axis=1) & (lo < hi)
    if beta is None:
        beta = ref_aligned_factor(grid, mu_of_frac) * h_piv / grid.r_outer_m
    beta = np.array(beta, dtype=float, copy=True).reshape(P)
    scale = np.abs(h_piv) / (r_m * grid.arc_rad)
    beta = np.clip(beta, np.where(ok, lo, beta), np.where(ok, hi, beta))
    inside = ok & (beta > lo) & (beta < hi)
    beta = np.where(ok & ~inside, 0.5 * (lo + hi), beta)
    br_lo, br_hi = lo.copy(), hi.copy()
    wgt, xi_i, eta_i = grid.weight, grid.interior(grid.xi), grid.interior(grid.eta)
    act_all = np.zeros((P,) + grid.shape, bool)
    load, s_xi, s_eta = np.zeros(P), np.zeros(P), np.zeros(P)
    conv = np.zeros(P, bool)
    iters = np.zeros(P, int)
    todo = np.flatnonzero(ok)
    for _ in range(40):
        if todo.size == 0:
            break
        u = todo
        ge = g_eta[u] + beta[u]
        h_rf = _ref_plane(h0[u], g_xi[u], ge, grid.xi_rf, grid.eta_rf)
        h_tf = _ref_plane(h0[u], g_xi[u], ge, grid.xi_tf, grid.eta_tf)
        hdot = _ref_plane(h0d[u], g_xid[u], g_etad[u], xi_i, eta_i)
        a_r = (h_rf**3 / (12.0 * mu_rf)) * grid.g_r
        a_t = (h_tf**3 / (12.0 * mu_tf)) * grid.g_t
        b = -omega * grid.couette * (h_tf[:, 1:, :] - h_tf[:, :-1, :]) - hdot * wgt
        act = act_all[u]
        db = -omega * grid.couette * (grid.eta_tf[1:, :] - grid.eta_tf[:-1, :])
        (p,) = _ref_factor_solve(a_r, a_t, act, [b])
        w_mult = _ref_apply(a_r, a_t, p) - b
        ps = np.abs(p).reshape(u.size, -1).max(axis=1)[:, None, None] + 1e-300
        ws = np.abs(b).reshape(u.size, -1).max(axis=1)[:, None, None] + 1e-300
        new_act = np.where(act, w_mult > -_LCP_TOL * ws, p < -_LCP_TOL * ps)
        same = (new_act == act).reshape(u.size, -1).all(axis=1)
        pw = p * wgt
        W = pw.reshape(u.size, -1).sum(axis=1)
        M = (pw * eta_i).reshape(u.size, -1).sum(axis=1)
        iters[u] += 1
        rhs2 = db - _ref_apply(3.0 * a_r / h_rf * grid.eta_rf, 3.0 * a_t / h_tf * grid.eta_tf, p)
        (dp,) = _ref_factor_solve(a_r, a_t, act, [rhs2])
        dM = (dp * wgt * eta_i).reshape(u.size, -1).sum(axis=1)
        unloaded = same & (W <= _UNLOADED)
        br_lo[u] = np.where(same & (M > 0), np.maximum(br_lo[u], beta[u]), br_lo[u])
        br_hi[u] = np.where(same & (M < 0), np.minimum(br_hi[u], beta[u]), br_hi[u])
        with np.errstate(divide="ignore", invalid="ignore"):
            step = -M / dM
        good = np.isfinite(step) & (dM < 0)
        step = np.where(good, step, 0.0)
        done = (same & good & (np.abs(step) <= _BETA_TOL * scale[u])) | unloaded
        new = beta[u] + step
        lo_u, hi_u = br_lo[u], br_hi[u]
        new = np.where(new <= lo_u, 0.5 * (beta[u] + lo_u), new)
        new = np.where(new >= hi_u, 0.5 * (beta[u] + hi_u), new)
        new = np.where(good, new, 0.5 * (lo_u + hi_u))
        new = np.where(~same & (np.abs(step) <= _FREEZE_TOL * scale[u]), beta[u], new)
        corr = np.where(done & ~unloaded, step, 0.0)
        keep = done[:, None, None]
        pa = np.where(keep, p + corr[:, None, None] * dp, p)
        act_all[u] = np.where(keep, act, new_act)
        pw = pa * wgt
        load[u] = pw.reshape(u.size, -1).sum(axis=1)
        s_xi[u] = (pw * xi_i).reshape(u.size, -1).sum(axis=1)
        s_eta[u] = (pw * eta_i).reshape(u.size, -1).sum(axis=1)
        beta[u] = np.where(done, beta[u] + corr, new)
        conv[u] = done
        todo = u[~done]
    return beta, load, s_xi, s_eta, conv & ok


def ref_aligned_factor(grid, mu_of_frac, _cache={}):  # noqa: B006 (a test-local memo)
    key = (id(grid), mu_of_frac)
    if key not in _cache:
        h = np.array([1e-4])
        r_m = 0.5 * (grid.r_inner_m + grid.r_outer_m)
        eta_l = r_m * np.sin(grid.pivot_fraction * grid.arc_rad)
        eta_t = -r_m * np.sin((1.0 - grid.pivot_fraction) * grid.arc_rad)
        z = np.zeros(1)
        guess = h / (eta_l - 2 * eta_t)
        beta = ref_solve_pads(grid, (h, z, z, z, z, z), 100.0, mu_of_frac, guess)[0]
        _cache[key] = float(beta[0] * grid.r_outer_m / h[0])
    return _cache[key]


def ref_evaluate(spec, state):
    """(forces (3,), tilts (n_pads,), every pad converged) of the previous solver."""
    tot, tilts, conv = np.zeros(3), [], []
    with single_thread_blas():
        for side in spec.sides:
            planes = film.pad_planes(side, spec.clearance_m, np.asarray(state, float))  # (n,)
            grid = side_grid(spec, side)
            beta, w, sx, se, ok = ref_solve_pads(grid, planes, OMEGA, spec.oil.viscosity_along_arc)
            tot += film.collar_loads(side, w, sx, se)
            tilts.append(beta)
            conv.append(ok)
    return tot, np.concatenate(tilts), bool(np.all(np.concatenate(conv)))


# ---------------------------------------------------------------------------------------


def test_lane_cholesky_solves_like_lapack_and_refuses_an_indefinite_matrix():
    g = rey.pad_grid(0.14, 0.2, math.radians(29.7), 0.6, 20, 30)
    rng = np.random.default_rng(5)
    P = 5
    h0 = 60e-6 * (1 + 0.5 * rng.random(P))
    ge = 8e-4 * (1 + 0.2 * rng.random(P))
    h_rf = rey.plane(h0, 1e-4 * rng.standard_normal(P), ge, g.xi_rf, g.eta_rf)
    h_tf = rey.plane(h0, 1e-4 * rng.standard_normal(P), ge, g.xi_tf, g.eta_tf)
    a_r, a_t = rey.conductances(g, h_rf, h_tf, 0.017, 0.017)
    active = rng.random((P,) + g.shape) < 0.2
    ab = rey.banded_upper(a_r, a_t, active)
    b = rng.standard_normal((P,) + g.shape)
    x = rey.BandedCholesky(ab).solve(b)
    with single_thread_blas():
        for k in range(P):
            c, info = lapack.dpbtrf(ab[k].T, lower=0)
            ref = lapack.dpbtrs(c, b[k].ravel(), lower=0)[0]
            assert np.allclose(x[k].ravel(), ref, rtol=1e-11, atol=1e-13 * np.abs(ref).max())
    ab[2, 7, -1] = -1.0  # a negative pivot
    with pytest.raises(np.linalg.LinAlgError):
        rey.BandedCholesky(ab)


@pytest.mark.parametrize("lanes", [5, 8, rey.TWO_COLUMN_MIN_LANES + 7, 32])
@pytest.mark.parametrize("n_r, n_t", [(2, 2), (2, 6), (4, 3), (4, 4), (5, 4), (7, 3)])
def test_lane_cholesky_on_odd_and_even_sizes_with_two_right_hand_sides(n_r, n_t, lanes):
    """Every lane Cholesky variant (one column per pass; two columns per pass for wide
    batches; left-looking blocks of 8 lanes for multiples of 8, issue 10) and the blocked
    substitutions: odd and even unknown counts, bandwidth 1, the five-point path with
    stale band entries (a reused work buffer) and two fused right-hand sides, against
    LAPACK's dpbtrf/dpbtrs per pad."""
    g = rey.pad_grid(0.14, 0.2, math.radians(29.7), 0.6, n_r, n_t)
    rng = np.random.default_rng(n_r * 10 + n_t)
    P, (m, q) = lanes, g.shape
    h0, g_xi, g_eta = 60e-6 * (1 + rng.random(P)), 1e-4 * rng.random(P), 8e-4 * (1 + rng.random(P))
    h_rf = rey.plane(h0, g_xi, g_eta, g.xi_rf, g.eta_rf)
    h_tf = rey.plane(h0, g_xi, g_eta, g.xi_tf, g.eta_tf)
    a_r, a_t = rey.conductances(g, h_rf, h_tf, 0.017, 0.017)
    active = rng.random((P, m, q)) < 0.25
    C = np.full((m * q, q + 1, P), 7.0)  # stale entries: five_point must not read them
    lanes = [np.ascontiguousarray(np.moveaxis(a, 0, -1)) for a in (a_r, a_t, active)]
    rey.band_lanes(*lanes, C)
    b = rng.standard_normal((m * q, 2, P))
    x = b.copy()
    assert rey.cholesky_lanes(C, x, True)
    rey.backward_lanes(C, x)
    ab = rey.banded_upper(a_r, a_t, active)
    with single_thread_blas():
        for k in range(P):
            c, info = lapack.dpbtrf(ab[k].T, lower=0)
            assert info == 0
            ref = lapack.dpbtrs(c, b[:, :, k], lower=0)[0]
            assert np.allclose(x[:, :, k], ref, rtol=1e-12, atol=1e-13 * np.abs(ref).max())


@pytest.mark.parametrize("n_r, n_t", [(2, 3), (4, 4), (5, 7), (20, 30)])
def test_blocked_lane_cholesky_is_bitwise_the_one_column_kernel(n_r, n_t):
    """The register-blocked kernels (multiples of 8 lanes) do the one-column kernel's and
    the column-oriented substitutions' operations in the same order: the same bits."""
    m, q = n_t - 1, n_r - 1
    rng = np.random.default_rng(n_r + n_t)
    P = 16
    a_r, a_t = rng.uniform(1, 2, (m, q + 1, P)), rng.uniform(1, 2, (m + 1, q, P))
    C0 = np.full((m * q, q + 1, P), 7.0)
    rey.band_lanes(a_r, a_t, rng.random((m, q, P)) < 0.2, C0)
    b = rng.standard_normal((m * q, 2, P))
    C1, x1, C2, x2 = C0.copy(), b.copy(), C0.copy(), b.copy()
    assert rey.cholesky_lanes(C1, x1, True) and rey._cholesky_one(C2, x2, True)  # blocked
    assert np.array_equal(C1, C2) and np.array_equal(x1, x2)
    # the right-hand sides where they lie (cholesky_rows): two fields 3 fields apart
    C3, buf = C0.copy(), np.zeros((4, m * q, P))
    buf[0], buf[3] = b[:, 0], b[:, 1]
    assert rey.cholesky_rows(C3, buf.reshape(-1), 2, 3 * m * q * P, True)
    assert np.array_equal(C3, C2) and np.array_equal(buf[[0, 3]], x2.transpose(1, 0, 2))
    rey.backward_rows(C3, buf.reshape(-1), 2, 3 * m * q * P)
    rey.backward_lanes(C1, x1)
    for k in range(m * q - 1, -1, -1):  # the column-oriented backward substitution
        for t in range(1, min(q, m * q - 1 - k) + 1):
            x2[k] -= C2[k, t] * x2[k + t]
        x2[k] *= C2[k, 0]
    assert np.array_equal(x1, x2) and np.array_equal(buf[[0, 3]], x2.transpose(1, 0, 2))
    y1, y2 = b.copy(), b.copy()
    rey.forward_lanes(C1, y1)
    y3 = b.transpose(1, 0, 2).copy()
    rey.forward_rows(C1, y3.reshape(-1), 2, m * q * P)
    for k in range(m * q):  # the column-oriented forward substitution
        y2[k] *= C2[k, 0]
        for t in range(1, min(q, m * q - 1 - k) + 1):
            y2[k + t] -= C2[k, t] * y2[k]
    assert np.array_equal(y1, y2) and np.array_equal(y3, y2.transpose(1, 0, 2))


@pytest.fixture(params=["compiled", "numpy"])
def path(request):
    """Both kernel paths (:mod:`solver._jit`): the numba lane kernels and their numpy twin."""
    _jit.set_mode(request.param)
    yield request.param
    _jit.set_mode(None)


def test_same_answers_as_the_previous_solver_on_random_barrel_states(spec, path):
    """Forces, moments and every pad tilt within 1e-6 (measured: ~1e-12) of the frozen
    previous implementation, with the same status, across the barrel and the velocity
    ranges; the work (Newton sweeps) is the same algorithm's. Both kernel paths."""
    for state in barrel_states(10, seed=11):
        forces, tilts, ok = ref_evaluate(spec, state)
        r = evaluate(spec, state, OMEGA)
        assert ok == bool(np.all(r.pad_converged))
        if not ok:
            continue
        assert np.allclose(r.forces, forces, rtol=1e-6, atol=1e-9), (state, r.forces, forces)
        assert np.allclose(r.tilt_rad, tilts, rtol=1e-6, atol=0), state


def test_warm_start_along_a_trajectory_gives_the_cold_answers_with_less_work(spec, path):
    traj = whirl(14)
    cold = [evaluate(spec, s, OMEGA) for s in traj]
    warm, r = [], None
    for s in traj:
        r = evaluate(spec, s, OMEGA, warm=None if r is None else r.warm)
        warm.append(r)
    for w, c in zip(warm, cold, strict=True):
        assert w.status == c.status == "ok"
        assert np.allclose(w.forces, c.forces, rtol=1e-6, atol=0)
        assert np.allclose(w.tilt_rad, c.tilt_rad, rtol=1e-6, atol=0)
    n_cold = sum(c.newton_iterations for c in cold[2:])
    n_warm = sum(w.newton_iterations for w in warm[2:])
    # from the third state on the tilt predictor is available: one sweep per pad
    assert all(w.newton_iterations == spec.n_pads for w in warm[2:])
    assert n_warm < 0.5 * n_cold
    assert sum(w.reynolds_solves for w in warm) < sum(c.reynolds_solves for c in cold)


def test_tilt_gradient_is_reused_for_a_few_states_and_renewed_after_a_second_sweep(spec):
    """Along a trajectory the predictor's gradient is computed at every
    TILT_GRADIENT_REUSE-th warm state and reused in between (ages 0, 1, ...); the answers
    are those of a fresh gradient at every state (both converge to the Newton tolerance)
    with one sweep per pad; a state that needs a second sweep (a jump) renews it at once."""
    traj = whirl(2 + 2 * TILT_GRADIENT_REUSE)
    r, ages, runs = None, [], []
    for s in traj:
        prev = r
        r = evaluate(spec, s, OMEGA, warm=None if r is None else r.warm)
        ages.append(r.warm.gradient_age)
        if prev is not None and 0 < r.warm.gradient_age < TILT_GRADIENT_REUSE:  # reused
            assert r.warm.tilt_gradient is prev.warm.tilt_gradient
        runs.append(r)
    n = TILT_GRADIENT_REUSE
    # cold (no predictor yet), then the first warm state (a zero predictor: more sweeps,
    # so renewed at once), then fresh every n-th state
    assert ages == [n, n] + list(range(n)) * 2, ages
    assert all(x.reynolds_solves == spec.n_pads for x in runs[2:])
    fresh, r = [], None  # a fresh gradient at every state (the previous behaviour)
    for s in traj:
        w = None if r is None else r.warm
        if w is not None:
            w = WarmStart(w.tilt_rad, w.cavitated, w.planes, w.tilt_gradient, n)
        r = evaluate(spec, s, OMEGA, warm=w)
        fresh.append(r)
    for a, b in zip(runs, fresh, strict=True):
        assert np.allclose(a.forces, b.forces, rtol=1e-9, atol=0)
        assert np.allclose(a.tilt_rad, b.tilt_rad, rtol=1e-9, atol=0)
    assert any(not np.array_equal(a.warm.tilt_gradient, b.warm.tilt_gradient)
               for a, b in zip(runs, fresh, strict=True))  # fmt: skip
    # a jump: more than one sweep, so the next state computes a fresh gradient
    far = traj[3] + np.array([20e-6, 4e-5, -3e-5, 0.05, 0.02, -0.02])
    j = evaluate(spec, far, OMEGA, warm=runs[3].warm)
    assert runs[3].warm.gradient_age > 0 and j.reynolds_solves > spec.n_pads
    assert j.warm.gradient_age == n
    assert evaluate(spec, far, OMEGA, warm=j.warm).warm.gradient_age == 0


def test_tilt_predictor_is_first_order(spec):
    """The warm start's predicted tilts err by O(d^2): halving the state step quarters the
    error (their base error, starting from the old tilts, only halves)."""
    s0 = np.array([-40e-6, 6e-5, -3e-5, 0.02, 0.01, -0.02])
    r0 = evaluate(spec, s0, OMEGA, warm=evaluate(spec, s0, OMEGA).warm)
    d = np.array([2e-7, 3e-7, 2e-7, 1e-3, 5e-4, 5e-4])
    errs = []
    for f in (1.0, 0.5):
        s1 = s0 + f * d
        exact = evaluate(spec, s1, OMEGA).tilt_rad
        planes = np.concatenate(
            [np.stack(film.pad_planes(sd, spec.clearance_m, s1), axis=1)
             for sd in spec.sides]
        )  # fmt: skip
        errs.append(np.abs(r0.warm.predicted_tilts(planes) - exact).max())
    assert errs[1] < 0.35 * errs[0]


def test_warm_start_is_frozen_and_checked(spec):
    r = evaluate(spec, [0.0, 5e-5, 0.0], OMEGA)
    assert isinstance(r.warm, WarmStart)
    with pytest.raises(ValueError):
        r.warm.tilt_rad[0] = 0.0
    with pytest.raises(ValueError, match="either beta0 or warm"):
        evaluate(spec, [0.0, 0, 0], OMEGA, beta0=r.tilt_rad, warm=r.warm)
    coarse = spec.with_grid(10, 15)
    with pytest.raises(ValueError, match="warm start"):
        evaluate(coarse, [0.0, 0, 0], OMEGA, warm=r.warm)


def test_evaluate_fast_path_is_the_per_side_assembly(spec):
    """evaluate() solves all pads as one set with a cached layout (issue 10); along a warm
    trajectory (and cold, with fields) its planes, tilts, loads, cavitated sets, tilt
    predictor and collar loads are those of the per-side route (film.pad_planes per side,
    pad.solve_pad_sets, film.collar_loads) to 1e-13; result arrays are independent of the
    warm start and of the next call's."""
    nd = spec.direct.n_pads
    grids = [side_grid(spec, sd) for sd in spec.sides]
    mu = spec.oil.viscosity_along_arc
    r = None
    for k, s in enumerate(whirl(5)):
        warm = r.warm if r is not None else None
        r = evaluate(spec, s, OMEGA, warm=warm, fields=k == 4)
        planes = [film.pad_planes(sd, spec.clearance_m, s) for sd in spec.sides]
        stacked = np.concatenate([np.stack(pl, axis=1) for pl in planes])
        assert np.array_equal(r.warm.planes, stacked)
        betas = actives = None
        fresh = warm is not None and warm.gradient_age + 1 >= TILT_GRADIENT_REUSE
        if warm is not None:
            b = warm.predicted_tilts(stacked)
            betas, actives = (b[:nd], b[nd:]), (warm.cavitated[:nd], warm.cavitated[nd:])
        sols = pad.solve_pad_sets(grids, planes, OMEGA, mu, betas=betas, actives=actives,
                                  tilt_gradient=fresh, fields=k == 4)  # fmt: skip
        tot = sum(np.array(film.collar_loads(sd, o.load_n, o.s_xi, o.s_eta))
                  for sd, o in zip(spec.sides, sols, strict=True))  # fmt: skip
        cat = lambda name, sols=sols: np.concatenate([getattr(o, name) for o in sols])  # noqa: E731
        assert np.allclose(r.forces, tot, rtol=1e-13, atol=0)
        for got, name in [(r.tilt_rad, "beta"), (r.load_n, "load_n"),
                          (r.pivot_moment_nm, "s_eta"), (r.pad_min_film_m, "min_film_m"),
                          (r.pivot_film_m, "pivot_film_m")]:  # fmt: skip
            assert np.allclose(got, cat(name), rtol=1e-13, atol=1e-300), name
        assert np.array_equal(r.warm.cavitated, cat("active"))
        if fresh:
            assert np.allclose(r.warm.tilt_gradient, cat("tilt_gradient"), rtol=1e-13, atol=0)
        elif warm is not None:  # reused (TILT_GRADIENT_REUSE)
            assert np.array_equal(r.warm.tilt_gradient, warm.tilt_gradient)
        else:
            assert not r.warm.tilt_gradient.any()
        assert r.reynolds_solves == r.newton_iterations == sum(o.solves for o in sols)
        assert r.pad_side == ("direct",) * nd + ("reverse",) * spec.reverse.n_pads
        assert np.array_equal(r.pad_index, np.r_[np.arange(nd), np.arange(spec.reverse.n_pads)])
    for f, o in zip(r.fields, sols, strict=True):
        assert np.allclose(f.pressure_pa, o.pressure, rtol=1e-13, atol=0)
        assert np.array_equal(f.cavitated, o.cavitated)
    for name in ("tilt_rad", "cavitated", "planes", "tilt_gradient"):
        assert not getattr(r.warm, name).flags.writeable, name
    tilts = r.warm.tilt_rad.copy()
    r.tilt_rad[:] = 0.0  # the result's arrays are its own
    r.pad_index[:] = -1
    assert np.array_equal(r.warm.tilt_rad, tilts)
    r2 = evaluate(spec, whirl(6)[5], OMEGA, warm=r.warm)
    assert np.array_equal(r2.pad_index[:nd], np.arange(nd))


@pytest.mark.parametrize("load_n,tilt", [(-200e3, 0.0), (-15e3, 0.0), (20e3, 1e-4)])
def test_exact_linearization_agrees_with_central_differences(spec, load_n, tilt, path):
    """Sensitivities (held cavitated sets) vs the SPEC §3 central differences: the
    diagonal terms within 1e-3 (the differences' truncation error is ~(0.5 um/h)^2), every
    term within 1e-3 of the largest of its matrix; one evaluation instead of 13."""
    eq = static_equilibrium(spec, load_n, OMEGA, tilt)
    fd = linearize(spec, eq.y_m, OMEGA, tilt, method="fd")
    ex = linearize(spec, eq.y_m, OMEGA, tilt)
    assert ex.evaluations == 1 and fd.evaluations == 13
    assert ex.reynolds_solves < 0.3 * fd.reynolds_solves
    for a, b in ((ex.K, fd.K), (ex.C, fd.C)):
        assert np.allclose(np.diag(a), np.diag(b), rtol=1e-3, atol=0)
        assert np.abs(a - b).max() < 1e-3 * np.abs(b).max()
    assert np.array_equal(ex.forces0, fd.forces0)


@pytest.mark.slow
def test_kernels_compile_without_a_writable_cache(tmp_path):
    """A read-only install (no writable __pycache__, no user cache): the kernels are
    compiled in the process (slow: tens of seconds) and give the same forces."""
    tree = tmp_path / "ro"
    tree.mkdir()
    for name in ("solver", "assets"):
        subprocess.run(["cp", "-r", str(ROOT / name), str(tree / name)], check=True)
    subprocess.run(["find", str(tree), "-name", "__pycache__", "-prune", "-exec", "rm", "-rf",
                    "{}", "+"], check=True)  # fmt: skip
    home = tmp_path / "home"
    home.mkdir()
    subprocess.run(["chmod", "-R", "a-w", str(tree), str(home)], check=True)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(HOME=str(home), PYTHONDONTWRITEBYTECODE="1", PYTHONPATH=str(tree))
    code = (
        "from solver.paths import default_model_path\n"
        "from solver.thrust import load_thrust_bearing, evaluate\n"
        "spec = load_thrust_bearing(default_model_path())\n"
        "r = evaluate(spec, [1e-5, 5e-5, 0, 0.01, 0, 0], 3600*2*3.141592653589793/60)\n"
        "print(r.status, repr(r.fy_n))\n"
    )
    try:
        out = subprocess.run([sys.executable, "-c", code], cwd=tree, env=env, check=True,
                             capture_output=True, text=True, timeout=600)  # fmt: skip
    finally:
        subprocess.run(["chmod", "-R", "u+w", str(tree), str(home)], check=True)
    status, fy = out.stdout.split()
    assert status == "ok"
    ref = evaluate(load_thrust_bearing(default_model_path()), [1e-5, 5e-5, 0, 0.01, 0, 0], OMEGA)
    assert float(fy) == pytest.approx(ref.fy_n, rel=1e-12)
