r"""The pad kernels of :mod:`solver.thrust.pad` in numpy and LAPACK (no compiler).

Same arguments, same per-pad algorithm and the same results (to rounding, ~1e-12) as
:func:`solver.thrust.pad._newton_kernel` and :func:`solver.thrust.pad._sensitivity_kernel`:
the safeguarded tilt Newton with one primal-dual active-set step per sweep, the exact
``dp/dbeta`` from the same factor, the tilt predictor from the adjoint of ``M_piv``, and
the film sensitivities by three adjoint solves. The arrays are pad-first (``(P, m, q)``
interior fields, ``m = n_t - 1``, ``q = n_r - 1``), every sweep treats all unconverged pads
at once, and each pad's banded system is factored by LAPACK (``dpbtrf``, ``dpbtrs``): one
call per pad, about 3-5x the compiled kernels' time per state (the previous solver's cost,
``docs/thrust_bearing.md``).

This path runs while the compiled kernels are not ready (:mod:`solver._jit`: the first use
of a fresh installation must not wait for the compiler) and wherever ``SSV_JIT=numpy``.
The fields use :mod:`solver.thrust.reynolds`'s numpy operator (``apply_operator``,
``banded_upper``), the reference of the lane kernels' tests.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from solver.thrust import reynolds as rey


class _Pads:
    """Per-pad geometry gathered from the stacked shapes (``pad._geometry``)."""

    def __init__(self, geo, shape_of):
        s = np.asarray(shape_of, np.int64)
        (self.xi_rf, self.eta_rf, self.xi_tf, self.eta_tf, self.xi, self.eta, self.wgt,
         self.k_rf, self.k_tf, self.cou) = (a[s] for a in geo)  # fmt: skip


def _films(g: _Pads, c, u):
    """Face films and coefficients of pads ``u`` with film coefficients ``c`` (6, P)."""
    e = (slice(None), None, None)
    h_rf = c[0][u][e] + c[1][u][e] * g.xi_rf[u] + c[2][u][e] * g.eta_rf[u]
    h_tf = c[0][u][e] + c[1][u][e] * g.xi_tf[u] + c[2][u][e] * g.eta_tf[u]
    return h_rf, h_rf * h_rf * h_rf * g.k_rf[u], h_tf, h_tf * h_tf * h_tf * g.k_tf[u]


def _factor(a_r, a_t, act):
    """LAPACK band Cholesky factors of the pads' reduced systems; None if one is not SPD."""
    ab = rey.banded_upper(a_r, a_t, act)
    out = []
    for k in range(ab.shape[0]):
        c, info = lapack.dpbtrf(ab[k].T, lower=0)
        if info != 0:
            return None
        out.append(c)
    return out


def _solve(factors, rhs):
    """Solve ``rhs`` (P, R, m, q) in place, R right-hand sides per pad."""
    P, R = rhs.shape[:2]
    for k in range(P):
        x = np.ascontiguousarray(rhs[k].reshape(R, -1).T)
        rhs[k] = lapack.dpbtrs(factors[k], x, lower=0)[0].T.reshape(rhs[k].shape)
    return rhs


def _film_derivative_rhs(g: _Pads, u, omega, coord, h_rf, a_r, h_tf, a_t, p, act):
    """``db/dc - (dA/dc) p`` (0 on cavitated nodes) for the film coefficient of ``coord``
    (0: h0, 1: g_xi, 2: g_eta and the tilt); ``dk/dc = 3 h^2 k_face * coordinate``."""
    if coord == 0:
        x_rf = x_tf = 1.0
    else:
        x_rf = (g.xi_rf if coord == 1 else g.eta_rf)[u]
        x_tf = (g.xi_tf if coord == 1 else g.eta_tf)[u]
    da_r = 3.0 * h_rf * h_rf * g.k_rf[u] * x_rf
    da_t = 3.0 * h_tf * h_tf * g.k_tf[u] * x_tf
    dap = rey.apply_operator(da_r, da_t, p)
    if coord == 0:
        db = np.zeros_like(dap)
    else:
        db = -omega * g.cou[u] * (x_tf[:, 1:, :] - x_tf[:, :-1, :])
    return np.where(act, 0.0, db - dap)


def _area_moment(g: _Pads, u, coord, act, scale):
    """``scale * cell area * (1, xi, eta)[coord]``, 0 on cavitated nodes."""
    x = 1.0 if coord == 0 else (g.xi if coord == 1 else g.eta)[u]
    return np.where(act, 0.0, scale * g.wgt[u] * x)


def _sums(g: _Pads, u, x):
    """(3, P): ``sum x dA (1, xi, eta)`` per pad."""
    xa = x * g.wgt[u]
    return np.stack([xa.sum(axis=(1, 2)), (xa * g.xi[u]).sum(axis=(1, 2)),
                     (xa * g.eta[u]).sum(axis=(1, 2))])  # fmt: skip


def _pressure(g, planes, bdot, beta, act, u, omega):
    """Films, coefficients, right-hand side and the pressure of pads ``u`` with the
    cavitated sets ``act[u]`` (the kernels' ``_batch``)."""
    c = planes.T.copy()
    c[2] += beta
    c[5] += bdot
    h_rf, a_r, h_tf, a_t = _films(g, c, u)
    e = (slice(None), None, None)
    hdot = c[3][u][e] + c[4][u][e] * g.xi[u] + c[5][u][e] * g.eta[u]
    b = -omega * g.cou[u] * (h_tf[:, 1:, :] - h_tf[:, :-1, :]) - hdot * g.wgt[u]
    actu = act[u]
    factors = _factor(a_r, a_t, actu)
    if factors is None:
        return None
    p = _solve(factors, np.where(actu, 0.0, b)[:, None])[:, 0]
    return h_rf, a_r, h_tf, a_t, b, actu, factors, p


def newton(geo, shape_of, planes, bdot, omega, equilibrate, beta, br_lo, br_hi, scale, todo0,
           act, p_out, load, s_xi, s_eta, dmdb, conv, iters, gradient, want_gradient,
           max_iter, beta_tol, freeze_tol, unloaded_load, lcp_tol, ws=None):  # fmt: skip
    """:func:`solver.thrust.pad._newton_kernel` in numpy (same arguments; ``ws`` unused)."""
    g = _Pads(geo, shape_of)
    solves = 0
    todo = np.flatnonzero(todo0)
    want = equilibrate and want_gradient
    for _ in range(max_iter):
        if todo.size == 0:
            break
        u = todo
        got = _pressure(g, planes, bdot, beta, act, u, omega)
        if got is None:
            return solves, False
        h_rf, a_r, h_tf, a_t, b, actl, factors, p = got
        solves += u.size
        w = rey.apply_operator(a_r, a_t, p) - b
        sums = _sums(g, u, p)
        if equilibrate:
            rhs = [_film_derivative_rhs(g, u, omega, 2, h_rf, a_r, h_tf, a_t, p, actl)]
            if want:  # adjoint of M_piv: A lam = cell area * eta
                rhs.append(_area_moment(g, u, 2, actl, 1.0))
            sol = _solve(factors, np.stack(rhs, axis=1))
            dp = sol[:, 0]
            lam = sol[:, -1]
            dsums = _sums(g, u, dp)
        else:
            dp = np.zeros_like(p)
            dsums = np.zeros((3, u.size))
        pmax = np.abs(p).max(axis=(1, 2))
        bmax = np.abs(b).max(axis=(1, 2))
        tol_p = (-lcp_tol * (pmax + 1e-300))[:, None, None]
        tol_w = (-lcp_tol * (bmax + 1e-300))[:, None, None]
        new_act = np.where(actl, w > tol_w, p < tol_p)
        same = ~(new_act != actl).any(axis=(1, 2))
        W, M = sums[0], sums[2]
        iters[u] += 1
        if not equilibrate:
            load[u], s_xi[u], s_eta[u] = W, sums[1], M
            conv[u] = same
            p_out[u] = p
            act[u] = new_act
            todo = u[~same]
            continue
        dM = dsums[2]
        unloaded = same & (W <= unloaded_load)
        br_lo[u] = np.where(same & (M > 0), np.maximum(br_lo[u], beta[u]), br_lo[u])
        br_hi[u] = np.where(same & (M < 0), np.minimum(br_hi[u], beta[u]), br_hi[u])
        with np.errstate(divide="ignore", invalid="ignore"):
            step = -M / dM
        good = np.isfinite(step) & (dM < 0)
        step = np.where(good, step, 0.0)
        done = (same & good & (np.abs(step) <= beta_tol * scale[u])) | unloaded
        new_beta = beta[u] + step
        new_beta = np.where(new_beta <= br_lo[u], 0.5 * (beta[u] + br_lo[u]), new_beta)
        new_beta = np.where(new_beta >= br_hi[u], 0.5 * (beta[u] + br_hi[u]), new_beta)
        new_beta = np.where(good, new_beta, 0.5 * (br_lo[u] + br_hi[u]))
        hold = ~same & (np.abs(step) <= freeze_tol * scale[u])
        new_beta = np.where(hold, beta[u], new_beta)  # let the cavitated set settle
        dmdb[u] = dM
        conv[u] = done
        corr = np.where(done & ~unloaded, step, 0.0)  # the last step, to first order
        load[u] = np.where(done, W + corr * dsums[0], W)
        s_xi[u] = np.where(done, sums[1] + corr * dsums[1], sums[1])
        s_eta[u] = np.where(done, M + corr * dM, M)
        beta[u] = np.where(done, beta[u] + corr, new_beta)
        if want:
            gradient[u[done & good], 2] = -1.0  # the tilt absorbs a tangential slope
        p_out[u] = p + corr[:, None, None] * dp
        act[u] = np.where(done[:, None, None], actl, new_act)
        if want:
            ok = done & (dM < 0)
            for k in (0, 1, 3, 4, 5):
                if k < 2:
                    src = _film_derivative_rhs(g, u, omega, k, h_rf, a_r, h_tf, a_t, p, actl)
                else:
                    src = _area_moment(g, u, k - 3, actl, -1.0)
                acc = (lam * src).sum(axis=(1, 2))
                gradient[u[ok], k] = -acc[ok] / dM[ok]
        todo = u[~done]
    return solves, True


def sensitivities(geo, shape_of, planes, bdot, beta, act, omega, out, ws=None):
    """:func:`solver.thrust.pad._sensitivity_kernel` in numpy (same arguments)."""
    g = _Pads(geo, shape_of)
    u = np.arange(beta.size)
    got = _pressure(g, planes, bdot, beta, act, u, omega)
    if got is None:
        return 0, False
    h_rf, a_r, h_tf, a_t, b, actl, factors, p = got
    lam = _solve(factors, np.stack([_area_moment(g, u, r, actl, 1.0) for r in range(3)], 1))
    for k in range(6):
        if k < 3:
            src = _film_derivative_rhs(g, u, omega, k, h_rf, a_r, h_tf, a_t, p, actl)
        else:
            src = _area_moment(g, u, k - 3, actl, -1.0)
        out[:, :, k] = (lam * src[:, None]).sum(axis=(2, 3))
    return beta.size, True
