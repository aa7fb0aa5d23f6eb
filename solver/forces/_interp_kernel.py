"""Tricubic Hermite interpolation on a uniform grid with one periodic axis (the kernel of
the ``interpolator`` force model; pure functions, arrays in and out).

Data live on the nodes of a uniform grid in normalized coordinates ``u = (u0, u1, u2)``
(node ``i`` at ``u = i``; axis 2 periodic with ``n2`` nodes, axes 0 and 1 bounded). In each
cell the interpolant is the tensor product of cubic Hermite polynomials (Lekien & Marsden
2005, "Tricubic interpolation in three dimensions", Int. J. Numer. Meth. Eng. 63) whose node
data are the value and the derivatives ``∂0, ∂1, ∂2, ∂01, ∂02, ∂12, ∂012``. The derivatives
come from the node values:

- first derivatives by five-point, fourth-order finite differences (centred inside,
  one-sided within two nodes of a bounded end; periodic along axis 2), so the interpolant
  is C¹ and converges as ``O(h⁴)`` on smooth data;
- along the bounded axes, optionally a **monotonicity limiter**: where the data are
  monotone around a node (the secants of the four intervals about it, ``δ_{i−2} … δ_{i+1}``,
  share one sign), the derivative is clipped to ``[0, 3 min(|δ_l|,
  |δ_r|)]`` of that sign, the Fritsch–Carlson sufficient condition for a monotone cubic
  on each interval (Fritsch & Carlson 1980, SIAM J. Numer. Anal. 17; the filter of Hyman
  1983, SIAM J. Sci. Stat. Comput. 4). It leaves the two intervals about an extremum
  alone, is inactive on smooth data as ``h → 0`` (so it keeps the fourth order) and stops the
  overshoot of a steep profile (films near a wall);
- mixed derivatives by the linear five-point operators applied to the (limited) first
  derivatives, axis 0 first.

Each cell's 64 Hermite data are turned into monomial coefficients once
(:func:`cell_coefficients`), so an evaluation gathers one block per state and contracts
it with ``(1, t, t², t³)`` of the three local coordinates (:func:`evaluate_cells`).

The interpolator's squeeze-rate tables keep the Hermite node data per level (float32) and
are summed in the Hermite basis (:func:`rate_part`, numpy). The whole model — domain test,
static cell sum, weight, damping (none, C(y), or the rate tables) and the analytic Jacobian
— is also one compiled loop over the states (:func:`evaluate_states`, numba, cached on
disk, registered in :mod:`solver._jit`'s background precompile); the model uses it once it
is loaded and the numpy functions until then (``interpolator.use_compiled``), with the
same answers to rounding (~1e-12 of a row).

Polar axis (``u1 = 0``, ``zero_axis1_start``): the angular derivative divided by the
radius, ``(∂f/∂u2)/u1``, is evaluated with the axis-1 basis divided by ``u1`` analytically
(:func:`_over_t` in the first cell; the first basis function's data are constant along
axis 2 there and drop out), never as 0/0.
"""

from __future__ import annotations

import math

import numpy as np

from solver.forces.base import FILM, OK, OUTSIDE

#: FD_WEIGHTS[(n, i)]: weights of the fourth-order derivative at node i of a five-node
#: window (unit spacing), i = 0..4; row 2 is the centred stencil.
_FD5 = np.array([
    [-25.0, 48.0, -36.0, 16.0, -3.0],
    [-3.0, -10.0, 18.0, -6.0, 1.0],
    [1.0, -8.0, 0.0, 8.0, -1.0],
    [-1.0, 6.0, -18.0, 10.0, 3.0],
    [3.0, -16.0, 36.0, -48.0, 25.0],
]) / 12.0  # fmt: skip
LIMIT_FACTOR = 3.0  # Fritsch–Carlson: |d| <= 3 |δ| keeps a cubic monotone on its interval

#: Monomial coefficients of the cubic Hermite basis: p(t) = Σ_m HERMITE[m, j] t^m data_j with
#: data (f(0), f'(0), f(1), f'(1)) in cell units.
HERMITE = np.array([
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [-3.0, -2.0, 3.0, -1.0],
    [2.0, 1.0, -2.0, 1.0],
])  # fmt: skip


def _fd_weights(n: int) -> np.ndarray:
    """(n, n) derivative matrix of a bounded axis with n nodes (unit spacing)."""
    D = np.zeros((n, n))
    if n >= 5:
        for i in range(n):
            lo = min(max(i - 2, 0), n - 5)
            D[i, lo : lo + 5] = _FD5[i - lo]
        return D
    # too few nodes for five points: differentiate the polynomial through all of them
    x = np.arange(n, dtype=float)
    V = np.vander(x, n, increasing=True)  # V[i, m] = x_i^m
    dV = np.zeros_like(V)
    for m in range(1, n):
        dV[:, m] = m * x ** (m - 1)
    return dV @ np.linalg.inv(V)


def derivative(f: np.ndarray, axis: int, *, periodic: bool = False) -> np.ndarray:
    """∂f/∂u along ``axis`` (unit node spacing), fourth order; ``f`` any shape."""
    f = np.moveaxis(np.asarray(f, float), axis, 0)
    if periodic:
        d = (np.roll(f, 2, 0) - 8.0 * np.roll(f, 1, 0) + 8.0 * np.roll(f, -1, 0)
             - np.roll(f, -2, 0)) / 12.0  # fmt: skip
    else:
        d = np.tensordot(_fd_weights(f.shape[0]), f, axes=(1, 0))
    return np.moveaxis(d, 0, axis)


def limit_monotone(f: np.ndarray, d: np.ndarray, axis: int) -> np.ndarray:
    """Derivatives ``d`` of node values ``f`` along a bounded ``axis``, clipped where the
    data are locally monotone to the Fritsch–Carlson box (module docstring).

    "Locally monotone" at node i: the secants of the four intervals around it (i−2 … i+1,
    those that exist) share one strict sign. The wide test keeps the limiter off within
    two intervals of an extremum, where it would clip a smooth profile (and cost the
    fourth order); a steep one-signed profile, the case it is for, is limited."""
    f = np.moveaxis(np.asarray(f, float), axis, 0)
    d = np.moveaxis(np.array(d, float), axis, 0)
    n = f.shape[0]
    if n < 3:
        return np.moveaxis(d, 0, axis)
    delta = np.diff(f, axis=0)  # (n-1, ...): secant of interval j = [j, j+1]
    sgn_d = np.sign(delta)
    mono = np.ones(f.shape, bool)
    for shift in (-2, -1, 0, 1):  # intervals i + shift, where they exist
        j = np.arange(n) + shift
        ok = (j >= 0) & (j < n - 1)
        ref = sgn_d[np.clip(np.arange(n) - 1, 0, n - 2)]  # sign of the left (or first) secant
        s = sgn_d[np.clip(j, 0, n - 2)]
        same = (s == ref) & (s != 0)
        mono &= np.where(ok.reshape((n,) + (1,) * (f.ndim - 1)), same, True)
    left = delta[np.clip(np.arange(n) - 1, 0, n - 2)]
    right = delta[np.clip(np.arange(n), 0, n - 2)]
    sgn = np.sign(left)
    cap = LIMIT_FACTOR * np.minimum(np.abs(left), np.abs(right))
    clipped = sgn * np.clip(sgn * d, 0.0, cap)
    d = np.where(mono, clipped, d)
    return np.moveaxis(d, 0, axis)


def node_data(f: np.ndarray, *, limit: tuple[bool, bool] = (True, True),
              zero_axis1_start: bool = False) -> np.ndarray:  # fmt: skip
    """Hermite node data of values ``f`` (n0, n1, n2, C) (axis 2 periodic).

    Returns (n0, n1, n2, 2, 2, 2, C): ``[..., b0, b1, b2, c]`` is the derivative of order
    ``b0, b1, b2`` ∈ {0, 1} along each axis (unit spacing). ``limit``: apply the monotone
    limiter along axes 0 and 1. ``zero_axis1_start``: the nodes ``u1 = 0`` are one point
    (a polar axis): their values are exactly constant along axis 2, so the derivatives
    along axis 2 of the value and of its axis-0 derivative are set to exactly zero there
    (those along axis 2 of the axis-1 derivative stay: the slope leaving the axis depends
    on the direction)."""
    f = np.asarray(f, float)
    d0 = derivative(f, 0)
    if limit[0]:
        d0 = limit_monotone(f, d0, 0)
    d1 = derivative(f, 1)
    if limit[1]:
        d1 = limit_monotone(f, d1, 1)
    out = np.empty(f.shape[:3] + (2, 2, 2) + f.shape[3:])
    out[:, :, :, 0, 0, 0] = f
    out[:, :, :, 1, 0, 0] = d0
    out[:, :, :, 0, 1, 0] = d1
    out[:, :, :, 0, 0, 1] = derivative(f, 2, periodic=True)
    d01 = derivative(d0, 1)
    out[:, :, :, 1, 1, 0] = d01
    out[:, :, :, 1, 0, 1] = derivative(d0, 2, periodic=True)
    out[:, :, :, 0, 1, 1] = derivative(d1, 2, periodic=True)
    out[:, :, :, 1, 1, 1] = derivative(d01, 2, periodic=True)
    if zero_axis1_start:
        out[:, 0, :, :, 0, 1] = 0.0
    return out


#: HERMITE ⊗ HERMITE ⊗ HERMITE: monomial index 16p + 4q + r from data index 16i + 4j + k
HERMITE_3D = np.einsum("pi,qj,rk->pqrijk", HERMITE, HERMITE, HERMITE).reshape(64, 64)


def cell_coefficients(data: np.ndarray) -> np.ndarray:
    """Monomial coefficients of every cell from Hermite node data (n0, n1, n2, 2, 2, 2, C).

    Returns (n0-1, n1-1, n2, C, 64): the interpolant in cell ``(i, j, k)`` is
    ``Σ P[i, j, k, c, 16p + 4q + r] t0^p t1^q t2^r`` with ``t = u − (i, j, k)`` ∈ [0, 1]³
    (cell ``k`` of the periodic axis joins node ``k`` to node ``(k + 1) mod n2``)."""
    from solver._blas import single_thread_blas

    n0, n1, n2 = data.shape[:3]
    nc = data.shape[-1]
    nxt = (np.arange(n2) + 1) % n2
    # X[..., C, c0, b0, c1, b1, c2, b2] over the 8 corners c and derivative orders b
    X = np.empty((n0 - 1, n1 - 1, n2, nc, 2, 2, 2, 2, 2, 2))
    for c0 in (0, 1):
        for c1 in (0, 1):
            for c2 in (0, 1):
                block = data[c0 : n0 - 1 + c0, c1 : n1 - 1 + c1]
                block = block[:, :, nxt] if c2 else block
                X[:, :, :, :, c0, :, c1, :, c2, :] = np.moveaxis(block, -1, 3)
    X = X.reshape(-1, 64)  # data index 16 (2 c0 + b0) + 4 (2 c1 + b1) + (2 c2 + b2)
    with single_thread_blas():  # a threaded BLAS is slow on these skinny products (SPEC §3)
        P = X @ HERMITE_3D.T
    return P.reshape(n0 - 1, n1 - 1, n2, nc, 64)


def locate(u: np.ndarray, n: int, *, periodic: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Cell index and local coordinate ``t`` ∈ [0, 1] of normalized coordinates ``u``
    (bounded axes: ``u`` is assumed in ``[0, n − 1]``, the last node belongs to the last
    cell; periodic: any ``u``)."""
    if periodic:
        u = np.mod(u, n)
        i = np.minimum(u.astype(np.intp), n - 1)
    else:
        i = np.clip(u.astype(np.intp), 0, n - 2)
    return i, u - i


def powers(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(1, t, t², t³)`` and its derivative ``(0, 1, 2t, 3t²)``, each (N, 4)."""
    n = t.shape[0]
    p = np.empty((n, 4))
    d = np.empty((n, 4))
    p[:, 0] = 1.0
    p[:, 1] = t
    np.multiply(t, t, out=p[:, 2])
    np.multiply(p[:, 2], t, out=p[:, 3])
    d[:, 0] = 0.0
    d[:, 1] = 1.0
    np.multiply(t, 2.0, out=d[:, 2])
    np.multiply(p[:, 2], 3.0, out=d[:, 3])
    return p, d


def tensor_weights(w0: np.ndarray, w1: np.ndarray, w2: np.ndarray) -> np.ndarray:
    """(N, 64) products ``w0[p] w1[q] w2[r]`` at ``16p + 4q + r`` of three (N, 4) factors."""
    n = w0.shape[0]
    w01 = (w0[:, :, None] * w1[:, None, :]).reshape(n, 16)
    return (w01[:, :, None] * w2[:, None, :]).reshape(n, 64)


def evaluate_cells(P: np.ndarray, cells: np.ndarray, t0, t1, t2, *, gradient: bool = False,
                   axis2_over_t1: np.ndarray | None = None):  # fmt: skip
    """Interpolant of the cells ``P[cells]`` (P: (M, C, 64) flattened coefficients, any
    float type; the sums are double precision) at local coordinates ``t0, t1, t2`` (N,).

    Returns values (N, C) and, with ``gradient``, the derivatives along the three axes
    (3, N, C) in cell units. ``axis2_over_t1`` (N, 4), optional: the factors of axis 1 to
    use in place of ``(1, t1, t1², t1³)`` in the axis-2 derivative (a polar axis divides
    that derivative by the radius; see the interpolator)."""
    Pc = P[cells]
    if Pc.dtype != np.float64:
        Pc = Pc.astype(np.float64)
    p0, d0 = powers(t0)
    p1, d1 = powers(t1)
    p2, d2 = powers(t2)
    F = np.einsum("nck,nk->nc", Pc, tensor_weights(p0, p1, p2))
    if not gradient:
        return F
    q1 = p1 if axis2_over_t1 is None else axis2_over_t1
    g0 = np.einsum("nck,nk->nc", Pc, tensor_weights(d0, p1, p2))
    g1 = np.einsum("nck,nk->nc", Pc, tensor_weights(p0, d1, p2))
    g2 = np.einsum("nck,nk->nc", Pc, tensor_weights(p0, q1, d2))
    return F, np.stack([g0, g1, g2])


# ------------------------------------------------------------------ squeeze-rate tables
def hermite(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cubic Hermite basis ``(h00, h01, h10, h11)`` at ``t`` (N,) and its derivative,
    each (N, 4) (``p(t) = h00 f(0) + h01 f'(0) + h10 f(1) + h11 f'(1)``, unit cell)."""
    t2 = t * t
    t3 = t2 * t
    H = np.stack([1.0 - 3.0 * t2 + 2.0 * t3, t - 2.0 * t2 + t3, 3.0 * t2 - 2.0 * t3,
                  t3 - t2], axis=1)  # fmt: skip
    dH = np.stack([6.0 * t2 - 6.0 * t, 3.0 * t2 - 4.0 * t + 1.0, 6.0 * t - 6.0 * t2,
                   3.0 * t2 - 2.0 * t], axis=1)  # fmt: skip
    return H, dH


#: the Hermite basis index ``2 c + b`` along each axis of corner ``c = 4 c0 + 2 c1 + c2`` and
#: node datum ``o = 4 b0 + 2 b1 + b2`` of a cell (``_BASIS[axis][c, o]``)
_BASIS = tuple(2 * ((np.arange(8)[:, None] >> (2 - ax)) & 1)
               + ((np.arange(8)[None, :] >> (2 - ax)) & 1) for ax in range(3))  # fmt: skip
RATE_CHANNELS_USED = 12  # ΔF, ∂ΔF/∂u, C_t; the 13th (Δh_min) is stored, not used
NUMPY_CHUNK = 2048  # states per numpy pass of the rate part (its gathers are (N, 8, 2, 8, 12))


def rate_part(q: np.ndarray, data: np.ndarray, params: np.ndarray, jacobian: bool = False):
    """The tabulated squeeze response (damping ``"state"`` of the interpolator) at states
    ``q`` (N, 6) inside the grid, numpy (the twin of the rate branch of
    :func:`evaluate_states`, same formulas): per state, the tricubic Hermite interpolant
    of the channels of the two rate levels bracketing its ``u`` (gathered from ``data``
    (nodes, L, 8, 13), node data of :func:`node_data` per level), combined along u by the
    cubic Hermite of ``(ΔF, ∂ΔF/∂u)`` at both levels (C¹ in ẏ) and linearly for the
    tilt-rate damping.

    ``params`` = (y_max, cl/2, R, h_min, tilt fraction, κ Ω, ẏ_max, L, n_a, n_s, n_α) of
    the rate grid. Returns ``(ΔF − C_t (θ̇, ψ̇))`` (N, 3) and, with ``jacobian``, its
    derivative with respect to the state (N, 3, 6): analytic, in (y, θ, ψ) through the
    Hermite basis, the coordinates (a, s, α), the level coordinate u(y, ẏ) and the weight
    ``w₃``; else None."""
    n = q.shape[0]
    out = np.empty((n, 3))
    jac = np.empty((n, 3, 6)) if jacobian else None
    for lo in range(0, n, NUMPY_CHUNK):
        sl = slice(lo, lo + NUMPY_CHUNK)
        r, j = _rate_chunk(q[sl], data, params, jacobian)
        out[sl] = r
        if jacobian:
            jac[sl] = j
    return out, jac


def _rate_chunk(q, data, params, jacobian):
    y_max, hc, R, hmin, tf, kom, vmax = (float(x) for x in params[:7])
    L, n_a, n_s, n_al = (int(x) for x in params[7:11])
    y, th, ps, yd, thd, psd = (q[:, i] for i in range(6))
    a = np.abs(y)
    phi = np.hypot(th, ps)
    room = hc - a - hmin
    rho = tf * room / R
    ia, ta = locate(a * ((n_a - 1) / y_max), n_a)
    s = phi / rho
    us = s * (n_s - 1)
    is_, ts = locate(us, n_s)
    v0 = kom * (hc - a)
    U = np.arcsinh(vmax / v0)
    u = np.arcsinh(yd / v0) / U
    k, tu = locate((u + 1.0) * (0.5 * (L - 1)), L)
    blk = (y >= 0.0).astype(np.intp)
    H0, dH0 = hermite(ta)
    H1, dH1 = hermite(ts)
    first = (is_ == 0)[:, None]
    Q1 = np.where(first, _over_t(ts), H1 / np.where(first[:, 0], 1.0, us)[:, None])
    I0, I1, I2 = _BASIS
    c = np.arange(8)

    def sums(alpha, rows, kinds):
        """[value, ∂t_a, ∂t_s, (∂t_α)/u_s][kinds] of the channels (n, 2, 12) at ``rows``."""
        ial, tal = locate(alpha * (n_al / (2.0 * np.pi)), n_al, periodic=True)
        node = (
            ((blk * n_a + ia)[rows, None] + (c >> 2)) * n_s + (is_[rows, None] + ((c >> 1) & 1))
        ) * n_al + (ial[:, None] + (c & 1)) % n_al
        D = data[node[:, :, None], k[rows, None, None] + np.arange(2), :, :RATE_CHANNELS_USED]
        D = D.astype(np.float64)  # (n, 8 corners, 2 levels, 8 data, 12 channels)
        H2, dH2 = hermite(tal)
        factors = ((H0, H1, H2), (dH0, H1, H2), (H0, dH1, H2), (H0, Q1, dH2))
        out = []
        for kind in kinds:
            X0, X1, X2 = factors[kind]
            Wk = X0[rows][:, I0] * X1[rows][:, I1] * X2[:, I2]
            out.append(np.einsum("nco,nclok->nlk", Wk, D))
        return out

    du = 2.0 / (L - 1)
    Hu, dHu = hermite(tu)
    t = tu[:, None]
    qt, qp = thd[:, None], psd[:, None]

    def combine(X, h, rows=slice(None)):  # the numerator of the rate part from channels X
        tr = t[rows]
        c_th = (1.0 - tr) * X[:, 0, 6:12:2] + tr * X[:, 1, 6:12:2]
        c_ps = (1.0 - tr) * X[:, 0, 7:12:2] + tr * X[:, 1, 7:12:2]
        h = h[rows]
        dF = (h[:, 0:1] * X[:, 0, 0:3] + (h[:, 1:2] * du) * X[:, 0, 3:6]
              + h[:, 2:3] * X[:, 1, 0:3] + (h[:, 3:4] * du) * X[:, 1, 3:6])  # fmt: skip
        return dF - c_th * qt[rows] - c_ps * qp[rows], c_th, c_ps

    alpha = np.arctan2(ps, th)
    every = slice(None)
    if not jacobian:
        (X,) = sums(alpha, every, (0,))
    else:
        X, Xa, Xs, Xal = sums(alpha, every, (0, 1, 2, 3))
    num, c_th, c_ps = combine(X, Hu)
    g = 1.0 - (y / hc) ** 2
    w3 = (g * g * g)[:, None]
    out = num / w3
    if not jacobian:
        return out, None
    # ∂/∂t_u at fixed position (the linear C_t contributes its slope between the levels)
    d_u = (dHu[:, 0:1] * X[:, 0, 0:3] + (dHu[:, 1:2] * du) * X[:, 0, 3:6]
           + dHu[:, 2:3] * X[:, 1, 0:3] + (dHu[:, 3:4] * du) * X[:, 1, 3:6]
           - (X[:, 1, 6:12:2] - X[:, 0, 6:12:2]) * qt
           - (X[:, 1, 7:12:2] - X[:, 0, 7:12:2]) * qp)  # fmt: skip
    r_a = combine(Xa, Hu)[0] * ((n_a - 1) / y_max)
    r_s = combine(Xs, Hu)[0] * (n_s - 1)
    r_al = combine(Xal, Hu)[0] * (n_al / (2.0 * np.pi) * (n_s - 1))
    sign = np.where(blk == 1, 1.0, -1.0)
    dw3 = (3.0 * g * g * (-2.0 * y / hc**2))[:, None]
    r0 = np.sqrt(v0 * v0 + yd * yd)
    du_dy = kom * sign * (yd / (v0 * r0) - u * vmax / (v0 * np.sqrt(v0 * v0 + vmax * vmax))) / U
    ok = phi > 0
    ca = np.where(ok, th / np.where(ok, phi, 1.0), 1.0)[:, None]
    sa = np.where(ok, ps / np.where(ok, phi, 1.0), 0.0)[:, None]
    sg = sign[:, None]
    J = np.empty((q.shape[0], 3, 6))
    J[:, :, 0] = (sg * r_a + r_s * sg * (s / room)[:, None] + d_u * (du_dy / du)[:, None]
                  - out * dw3) / w3  # fmt: skip
    J[:, :, 1] = (r_s * ca - r_al * sa) / (rho[:, None] * w3)
    J[:, :, 2] = (r_s * sa + r_al * ca) / (rho[:, None] * w3)
    polar = np.flatnonzero(~ok)
    if polar.size:  # the means of opposite directions (evaluate_states)
        rs = [r_s[polar]] + [
            combine(sums(np.full(polar.size, 0.5 * np.pi * m), polar, (2,))[0], Hu, polar)[0]
            * (n_s - 1) for m in (1, 2, 3)]  # fmt: skip
        den = rho[polar, None] * w3[polar]
        J[polar, :, 1] = 0.5 * (rs[0] - rs[2]) / den
        J[polar, :, 2] = 0.5 * (rs[1] - rs[3]) / den
    J[:, :, 3] = d_u * (1.0 / (U * r0) / du)[:, None] / w3
    J[:, :, 4] = -c_th / w3
    J[:, :, 5] = -c_ps / w3
    return out, J


def _over_t(t: np.ndarray) -> np.ndarray:
    """The Hermite basis divided by t, (N, 4); the first function (1 at t = 0) is dropped:
    its coefficient is constant along the polar angle, so it has no angular derivative."""
    return np.stack([np.zeros_like(t), (1.0 - t) ** 2, 3.0 * t - 2.0 * t * t, t * t - t], axis=1)


# ------------------------------------------------------------- the compiled evaluation
def _jit(fn):
    """``numba.njit``, cached on disk, ``error_model="numpy"``, ``nogil`` and the fast-math
    flags that let the 64-term sums be reassociated (SIMD) but keep NaN and inf semantics
    (``nnan``/``ninf`` off: a NaN or infinite state must fail the domain test and come back
    ``outside_domain``, as on the numpy path); compiled per process where no cache
    location is writable."""
    import numba

    opts = {"error_model": "numpy", "nogil": True,
            "fastmath": {"reassoc", "contract", "nsz", "arcp"}}  # fmt: skip
    try:
        return numba.njit(cache=True, **opts)(fn)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return numba.njit(**opts)(fn)


#: damping modes of :func:`evaluate_states`
MODE_OFF, MODE_LOAD_PATH, MODE_STATE = 0, 1, 2
#: length of :func:`evaluate_states`' ``params``: 16 of the grid, the domain and the load-path
#: fit, 11 of the rate tables (``RateTables._params``)
N_PARAMS = 27


@_jit
def _cell_of(a, phi, alpha, fa, n_a, rho, n_s, fal, n_al):
    """The cell of a barrel grid (``n_a`` × ``n_s`` × ``n_al`` nodes; ``fa``, ``fal`` the
    node spacings' inverses along |y| and α, ``rho`` the tilt radius at |y|) holding the
    point (|y| = a, φ, α) and its local coordinates (:func:`locate`): ``(ia, ta, is_, ts,
    ial, tal, s, us)`` with ``s = φ/ρ`` and ``us = s (n_s − 1)``."""
    ua = a * fa
    ia = min(max(int(ua), 0), n_a - 2)
    s = phi / rho
    us = s * (n_s - 1)
    is_ = min(max(int(us), 0), n_s - 2)
    ual = (alpha * fal) % n_al
    ial = min(int(ual), n_al - 1)
    return ia, ua - ia, is_, us - is_, ial, ual - ial, s, us


@_jit
def _rate_sums(rdata, shape, cell, loc, us, k, nw, hu, hd, tu, thd, psd, Hb, dHb, Q1, R):
    """The rate part's numerator ``ΔF_i − C_t (θ̇, ψ̇)`` (before the weight) in the rate-grid
    cell ``cell`` = (block, i_a, i_s, i_α) at local coordinates ``loc`` = (t_a, t_s, t_α),
    levels ``k, k + 1``: per datum of the cell's 8 corners, the levels combined along u
    (cubic Hermite ``hu`` for ΔF, linear in ``tu`` for C_t), then weighted by the tricubic
    Hermite basis. Writes ``R[0, i]``; with ``nw`` > 1 also its derivatives along t_a
    (``R[1]``), t_s (``R[2]``), and (``nw`` = 4) t_α divided by u_s (``R[3]``, the polar
    axis: :func:`_over_t`), along t_u (``R[4]``, basis ``hd``) and the interpolated
    C_t columns (``R[5]``, ``R[6]``). ``Hb``, ``dHb`` (3, 4), ``Q1`` (4,): scratch."""
    rn_a, rn_s, rn_al = shape
    blk, ia, is_, ial = cell
    for ax in range(3):
        t = loc[ax]
        t2 = t * t
        t3 = t2 * t
        Hb[ax, 0] = 1.0 - 3.0 * t2 + 2.0 * t3
        Hb[ax, 1] = t - 2.0 * t2 + t3
        Hb[ax, 2] = 3.0 * t2 - 2.0 * t3
        Hb[ax, 3] = t3 - t2
        dHb[ax, 0] = 6.0 * t2 - 6.0 * t
        dHb[ax, 1] = 3.0 * t2 - 4.0 * t + 1.0
        dHb[ax, 2] = 6.0 * t - 6.0 * t2
        dHb[ax, 3] = 3.0 * t2 - 2.0 * t
    ts = loc[1]
    if is_ == 0:  # the basis over t_s (_over_t)
        Q1[0] = 0.0
        Q1[1] = (1.0 - ts) * (1.0 - ts)
        Q1[2] = 3.0 * ts - 2.0 * ts * ts
        Q1[3] = ts * ts - ts
    else:
        for m in range(4):
            Q1[m] = Hb[1, m] / us
    R[:] = 0.0
    tm = 1.0 - tu
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for c0 in range(2):
        for c1 in range(2):
            for c2 in range(2):
                node = ((blk * rn_a + ia + c0) * rn_s + is_ + c1) * rn_al + (
                    (ial + c2) % rn_al)  # fmt: skip
                for o in range(8):
                    j0 = 2 * c0 + (o >> 2)
                    j1 = 2 * c1 + ((o >> 1) & 1)
                    j2 = 2 * c2 + (o & 1)
                    D0 = rdata[node, k, o]
                    D1 = rdata[node, k + 1, o]
                    w0 = Hb[0, j0] * Hb[1, j1] * Hb[2, j2]
                    v0 = (
                        hu[0] * D0[0]
                        + hu[1] * D0[3]
                        + hu[2] * D1[0]
                        + hu[3] * D1[3]
                        - (tm * D0[6] + tu * D1[6]) * thd
                        - (tm * D0[7] + tu * D1[7]) * psd
                    )
                    v1 = (
                        hu[0] * D0[1]
                        + hu[1] * D0[4]
                        + hu[2] * D1[1]
                        + hu[3] * D1[4]
                        - (tm * D0[8] + tu * D1[8]) * thd
                        - (tm * D0[9] + tu * D1[9]) * psd
                    )
                    v2 = (hu[0] * D0[2] + hu[1] * D0[5] + hu[2] * D1[2] + hu[3] * D1[5]
                          - (tm * D0[10] + tu * D1[10]) * thd
                          - (tm * D0[11] + tu * D1[11]) * psd)  # fmt: skip
                    s0 += w0 * v0
                    s1 += w0 * v1
                    s2 += w0 * v2
                    if nw > 1:
                        w1 = dHb[0, j0] * Hb[1, j1] * Hb[2, j2]
                        w2 = Hb[0, j0] * dHb[1, j1] * Hb[2, j2]
                        w3 = Hb[0, j0] * Q1[j1] * dHb[2, j2] if nw > 3 else 0.0
                        for i, v in ((0, v0), (1, v1), (2, v2)):
                            R[1, i] += w1 * v
                            R[2, i] += w2 * v
                            R[3, i] += w3 * v
                            c_th = tm * D0[6 + 2 * i] + tu * D1[6 + 2 * i]
                            c_ps = tm * D0[7 + 2 * i] + tu * D1[7 + 2 * i]
                            # (1.0 * : the difference in double precision, not float32)
                            vu = (hd[0] * D0[i] + hd[1] * D0[3 + i] + hd[2] * D1[i]
                                  + hd[3] * D1[3 + i]
                                  - (1.0 * D1[6 + 2 * i] - D0[6 + 2 * i]) * thd
                                  - (1.0 * D1[7 + 2 * i] - D0[7 + 2 * i]) * psd)  # fmt: skip
                            R[4, i] += w0 * vu
                            R[5, i] += w0 * c_th
                            R[6, i] += w0 * c_ps
    R[0, 0] = s0
    R[0, 1] = s1
    R[0, 2] = s2


@_jit
def evaluate_states(q, order, cells, rdata, dcoef, params, mode, want_jacobian, F, J, hmin,
                    codes):  # fmt: skip
    """The whole interpolator at states ``q`` (N, 6), compiled: per state (in the order of the
    row indices ``order``, or of the rows where it is empty), the domain test,
    the static tricubic cell sum (3 forces and the film, monomial coefficients ``cells``
    (M, 4, 64)), the weight ``w(y)``, the damping of ``mode`` (:data:`MODE_OFF`;
    :data:`MODE_LOAD_PATH`: the C(y) spline ``dcoef`` (n_c − 1, 4, 9); :data:`MODE_STATE`:
    the rate tables ``rdata`` (nodes, L, 8, 13), as :func:`rate_part`) and, with
    ``want_jacobian``, the analytic ∂F/∂state (the static gradient as in the numpy path,
    the rate tables' by their Hermite basis as :func:`rate_part`). The order changes no
    number, only the memory traffic: states of one y slab of the rate grid share its
    ~0.2 MB of tables (L2-resident) where random states gather 6.6 kB each from all 3 MB.

    ``params`` (:data:`N_PARAMS`): y_max, cl/2, R, h_min, tilt fraction, n_a, n_s, n_α of
    the grid; the bounds y_max·(1+ε), ẏ_max·(1+ε), tilt-rate max·(1+ε), 1+ε of the domain;
    the failure film; the load-path spline's first node, spacing and node count; the rate
    tables' 11 parameters. Writes ``F`` (N, 3), ``J`` (N, 3, 6) (with ``want_jacobian``),
    ``hmin`` (N,) (the interpolated static film) and ``codes`` (N,) int8 (ok, outside_domain
    with NaN forces, film_failure with its forces); returns the number of flagged rows."""
    y_max, hc, Rc, hg, tf = params[0], params[1], params[2], params[3], params[4]
    n_a, n_s, n_al = int(params[5]), int(params[6]), int(params[7])
    ylim, vlim, tlim, slack, h_fail = params[8], params[9], params[10], params[11], params[12]
    dy0, dh, n_c = params[13], params[14], int(params[15])
    ry_max, rhc, rR, rhg, rtf = params[16], params[17], params[18], params[19], params[20]
    kom, rvmax, L = params[21], params[22], int(params[23])
    rn_a, rn_s, rn_al = int(params[24]), int(params[25]), int(params[26])
    fa = (n_a - 1) / y_max
    fal = n_al / (2.0 * np.pi)
    rfa = (rn_a - 1) / ry_max
    rfal = rn_al / (2.0 * np.pi)
    du = 2.0 / (L - 1) if L > 1 else 1.0
    P0 = np.empty(4)
    D0 = np.empty(4)
    P1 = np.empty(4)
    D1 = np.empty(4)
    O1 = np.empty(4)
    P2 = np.empty(4)
    D2 = np.empty(4)
    A = np.empty(16)
    B = np.empty(16)
    G = np.empty(4)
    Gd = np.empty((3, 3))  # (channel, axis a / s / α over s)
    Cd = np.empty(9)
    dCd = np.empty(9)
    Hb = np.empty((3, 4))  # rate grid: Hermite basis of a, s, α
    dHb = np.empty((3, 4))
    Q1 = np.empty(4)
    Rp = np.empty((4, 7, 3))  # _rate_sums at the state and (polar axis) at α = π/2, π, 3π/2
    hu = np.empty(4)  # Hermite basis along u and its derivative (times the level spacing
    hd = np.empty(4)  # for the ∂/∂u data)
    nan = np.nan
    flagged = 0
    sorted_ = order.shape[0] > 0
    for m_ in range(q.shape[0]):
        n = order[m_] if sorted_ else m_
        y, th, ps, yd, thd, psd = q[n, 0], q[n, 1], q[n, 2], q[n, 3], q[n, 4], q[n, 5]
        a = abs(y)
        phi = np.hypot(th, ps)
        room = hc - a - hg
        rho = tf * room / Rc
        if not (a <= ylim and phi <= rho * slack and abs(yd) <= vlim and abs(thd) <= tlim
                and abs(psd) <= tlim):  # fmt: skip
            codes[n] = OUTSIDE
            hmin[n] = nan
            for i in range(3):
                F[n, i] = nan
                if want_jacobian:
                    for j in range(6):
                        J[n, i, j] = nan
            flagged += 1
            continue
        # ---- static part: the cell and its local coordinates (kernel.locate)
        pos = y >= 0.0
        sign = 1.0 if pos else -1.0
        alpha = np.arctan2(ps, th)
        ia, ta, is_, ts, ial, tal, s, us = _cell_of(a, phi, alpha, fa, n_a, rho, n_s, fal, n_al)
        cell = (((n_a - 1 if pos else 0) + ia) * (n_s - 1) + is_) * n_al + ial
        for P, Dp, t in ((P0, D0, ta), (P1, D1, ts), (P2, D2, tal)):
            P[0] = 1.0
            P[1] = t
            P[2] = t * t
            P[3] = t * t * t
            Dp[0] = 0.0
            Dp[1] = 1.0
            Dp[2] = 2.0 * t
            Dp[3] = 3.0 * t * t
        if is_ == 0:  # (∂G/∂α)/s: u_s = t_s, the m = 0 coefficients do not depend on α
            O1[0] = 0.0
            O1[1] = 1.0
            O1[2] = ts
            O1[3] = ts * ts
        else:
            for m in range(4):
                O1[m] = P1[m] / us
        for c in range(4):
            grad = want_jacobian and c < 3
            for pq in range(16):
                o = 4 * pq
                c0, c1, c2, c3 = cells[cell, c, o], cells[cell, c, o + 1], cells[
                    cell, c, o + 2], cells[cell, c, o + 3]  # fmt: skip
                A[pq] = c0 + c1 * P2[1] + c2 * P2[2] + c3 * P2[3]
                if grad:
                    B[pq] = c1 + c2 * D2[2] + c3 * D2[3]
            v = 0.0
            g0 = 0.0
            g1 = 0.0
            g2 = 0.0
            for p in range(4):
                r = 4 * p
                sp = A[r] + A[r + 1] * P1[1] + A[r + 2] * P1[2] + A[r + 3] * P1[3]
                v += P0[p] * sp
                if grad:
                    g0 += D0[p] * sp
                    g1 += P0[p] * (A[r + 1] + A[r + 2] * D1[2] + A[r + 3] * D1[3])
                    g2 += P0[p] * (B[r] * O1[0] + B[r + 1] * O1[1] + B[r + 2] * O1[2]
                                   + B[r + 3] * O1[3])  # fmt: skip
            G[c] = v
            if grad:
                Gd[c, 0] = g0 * fa
                Gd[c, 1] = g1 * (n_s - 1)
                Gd[c, 2] = g2 * (fal * (n_s - 1))
        gw = 1.0 - (y / hc) ** 2
        w = gw * gw
        if phi > 0:
            ca = th / phi
            sa = ps / phi
        else:
            ca = 1.0
            sa = 0.0
        for i in range(3):
            f = G[i] / w
            F[n, i] = f
            if want_jacobian:
                dw = 2.0 * gw * (-2.0 * y / hc**2)
                J[n, i, 0] = (sign * Gd[i, 0] + Gd[i, 1] * sign * s / room - f * dw) / w
                J[n, i, 1] = (Gd[i, 1] * ca - Gd[i, 2] * sa) / (rho * w)
                J[n, i, 2] = (Gd[i, 1] * sa + Gd[i, 2] * ca) / (rho * w)
                J[n, i, 3] = 0.0
                J[n, i, 4] = 0.0
                J[n, i, 5] = 0.0
        film = G[3]
        # ---- the load path's C(y) (DampingFit)
        if mode == MODE_LOAD_PATH:
            k = min(max(int((y - dy0) / dh), 0), n_c - 2)
            ddy = y - (dy0 + k * dh)
            g3 = gw * gw * gw
            dw3 = 3.0 * (gw * gw) * (-2.0 * y / hc**2)
            for r in range(9):
                e0, e1, e2, e3 = dcoef[k, 0, r], dcoef[k, 1, r], dcoef[k, 2, r], dcoef[k, 3, r]
                Cd[r] = (((e0 * ddy + e1) * ddy + e2) * ddy + e3) / g3
                dCd[r] = ((3.0 * e0 * ddy + 2.0 * e1) * ddy + e2 - Cd[r] * dw3) / g3
            for i in range(3):
                F[n, i] -= Cd[3 * i] * yd + Cd[3 * i + 1] * thd + Cd[3 * i + 2] * psd
                if want_jacobian:
                    J[n, i, 0] -= dCd[3 * i] * yd + dCd[3 * i + 1] * thd + dCd[3 * i + 2] * psd
                    for j in range(3):
                        J[n, i, 3 + j] = -Cd[3 * i + j]
        # ---- the tabulated squeeze response (rate_part)
        elif mode == MODE_STATE:
            rroom = rhc - a - rhg
            rrho = rtf * rroom / rR
            ia, ta, is_, ts, ial, tal, rs, us = _cell_of(a, phi, alpha, rfa, rn_a, rrho, rn_s,
                                                          rfal, rn_al)  # fmt: skip
            v0 = kom * (rhc - a)
            U = np.arcsinh(rvmax / v0)
            u = np.arcsinh(yd / v0) / U
            uu = (u + 1.0) * (0.5 * (L - 1))
            k = min(max(int(uu), 0), L - 2)
            t = uu - k
            t2 = t * t
            t3 = t2 * t
            hu[0] = 1.0 - 3.0 * t2 + 2.0 * t3
            hu[1] = (t - 2.0 * t2 + t3) * du
            hu[2] = 3.0 * t2 - 2.0 * t3
            hu[3] = (t3 - t2) * du
            hd[0] = 6.0 * t2 - 6.0 * t
            hd[1] = (3.0 * t2 - 4.0 * t + 1.0) * du
            hd[2] = 6.0 * t - 6.0 * t2
            hd[3] = (3.0 * t2 - 2.0 * t) * du
            blk = 1 if pos else 0
            shape = (rn_a, rn_s, rn_al)
            _rate_sums(rdata, shape, (blk, ia, is_, ial), (ta, ts, tal), us, k,
                       4 if want_jacobian else 1, hu, hd, t, thd, psd, Hb, dHb, Q1,
                       Rp[0])  # fmt: skip
            # on the polar axis the tilt derivatives are the means of opposite directions
            # (the squeeze tables' slope leaving the axis need not be odd in α: a cone)
            polar = want_jacobian and phi == 0.0
            if polar:
                for m in range(1, 4):  # α = π/2, π, 3π/2
                    ual = (0.5 * np.pi * m * rfal) % rn_al
                    ial = min(int(ual), rn_al - 1)
                    _rate_sums(rdata, shape, (blk, ia, is_, ial), (ta, ts, ual - ial), us, k,
                               3, hu, hd, t, thd, psd, Hb, dHb, Q1, Rp[m])  # fmt: skip
            g = 1.0 - (y / rhc) ** 2
            w3 = g * g * g
            for i in range(3):
                rv = Rp[0, 0, i] / w3
                F[n, i] += rv
                if want_jacobian:
                    r_a = Rp[0, 1, i] * rfa
                    r_s = Rp[0, 2, i] * (rn_s - 1)
                    r_al = Rp[0, 3, i] * (rfal * (rn_s - 1))
                    d_u = Rp[0, 4, i]
                    r0 = np.sqrt(v0 * v0 + yd * yd)
                    du_dy = kom * sign * (yd / (v0 * r0) - u * rvmax / (
                        v0 * np.sqrt(v0 * v0 + rvmax * rvmax))) / U  # fmt: skip
                    dw3 = 3.0 * g * g * (-2.0 * y / rhc**2)
                    J[n, i, 0] += (sign * r_a + r_s * sign * (rs / rroom) + d_u * (du_dy / du)
                                   - rv * dw3) / w3  # fmt: skip
                    if polar:
                        J[n, i, 1] += 0.5 * (r_s - Rp[2, 2, i] * (rn_s - 1)) / (rrho * w3)
                        J[n, i, 2] += 0.5 * (Rp[1, 2, i] - Rp[3, 2, i]) * (rn_s - 1) / (
                            rrho * w3)  # fmt: skip
                    else:
                        J[n, i, 1] += (r_s * ca - r_al * sa) / (rrho * w3)
                        J[n, i, 2] += (r_s * sa + r_al * ca) / (rrho * w3)
                    J[n, i, 3] = d_u * (1.0 / (U * r0) / du) / w3
                    J[n, i, 4] = -Rp[0, 5, i] / w3
                    J[n, i, 5] = -Rp[0, 6, i] / w3
        hmin[n] = film
        if film <= h_fail:
            codes[n] = FILM
            flagged += 1
        else:
            codes[n] = OK
    return flagged


@_jit
def slab_order(q, n_a, n_alpha, y_max):
    """The rows of ``q`` (N, 6) ordered by y slab of a barrel grid (``n_a`` nodes along
    |y| ≤ ``y_max`` per sign of y) and then by α cell (``n_alpha``), stable: a counting sort
    of the key ``(slab + n_a [y ≥ 0]) (n_alpha + 1) + α cell`` (``np.argsort(key,
    kind="stable")`` of the same key, NaN rows included: a test)."""
    n = q.shape[0]
    n_keys = 2 * n_a * (n_alpha + 1)
    key = np.empty(n, np.intp)
    fa = (n_a - 1) / y_max
    fal = n_alpha / (2.0 * np.pi)
    for i in range(n):
        y = q[i, 0]
        a = abs(y)
        if not a <= y_max:  # beyond, inf and NaN: y_max (np.fmin)
            a = y_max
        k = int(a * fa)
        if y >= 0.0:
            k += n_a
        al = math.atan2(q[i, 2], q[i, 1]) * fal + 0.5 * n_alpha
        if not al >= 0.0:  # and NaN: 0 (np.fmax)
            al = 0.0
        if al > n_alpha:
            al = float(n_alpha)
        key[i] = k * (n_alpha + 1) + int(al)
    start = np.zeros(n_keys + 1, np.intp)
    for i in range(n):
        start[key[i] + 1] += 1
    for k in range(n_keys):
        start[k + 1] += start[k]
    out = np.empty(n, np.intp)
    for i in range(n):
        out[start[key[i]]] = i
        start[key[i]] += 1
    return out


def warm() -> None:
    """Compile :func:`evaluate_states` (or load it from numba's cache) for the one signature
    the interpolator calls it with, on zero states."""
    evaluate_states(np.zeros((0, 6)), np.zeros(0, np.intp), np.zeros((1, 4, 64)),
                    np.zeros((1, 2, 8, 13), np.float32), np.zeros((1, 4, 9)), np.zeros(N_PARAMS),
                    MODE_OFF, False, np.empty((0, 3)), np.empty((0, 3, 6)), np.empty(0),
                    np.empty(0, np.int8))  # fmt: skip
    slab_order(np.zeros((0, 6)), 2, 2, 1.0)
