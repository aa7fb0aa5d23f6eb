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
pad shape (computed once per pad shape and viscosity field, cached). The start matters
beyond the work: a pad fully cavitated at its start tilt (strong separating squeeze) is
"unloaded" and keeps that tilt, although a loaded equilibrium may exist at another tilt
(M_piv = 0 on the whole cavitated range: the equilibrium is not unique). Subtracting the
tangential slope ``g_eta``, which the tilt absorbs exactly, would save ~13 % of the sweeps
from a cold start but would pick the other branch for such pads, so the default start
stays. A caller following a trajectory passes the previous tilts and cavitated sets
(``beta``, ``active``), moved to first order by ``tilt_gradient`` (d beta / d planes at the
previous solution, one adjoint solve); it follows the branch it is on.

Implementation: the sweeps run in one numba kernel (:func:`_newton_kernel`); each sweep
gathers the unconverged pads of all pad shapes of the call (same grid counts, e.g. both
sides of the bearing) into lanes of at most ``MAX_LANES`` and factors them together
(:mod:`solver.thrust.reynolds`, ``*_lanes``; batches are padded to a multiple of 8 lanes,
which selects the register-blocked band Cholesky and substitutions). The per-pad logic is
the scalar Newton above,
so a pad's iterates do not depend on which pads share its batch. The same kernels exist in
numpy and LAPACK (:mod:`solver.thrust._pad_numpy`, same answers to ~1e-12, same sweeps);
:func:`solver._jit.use_compiled` picks the path per call, so that a first use never waits
for numba's compiler (``docs/thrust_bearing.md``).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from solver import _jit
from solver._blas import single_thread_blas
from solver.status import SolverError, Status
from solver.thrust import _pad_numpy
from solver.thrust import reynolds as rey

NEWTON_MAX_ITER = 40  # sweeps; a failing pad is reported, never returned silently
BETA_TOL = 1e-5  # converged when |dbeta| < BETA_TOL * h_pivot / (r_m arc)
H_FLOOR_FRACTION = 0.01  # iterates keep the film above this fraction of the pivot film
FREEZE_TOL = 1e-3  # a step below this (x tilt scale) waits while the cavitated set settles
UNLOADED_LOAD = 1e-12  # N; a pad carrying less (fully cavitated) is "unloaded", beta kept
MAX_LANES = 32  # pads factored together (a bearing state has 29); more: no gain, more memory
MIN_LANES = 8  # batches are padded to a multiple of this (shorter lane loops are not faster)
PLANES = ("h0", "g_xi", "g_eta", "h0dot", "g_xidot", "g_etadot")  # order of plane coefficients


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
    active: np.ndarray | None = None  # (P, n_t-1, n_r-1) bool: interior cavitated set
    tilt_gradient: np.ndarray | None = None  # (P, 6) d beta / d planes (PLANES order)


def _mu_fields(grid: rey.PadGrid, mu_of_frac):
    return np.asarray(mu_of_frac(grid.theta_frac_rf)), np.asarray(mu_of_frac(grid.theta_frac_tf))


def _full(grid: rey.PadGrid, a: np.ndarray, fill=0.0) -> np.ndarray:
    out = np.full((a.shape[0], grid.n_t + 1, grid.n_r + 1), fill, dtype=a.dtype)
    out[:, 1:-1, 1:-1] = a
    return out


@lru_cache(maxsize=64)
def _arc_nodes(grids: tuple[rey.PadGrid, ...]) -> tuple[np.ndarray, ...]:
    """``(xi, eta)`` of the nodes on the inner and outer arcs of each pad shape, flattened
    (G, 2 (n_t+1)), the masks of those with ``eta < 0``, ``eta > 0`` and on the pivot line,
    ``eta`` with 1 where it is 0 (a safe divisor), and the mean radii (G,).

    Along a radial grid line the film ``h0 + g_xi xi + g_eta eta`` is linear in r (xi and
    eta are r times functions of the angle), and so is ``h + beta eta``: its extremes over
    the line's nodes, and the tilts that keep them above a floor, are decided at the two
    end nodes. The minimum film and the tilt bounds are therefore exact on these nodes."""
    xi = np.stack([g.xi[:, [0, -1]].ravel() for g in grids])
    eta = np.stack([g.eta[:, [0, -1]].ravel() for g in grids])
    r_out = np.array([g.r_outer_m for g in grids])[:, None]
    on_line = np.abs(eta) < 1e-14 * r_out
    r_m = np.array([0.5 * (g.r_inner_m + g.r_outer_m) for g in grids])
    return xi, eta, eta < 0, eta > 0, on_line, np.where(eta == 0, 1.0, eta), r_m


def tilt_bounds(grid: rey.PadGrid, h0, g_xi, g_eta):
    """Tilts (beta_lo, beta_hi) keeping every node film above the floor; and the pivot film
    (decided on the arc nodes, :func:`_arc_nodes`)."""
    h0, g_xi, g_eta = (np.asarray(a, float) for a in (h0, g_xi, g_eta))
    return _bounds(_pack((grid,), (h0.shape[0],)), h0, g_xi, g_eta)


# ------------------------------------------------------------------------ geometry pack


@lru_cache(maxsize=64)
def _geometry(grids: tuple[rey.PadGrid, ...], mu_of_frac) -> tuple[np.ndarray, ...]:
    """Contiguous per-shape arrays of the kernels, stacked over the shapes (G, ...):
    face coordinates ``xi_rf, eta_rf, xi_tf, eta_tf``, interior ``xi, eta``, cell areas,
    face factors ``k_rf, k_tf`` (:func:`face_factors`) and the Couette factor per node."""
    g0 = grids[0]
    if any((g.n_r, g.n_t) != (g0.n_r, g0.n_t) for g in grids):
        raise ValueError("pad shapes solved together must have the same grid counts")
    parts = []
    for g in grids:
        k_rf, k_tf = face_factors(g, mu_of_frac)
        parts.append(
            (
                g.xi_rf, g.eta_rf, g.xi_tf, g.eta_tf, g.interior(g.xi), g.interior(g.eta),
                g.weight, k_rf, k_tf, np.broadcast_to(g.couette, g.weight.shape),
            )
        )  # fmt: skip
    return tuple(np.ascontiguousarray(np.stack(a).astype(float)) for a in zip(*parts, strict=True))


def face_factors(grid: rey.PadGrid, mu_of_frac) -> tuple[np.ndarray, np.ndarray]:
    """``(g_r / (12 mu), g_t / (12 mu))`` at the radial and circumferential faces, so that
    a face coefficient is ``h^3`` times its factor (a product, no division per sweep)."""
    mu_rf, mu_tf = _mu_fields(grid, mu_of_frac)
    k_rf = np.broadcast_to(grid.g_r / (12.0 * mu_rf), grid.xi_rf.shape)
    k_tf = np.broadcast_to(grid.g_t / (12.0 * mu_tf), grid.xi_tf.shape)
    return k_rf, k_tf


# ------------------------------------------------------------------------ kernels
# Lane arrays have the lane (pad of the batch) innermost: (m, q, L) interior fields,
# (m, q+1, L) radial faces, (m+1, q, L) circumferential faces (m = n_t-1, q = n_r-1).
# Lanes past the batch's pads hold a dummy pad: unit film, fully cavitated (identity).


@rey.jit
def _view(buf, shape):
    """Contiguous view of the first prod(shape) entries of a flat work buffer."""
    size = 1
    for d in shape:
        size *= d
    return buf[:size].reshape(shape)


@rey.jit
def _lanes(shape_of, planes, bdot, beta, ids, nl):
    """Per-lane shape index and film coefficients (h0, g_xi, g_eta + beta, h0dot, g_xidot,
    g_etadot + betadot) of the pads ``ids``; dummy lanes: shape 0, unit film, no motion."""
    sl = np.zeros(nl, np.uint64)  # unsigned: no wraparound test in the lane loops
    c = np.zeros((6, nl))
    c[0, :] = 1.0
    for p in range(ids.size):
        u = ids[p]
        sl[p] = shape_of[u]
        for k in range(6):
            c[k, p] = planes[u, k]
        c[2, p] += beta[u]
        c[5, p] += bdot[u]
    return sl, c


@rey.jit
def _assemble(geo, sl, c, ids, omega, act, h_rf, a_r, h_tf, a_t, b, actl):
    """Face films and coefficients, right-hand side and start cavitated set of a batch."""
    xi_rf, eta_rf, xi_tf, eta_tf, xi_i, eta_i, wgt, k_rf, k_tf, cou = geo
    m, q1, nl = a_r.shape
    q = q1 - 1
    for j in range(m):
        for i in range(q1):
            for p in range(nl):
                s = sl[p]
                h = c[0, p] + c[1, p] * xi_rf[s, j, i] + c[2, p] * eta_rf[s, j, i]
                h_rf[j, i, p] = h
                a_r[j, i, p] = h * h * h * k_rf[s, j, i]
    for j in range(m + 1):
        for i in range(q):
            for p in range(nl):
                s = sl[p]
                h = c[0, p] + c[1, p] * xi_tf[s, j, i] + c[2, p] * eta_tf[s, j, i]
                h_tf[j, i, p] = h
                a_t[j, i, p] = h * h * h * k_tf[s, j, i]
    for j in range(m):
        for i in range(q):
            for p in range(nl):
                s = sl[p]
                hdot = c[3, p] + c[4, p] * xi_i[s, j, i] + c[5, p] * eta_i[s, j, i]
                couette = -omega * cou[s, j, i] * (h_tf[j + 1, i, p] - h_tf[j, i, p])
                b[j, i, p] = couette - hdot * wgt[s, j, i]
    for p in range(nl):  # pad outermost: the pad arrays are read contiguously
        if p < ids.size:
            u = ids[p]
            for j in range(m):
                for i in range(q):
                    actl[j, i, p] = act[u, j, i]
        else:
            for j in range(m):
                for i in range(q):
                    actl[j, i, p] = True


@rey.jit
def _film_derivative_rhs(geo, sl, omega, coord, h_rf, a_r, h_tf, a_t, p, actl, da_r, da_t, out):
    """``out = db/dc - (dA/dc) p`` (zero on cavitated nodes) for the film coefficient ``c``
    of the face coordinate ``coord`` (0: h0, unit; 1: g_xi, xi; 2: g_eta and the tilt,
    eta); ``dk/dc = 3 h^2 k_face * coordinate`` (:func:`face_factors`). ``da_r``, ``da_t``:
    work arrays."""
    xi_rf, eta_rf, xi_tf, eta_tf = geo[0], geo[1], geo[2], geo[3]
    k_rf, k_tf, cou = geo[7], geo[8], geo[9]
    m, q1, nl = a_r.shape
    q = q1 - 1
    x_rf = xi_rf if coord == 1 else eta_rf
    x_tf = xi_tf if coord == 1 else eta_tf
    for j in range(m):
        for i in range(q1):
            for p_ in range(nl):
                s = sl[p_]
                h = h_rf[j, i, p_]
                x = 1.0 if coord == 0 else x_rf[s, j, i]
                da_r[j, i, p_] = 3.0 * h * h * k_rf[s, j, i] * x
    for j in range(m + 1):
        for i in range(q):
            for p_ in range(nl):
                s = sl[p_]
                h = h_tf[j, i, p_]
                x = 1.0 if coord == 0 else x_tf[s, j, i]
                da_t[j, i, p_] = 3.0 * h * h * k_tf[s, j, i] * x
    rey.operator_lanes(da_r, da_t, p, out)
    for j in range(m):
        for i in range(q):
            for p_ in range(nl):
                s = sl[p_]
                if coord == 0:
                    db = 0.0  # a uniform film change leaves the Couette term unchanged
                else:
                    db = -omega * cou[s, j, i] * (x_tf[s, j + 1, i] - x_tf[s, j, i])
                out[j, i, p_] = 0.0 if actl[j, i, p_] else db - out[j, i, p_]


@rey.jit
def _area_moment(geo, sl, coord, actl, scale, out):
    """``out = scale * cell area * coordinate`` (0: 1, 1: xi, 2: eta), zero on cavitated
    nodes: with ``scale = -1`` the db/dc of the film-rate coefficient c (0: h0dot, 1:
    g_xidot, 2: g_etadot); with +1 the right-hand side of the adjoint of W, S_xi, S_eta."""
    xi_i, eta_i, wgt = geo[4], geo[5], geo[6]
    m, q, nl = out.shape
    for j in range(m):
        for i in range(q):
            for p_ in range(nl):
                s = sl[p_]
                x = 1.0 if coord == 0 else (xi_i[s, j, i] if coord == 1 else eta_i[s, j, i])
                out[j, i, p_] = 0.0 if actl[j, i, p_] else scale * wgt[s, j, i] * x


@rey.jit
def _lane_sums(geo, sl, x, out):
    """``out[k, lane] = sum x * cell area * (1, xi, eta)[k]`` (W, S_xi, S_eta of a field)."""
    xi_i, eta_i, wgt = geo[4], geo[5], geo[6]
    m, q, nl = x.shape
    out[...] = 0.0
    for j in range(m):
        for i in range(q):
            for p_ in range(nl):
                s = sl[p_]
                xa = x[j, i, p_] * wgt[s, j, i]
                out[0, p_] += xa
                out[1, p_] += xa * xi_i[s, j, i]
                out[2, p_] += xa * eta_i[s, j, i]


@rey.jit
def _solve_stack(C, xs, work):
    """Solve the right-hand sides ``xs`` (R, m, q, L) in place with one pass over the factor
    (where they are: :func:`solver.thrust.reynolds.forward_rows`; other lane counts than
    multiples of 8 through a copy into an (m q, R, L) stack)."""
    nr, m, q, nl = xs.shape
    if nl % 8 == 0:
        xf = xs.reshape(-1)
        rey.forward_rows(C, xf, nr, m * q * nl)
        rey.backward_rows(C, xf, nr, m * q * nl)
        return
    X = _view(work, (m * q, nr, nl))
    for r in range(nr):
        X[:, r, :] = xs[r].reshape(m * q, nl)
    rey.solve_lanes(C, X)
    for r in range(nr):
        xs[r] = X[:, r, :].copy().reshape(m, q, nl)


def _workspace(m: int, q: int) -> tuple[np.ndarray, ...]:
    """Flat work buffers of the kernels for ``MAX_LANES`` lanes, kept per thread and grid.

    Several MB: allocating them per call cost a page fault per 4 kB page (about 1 ms per
    evaluation, measured); the buffers hold no state between calls."""
    cache = _SCRATCH.__dict__.setdefault("buffers", {})
    if (m, q) not in cache:
        cache[(m, q)] = _new_workspace(m, q, max(MIN_LANES, -(-MAX_LANES // 8) * 8))
    return cache[(m, q)]


_SCRATCH = threading.local()


def _new_workspace(m, q, nl):
    face = m * (q + 1) * nl + (m + 1) * q * nl
    node = m * q * nl
    return (
        np.empty(face), np.empty(face), np.empty(face), np.empty(face),  # films, coefficients
        np.empty(m * q * (q + 1) * nl),  # band factor
        np.empty(6 * node),  # b, p, w, dp, lam, src
        np.empty(4 * node),  # multi-RHS solves
        np.empty(2 * node, np.bool_),  # cavitated sets: this sweep's, the next one's
    )  # fmt: skip


@rey.jit
def _batch(geo, shape_of, planes, bdot, beta, act, ids, omega, ws, with_lam):
    """Assemble and factor a batch; solve the pressure. Returns the lane fields.

    With ``with_lam`` also the adjoint ``lam`` of M_piv (``A lam = cell area * eta``, zero
    on cavitated nodes; it does not depend on p) into ``ws[5]`` after ``b, p, w, dp``: it
    rides along as a second right-hand side in the factorization's fused forward pass and
    in p's backward pass, solved in place (:func:`solver.thrust.reynolds.cholesky_rows`)."""
    m, q = act.shape[1], act.shape[2]
    nl = max(MIN_LANES, -(-ids.size // 8) * 8)
    sl, c = _lanes(shape_of, planes, bdot, beta, ids, nl)
    h_rf = _view(ws[0], (m, q + 1, nl))
    h_tf = _view(ws[0][m * (q + 1) * nl :], (m + 1, q, nl))
    a_r = _view(ws[1], (m, q + 1, nl))
    a_t = _view(ws[1][m * (q + 1) * nl :], (m + 1, q, nl))
    node = m * q * nl
    b = _view(ws[5], (m, q, nl))
    actl = _view(ws[7], (m, q, nl))
    _assemble(geo, sl, c, ids, omega, act, h_rf, a_r, h_tf, a_t, b, actl)
    C = _view(ws[4], (m * q, q + 1, nl))
    rey.band_lanes(a_r, a_t, actl, C)
    p = _view(ws[5][node:], (m, q, nl))
    for j in range(m):
        for i in range(q):
            for p_ in range(nl):
                p[j, i, p_] = 0.0 if actl[j, i, p_] else b[j, i, p_]
    nr = 1
    if with_lam:
        _area_moment(geo, sl, 2, actl, 1.0, _view(ws[5][4 * node :], (m, q, nl)))
        nr = 2
    xf = ws[5][node:]  # p, and lam 3 fields further
    spd = rey.cholesky_rows(C, xf, nr, 3 * node, True)  # and L y = b
    rey.backward_rows(C, xf, nr, 3 * node)
    return sl, h_rf, h_tf, a_r, a_t, b, actl, C, p, spd


@rey.jit
def _newton_kernel(
    geo, shape_of, planes, bdot, omega, equilibrate, beta, br_lo, br_hi, scale, todo0,
    act, p_out, load, s_xi, s_eta, dmdb, conv, iters, gradient, want_gradient,
    max_iter, beta_tol, freeze_tol, unloaded_load, lcp_tol, ws,
):  # fmt: skip
    """All Newton sweeps (module docstring) of the pads with ``todo0``; fills the outputs.

    Returns (factorizations, all matrices positive definite)."""
    m, q = act.shape[1], act.shape[2]
    node = m * q
    solves = 0
    todo = np.flatnonzero(todo0)
    nr = 2 if (equilibrate and want_gradient) else 1
    for _ in range(max_iter):
        if todo.size == 0:
            break
        keep = np.empty(todo.size, np.int64)
        n_keep = 0
        for start in range(0, todo.size, MAX_LANES):
            ids = todo[start : start + MAX_LANES]
            sl, h_rf, h_tf, a_r, a_t, b, actl, C, p, spd = _batch(
                geo, shape_of, planes, bdot, beta, act, ids, omega, ws, nr == 2
            )
            if not spd:
                return solves, False
            solves += ids.size
            nl = p.shape[2]
            w = _view(ws[5][2 * node * nl :], (m, q, nl))
            rey.operator_lanes(a_r, a_t, p, w)
            w -= b
            sums = np.empty((3, nl))
            _lane_sums(geo, sl, p, sums)
            dp = _view(ws[5][3 * node * nl :], (m, q, nl))
            lam = _view(ws[5][4 * node * nl :], (m, q, nl))  # solved in _batch (nr = 2)
            dsums = np.zeros((3, nl))
            if not equilibrate:
                dp[...] = 0.0
            else:
                _film_derivative_rhs(geo, sl, omega, 2, h_rf, a_r, h_tf, a_t, p, actl,
                                     ws[2][: a_r.size].reshape(a_r.shape),
                                     ws[3][: a_t.size].reshape(a_t.shape), dp)  # fmt: skip
                dpf = dp.reshape(-1)
                rey.forward_rows(C, dpf, 1, 0)
                rey.backward_rows(C, dpf, 1, 0)
                _lane_sums(geo, sl, dp, dsums)
            pmax = np.zeros(nl)
            bmax = np.zeros(nl)
            for j in range(m):
                for i in range(q):
                    for p_ in range(nl):
                        pmax[p_] = max(pmax[p_], abs(p[j, i, p_]))
                        bmax[p_] = max(bmax[p_], abs(b[j, i, p_]))
            tol_p = -lcp_tol * (pmax + 1e-300)
            tol_w = -lcp_tol * (bmax + 1e-300)
            new_act = _view(ws[7][node * nl :], (m, q, nl))
            changed = np.zeros(nl, np.bool_)
            for j in range(m):
                for i in range(q):
                    for p_ in range(nl):
                        a_ = actl[j, i, p_]
                        new = w[j, i, p_] > tol_w[p_] if a_ else p[j, i, p_] < tol_p[p_]
                        new_act[j, i, p_] = new
                        changed[p_] |= new != a_
            corr = np.zeros(nl)
            done = np.zeros(nl, np.bool_)
            for p_ in range(ids.size):
                u = ids[p_]
                same = not changed[p_]
                W, M = sums[0, p_], sums[2, p_]
                iters[u] += 1
                if not equilibrate:
                    load[u], s_xi[u], s_eta[u] = W, sums[1, p_], M
                    conv[u] = same
                    if not same:
                        keep[n_keep] = u
                        n_keep += 1
                    continue
                dM = dsums[2, p_]
                unloaded = same and W <= unloaded_load
                if same and M > 0:
                    br_lo[u] = max(br_lo[u], beta[u])
                if same and M < 0:
                    br_hi[u] = min(br_hi[u], beta[u])
                step = -M / dM
                good = np.isfinite(step) and dM < 0
                if not good:
                    step = 0.0
                small = same and good and abs(step) <= beta_tol * scale[u]
                done[p_] = small or unloaded
                new_beta = beta[u] + step
                if new_beta <= br_lo[u]:
                    new_beta = 0.5 * (beta[u] + br_lo[u])
                if new_beta >= br_hi[u]:
                    new_beta = 0.5 * (beta[u] + br_hi[u])
                if not good:
                    new_beta = 0.5 * (br_lo[u] + br_hi[u])
                if not same and abs(step) <= freeze_tol * scale[u]:
                    new_beta = beta[u]  # hold: let the cavitated set settle at fixed beta
                dmdb[u] = dM
                conv[u] = done[p_]
                if done[p_]:
                    corr[p_] = 0.0 if unloaded else step  # the last step, to first order
                    load[u] = W + corr[p_] * dsums[0, p_]
                    s_xi[u] = sums[1, p_] + corr[p_] * dsums[1, p_]
                    s_eta[u] = M + corr[p_] * dM
                    beta[u] = beta[u] + corr[p_]
                    if want_gradient and good:
                        gradient[u, 2] = -1.0  # the tilt absorbs a tangential slope
                else:
                    load[u], s_xi[u], s_eta[u] = W, sums[1, p_], M
                    beta[u] = new_beta
                    keep[n_keep] = u
                    n_keep += 1
            # back to the pads: a converged pad keeps the set it was solved with (pad
            # outermost: the pad arrays are written contiguously)
            for p_ in range(ids.size):
                u = ids[p_]
                cp = corr[p_]
                src = actl if done[p_] else new_act
                for j in range(m):
                    for i in range(q):
                        p_out[u, j, i] = p[j, i, p_] + cp * dp[j, i, p_]
                        act[u, j, i] = src[j, i, p_]
            if equilibrate and want_gradient:
                _tilt_gradient(geo, sl, ids, omega, h_rf, a_r, h_tf, a_t, p, actl, lam,
                               dmdb, conv, gradient, ws)  # fmt: skip
        todo = keep[:n_keep].copy()
    return solves, True


@rey.jit
def _tilt_gradient(geo, sl, ids, omega, h_rf, a_r, h_tf, a_t, p, actl, lam, dmdb, conv,
                   gradient, ws):  # fmt: skip
    """``d beta / d planes = -(dM/d planes) / (dM/d beta)`` of the pads of this batch that
    converged, with ``dM/dc = lam . (db/dc - dA/dc p)`` (adjoint ``lam`` of M). For the
    film-rate coefficients ``db/dc = -(cell area) (1, xi, eta)`` and dA/dc = 0, so their
    three terms are the area moments of ``lam`` (zero on cavitated nodes): one pass."""
    m, q, nl = p.shape
    src = _view(ws[5][5 * m * q * nl :], (m, q, nl))
    rates = np.empty((3, nl))
    _lane_sums(geo, sl, lam, rates)
    for k in (0, 1):
        _film_derivative_rhs(geo, sl, omega, k, h_rf, a_r, h_tf, a_t, p, actl,
                             ws[2][: a_r.size].reshape(a_r.shape),
                             ws[3][: a_t.size].reshape(a_t.shape), src)  # fmt: skip
        acc = np.zeros(nl)
        for j in range(m):
            for i in range(q):
                for p_ in range(nl):
                    acc[p_] += lam[j, i, p_] * src[j, i, p_]
        for p_ in range(ids.size):
            u = ids[p_]
            if conv[u] and dmdb[u] < 0:
                gradient[u, k] = -acc[p_] / dmdb[u]
    for p_ in range(ids.size):
        u = ids[p_]
        if conv[u] and dmdb[u] < 0:
            for r in range(3):
                gradient[u, 3 + r] = rates[r, p_] / dmdb[u]


@rey.jit
def _sensitivity_kernel(geo, shape_of, planes, bdot, beta, act, omega, out, ws):
    """Partial derivatives of ``(W, S_xi, S_eta)`` with respect to the plane coefficients
    (PLANES order) at fixed tilt and cavitated set, into ``out`` (P, 3, 6); one
    factorization per pad and three adjoint solves: ``dR/dc = lam_R . (db/dc - dA/dc p)``,
    ``A lam_R = (cell area) * (1, xi, eta)``. Returns (factorizations, positive definite)."""
    P, m, q = act.shape
    allp = np.arange(P)
    for start in range(0, P, MAX_LANES):
        ids = allp[start : start + MAX_LANES]
        sl, h_rf, h_tf, a_r, a_t, b, actl, C, p, spd = _batch(
            geo, shape_of, planes, bdot, beta, act, ids, omega, ws, False
        )
        if not spd:
            return start, False
        nl = p.shape[2]
        lam = np.empty((3, m, q, nl))  # adjoints of W, S_xi, S_eta
        for r in range(3):
            _area_moment(geo, sl, r, actl, 1.0, lam[r])
        _solve_stack(C, lam, ws[6])
        src = np.empty((m, q, nl))
        for k in range(6):
            if k < 3:
                _film_derivative_rhs(geo, sl, omega, k, h_rf, a_r, h_tf, a_t, p, actl,
                                     ws[2][: a_r.size].reshape(a_r.shape),
                                     ws[3][: a_t.size].reshape(a_t.shape), src)  # fmt: skip
            else:
                _area_moment(geo, sl, k - 3, actl, -1.0, src)
            for r in range(3):
                acc = np.zeros(nl)
                for j in range(m):
                    for i in range(q):
                        for p_ in range(nl):
                            acc[p_] += lam[r, j, i, p_] * src[j, i, p_]
                for p_ in range(ids.size):
                    out[ids[p_], r, k] = acc[p_]
    return P, True


# ------------------------------------------------------------------------ entry points


def _start_tilts(grid, mu_of_frac, h_piv):
    """Similarity start: the aligned pad's tilt at the pivot film (module docstring)."""
    return aligned_tilt_factor(grid, mu_of_frac) * h_piv / grid.r_outer_m


@lru_cache(maxsize=64)
def _pack(grids: tuple[rey.PadGrid, ...], counts: tuple[int, ...]) -> dict:
    """What a call's pads of ``counts`` pads per shape share whatever their state (issue
    10: rebuilt per call it was ~1/10 of a warm bearing evaluation): the shape index
    (P,), the slices of the shapes, the arc nodes of :func:`_arc_nodes` per pad and the
    tilt scale divisor ``r_m arc`` per pad. Read-only arrays."""
    ns = len(grids)
    ends = np.cumsum(counts)
    shape_of = np.repeat(np.arange(ns, dtype=np.int64), counts)
    xi_a, eta_a, neg, pos, on_line, eta_d, r_m = (a[shape_of] for a in _arc_nodes(grids))
    r_arc = np.array([0.5 * (g.r_inner_m + g.r_outer_m) * g.arc_rad for g in grids])
    out = dict(
        shape_of=shape_of, xi_a=xi_a, eta_a=eta_a, neg=neg, pos=pos, on_line=on_line,
        neg_eta_d=-eta_d, eta_d=eta_d, r_m=r_m, r_arc=r_arc[shape_of],
    )  # fmt: skip
    for a in out.values():
        a.setflags(write=False)
    out["sides"] = tuple(slice(int(e) - c, int(e)) for c, e in zip(counts, ends, strict=True))
    out["box"] = tuple(out[k] for k in ("xi_a", "eta_a", "neg", "pos", "on_line", "neg_eta_d",
                                         "eta_d", "r_m", "r_arc"))  # fmt: skip
    return out


def _bounds(pk, h0, g_xi, g_eta):
    """:func:`tilt_bounds` of the pads of a :func:`_pack` (several shapes at once):
    ``(beta_lo, beta_hi, pivot film, bracket not empty)`` per pad."""
    e = (slice(None), None)
    hc = h0[e] + g_xi[e] * pk["xi_a"] + g_eta[e] * pk["eta_a"]
    h_piv = h0 + g_xi * pk["r_m"]
    room = hc - (H_FLOOR_FRACTION * np.abs(h_piv))[e]
    # reductions over the masked nodes (= over np.where(mask, x, +-inf / True))
    hi = (room / pk["neg_eta_d"]).min(axis=1, where=pk["neg"], initial=np.inf)
    lo = (-room / pk["eta_d"]).max(axis=1, where=pk["pos"], initial=-np.inf)
    ok = (room > 0).all(axis=1, where=pk["on_line"]) & (lo < hi)
    return lo, hi, h_piv, ok


@rey.jit
def _box_kernel(planes, xi_a, eta_a, neg, pos, on_line, neg_eta_d, eta_d, r_m, r_arc,
                beta, clip, equilibrate, lo, hi, h_piv, ok, scale):  # fmt: skip
    """:func:`_bounds` of all pads in one compiled loop (its operations, the same bits;
    NaN propagates as in numpy's reductions), the tilt scale ``|h_piv| / (r_m arc)`` and,
    with ``clip``, the start tilts ``beta`` moved into their brackets in place as
    :func:`_solve_flat` does (``equilibrate``: clipped, and to the middle when on a bound;
    else ``ok`` also requires the fixed tilt to lie inside). Issue 10: ~25 small numpy
    calls per evaluation, 0.1-0.2 ms with the caches cold after the Newton kernel."""
    P, na = xi_a.shape
    for u in range(P):
        h0, gx, ge = planes[u, 0], planes[u, 1], planes[u, 2]
        hp = h0 + gx * r_m[u]
        fl = H_FLOOR_FRACTION * abs(hp)
        lo_u, hi_u, good = -np.inf, np.inf, True
        for a in range(na):
            room = h0 + gx * xi_a[u, a] + ge * eta_a[u, a] - fl
            if neg[u, a]:
                v = room / neg_eta_d[u, a]
                if v < hi_u or v != v:
                    hi_u = v if hi_u == hi_u else hi_u
            if pos[u, a]:
                v = -room / eta_d[u, a]
                if v > lo_u or v != v:
                    lo_u = v if lo_u == lo_u else lo_u
            if on_line[u, a] and not room > 0.0:
                good = False
        lo[u], hi[u], h_piv[u] = lo_u, hi_u, hp
        ok_u = good and lo_u < hi_u
        scale[u] = abs(hp) / r_arc[u]
        if clip:
            b = beta[u]
            if not equilibrate:
                ok_u = ok_u and b > lo_u and b < hi_u
            elif ok_u:
                if b < lo_u:
                    b = lo_u
                if b > hi_u:
                    b = hi_u
                if not (b > lo_u and b < hi_u):
                    b = 0.5 * (lo_u + hi_u)
                beta[u] = b
        ok[u] = ok_u


@rey.jit
def _arc_min_kernel(planes, beta, xi_a, eta_a, tilted, h_min):
    """``tilted = g_eta + beta`` and the minimum film over the arc nodes (as numpy's min)."""
    P, na = xi_a.shape
    for u in range(P):
        t = planes[u, 2] + beta[u]
        tilted[u] = t
        h0, gx = planes[u, 0], planes[u, 1]
        v = np.inf
        for a in range(na):
            h = h0 + gx * xi_a[u, a] + t * eta_a[u, a]
            if h < v or h != h:
                v = h if v == v else v
        h_min[u] = v


@rey.jit
def _state_planes_kernel(q, half_cl, sign, cos, sin, out):
    """(P, 6) film planes of pads of side signs ``sign`` and pivot trig ``cos``, ``sin`` at
    the collar state ``q`` (6,): :func:`solver.thrust.film.pad_planes`' operations in its
    order (the same bits), ``half_cl`` = 0.5 clearance."""
    y, th, ps, yd, thd, psd = q[0], q[1], q[2], q[3], q[4], q[5]
    for u in range(sign.size):
        s, c, sn = sign[u], cos[u], sin[u]
        out[u, 0] = half_cl + s * y + 0.0 * c
        out[u, 1] = s * (ps * c - th * sn)
        out[u, 2] = s * (-ps * sn - th * c)
        out[u, 3] = s * yd + 0.0 * c
        out[u, 4] = s * (psd * c - thd * sn)
        out[u, 5] = s * (-psd * sn - thd * c)


@rey.jit
def _collar_kernel(planes, beta, xi_a, eta_a, sign, cos, sin, ends, load, s_xi, s_eta, conv,
                   ok, h_piv, iters, tilted, h_min, out):  # fmt: skip
    """After the Newton kernel, in one compiled loop: :func:`_arc_min_kernel`'s ``tilted``
    and arc minimum film, ``conv &= ok`` in place, and into ``out`` (7,) the collar loads
    ``(F_y, M_x, M_z)`` summed as :func:`solver.thrust.film.loads_from_trig` per side
    (pads ``ends[k-1]:ends[k]``, side sign ``sign``; sums in pad order, within ~1e-16 of
    numpy's pairwise sums), the minimum of ``h_min`` (as numpy's min), whether every
    pad converged and every pivot film is > 0 (1.0 / 0.0) and the sum of ``iters``. Issue
    10: ~30 small numpy calls per bearing evaluation, with the caches cold after the
    Newton kernel."""
    _arc_min_kernel(planes, beta, xi_a, eta_a, tilted, h_min)
    P = beta.size
    all_conv, piv_ok, hmin, nit = True, True, np.inf, 0
    px, pz = np.empty(P), np.empty(P)
    for u in range(P):
        c = conv[u] and ok[u]
        conv[u] = c
        all_conv = all_conv and c
        if not h_piv[u] > 0.0:
            piv_ok = False
        v = h_min[u]
        if v < hmin or v != v:
            hmin = v if hmin == hmin else hmin
        nit += iters[u]
        px[u] = s_xi[u] * cos[u] - s_eta[u] * sin[u]  # integral p x dA
        pz[u] = s_xi[u] * sin[u] + s_eta[u] * cos[u]  # integral p z dA
    fy, mx, mz, lo = 0.0, 0.0, 0.0, 0
    for k in range(ends.size):
        s, w, sz, sx = sign[lo], 0.0, 0.0, 0.0
        for u in range(lo, ends[k]):
            w += load[u]
            sz += pz[u]
            sx += px[u]
        fy += s * w
        mx += -s * sz
        mz += s * sx
        lo = ends[k]
    out[0], out[1], out[2], out[3] = fy, mx, mz, hmin
    out[4], out[5], out[6] = 1.0 if all_conv else 0.0, 1.0 if piv_ok else 0.0, nit


def collar_inputs(signs, cos, sin, counts) -> tuple[np.ndarray, ...]:
    """``(sign, cos, sin, ends)`` of :func:`_collar_kernel` (read-only; pads of
    ``counts`` per side, one array per side of each of ``signs``, ``cos``, ``sin``)."""
    out = (
        np.concatenate([np.full(n, float(s)) for s, n in zip(signs, counts, strict=True)]),
        np.concatenate(cos).astype(float),
        np.concatenate(sin).astype(float),
        np.cumsum(np.asarray(counts, dtype=np.int64)),
    )
    for a in out:
        a.setflags(write=False)
    return out


_OUT = threading.local()


def _pressure_out(P: int, m: int, q: int) -> np.ndarray:
    """A per-thread (P, m, q) buffer for the kernel's pressure output when the caller
    keeps no fields (the kernel only writes it)."""
    cache = _OUT.__dict__.setdefault("buffers", {})
    if (P, m, q) not in cache:
        cache[(P, m, q)] = np.empty((P, m, q))
    return cache[(P, m, q)]


def _solve_flat(grids, counts, planes, omega, mu_of_frac, betas, bdot, act, *,
                equilibrate=True, fields=False, tilt_gradient=False, collar=None,
                prepared=None, compiled=None):  # fmt: skip
    """Core of :func:`solve_pad_sets` on the pads of all shapes as one set of arrays:
    ``planes`` (P, 6) C-contiguous, ``betas`` one (P,) array or a sequence per shape
    (entries may be None: similarity start), ``bdot`` (P,), ``act`` (P, m, q) bool start
    cavitated sets, written in place (the solution's sets). Returns a dict of (P,) arrays
    (``beta``, ``load_n``, ``s_xi``, ``s_eta``, ``dm_dbeta``, ``pivot_film_m``,
    ``converged``, ``iterations``, ``tilt_gradient``), ``active`` (= ``act``), ``tilted``,
    ``pressure`` (the interior pressure, a reused buffer unless ``fields``), ``min_film_m``
    (None with ``fields``: per shape from the node films), ``solves`` (factorizations)
    and the ``pack``.

    ``collar``: optional :func:`collar_inputs` of the pads; on the compiled path the result
    then has ``collar``, :func:`_collar_kernel`'s ``out`` (collar loads, minimum film and
    flags), else None. ``prepared``: optional ``(_geometry(grids, mu_of_frac),
    _pack(grids, counts))`` held by the caller (saves their cache look-ups); ``compiled``:
    the caller's :func:`solver._jit.use_compiled` decision (default: asked here)."""
    if prepared is None:
        geo, pk = _geometry(grids, mu_of_frac), _pack(grids, counts)
    else:
        geo, pk = prepared
    m, q = grids[0].shape
    shape_of = pk["shape_of"]
    Pt = planes.shape[0]
    if compiled is None:
        compiled = _jit.use_compiled(Pt)
    given = isinstance(betas, np.ndarray)
    if given:
        beta = betas if equilibrate else betas.copy()  # the kernel writes the tilts
    if compiled:  # bounds, scale and the start tilts' clipping in one compiled loop
        box = pk["box"]
        lo, hi, h_piv, scale, tilted, h_min = np.empty((6, Pt))  # after the kernel: _arc_min
        ok = np.empty(Pt, bool)
        if not given:  # the similarity start needs the pivot films first
            _box_kernel(planes, *box, h_piv, False, equilibrate, lo, hi, h_piv, ok, scale)
    else:
        lo, hi, h_piv, ok = _bounds(pk, planes[:, 0], planes[:, 1], planes[:, 2])
    if not given:
        beta = []
        for grid, P, sl, b in zip(grids, counts, pk["sides"], betas, strict=True):
            b = _start_tilts(grid, mu_of_frac, h_piv[sl]) if b is None else b
            beta.append(np.asarray(b, dtype=float).reshape(P))
        beta = np.concatenate(beta)
    if compiled:
        _box_kernel(planes, *box, beta, True, equilibrate, lo, hi, h_piv, ok, scale)
    else:
        scale = np.abs(h_piv) / pk["r_arc"]
        if equilibrate:
            # np.clip(beta, lo', hi') is minimum(maximum(beta, lo'), hi')
            beta = np.minimum(np.maximum(beta, np.where(ok, lo, beta)), np.where(ok, hi, beta))
            inside = ok & (beta > lo) & (beta < hi)
            beta = np.where(ok & ~inside, 0.5 * (lo + hi), beta)
        else:
            ok = ok & (beta > lo) & (beta < hi)
    p_out = np.zeros((Pt, m, q)) if fields else _pressure_out(Pt, m, q)
    load, s_xi, s_eta, dmdb = np.zeros((4, Pt))
    conv = np.zeros(Pt, bool)
    iters = np.zeros(Pt, np.int64)
    gradient = np.zeros((Pt, 6))
    args = (
        geo, shape_of, planes, bdot, float(omega), bool(equilibrate), beta, lo, hi, scale, ok,
        act, p_out, load, s_xi, s_eta, dmdb, conv, iters, gradient,
        bool(tilt_gradient and equilibrate), NEWTON_MAX_ITER, BETA_TOL, FREEZE_TOL,
        UNLOADED_LOAD, rey.LCP_TOL, _workspace(m, q),
    )  # fmt: skip
    if compiled:  # no BLAS in the compiled kernels: nothing to pin
        solves, spd = _newton_kernel(*args)
    else:  # LAPACK's band Cholesky (SPEC §3: one BLAS thread)
        with single_thread_blas():
            solves, spd = _pad_numpy.newton(*args)
    if not spd:
        raise np.linalg.LinAlgError("pad matrix not positive definite")
    solves = int(solves)
    col = None
    if compiled:  # the same operations in one loop
        if collar is None:
            _arc_min_kernel(planes, beta, pk["xi_a"], pk["eta_a"], tilted, h_min)
            assert solves == iters.sum()
            conv &= ok
        else:  # and the collar loads, conv &= ok and the status flags
            col = np.empty(7)
            _collar_kernel(planes, beta, pk["xi_a"], pk["eta_a"], *collar, load, s_xi, s_eta,
                           conv, ok, h_piv, iters, tilted, h_min, col)  # fmt: skip
            assert solves == col[6]
        if fields:
            h_min = None
    else:
        assert solves == iters.sum()
        conv &= ok
        h_min = None
        tilted = planes[:, 2] + beta
        if not fields:  # minimum film on the arc nodes, all shapes at once
            e = (slice(None), None)
            h_min = (planes[:, 0][e] + planes[:, 1][e] * pk["xi_a"] + tilted[e] * pk["eta_a"]).min(
                axis=1
            )
    return dict(
        beta=beta, load_n=load, s_xi=s_xi, s_eta=s_eta, dm_dbeta=dmdb, pivot_film_m=h_piv,
        converged=conv, iterations=iters, active=act, tilt_gradient=gradient,
        tilted=tilted, pressure=p_out, min_film_m=h_min, pack=pk, solves=solves, collar=col,
    )  # fmt: skip


def node_fields(grid: rey.PadGrid, planes, tilted, pressure, active):
    """``(min film, node pressure, node film, node cavitated)`` of pads of one shape from
    their planes (P, 6), tilted tangential slopes ``g_eta + beta`` (P,), interior pressure
    and cavitated sets (P, m, q)."""
    film_nodes = rey.plane(planes[:, 0], planes[:, 1], tilted, grid.xi, grid.eta)
    return (
        film_nodes.reshape(planes.shape[0], -1).min(axis=1),
        _full(grid, np.maximum(pressure, 0.0)),
        film_nodes,
        _full(grid, active, False),
    )


def solve_pad_sets(
    grids,
    planes_list,
    omega: float,
    mu_of_frac,
    *,
    betas=None,
    betadots=None,
    actives=None,
    equilibrate: bool = True,
    fields: bool = False,
    tilt_gradient: bool = False,
) -> list[PadSolution]:
    """:func:`solve_pads` for several pad shapes with the same grid counts in one kernel
    call (e.g. both sides of the bearing: their pads share the lanes of a batch).

    ``grids``, ``planes_list`` and the optional ``betas``, ``betadots``, ``actives``
    (start cavitated sets, (P, n_t-1, n_r-1) bool) are sequences with one entry per shape
    (an entry may be None). Returns one :class:`PadSolution` per shape."""
    grids = tuple(grids)
    ns = len(grids)
    betas = [None] * ns if betas is None else list(betas)
    betadots = [None] * ns if betadots is None else list(betadots)
    actives = [None] * ns if actives is None else list(actives)
    m, q = grids[0].shape
    # the pads of all shapes in one set of arrays (P,): per-pad work is vectorized across
    # the shapes (issue 10: the Python around the kernel was ~1/4 of a warm evaluation)
    planes = np.concatenate([np.stack([np.asarray(a, dtype=float) for a in pl], axis=1)
                             for pl in planes_list])  # fmt: skip
    counts = tuple(len(pl[0]) for pl in planes_list)
    if len(counts) != ns:
        raise ValueError(f"{ns} pad shapes but {len(counts)} sets of film planes")
    bdot, act = [], []
    for g, P in enumerate(counts):
        bdot.append(
            np.zeros(P) if betadots[g] is None else np.asarray(betadots[g], float).reshape(P)
        )
        a = np.zeros((P, m, q), bool) if actives[g] is None else np.asarray(actives[g], bool)
        if a.shape != (P, m, q):
            raise ValueError(f"start cavitated sets must have shape {(P, m, q)}, got {a.shape}")
        act.append(a)
    r = _solve_flat(
        grids, counts, planes, omega, mu_of_frac, betas, np.concatenate(bdot),
        np.concatenate(act), equilibrate=equilibrate, fields=fields, tilt_gradient=tilt_gradient,
    )  # fmt: skip
    out = []
    for grid, sl in zip(grids, r["pack"]["sides"], strict=True):
        sol = dict(
            beta=r["beta"][sl],
            load_n=r["load_n"][sl],
            s_xi=r["s_xi"][sl],
            s_eta=r["s_eta"][sl],
            dm_dbeta=r["dm_dbeta"][sl],
            pivot_film_m=r["pivot_film_m"][sl],
            converged=r["converged"][sl],
            iterations=r["iterations"][sl],
            solves=int(r["iterations"][sl].sum()),  # one factorization per pad and sweep
            active=r["active"][sl],
            tilt_gradient=r["tilt_gradient"][sl] if tilt_gradient else None,
        )
        if fields:
            h_min, pressure, film_nodes, cav = node_fields(
                grid, planes[sl], r["tilted"][sl], r["pressure"][sl], r["active"][sl]
            )
            sol.update(min_film_m=h_min, pressure=pressure, film=film_nodes, cavitated=cav)
        else:
            sol.update(min_film_m=r["min_film_m"][sl])
        out.append(PadSolution(**sol))
    return out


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
    active=None,
    tilt_gradient: bool = False,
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
        the similarity tilt ``b0 h_pivot / r_outer - g_eta``).
    betadot : (P,) pad tilt rate, rad/s, entering dh/dt (pad dynamics; default 0).
    equilibrate : solve M_piv = 0 for beta (default) or keep beta fixed.
    fields : also return node pressure, film and cavitation fields.
    active : (P, n_t-1, n_r-1) bool start cavitated sets (warm start; default none).
    tilt_gradient : also return ``d beta / d planes`` (P, 6) at the solution (warm start
        predictor; one more right-hand side per sweep).
    """
    return solve_pad_sets(
        (grid,), (planes,), omega, mu_of_frac, betas=(beta,), betadots=(betadot,),
        actives=(active,), equilibrate=equilibrate, fields=fields, tilt_gradient=tilt_gradient,
    )[0]  # fmt: skip


def film_sensitivities(grids, planes_list, omega: float, mu_of_frac, betas, actives):
    """Partial derivatives ``d(W, S_xi, S_eta)/d planes`` at fixed tilts and cavitated sets.

    Returns ``(list of (P, 3, 6) arrays, one per shape, factorizations)``; columns in
    :data:`PLANES` order. The tilt-relaxed derivative follows from these (row 2 is M_piv;
    the tilt acts as ``g_eta``): ``dR/dc - dR/dg_eta (dM/dc) / (dM/dg_eta)``."""
    grids = tuple(grids)
    geo = _geometry(grids, mu_of_frac)
    planes = np.concatenate([np.stack([np.asarray(a, float) for a in pl], axis=1)
                             for pl in planes_list])  # fmt: skip
    shape_of = np.concatenate([np.full(len(b), g, np.int64) for g, b in enumerate(betas)])
    beta = np.ascontiguousarray(np.concatenate([np.asarray(b, float) for b in betas]))
    act = np.ascontiguousarray(np.concatenate([np.asarray(a, bool) for a in actives]))
    out = np.zeros((beta.size, 3, 6))
    kernel = _sensitivity_kernel if _jit.use_compiled(beta.size) else _pad_numpy.sensitivities
    solves, spd = kernel(
        geo, shape_of, np.ascontiguousarray(planes), np.zeros(beta.size), beta, act,
        float(omega), out, _workspace(*act.shape[1:]),
    )  # fmt: skip
    if not spd:
        raise np.linalg.LinAlgError("pad matrix not positive definite")
    splits = np.cumsum([len(b) for b in betas])[:-1]
    return np.split(out, splits), int(solves)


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


def warm_kernels() -> dict[str, float]:
    """Run every compiled kernel once on tiny pads (two shapes of 3 x 4 intervals), so that
    numba compiles, or loads from its cache, each signature the solver uses: the Newton
    kernel (cold, warm with the tilt predictor, fixed tilts), the film sensitivities and
    the lane band Cholesky. Seconds per step (:func:`solver._jit.warm`)."""
    import time

    def mu(frac):
        return 0.02 - 0.01 * np.asarray(frac)

    grids = (rey.pad_grid(0.1, 0.2, 0.4, 0.6, 3, 4), rey.pad_grid(0.1, 0.15, 0.3, 0.6, 3, 4))
    z = np.zeros(2)
    planes = [(np.full(2, 1e-4), np.array([1e-5, -1e-5]), z, np.array([0.0, 1e-3]), z, z)] * 2
    times = {}
    t0 = time.perf_counter()
    sols = solve_pad_sets(grids, planes, 100.0, mu)
    times["newton (cold)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    solve_pad_sets(grids, planes, 100.0, mu, betas=[s.beta for s in sols],
                   actives=[s.active for s in sols], tilt_gradient=True, fields=True)  # fmt: skip
    solve_pad_sets(grids, planes, 100.0, mu, betas=[s.beta for s in sols], equilibrate=False)
    times["newton (warm, fixed tilt)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    film_sensitivities(grids, planes, 100.0, mu, [s.beta for s in sols],
                       [s.active for s in sols])  # fmt: skip
    times["film sensitivities"] = time.perf_counter() - t0
    t0 = time.perf_counter()  # a bearing state's film planes and collar loads (bearing.py)
    col = collar_inputs((1, -1), ([1.0, 0.0], [0.0, 1.0]), ([0.0, 1.0], [1.0, 0.0]), (2, 2))
    flat = np.empty((4, 6))
    _state_planes_kernel(np.array([1e-6, 1e-6, 0.0, 0.0, 0.0, 0.0]), 1e-4, *col[:3], flat)
    _solve_flat(grids, (2, 2), flat, 100.0, mu, np.concatenate([s.beta for s in sols]),
                np.zeros(4), np.concatenate([s.active for s in sols]), tilt_gradient=True,
                collar=col)  # fmt: skip
    times["bearing planes and collar loads"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    g = grids[0]
    h = rey.plane(np.full(2, 1e-4), z, np.full(2, 1e-4), g.xi_rf, g.eta_rf)
    ht = rey.plane(np.full(2, 1e-4), z, np.full(2, 1e-4), g.xi_tf, g.eta_tf)
    a_r, a_t = rey.conductances(g, h, ht, 0.02, 0.02)
    rey.solve_lcp(a_r, a_t, rey.couette_rhs(g, 100.0, ht))
    times["lane band Cholesky"] = time.perf_counter() - t0
    return times
