r"""Reynolds equation on an annular-sector pad: finite volumes, banded Cholesky, exact LCP.

Equation (SPEC §3; incompressible, laminar, Newtonian; polar pad coordinates, runner speed
Omega r along +vartheta; Hamrock, *Fundamentals of Fluid Film Lubrication*, ch. 7)::

    (1/r) d/dr (r h^3/(12 mu) dp/dr) + (1/r^2) d/dvartheta (h^3/(12 mu) dp/dvartheta)
        = (Omega/2) dh/dvartheta + dh/dt,          p = 0 on the four pad edges.

Discretization: node-centred finite volumes on a uniform (r, vartheta) grid of
``n_r x n_t`` intervals; the cell of interior node (i, j) has area r_i dr dvartheta. Face
conductances ``k = h^3/(12 mu)`` use the exact planar film at the face midpoints; the
Couette term is integrated exactly as ``(Omega/2) r_i dr (h_{j+1/2} - h_{j-1/2})``. The
result ``A p = b`` is symmetric positive definite, a 5-point M-matrix; unknowns are ordered
radius-fastest (the shorter direction), so A is banded with ``kd = n_r - 1`` and LAPACK's
banded Cholesky (``dpbtrf``/``dpbtrs``) factors it once and reuses it for extra
right-hand sides. Second-order accurate (tested).

Cavitation (Swift-Stieber / Christopherson) as the linear complementarity problem

    p >= 0,   w = A p - b >= 0,   p . w = 0,

solved exactly by the primal-dual active-set method (Hintermueller, Ito & Kunisch, SIAM J.
Optim. 13 (2003) 865): active nodes (p = 0) are eliminated (identity rows, which keeps A
banded SPD); for an M-matrix the method terminates in finitely many steps.

Arrays are laid out ``(pad, vartheta index j, r index i)``; "interior" arrays have shape
``(P, n_t - 1, n_r - 1)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg import lapack

LCP_MAX_ITER = 50  # active-set sweeps; an M-matrix LCP terminates long before this
LCP_TOL = 1e-12  # relative tolerance on p and on the multiplier w when switching sets


@dataclass(frozen=True, eq=False)
class PadGrid:
    """Grid and geometric factors of one pad shape. Build with :func:`pad_grid`."""

    r_inner_m: float
    r_outer_m: float
    arc_rad: float
    pivot_fraction: float
    n_r: int
    n_t: int
    r: np.ndarray  # (n_r+1,) node radii
    theta: np.ndarray  # (n_t+1,) node angles from the leading edge
    xi: np.ndarray  # (n_t+1, n_r+1) node coordinate along the pivot line
    eta: np.ndarray  # (n_t+1, n_r+1) node distance from the pivot line (+ toward leading edge)
    xi_rf: np.ndarray  # (n_t-1, n_r) radial-flux faces (r_{i+1/2}, theta_j), interior j
    eta_rf: np.ndarray
    xi_tf: np.ndarray  # (n_t, n_r-1) circumferential-flux faces (r_i, theta_{j+1/2}), interior i
    eta_tf: np.ndarray
    theta_frac_rf: np.ndarray  # (n_t-1, 1) arc fraction of radial faces (for mu(theta))
    theta_frac_tf: np.ndarray  # (n_t, 1)
    g_r: np.ndarray  # (n_r,) r_{i+1/2} dtheta / dr
    g_t: np.ndarray  # (n_r-1,) dr / (r_i dtheta)
    weight: np.ndarray  # (n_t-1, n_r-1) cell areas r_i dr dtheta
    couette: np.ndarray  # (n_r-1,) r_i dr / 2  (times Omega and the face-film difference)

    @property
    def kd(self) -> int:
        return self.n_r - 1

    @property
    def shape(self) -> tuple[int, int]:
        """Shape of an interior field, (n_t - 1, n_r - 1)."""
        return (self.n_t - 1, self.n_r - 1)

    @property
    def n_unknowns(self) -> int:
        return (self.n_t - 1) * (self.n_r - 1)

    def interior(self, a: np.ndarray) -> np.ndarray:
        """Interior part of a node field (..., n_t+1, n_r+1)."""
        return a[..., 1:-1, 1:-1]


@lru_cache(maxsize=64)
def pad_grid(
    r_inner_m: float, r_outer_m: float, arc_rad: float, pivot_fraction: float, n_r: int, n_t: int
) -> PadGrid:
    """The (cached) grid of one pad shape: ``n_r`` radial and ``n_t`` circumferential intervals."""
    if n_r < 2 or n_t < 2:
        raise ValueError(f"grid needs at least 2x2 intervals, got {n_r}x{n_t}")
    r = np.linspace(r_inner_m, r_outer_m, n_r + 1)
    th = np.linspace(0.0, arc_rad, n_t + 1)
    dr, dth = r[1] - r[0], th[1] - th[0]
    thp = pivot_fraction * arc_rad

    def xe(rr, tt):
        return rr * np.cos(thp - tt), rr * np.sin(thp - tt)

    xi, eta = xe(r[None, :], th[:, None])
    rh = 0.5 * (r[1:] + r[:-1])
    thh = 0.5 * (th[1:] + th[:-1])
    xi_rf, eta_rf = xe(rh[None, :], th[1:-1, None])
    xi_tf, eta_tf = xe(r[None, 1:-1], thh[:, None])
    ri = r[1:-1]
    return PadGrid(
        r_inner_m=r_inner_m,
        r_outer_m=r_outer_m,
        arc_rad=arc_rad,
        pivot_fraction=pivot_fraction,
        n_r=n_r,
        n_t=n_t,
        r=r,
        theta=th,
        xi=xi,
        eta=eta,
        xi_rf=xi_rf,
        eta_rf=eta_rf,
        xi_tf=xi_tf,
        eta_tf=eta_tf,
        theta_frac_rf=(th[1:-1] / arc_rad)[:, None],
        theta_frac_tf=(thh / arc_rad)[:, None],
        g_r=rh * dth / dr,
        g_t=dr / (ri * dth),
        weight=np.broadcast_to(ri * dr * dth, (n_t - 1, n_r - 1)).copy(),
        couette=0.5 * ri * dr,
    )


def plane(h0, g_xi, g_eta, xi, eta) -> np.ndarray:
    """Planar film ``h0 + g_xi xi + g_eta eta``: coefficients (P,), coordinates (...).

    Returns shape (P, ...)."""
    e = (slice(None),) + (None,) * np.ndim(xi)
    return h0[e] + g_xi[e] * xi + g_eta[e] * eta


def conductances(grid: PadGrid, h_rf, h_tf, mu_rf, mu_tf):
    """Face coefficients ``(a_r, a_t)`` of the FV operator, (P, n_t-1, n_r) and (P, n_t, n_r-1).

    ``a_r = r_{i+1/2} dtheta/dr * h^3/(12 mu)``, ``a_t = dr/(r_i dtheta) * h^3/(12 mu)``."""
    a_r = (h_rf**3 / (12.0 * mu_rf)) * grid.g_r
    a_t = (h_tf**3 / (12.0 * mu_tf)) * grid.g_t
    return a_r, a_t


def apply_operator(a_r, a_t, p) -> np.ndarray:
    """``A p`` for interior pressures ``p`` (P, n_t-1, n_r-1), zero on the pad edges."""
    pp = np.pad(p, ((0, 0), (1, 1), (1, 1)))
    fr = a_r * (pp[:, 1:-1, 1:] - pp[:, 1:-1, :-1])  # (P, n_t-1, n_r)
    ft = a_t * (pp[:, 1:, 1:-1] - pp[:, :-1, 1:-1])  # (P, n_t, n_r-1)
    return -(fr[:, :, 1:] - fr[:, :, :-1]) - (ft[:, 1:, :] - ft[:, :-1, :])


def banded_upper(a_r, a_t, active=None) -> np.ndarray:
    """LAPACK upper banded storage of A, C-ordered as (P, n, kd+1) (pass ``[p].T``).

    Nodes in ``active`` (bool, interior shape) get an identity row and column."""
    P, m, q = a_r.shape[0], a_r.shape[1], a_t.shape[2]
    kd = q
    ab = np.zeros((P, m, q, kd + 1))
    diag = a_r[:, :, :-1] + a_r[:, :, 1:] + a_t[:, :-1, :] + a_t[:, 1:, :]
    ab[:, :, 1:, kd - 1] = -a_r[:, :, 1:-1]
    ab[:, 1:, :, 0] = -a_t[:, 1:-1, :]
    if active is not None and active.any():
        ab[..., kd] = np.where(active, 1.0, diag)
        left = active.copy()
        left[:, :, 1:] |= active[:, :, :-1]
        up = active.copy()
        up[:, 1:, :] |= active[:, :-1, :]
        ab[..., kd - 1] *= ~left
        ab[..., 0] *= ~up
    else:
        ab[..., kd] = diag
    return ab.reshape(P, m * q, kd + 1)


class BandedCholesky:
    """Banded Cholesky factors of a batch of SPD pad matrices, reusable for extra RHS."""

    def __init__(self, ab: np.ndarray):
        self.factors = []  # callers pin BLAS threads at the bearing-level entry (solver._blas)
        for k in range(ab.shape[0]):
            c, info = lapack.dpbtrf(ab[k].T, lower=0, overwrite_ab=1)
            if info != 0:
                raise np.linalg.LinAlgError(f"pad matrix not positive definite (info={info})")
            self.factors.append(c)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Solve for ``rhs`` of shape (P, n_t-1, n_r-1) (one RHS per pad)."""
        shape = rhs.shape
        flat = rhs.reshape(shape[0], -1)
        out = np.empty_like(flat)
        for k, c in enumerate(self.factors):
            out[k], info = lapack.dpbtrs(c, flat[k], lower=0)
        return out.reshape(shape)


def couette_rhs(grid: PadGrid, omega, h_tf) -> np.ndarray:
    """Couette part of b: ``-(Omega/2) r_i dr (h_{j+1/2} - h_{j-1/2})`` (P, n_t-1, n_r-1)."""
    return -omega * grid.couette * (h_tf[:, 1:, :] - h_tf[:, :-1, :])


@dataclass(frozen=True)
class LcpSolution:
    """Pressure of a batch of pads with fixed films (cavitation by complementarity)."""

    p: np.ndarray  # (P, n_t-1, n_r-1) interior pressure, Pa, >= 0
    active: np.ndarray  # (P, n_t-1, n_r-1) bool, cavitated (p = 0) nodes
    factor: BandedCholesky  # factors of the final reduced systems
    iterations: int  # active-set sweeps (each one factorization of the changed pads)
    solves: int  # pad factorizations performed
    converged: bool


def switch_active(p, w, active, pscale, wscale) -> np.ndarray:
    """Primal-dual active-set update: free nodes with p < 0 become active, active nodes with
    a negative multiplier w = (A p - b) are released (tolerances scale with the fields)."""
    return np.where(active, w > -LCP_TOL * wscale, p < -LCP_TOL * pscale)


def solve_lcp(a_r, a_t, b, active=None, max_iter: int = LCP_MAX_ITER) -> LcpSolution:
    """Solve ``p >= 0, A p - b >= 0, p (A p - b) = 0`` for a batch of pads.

    ``active`` is a starting guess of the cavitated set (default: none)."""
    P = b.shape[0]
    act = np.zeros(b.shape, bool) if active is None else active.copy()
    solves = 0
    converged = False
    it = 0
    fac = None
    p = np.zeros_like(b)
    while it < max_iter:
        it += 1
        fac = BandedCholesky(banded_upper(a_r, a_t, act))
        solves += P
        p = fac.solve(np.where(act, 0.0, b))
        w = apply_operator(a_r, a_t, p) - b
        ps = np.abs(p).reshape(P, -1).max(axis=1)[:, None, None] + 1e-300
        ws = np.abs(b).reshape(P, -1).max(axis=1)[:, None, None] + 1e-300
        new = switch_active(p, w, act, ps, ws)
        if np.array_equal(new, act):
            converged = True
            break
        act = new
    return LcpSolution(np.maximum(p, 0.0), act, fac, it, solves, converged)
