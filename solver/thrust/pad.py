r"""Pad tilt equilibrium (safeguarded Newton on beta) and the pad-dynamics entry point.

Each pad tilts about its pivot line until the pressure moment about that line vanishes,
``M_piv(beta) = integral p eta dA = 0`` (module :mod:`solver.thrust.film` for signs). The
pads are quasi-static (SPEC §3: much faster than the rotor, no betadot in the film rate).

Newton's derivative is exact: with the cavitated set fixed, ``A(beta) p = b(beta)`` gives
``A dp/dbeta = db/dbeta - (dA/dbeta) p``, one extra solve with the same banded Cholesky
factor (dA/dbeta from dk/dbeta = 3 h^2/(12 mu) eta at the faces). The cavitated set is
updated in the same sweep (one primal-dual active-set step per Newton step), so an
iteration costs one factorization per unconverged pad. Safeguards: every iterate stays
inside the bracket of tilts that keep the film above ``H_FLOOR_FRACTION`` of the pivot
film and inside the sign bracket learnt from M (M decreases with beta); a step leaving it
is replaced by a step half way to the violated bound. A pad is converged when its
cavitated set did not change and the Newton step is below ``BETA_TOL`` of the tilt scale;
the last step is then applied to p to first order (error O(step^2)), so a converged pad
costs typically 2-3 factorizations from the default start. Near the root, a node on the
cavitation boundary could make the joint (beta, cavitated set) update cycle; small steps
are therefore held (``FREEZE_TOL``) until the set settles at fixed beta, where the
active-set method terminates.

Start: the aligned-pad similarity solution. For an isoviscous flat film the equilibrium
tilt of an aligned pad is ``beta = b0 h_pivot / r_outer`` with ``b0`` a pure number of the
pad shape (computed once per pad shape and viscosity field, cached).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from solver.status import SolverError, Status
from solver.thrust import reynolds as rey

NEWTON_MAX_ITER = 40  # sweeps; a failing pad is reported, never returned silently
BETA_TOL = 1e-5  # converged when |dbeta| < BETA_TOL * h_pivot / (r_m arc)
H_FLOOR_FRACTION = 0.01  # iterates keep the film above this fraction of the pivot film
FREEZE_TOL = 1e-3  # a step below this (x tilt scale) waits while the cavitated set settles
UNLOADED_LOAD = 1e-12  # N; a pad carrying less (fully cavitated) is "unloaded", beta kept


@dataclass(frozen=True)
class PadSolution:
    """Equilibrated (or fixed-tilt) pads of one pad shape. Arrays have shape (P,)."""

    beta: np.ndarray  # tilt, rad
    load_n: np.ndarray  # W = integral p dA, N
    s_xi: np.ndarray  # integral p xi dA, N m
    s_eta: np.ndarray  # integral p eta dA = pivot moment M_piv, N m
    dm_dbeta: np.ndarray  # d M_piv / d beta at the solution (cavitated set fixed), N m/rad
    min_film_m: np.ndarray  # minimum film over the pad nodes, m
    pivot_film_m: np.ndarray  # film at the pivot line, mean radius, m
    converged: np.ndarray  # bool
    iterations: np.ndarray  # Newton sweeps per pad
    solves: int  # pad factorizations in total
    pressure: np.ndarray | None = None  # (P, n_t+1, n_r+1) node pressure, Pa
    film: np.ndarray | None = None  # (P, n_t+1, n_r+1) node film, m
    cavitated: np.ndarray | None = None  # (P, n_t+1, n_r+1) bool


def _mu_fields(grid: rey.PadGrid, mu_of_frac):
    return np.asarray(mu_of_frac(grid.theta_frac_rf)), np.asarray(mu_of_frac(grid.theta_frac_tf))


def _full(grid: rey.PadGrid, a: np.ndarray, fill=0.0) -> np.ndarray:
    out = np.full((a.shape[0], grid.n_t + 1, grid.n_r + 1), fill, dtype=a.dtype)
    out[:, 1:-1, 1:-1] = a
    return out


def tilt_bounds(grid: rey.PadGrid, h0, g_xi, g_eta):
    """Tilts (beta_lo, beta_hi) keeping every node film above the floor; and the pivot film."""
    hc = rey.plane(h0, g_xi, g_eta, grid.xi, grid.eta).reshape(h0.shape[0], -1)
    eta = grid.eta.ravel()
    r_m = 0.5 * (grid.r_inner_m + grid.r_outer_m)
    h_piv = h0 + g_xi * r_m
    floor = H_FLOOR_FRACTION * np.abs(h_piv)[:, None]
    room = hc - floor
    with np.errstate(divide="ignore", invalid="ignore"):
        hi = np.where(eta < 0, room / -eta, np.inf).min(axis=1)
        lo = np.where(eta > 0, -room / eta, -np.inf).max(axis=1)
    on_line = np.abs(eta) < 1e-14 * grid.r_outer_m
    ok = (room[:, on_line] > 0).all(axis=1) & (lo < hi)
    return lo, hi, h_piv, ok


def solve_pads(
    grid: rey.PadGrid,
    planes,
    omega: float,
    mu_of_frac,
    *,
    beta=None,
    betadot=None,
    equilibrate: bool = True,
    fields: bool = False,
) -> PadSolution:
    """Pressure of a batch of pads of one shape, with tilt equilibrium or at fixed tilt.

    Parameters
    ----------
    grid : the pad grid.
    planes : ``(h0, g_xi, g_eta, h0dot, g_xidot, g_etadot)``, each (P,) (see
        :func:`solver.thrust.film.pad_planes`): the film without the pad tilt.
    omega : runner speed, rad/s.
    mu_of_frac : callable, viscosity (Pa s) at fractions of the arc.
    beta : (P,) tilt (fixed when ``equilibrate`` is False, else the Newton start; default
        the aligned similarity tilt).
    betadot : (P,) pad tilt rate, rad/s, entering dh/dt (pad dynamics; default 0).
    equilibrate : solve M_piv = 0 for beta (default) or keep beta fixed.
    fields : also return node pressure, film and cavitation fields.
    """
    h0, g_xi, g_eta, h0d, g_xid, g_etad = (np.asarray(a, dtype=float) for a in planes)
    P = h0.shape[0]
    mu_rf, mu_tf = _mu_fields(grid, mu_of_frac)
    lo, hi, h_piv, ok = tilt_bounds(grid, h0, g_xi, g_eta)
    if beta is None:
        beta = aligned_tilt_factor(grid, mu_of_frac) * h_piv / grid.r_outer_m
    beta = np.array(beta, dtype=float, copy=True).reshape(P)
    bdot = np.zeros(P) if betadot is None else np.asarray(betadot, float).reshape(P)
    beta_scale = np.abs(h_piv) / (0.5 * (grid.r_inner_m + grid.r_outer_m) * grid.arc_rad)
    if equilibrate:
        beta = np.clip(beta, np.where(ok, lo, beta), np.where(ok, hi, beta))
        inside = ok & (beta > lo) & (beta < hi)
        beta = np.where(ok & ~inside, 0.5 * (lo + hi), beta)
    else:
        ok = ok & (beta > lo) & (beta < hi)
    br_lo, br_hi = lo.copy(), hi.copy()

    wgt, xi_i, eta_i = grid.weight, grid.interior(grid.xi), grid.interior(grid.eta)
    shape = grid.shape
    p_all = np.zeros((P,) + shape)
    act_all = np.zeros((P,) + shape, bool)
    load = np.zeros(P)
    s_xi = np.zeros(P)
    s_eta = np.zeros(P)
    dmdb = np.zeros(P)
    conv = np.zeros(P, bool)
    iters = np.zeros(P, int)
    solves = 0
    todo = np.flatnonzero(ok)
    for _ in range(NEWTON_MAX_ITER):
        if todo.size == 0:
            break
        u = todo
        ge = g_eta[u] + beta[u]
        h_rf = rey.plane(h0[u], g_xi[u], ge, grid.xi_rf, grid.eta_rf)
        h_tf = rey.plane(h0[u], g_xi[u], ge, grid.xi_tf, grid.eta_tf)
        hdot = rey.plane(h0d[u], g_xid[u], g_etad[u] + bdot[u], xi_i, eta_i)
        a_r, a_t = rey.conductances(grid, h_rf, h_tf, mu_rf, mu_tf)
        b = rey.couette_rhs(grid, omega, h_tf) - hdot * wgt
        act = act_all[u]
        fac = rey.BandedCholesky(rey.banded_upper(a_r, a_t, act))
        solves += u.size
        p = fac.solve(np.where(act, 0.0, b))
        w_mult = rey.apply_operator(a_r, a_t, p) - b
        pscale = np.abs(p).reshape(u.size, -1).max(axis=1)[:, None, None] + 1e-300
        wscale = np.abs(b).reshape(u.size, -1).max(axis=1)[:, None, None] + 1e-300
        new_act = rey.switch_active(p, w_mult, act, pscale, wscale)
        same = (new_act == act).reshape(u.size, -1).all(axis=1)
        pw = p * wgt
        W = pw.reshape(u.size, -1).sum(axis=1)
        M = (pw * eta_i).reshape(u.size, -1).sum(axis=1)
        iters[u] += 1
        if not equilibrate:
            p_all[u], act_all[u] = p, new_act
            load[u], s_eta[u] = W, M
            s_xi[u] = (pw * xi_i).reshape(u.size, -1).sum(axis=1)
            conv[u] = same
            todo = u[~same]
            continue
        da_r = 3.0 * a_r / h_rf * grid.eta_rf
        da_t = 3.0 * a_t / h_tf * grid.eta_tf
        db = -omega * grid.couette * (grid.eta_tf[1:, :] - grid.eta_tf[:-1, :])
        rhs2 = db - rey.apply_operator(da_r, da_t, p)
        dp = fac.solve(np.where(act, 0.0, rhs2))
        dM = (dp * wgt * eta_i).reshape(u.size, -1).sum(axis=1)
        unloaded = same & (W <= UNLOADED_LOAD)
        # Newton step, safeguarded by the sign bracket (M decreases with beta).
        # (only a settled cavitated set gives a trustworthy sign of M)
        br_lo[u] = np.where(same & (M > 0), np.maximum(br_lo[u], beta[u]), br_lo[u])
        br_hi[u] = np.where(same & (M < 0), np.minimum(br_hi[u], beta[u]), br_hi[u])
        with np.errstate(divide="ignore", invalid="ignore"):
            step = -M / dM
        good = np.isfinite(step) & (dM < 0)
        step = np.where(good, step, 0.0)
        small = same & good & (np.abs(step) <= BETA_TOL * beta_scale[u])
        done = small | unloaded
        new = beta[u] + step
        lo_u, hi_u = br_lo[u], br_hi[u]
        new = np.where(new <= lo_u, 0.5 * (beta[u] + lo_u), new)
        new = np.where(new >= hi_u, 0.5 * (beta[u] + hi_u), new)
        new = np.where(good, new, 0.5 * (lo_u + hi_u))
        # near the root a node on the cavitation boundary could make the joint update
        # cycle: hold beta while the active set settles (PDAS at fixed film terminates)
        freeze = ~same & (np.abs(step) <= FREEZE_TOL * beta_scale[u])
        new = np.where(freeze, beta[u], new)
        # converged pads: apply the final step to first order
        corr = np.where(done & ~unloaded, step, 0.0)
        p_fin = p + corr[:, None, None] * dp
        keep = done[:, None, None]
        p_all[u] = np.where(keep, p_fin, p)
        act_all[u] = np.where(keep, act, new_act)
        pw = p_all[u] * wgt
        load[u] = pw.reshape(u.size, -1).sum(axis=1)
        s_xi[u] = (pw * xi_i).reshape(u.size, -1).sum(axis=1)
        s_eta[u] = (pw * eta_i).reshape(u.size, -1).sum(axis=1)
        dmdb[u] = dM
        beta[u] = np.where(done, beta[u] + corr, new)
        conv[u] = done
        todo = u[~done]
    p_all = np.maximum(p_all, 0.0)
    film_nodes = rey.plane(h0, g_xi, g_eta + beta, grid.xi, grid.eta)
    min_film = film_nodes.reshape(P, -1).min(axis=1)
    out = dict(
        beta=beta,
        load_n=load,
        s_xi=s_xi,
        s_eta=s_eta,
        dm_dbeta=dmdb,
        min_film_m=min_film,
        pivot_film_m=h_piv,
        converged=conv & ok,
        iterations=iters,
        solves=solves,
    )
    if fields:
        out.update(
            pressure=_full(grid, p_all),
            film=film_nodes,
            cavitated=_full(grid, act_all, False),
        )
    return PadSolution(**out)


@lru_cache(maxsize=64)
def _aligned_factor(grid: rey.PadGrid, mu_of_frac) -> float:
    h = np.array([1e-4])
    r_m = 0.5 * (grid.r_inner_m + grid.r_outer_m)
    eta_l = r_m * np.sin(grid.pivot_fraction * grid.arc_rad)
    eta_t = -r_m * np.sin((1.0 - grid.pivot_fraction) * grid.arc_rad)
    guess = h / (eta_l - 2.0 * eta_t)  # leading film twice the trailing film
    z = np.zeros(1)
    sol = solve_pads(grid, (h, z, z, z, z, z), 100.0, mu_of_frac, beta=guess)
    if not sol.converged[0]:
        raise SolverError("aligned pad tilt equilibrium did not converge", Status.NOT_CONVERGED)
    return float(sol.beta[0] * grid.r_outer_m / h[0])


def aligned_tilt_factor(grid: rey.PadGrid, mu_of_frac) -> float:
    """``b0 = beta r_outer / h_pivot`` of an aligned, steady pad in equilibrium (cached).

    ``mu_of_frac`` must be hashable (e.g. a bound method of a frozen spec) for caching."""
    return _aligned_factor(grid, mu_of_frac)
