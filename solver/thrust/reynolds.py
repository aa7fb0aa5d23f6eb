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

Kernels (issue 10, "fast Reynolds"). The pads of a batch share one grid, hence one band
structure, so they are factored in lock-step: the ``*_lanes`` kernels (numba) hold a batch
with the pad index innermost (``(..., L)``, "lanes"), and every inner loop runs over the
lanes: the band Cholesky of 29 pads is then one pass of short vector loops instead of 29
LAPACK ``dpbtrf`` calls (measured on the 2-core machines: 20-25 µs per pad instead of
90-125 µs; numbers in ``docs/thrust_bearing.md``). Column band storage
``C[k, t, l] = A[k + t, k]`` (``t = 0 .. kd``), unknown ``k = j (n_r - 1) + i``. The lane loops
index with unsigned integers: numba's negative-index wraparound on signed indices keeps
LLVM from vectorizing them (about 2x on the factorization). Batches of a multiple of 8
lanes (all of the Newton kernel's) use register-blocked left-looking kernels
(:func:`_cholesky_blocked`, :func:`_forward_blocked`, :func:`_backward_blocked`, compiled
with LLVM's SLP vectorizer): each entry is summed in registers instead of being loaded and
stored once per update, ~1.6x faster factorization and ~1.9x faster substitutions, the
same bits as the column-at-a-time kernels. :func:`cholesky_rows`, :func:`forward_rows` and
:func:`backward_rows` run them on right-hand sides lying anywhere in a flat buffer (fields a
fixed distance apart), so that the Newton kernel solves its fields without copies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numba
import numpy as np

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


def jit(fn=None, *, inline: bool = False, slp: bool = False):
    """``numba.njit`` for the kernels, cached on disk (``__pycache__`` or ``NUMBA_CACHE_DIR``).

    Float division follows numpy (inf/nan, no exception: the Newton safeguards test for it).
    Where no cache location is writable (a read-only install) the kernels are compiled in
    each process instead (seconds at first use), never an error. ``@jit(inline=True)``: a
    small helper inlined into its callers by numba itself (``inline="always"``); called as
    a separate function its short lane loops measured 1.5-2x slower. ``@jit(slp=True)``:
    compiled with LLVM's SLP (straight-line) vectorizer, which numba leaves off by default
    (``NUMBA_SLP_VECTORIZE``): it packs the written-out lanes of :func:`_cholesky_blocked`
    into vectors. Only the optimization differs (no reassociation: the same answers)."""
    if fn is None:
        return lambda f: jit(f, inline=inline, slp=slp)
    opts = {"error_model": "numpy", "nogil": True, "inline": "always" if inline else "never"}
    try:
        disp = numba.njit(cache=True, **opts)(fn)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        disp = numba.njit(**opts)(fn)
    if slp:
        disp.compile = _with_slp(disp.compile)
    return disp


def _with_slp(compile_):
    """``compile_`` (a dispatcher's) run with numba's SLP vectorizer switched on: numba
    reads ``config.SLP_VECTORIZE`` when it builds the pass pipeline of a compilation."""

    def compile(sig):
        from numba.core import config

        before = config.SLP_VECTORIZE
        config.SLP_VECTORIZE = 1
        try:
            return compile_(sig)
        finally:
            config.SLP_VECTORIZE = before

    return compile


_U = np.uint64  # unsigned lane indices (see the module docstring)


@jit(inline=True)
def _scale_rows(xf, xo, cf, co, nr, lanes) -> None:
    """``x[xo + r L + p] *= c[co + p]`` for the ``nr`` right-hand sides of one unknown."""
    for r in range(nr):
        o = xo + r * lanes
        for p in range(lanes):
            xf[o + p] *= cf[co + p]


@jit(inline=True)
def _axpy_rows(xf, dst, src, cf, co, nr, lanes) -> None:
    """``x[dst + r L + p] -= c[co + p] * x[src + r L + p]``: one factor entry applied to the
    ``nr`` right-hand sides (the step of both triangular substitutions)."""
    for r in range(nr):
        o, s = dst + r * lanes, src + r * lanes
        for p in range(lanes):
            xf[o + p] -= cf[co + p] * xf[s + p]


@jit(inline=True)
def _pivot_column(Cf, base, ck, m, lanes) -> bool:
    """Finish factor column ``k`` (at ``base``; ``m`` entries below the diagonal): store
    ``1 / L[k, k]`` and ``L[k + t, k]`` into ``ck`` and back into the band; zero ``ck``
    past ``m``. False when the pivot is not positive."""
    ok = True
    for p in range(lanes):
        d = Cf[base + p]
        if not d > 0.0:
            ok = False
        ck[p] = 1.0 / math.sqrt(d)
    for t in range(_U(1), _U(m + 1)):
        o = t * lanes
        for p in range(lanes):
            ck[o + p] = Cf[base + o + p] * ck[p]
    for t in range(_U(m + 1) * lanes, _U(ck.size)):
        ck[t] = 0.0
    for t in range(_U(m + 1) * lanes):
        Cf[base + t] = ck[t]
    return ok


@jit(inline=True)
def _row_strides(x):
    """``(R, distance between right-hand sides, distance between unknowns)`` of ``x``
    (n, R, L) in elements, the index arguments of the blocked kernels (unsigned)."""
    return _U(x.shape[1]), _U(x.shape[2]), _U(x.shape[1] * x.shape[2])


TWO_COLUMN_MIN_LANES = 17  # narrower batches: one column at a time (see cholesky_lanes)


@jit
def cholesky_lanes(C, x, five_point: bool) -> bool:
    """In-place band Cholesky ``A = L L^T`` of a batch, column storage ``C`` (n, kd+1, L),
    and the forward substitution ``L y = b`` of the right-hand sides ``x`` (n, R, L; R may
    be 0) fused into it (each column is used while it is in cache).

    On return ``C[k, 0] = 1 / L[k, k]`` and ``C[k, t] = L[k + t, k]``, ``x = y``. With
    ``five_point`` only the entries ``t = 0, 1, kd`` of A are read (a 5-point operator has
    no others): the rest of the band is cleared as the factorization reaches it, which saves
    a pass over memory. Returns False when a pivot is not positive (not positive definite).

    Batches of a multiple of 8 lanes (every batch of the Newton kernel) are factored by
    :func:`_cholesky_blocked` (left-looking, partial sums in registers: 1.5x faster than
    :func:`_cholesky_two` at 32 lanes, the same bits as :func:`_cholesky_one`). Other
    batches of more than 16 lanes are factored two columns at a time
    (:func:`_cholesky_two`, ~15 % less time at 24-32 lanes); narrower ones one column at a
    time (:func:`_cholesky_one`: there the two-column update loop is too short for the
    compiler's vector loop and ran 2x slower at 8 lanes)."""
    if C.shape[2] % 8 == 0:
        return _cholesky_blocked(C, x.reshape(-1), *_row_strides(x), five_point)
    if C.shape[2] >= TWO_COLUMN_MIN_LANES:
        return _cholesky_two(C, x, five_point)
    return _cholesky_one(C, x, five_point)


@jit
def _cholesky_one(C, x, five_point: bool) -> bool:
    """:func:`cholesky_lanes` one column at a time (right-looking, rank-1 updates)."""
    n, kd1, nl = C.shape
    kd = kd1 - 1
    nr = _U(x.shape[1])
    Cf = C.reshape(-1)
    xf = x.reshape(-1)
    lanes = _U(nl)
    xrow = nr * lanes
    ok = True
    if five_point:
        for r in range(min(kd, n)):
            for t in range(2, kd):
                C[r, t, :] = 0.0
    for k in range(n):
        base = _U(k * kd1 * nl)
        if five_point and k + kd < n:
            rb = _U((k + kd) * kd1 * nl)
            for t in range(_U(2) * lanes, _U(kd) * lanes):
                Cf[rb + t] = 0.0
        for p in range(lanes):
            if not Cf[base + p] > 0.0:
                ok = False
            Cf[base + p] = 1.0 / math.sqrt(Cf[base + p])
        m = min(kd, n - 1 - k)
        for t in range(1, m + 1):
            o = base + _U(t) * lanes
            for p in range(lanes):
                Cf[o + p] *= Cf[base + p]
        xb = _U(k) * xrow
        _scale_rows(xf, xb, Cf, base, nr, lanes)
        for t1 in range(1, m + 1):
            row = _U((k + t1) * kd1 * nl)
            l1 = base + _U(t1) * lanes
            for t2 in range(t1, m + 1):
                r_ = row + _U(t2 - t1) * lanes
                c2 = base + _U(t2) * lanes
                for p in range(lanes):
                    Cf[r_ + p] -= Cf[c2 + p] * Cf[l1 + p]
            _axpy_rows(xf, _U(k + t1) * xrow, xb, Cf, l1, nr, lanes)
    return ok


@jit
def _cholesky_two(C, x, five_point: bool) -> bool:
    """:func:`cholesky_lanes` two columns at a time (issue 10, third pass): columns ``k``
    and ``k+1`` are finished into small separate arrays, then the trailing band gets both
    rank-1 updates in one pass (each trailing entry is loaded and stored once per two
    columns, and the multipliers come from arrays the compiler knows apart from the band)."""
    n, kd1, nl = C.shape
    kd = kd1 - 1
    nr = _U(x.shape[1])
    Cf = C.reshape(-1)
    xf = x.reshape(-1)
    lanes = _U(nl)
    xrow = nr * lanes
    col = _U(kd1) * lanes
    ck0 = np.zeros((kd1 + 1) * nl)  # column k, relative rows t = 0 .. kd (zero past its end)
    ck1 = np.zeros(kd1 * nl)  # column k + 1
    ok = True
    if five_point:
        for r in range(min(kd, n)):
            for t in range(2, kd):
                C[r, t, :] = 0.0
    for k in range(0, n, 2):
        if five_point:  # columns first reached now: clear their unused band entries
            for c in range(k + kd, min(k + kd + 2, n)):
                rb = _U(c) * col
                for t in range(_U(2) * lanes, _U(kd) * lanes):
                    Cf[rb + t] = 0.0
        m0 = min(kd, n - 1 - k)
        ok &= _pivot_column(Cf, _U(k) * col, ck0, m0, lanes)
        x0 = _U(k) * xrow
        _scale_rows(xf, x0, ck0, _U(0), nr, lanes)
        if k + 1 == n:
            break
        b1 = _U(k + 1) * col  # column k + 1: update by column k, then finish it
        for u in range(_U(m0)):
            o, c2 = b1 + u * lanes, (u + _U(1)) * lanes
            for p in range(lanes):
                Cf[o + p] -= ck0[c2 + p] * ck0[lanes + p]
        m1 = min(kd, n - 2 - k)
        ok &= _pivot_column(Cf, b1, ck1, m1, lanes)
        x1 = _U(k + 1) * xrow
        _axpy_rows(xf, x1, x0, ck0, lanes, nr, lanes)
        _scale_rows(xf, x1, ck1, _U(0), nr, lanes)
        for s in range(_U(1), _U(m1 + 1)):  # trailing columns k + 1 + s: both updates
            row = (_U(k + 1) + s) * col
            a0, a1 = (s + _U(1)) * lanes, s * lanes
            for u in range(_U(m1 + 1) - s):
                r_, uu = row + u * lanes, u * lanes
                for p in range(lanes):
                    Cf[r_ + p] -= ck0[a0 + uu + p] * ck0[a0 + p] + ck1[a1 + uu + p] * ck1[a1 + p]
            xt = (_U(k + 1) + s) * xrow
            _axpy_rows(xf, xt, x0, ck0, a0, nr, lanes)
            _axpy_rows(xf, xt, x1, ck1, a1, nr, lanes)
    return ok


@jit(slp=True)
def _cholesky_blocked(C, xf, nr, rs, ks, five_point: bool) -> bool:
    """:func:`cholesky_lanes` for batches of a multiple of 8 lanes (issue 10, fifth pass):
    left-looking (each factor column is finished from the finished columns to its left)
    in blocks of 8 lanes and 4 band rows, the 4 x 8 partial sums held in registers over the
    sum (LLVM's SLP vectorizer packs each row's 8 lanes into vectors; ``@jit(slp=True)``).
    Written out by hand: numba has no vector type. Each trailing entry is loaded and
    stored once per column instead of once per rank-1 update. The subtractions run in
    the same order as :func:`_cholesky_one` (ascending columns), so the factor and ``x``
    are the same to the last bit. The right-hand sides are the flat ``xf``, unknown ``k``
    of side ``r`` at ``xf[k ks + r rs + lane]`` (:func:`_row_strides`, :func:`cholesky_rows`)."""
    n, kd1, nl = C.shape
    kd = kd1 - 1
    Cf = C.reshape(-1)
    lanes = _U(nl)
    col = _U(kd1) * lanes
    ok = True
    for blk in range(nl // 8):
        o = _U(blk * 8)
        for k in range(n):
            kb = _U(k) * col + o
            if five_point:  # a 5-point operator has only the entries t = 0, 1, kd
                for t in range(_U(2), _U(kd)):
                    for p in range(_U(8)):
                        Cf[kb + t * lanes + p] = 0.0
            for t0 in range(0, kd1, 4):  # rows k + t0 .. k + t0 + 3 of column k
                nt = min(4, kd1 - t0)
                base = kb + _U(t0) * lanes
                a00 = Cf[base + _U(0) * lanes + _U(0)]
                a01 = Cf[base + _U(0) * lanes + _U(1)]
                a02 = Cf[base + _U(0) * lanes + _U(2)]
                a03 = Cf[base + _U(0) * lanes + _U(3)]
                a04 = Cf[base + _U(0) * lanes + _U(4)]
                a05 = Cf[base + _U(0) * lanes + _U(5)]
                a06 = Cf[base + _U(0) * lanes + _U(6)]
                a07 = Cf[base + _U(0) * lanes + _U(7)]
                a10 = a11 = a12 = a13 = a14 = a15 = a16 = a17 = 0.0
                if nt > 1:
                    a10 = Cf[base + _U(1) * lanes + _U(0)]
                    a11 = Cf[base + _U(1) * lanes + _U(1)]
                    a12 = Cf[base + _U(1) * lanes + _U(2)]
                    a13 = Cf[base + _U(1) * lanes + _U(3)]
                    a14 = Cf[base + _U(1) * lanes + _U(4)]
                    a15 = Cf[base + _U(1) * lanes + _U(5)]
                    a16 = Cf[base + _U(1) * lanes + _U(6)]
                    a17 = Cf[base + _U(1) * lanes + _U(7)]
                a20 = a21 = a22 = a23 = a24 = a25 = a26 = a27 = 0.0
                if nt > 2:
                    a20 = Cf[base + _U(2) * lanes + _U(0)]
                    a21 = Cf[base + _U(2) * lanes + _U(1)]
                    a22 = Cf[base + _U(2) * lanes + _U(2)]
                    a23 = Cf[base + _U(2) * lanes + _U(3)]
                    a24 = Cf[base + _U(2) * lanes + _U(4)]
                    a25 = Cf[base + _U(2) * lanes + _U(5)]
                    a26 = Cf[base + _U(2) * lanes + _U(6)]
                    a27 = Cf[base + _U(2) * lanes + _U(7)]
                a30 = a31 = a32 = a33 = a34 = a35 = a36 = a37 = 0.0
                if nt > 3:
                    a30 = Cf[base + _U(3) * lanes + _U(0)]
                    a31 = Cf[base + _U(3) * lanes + _U(1)]
                    a32 = Cf[base + _U(3) * lanes + _U(2)]
                    a33 = Cf[base + _U(3) * lanes + _U(3)]
                    a34 = Cf[base + _U(3) * lanes + _U(4)]
                    a35 = Cf[base + _U(3) * lanes + _U(5)]
                    a36 = Cf[base + _U(3) * lanes + _U(6)]
                    a37 = Cf[base + _U(3) * lanes + _U(7)]
                # columns j with rows past the band of j for some of these rows come first
                j0 = k - kd + t0
                j = j0 + 0
                if j >= 0 and j < k:
                    mb = _U(j) * col + _U(k - j) * lanes + o
                    m0 = Cf[mb + _U(0)]
                    m1 = Cf[mb + _U(1)]
                    m2 = Cf[mb + _U(2)]
                    m3 = Cf[mb + _U(3)]
                    m4 = Cf[mb + _U(4)]
                    m5 = Cf[mb + _U(5)]
                    m6 = Cf[mb + _U(6)]
                    m7 = Cf[mb + _U(7)]
                    cb = mb + _U(t0) * lanes
                    a00 -= Cf[cb + _U(0) * lanes + _U(0)] * m0
                    a01 -= Cf[cb + _U(0) * lanes + _U(1)] * m1
                    a02 -= Cf[cb + _U(0) * lanes + _U(2)] * m2
                    a03 -= Cf[cb + _U(0) * lanes + _U(3)] * m3
                    a04 -= Cf[cb + _U(0) * lanes + _U(4)] * m4
                    a05 -= Cf[cb + _U(0) * lanes + _U(5)] * m5
                    a06 -= Cf[cb + _U(0) * lanes + _U(6)] * m6
                    a07 -= Cf[cb + _U(0) * lanes + _U(7)] * m7
                j = j0 + 1
                if j >= 0 and j < k:
                    mb = _U(j) * col + _U(k - j) * lanes + o
                    m0 = Cf[mb + _U(0)]
                    m1 = Cf[mb + _U(1)]
                    m2 = Cf[mb + _U(2)]
                    m3 = Cf[mb + _U(3)]
                    m4 = Cf[mb + _U(4)]
                    m5 = Cf[mb + _U(5)]
                    m6 = Cf[mb + _U(6)]
                    m7 = Cf[mb + _U(7)]
                    cb = mb + _U(t0) * lanes
                    a00 -= Cf[cb + _U(0) * lanes + _U(0)] * m0
                    a01 -= Cf[cb + _U(0) * lanes + _U(1)] * m1
                    a02 -= Cf[cb + _U(0) * lanes + _U(2)] * m2
                    a03 -= Cf[cb + _U(0) * lanes + _U(3)] * m3
                    a04 -= Cf[cb + _U(0) * lanes + _U(4)] * m4
                    a05 -= Cf[cb + _U(0) * lanes + _U(5)] * m5
                    a06 -= Cf[cb + _U(0) * lanes + _U(6)] * m6
                    a07 -= Cf[cb + _U(0) * lanes + _U(7)] * m7
                    a10 -= Cf[cb + _U(1) * lanes + _U(0)] * m0
                    a11 -= Cf[cb + _U(1) * lanes + _U(1)] * m1
                    a12 -= Cf[cb + _U(1) * lanes + _U(2)] * m2
                    a13 -= Cf[cb + _U(1) * lanes + _U(3)] * m3
                    a14 -= Cf[cb + _U(1) * lanes + _U(4)] * m4
                    a15 -= Cf[cb + _U(1) * lanes + _U(5)] * m5
                    a16 -= Cf[cb + _U(1) * lanes + _U(6)] * m6
                    a17 -= Cf[cb + _U(1) * lanes + _U(7)] * m7
                j = j0 + 2
                if j >= 0 and j < k:
                    mb = _U(j) * col + _U(k - j) * lanes + o
                    m0 = Cf[mb + _U(0)]
                    m1 = Cf[mb + _U(1)]
                    m2 = Cf[mb + _U(2)]
                    m3 = Cf[mb + _U(3)]
                    m4 = Cf[mb + _U(4)]
                    m5 = Cf[mb + _U(5)]
                    m6 = Cf[mb + _U(6)]
                    m7 = Cf[mb + _U(7)]
                    cb = mb + _U(t0) * lanes
                    a00 -= Cf[cb + _U(0) * lanes + _U(0)] * m0
                    a01 -= Cf[cb + _U(0) * lanes + _U(1)] * m1
                    a02 -= Cf[cb + _U(0) * lanes + _U(2)] * m2
                    a03 -= Cf[cb + _U(0) * lanes + _U(3)] * m3
                    a04 -= Cf[cb + _U(0) * lanes + _U(4)] * m4
                    a05 -= Cf[cb + _U(0) * lanes + _U(5)] * m5
                    a06 -= Cf[cb + _U(0) * lanes + _U(6)] * m6
                    a07 -= Cf[cb + _U(0) * lanes + _U(7)] * m7
                    a10 -= Cf[cb + _U(1) * lanes + _U(0)] * m0
                    a11 -= Cf[cb + _U(1) * lanes + _U(1)] * m1
                    a12 -= Cf[cb + _U(1) * lanes + _U(2)] * m2
                    a13 -= Cf[cb + _U(1) * lanes + _U(3)] * m3
                    a14 -= Cf[cb + _U(1) * lanes + _U(4)] * m4
                    a15 -= Cf[cb + _U(1) * lanes + _U(5)] * m5
                    a16 -= Cf[cb + _U(1) * lanes + _U(6)] * m6
                    a17 -= Cf[cb + _U(1) * lanes + _U(7)] * m7
                    a20 -= Cf[cb + _U(2) * lanes + _U(0)] * m0
                    a21 -= Cf[cb + _U(2) * lanes + _U(1)] * m1
                    a22 -= Cf[cb + _U(2) * lanes + _U(2)] * m2
                    a23 -= Cf[cb + _U(2) * lanes + _U(3)] * m3
                    a24 -= Cf[cb + _U(2) * lanes + _U(4)] * m4
                    a25 -= Cf[cb + _U(2) * lanes + _U(5)] * m5
                    a26 -= Cf[cb + _U(2) * lanes + _U(6)] * m6
                    a27 -= Cf[cb + _U(2) * lanes + _U(7)] * m7
                for j in range(max(0, j0 + 3), k):
                    mb = _U(j) * col + _U(k - j) * lanes + o
                    m0 = Cf[mb + _U(0)]
                    m1 = Cf[mb + _U(1)]
                    m2 = Cf[mb + _U(2)]
                    m3 = Cf[mb + _U(3)]
                    m4 = Cf[mb + _U(4)]
                    m5 = Cf[mb + _U(5)]
                    m6 = Cf[mb + _U(6)]
                    m7 = Cf[mb + _U(7)]
                    cb = mb + _U(t0) * lanes
                    a00 -= Cf[cb + _U(0) * lanes + _U(0)] * m0
                    a01 -= Cf[cb + _U(0) * lanes + _U(1)] * m1
                    a02 -= Cf[cb + _U(0) * lanes + _U(2)] * m2
                    a03 -= Cf[cb + _U(0) * lanes + _U(3)] * m3
                    a04 -= Cf[cb + _U(0) * lanes + _U(4)] * m4
                    a05 -= Cf[cb + _U(0) * lanes + _U(5)] * m5
                    a06 -= Cf[cb + _U(0) * lanes + _U(6)] * m6
                    a07 -= Cf[cb + _U(0) * lanes + _U(7)] * m7
                    a10 -= Cf[cb + _U(1) * lanes + _U(0)] * m0
                    a11 -= Cf[cb + _U(1) * lanes + _U(1)] * m1
                    a12 -= Cf[cb + _U(1) * lanes + _U(2)] * m2
                    a13 -= Cf[cb + _U(1) * lanes + _U(3)] * m3
                    a14 -= Cf[cb + _U(1) * lanes + _U(4)] * m4
                    a15 -= Cf[cb + _U(1) * lanes + _U(5)] * m5
                    a16 -= Cf[cb + _U(1) * lanes + _U(6)] * m6
                    a17 -= Cf[cb + _U(1) * lanes + _U(7)] * m7
                    a20 -= Cf[cb + _U(2) * lanes + _U(0)] * m0
                    a21 -= Cf[cb + _U(2) * lanes + _U(1)] * m1
                    a22 -= Cf[cb + _U(2) * lanes + _U(2)] * m2
                    a23 -= Cf[cb + _U(2) * lanes + _U(3)] * m3
                    a24 -= Cf[cb + _U(2) * lanes + _U(4)] * m4
                    a25 -= Cf[cb + _U(2) * lanes + _U(5)] * m5
                    a26 -= Cf[cb + _U(2) * lanes + _U(6)] * m6
                    a27 -= Cf[cb + _U(2) * lanes + _U(7)] * m7
                    a30 -= Cf[cb + _U(3) * lanes + _U(0)] * m0
                    a31 -= Cf[cb + _U(3) * lanes + _U(1)] * m1
                    a32 -= Cf[cb + _U(3) * lanes + _U(2)] * m2
                    a33 -= Cf[cb + _U(3) * lanes + _U(3)] * m3
                    a34 -= Cf[cb + _U(3) * lanes + _U(4)] * m4
                    a35 -= Cf[cb + _U(3) * lanes + _U(5)] * m5
                    a36 -= Cf[cb + _U(3) * lanes + _U(6)] * m6
                    a37 -= Cf[cb + _U(3) * lanes + _U(7)] * m7
                if t0 == 0:  # the diagonal: store 1 / L[k, k]
                    ok &= (a00 > 0.0) & (a01 > 0.0) & (a02 > 0.0) & (a03 > 0.0)
                    ok &= (a04 > 0.0) & (a05 > 0.0) & (a06 > 0.0) & (a07 > 0.0)
                    i0 = 1.0 / math.sqrt(a00)
                    i1 = 1.0 / math.sqrt(a01)
                    i2 = 1.0 / math.sqrt(a02)
                    i3 = 1.0 / math.sqrt(a03)
                    i4 = 1.0 / math.sqrt(a04)
                    i5 = 1.0 / math.sqrt(a05)
                    i6 = 1.0 / math.sqrt(a06)
                    i7 = 1.0 / math.sqrt(a07)
                    a00 = i0
                    a01 = i1
                    a02 = i2
                    a03 = i3
                    a04 = i4
                    a05 = i5
                    a06 = i6
                    a07 = i7
                    a10 *= i0
                    a11 *= i1
                    a12 *= i2
                    a13 *= i3
                    a14 *= i4
                    a15 *= i5
                    a16 *= i6
                    a17 *= i7
                    a20 *= i0
                    a21 *= i1
                    a22 *= i2
                    a23 *= i3
                    a24 *= i4
                    a25 *= i5
                    a26 *= i6
                    a27 *= i7
                    a30 *= i0
                    a31 *= i1
                    a32 *= i2
                    a33 *= i3
                    a34 *= i4
                    a35 *= i5
                    a36 *= i6
                    a37 *= i7
                else:
                    a00 *= i0
                    a01 *= i1
                    a02 *= i2
                    a03 *= i3
                    a04 *= i4
                    a05 *= i5
                    a06 *= i6
                    a07 *= i7
                    a10 *= i0
                    a11 *= i1
                    a12 *= i2
                    a13 *= i3
                    a14 *= i4
                    a15 *= i5
                    a16 *= i6
                    a17 *= i7
                    a20 *= i0
                    a21 *= i1
                    a22 *= i2
                    a23 *= i3
                    a24 *= i4
                    a25 *= i5
                    a26 *= i6
                    a27 *= i7
                    a30 *= i0
                    a31 *= i1
                    a32 *= i2
                    a33 *= i3
                    a34 *= i4
                    a35 *= i5
                    a36 *= i6
                    a37 *= i7
                Cf[base + _U(0) * lanes + _U(0)] = a00
                Cf[base + _U(0) * lanes + _U(1)] = a01
                Cf[base + _U(0) * lanes + _U(2)] = a02
                Cf[base + _U(0) * lanes + _U(3)] = a03
                Cf[base + _U(0) * lanes + _U(4)] = a04
                Cf[base + _U(0) * lanes + _U(5)] = a05
                Cf[base + _U(0) * lanes + _U(6)] = a06
                Cf[base + _U(0) * lanes + _U(7)] = a07
                if nt > 1:
                    Cf[base + _U(1) * lanes + _U(0)] = a10
                    Cf[base + _U(1) * lanes + _U(1)] = a11
                    Cf[base + _U(1) * lanes + _U(2)] = a12
                    Cf[base + _U(1) * lanes + _U(3)] = a13
                    Cf[base + _U(1) * lanes + _U(4)] = a14
                    Cf[base + _U(1) * lanes + _U(5)] = a15
                    Cf[base + _U(1) * lanes + _U(6)] = a16
                    Cf[base + _U(1) * lanes + _U(7)] = a17
                if nt > 2:
                    Cf[base + _U(2) * lanes + _U(0)] = a20
                    Cf[base + _U(2) * lanes + _U(1)] = a21
                    Cf[base + _U(2) * lanes + _U(2)] = a22
                    Cf[base + _U(2) * lanes + _U(3)] = a23
                    Cf[base + _U(2) * lanes + _U(4)] = a24
                    Cf[base + _U(2) * lanes + _U(5)] = a25
                    Cf[base + _U(2) * lanes + _U(6)] = a26
                    Cf[base + _U(2) * lanes + _U(7)] = a27
                if nt > 3:
                    Cf[base + _U(3) * lanes + _U(0)] = a30
                    Cf[base + _U(3) * lanes + _U(1)] = a31
                    Cf[base + _U(3) * lanes + _U(2)] = a32
                    Cf[base + _U(3) * lanes + _U(3)] = a33
                    Cf[base + _U(3) * lanes + _U(4)] = a34
                    Cf[base + _U(3) * lanes + _U(5)] = a35
                    Cf[base + _U(3) * lanes + _U(6)] = a36
                    Cf[base + _U(3) * lanes + _U(7)] = a37
            for r in range(nr):  # forward substitution, row k: y[k] = (b[k] - sum) / L[k, k]
                xb = _U(k) * ks + r * rs + o
                s0 = xf[xb + _U(0)]
                s1 = xf[xb + _U(1)]
                s2 = xf[xb + _U(2)]
                s3 = xf[xb + _U(3)]
                s4 = xf[xb + _U(4)]
                s5 = xf[xb + _U(5)]
                s6 = xf[xb + _U(6)]
                s7 = xf[xb + _U(7)]
                for j in range(max(0, k - kd), k):
                    mb = _U(j) * col + _U(k - j) * lanes + o
                    yb = _U(j) * ks + r * rs + o
                    s0 -= Cf[mb + _U(0)] * xf[yb + _U(0)]
                    s1 -= Cf[mb + _U(1)] * xf[yb + _U(1)]
                    s2 -= Cf[mb + _U(2)] * xf[yb + _U(2)]
                    s3 -= Cf[mb + _U(3)] * xf[yb + _U(3)]
                    s4 -= Cf[mb + _U(4)] * xf[yb + _U(4)]
                    s5 -= Cf[mb + _U(5)] * xf[yb + _U(5)]
                    s6 -= Cf[mb + _U(6)] * xf[yb + _U(6)]
                    s7 -= Cf[mb + _U(7)] * xf[yb + _U(7)]
                xf[xb + _U(0)] = s0 * Cf[kb + _U(0)]
                xf[xb + _U(1)] = s1 * Cf[kb + _U(1)]
                xf[xb + _U(2)] = s2 * Cf[kb + _U(2)]
                xf[xb + _U(3)] = s3 * Cf[kb + _U(3)]
                xf[xb + _U(4)] = s4 * Cf[kb + _U(4)]
                xf[xb + _U(5)] = s5 * Cf[kb + _U(5)]
                xf[xb + _U(6)] = s6 * Cf[kb + _U(6)]
                xf[xb + _U(7)] = s7 * Cf[kb + _U(7)]
    return ok


@jit(slp=True)
def _forward_blocked(C, xf, nr, rs, ks) -> None:
    """:func:`forward_lanes` for a multiple of 8 lanes: row k of ``L y = b`` as one sum in
    registers per block of 8 lanes (as :func:`_cholesky_blocked`; the same order of
    operations as the column-oriented loop, so the same bits)."""
    n, kd1, nl = C.shape
    kd = kd1 - 1
    Cf = C.reshape(-1)
    lanes = _U(nl)
    col = _U(kd1) * lanes
    for blk in range(nl // 8):
        o = _U(blk * 8)
        for k in range(n):
            kb = _U(k) * col + o
            for r in range(nr):
                xb = _U(k) * ks + r * rs + o
                s0 = xf[xb + _U(0)]
                s1 = xf[xb + _U(1)]
                s2 = xf[xb + _U(2)]
                s3 = xf[xb + _U(3)]
                s4 = xf[xb + _U(4)]
                s5 = xf[xb + _U(5)]
                s6 = xf[xb + _U(6)]
                s7 = xf[xb + _U(7)]
                for j in range(max(0, k - kd), k):
                    mb = _U(j) * col + _U(k - j) * lanes + o
                    yb = _U(j) * ks + r * rs + o
                    s0 -= Cf[mb + _U(0)] * xf[yb + _U(0)]
                    s1 -= Cf[mb + _U(1)] * xf[yb + _U(1)]
                    s2 -= Cf[mb + _U(2)] * xf[yb + _U(2)]
                    s3 -= Cf[mb + _U(3)] * xf[yb + _U(3)]
                    s4 -= Cf[mb + _U(4)] * xf[yb + _U(4)]
                    s5 -= Cf[mb + _U(5)] * xf[yb + _U(5)]
                    s6 -= Cf[mb + _U(6)] * xf[yb + _U(6)]
                    s7 -= Cf[mb + _U(7)] * xf[yb + _U(7)]
                xf[xb + _U(0)] = s0 * Cf[kb + _U(0)]
                xf[xb + _U(1)] = s1 * Cf[kb + _U(1)]
                xf[xb + _U(2)] = s2 * Cf[kb + _U(2)]
                xf[xb + _U(3)] = s3 * Cf[kb + _U(3)]
                xf[xb + _U(4)] = s4 * Cf[kb + _U(4)]
                xf[xb + _U(5)] = s5 * Cf[kb + _U(5)]
                xf[xb + _U(6)] = s6 * Cf[kb + _U(6)]
                xf[xb + _U(7)] = s7 * Cf[kb + _U(7)]


@jit(slp=True)
def _backward_blocked(C, xf, nr, rs, ks) -> None:
    """:func:`backward_lanes` for a multiple of 8 lanes (row k of ``L^T x = y`` as one sum
    in registers per block of 8 lanes; the same bits as the column-oriented loop)."""
    n, kd1, nl = C.shape
    kd = kd1 - 1
    Cf = C.reshape(-1)
    lanes = _U(nl)
    col = _U(kd1) * lanes
    for blk in range(nl // 8):
        o = _U(blk * 8)
        for k in range(n - 1, -1, -1):
            kb = _U(k) * col + o
            for r in range(nr):
                xb = _U(k) * ks + r * rs + o
                s0 = xf[xb + _U(0)]
                s1 = xf[xb + _U(1)]
                s2 = xf[xb + _U(2)]
                s3 = xf[xb + _U(3)]
                s4 = xf[xb + _U(4)]
                s5 = xf[xb + _U(5)]
                s6 = xf[xb + _U(6)]
                s7 = xf[xb + _U(7)]
                for t in range(1, min(kd, n - 1 - k) + 1):
                    mb = kb + _U(t) * lanes
                    yb = (_U(k) + _U(t)) * ks + r * rs + o
                    s0 -= Cf[mb + _U(0)] * xf[yb + _U(0)]
                    s1 -= Cf[mb + _U(1)] * xf[yb + _U(1)]
                    s2 -= Cf[mb + _U(2)] * xf[yb + _U(2)]
                    s3 -= Cf[mb + _U(3)] * xf[yb + _U(3)]
                    s4 -= Cf[mb + _U(4)] * xf[yb + _U(4)]
                    s5 -= Cf[mb + _U(5)] * xf[yb + _U(5)]
                    s6 -= Cf[mb + _U(6)] * xf[yb + _U(6)]
                    s7 -= Cf[mb + _U(7)] * xf[yb + _U(7)]
                xf[xb + _U(0)] = s0 * Cf[kb + _U(0)]
                xf[xb + _U(1)] = s1 * Cf[kb + _U(1)]
                xf[xb + _U(2)] = s2 * Cf[kb + _U(2)]
                xf[xb + _U(3)] = s3 * Cf[kb + _U(3)]
                xf[xb + _U(4)] = s4 * Cf[kb + _U(4)]
                xf[xb + _U(5)] = s5 * Cf[kb + _U(5)]
                xf[xb + _U(6)] = s6 * Cf[kb + _U(6)]
                xf[xb + _U(7)] = s7 * Cf[kb + _U(7)]


@jit
def forward_lanes(C, x) -> None:
    """``L y = b`` in place for ``x`` (n, R, L) with the factor of :func:`cholesky_lanes`."""
    if C.shape[2] % 8 == 0:
        _forward_blocked(C, x.reshape(-1), *_row_strides(x))
        return
    n, kd1, nl = C.shape
    kd = kd1 - 1
    nr = _U(x.shape[1])
    Cf = C.reshape(-1)
    xf = x.reshape(-1)
    lanes = _U(nl)
    row = nr * lanes
    for k in range(n):
        cb = _U(k * kd1 * nl)
        _scale_rows(xf, _U(k) * row, Cf, cb, nr, lanes)
        for t in range(_U(1), _U(min(kd, n - 1 - k) + 1)):
            _axpy_rows(xf, (_U(k) + t) * row, _U(k) * row, Cf, cb + t * lanes, nr, lanes)


@jit
def backward_lanes(C, x) -> None:
    """``L^T x = y`` in place for ``x`` (n, R, L) with the factor of :func:`cholesky_lanes`."""
    if C.shape[2] % 8 == 0:
        _backward_blocked(C, x.reshape(-1), *_row_strides(x))
        return
    n, kd1, nl = C.shape
    kd = kd1 - 1
    nr = _U(x.shape[1])
    Cf = C.reshape(-1)
    xf = x.reshape(-1)
    lanes = _U(nl)
    row = nr * lanes
    for k in range(n - 1, -1, -1):
        cb = _U(k * kd1 * nl)
        for t in range(_U(1), _U(min(kd, n - 1 - k) + 1)):
            _axpy_rows(xf, _U(k) * row, (_U(k) + t) * row, Cf, cb + t * lanes, nr, lanes)
        _scale_rows(xf, _U(k) * row, Cf, cb, nr, lanes)


@jit
def solve_lanes(C, x) -> None:
    """Solve ``A x = b`` in place, ``x`` (n, R, L): R right-hand sides per lane."""
    forward_lanes(C, x)
    backward_lanes(C, x)


@jit
def cholesky_rows(C, xf, nr, rs, five_point: bool) -> bool:
    """:func:`cholesky_lanes` (a multiple of 8 lanes only) with the ``nr`` right-hand sides
    anywhere in the flat buffer ``xf``: unknown ``k`` of right-hand side ``r`` at
    ``xf[r rs + k L + lane]``, i.e. ``nr`` contiguous (n, L) fields ``rs`` elements apart
    (issue 10: the Newton kernel's fields are solved where they are, with no copy into an
    (n, R, L) stack). The same operations as :func:`cholesky_lanes`, the same bits."""
    return _cholesky_blocked(C, xf, _U(nr), _U(rs), _U(C.shape[2]), five_point)


@jit
def forward_rows(C, xf, nr, rs) -> None:
    """:func:`forward_lanes` on the layout of :func:`cholesky_rows`."""
    _forward_blocked(C, xf, _U(nr), _U(rs), _U(C.shape[2]))


@jit
def backward_rows(C, xf, nr, rs) -> None:
    """:func:`backward_lanes` on the layout of :func:`cholesky_rows`."""
    _backward_blocked(C, xf, _U(nr), _U(rs), _U(C.shape[2]))


@jit
def band_lanes(a_r, a_t, active, C) -> None:
    """Column band storage of A (module docstring) for a batch of pads, into ``C``.

    ``a_r`` (m, q+1, L), ``a_t`` (m+1, q, L) face coefficients, ``active`` (m, q, L) bool:
    cavitated nodes get an identity row and column; ``C`` (m q, q+1, L). Only the entries
    ``t = 0, 1, q`` are written (factor with ``cholesky_lanes(..., five_point=True)``)."""
    m, q1, nl = a_r.shape
    q = q1 - 1
    for j in range(m):
        for i in range(q):
            k = j * q + i
            for p in range(nl):
                act = active[j, i, p]
                diag = a_r[j, i, p] + a_r[j, i + 1, p] + a_t[j, i, p] + a_t[j + 1, i, p]
                C[k, 0, p] = 1.0 if act else diag
                east = i + 1 < q and not (act or active[j, i + 1, p])
                north = j + 1 < m and not (act or active[j + 1, i, p])
                if q > 1:
                    C[k, 1, p] = -a_r[j, i + 1, p] if east else 0.0
                C[k, q, p] = -a_t[j + 1, i, p] if north else 0.0


@jit
def operator_lanes(a_r, a_t, x, out) -> None:
    """``out = A x`` (the full operator, no cavitated rows) for interior ``x`` (m, q, L)."""
    m, q, nl = x.shape
    for j in range(m):
        for i in range(q):
            for p in range(nl):
                xc = x[j, i, p]
                xw = x[j, i - 1, p] if i > 0 else 0.0
                xe = x[j, i + 1, p] if i + 1 < q else 0.0
                xs = x[j - 1, i, p] if j > 0 else 0.0
                xn = x[j + 1, i, p] if j + 1 < m else 0.0
                out[j, i, p] = (
                    a_r[j, i + 1, p] * (xc - xe)
                    + a_r[j, i, p] * (xc - xw)
                    + a_t[j + 1, i, p] * (xc - xn)
                    + a_t[j, i, p] * (xc - xs)
                )


class BandedCholesky:
    """Band Cholesky factors of a batch of SPD pad matrices, reusable for extra RHS.

    Takes LAPACK's upper band storage as built by :func:`banded_upper` ((P, n, kd+1),
    ``ab[p, j, kd + i - j] = A[i, j]``) and factors the batch with :func:`cholesky_lanes`."""

    def __init__(self, ab: np.ndarray):
        P, n, kd1 = ab.shape
        kd = kd1 - 1
        C = np.zeros((n, kd1, P))
        for t in range(kd1):  # C[k, t] = A[k + t, k] = ab[k + t, kd - t]
            C[: n - t, t, :] = ab[:, t:, kd - t].T
        if not cholesky_lanes(C, np.empty((n, 0, P)), False):
            raise np.linalg.LinAlgError("pad matrix not positive definite")
        self.C = C

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Solve for ``rhs`` of shape (P, n_t-1, n_r-1) (one RHS per pad)."""
        P = rhs.shape[0]
        x = np.ascontiguousarray(rhs.reshape(P, -1).T)[:, None, :]
        solve_lanes(self.C, x)
        return x[:, 0, :].T.reshape(rhs.shape)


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
