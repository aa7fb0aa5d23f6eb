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
"""

from __future__ import annotations

import numpy as np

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
def _jit(fn):
    """``numba.njit``, cached on disk, ``fastmath`` (the 64-term sums may be reassociated:
    SIMD; no NaN/inf reach them inside the domain); compiled per process where no cache
    location is writable."""
    import numba

    opts = {"error_model": "numpy", "nogil": True, "fastmath": True}
    try:
        return numba.njit(cache=True, **opts)(fn)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return numba.njit(**opts)(fn)


@_jit
def rate_response(q, data, params, want_jacobian, out):
    """The tabulated squeeze response (the ``"state"`` damping of the interpolator) at
    states ``q`` (N, 6) inside the grid, compiled (numba): per state, the tricubic Hermite
    interpolant of the 13 channels of the two rate levels bracketing its ``u`` (gathered
    from ``data`` (nodes, L, 8, 13), node data of :func:`node_data` per level), combined
    along u by the cubic Hermite of ``(ΔF, ∂ΔF/∂u)`` at both levels (C¹ in ẏ) and linearly
    for the tilt-rate damping and the film.

    ``params`` = (y_max, cl/2, R, h_min, tilt fraction, κ Ω, ẏ_max, L, n_a, n_s, n_α).
    Writes ``out`` (N, 13): ``(ΔF − C_t (θ̇, ψ̇)) / w₃`` (3), Δh_min (1) and, with
    ``want_jacobian``, the derivative with respect to (ẏ, θ̇, ψ̇) (3 × 3, row-major)."""
    y_max, hc, R, hmin, tf = params[0], params[1], params[2], params[3], params[4]
    kom, vmax, L = params[5], params[6], int(params[7])
    n_a, n_s, n_alpha = int(params[8]), int(params[9]), int(params[10])
    H0 = np.empty(4)
    H1 = np.empty(4)
    H2 = np.empty(4)
    acc = np.empty(26)  # the 13 channels of the two levels
    W = np.empty(8)
    du = 2.0 / (L - 1)
    for n in range(q.shape[0]):
        y, th, ps, yd, thd, psd = q[n, 0], q[n, 1], q[n, 2], q[n, 3], q[n, 4], q[n, 5]
        a = abs(y)
        phi = np.sqrt(th * th + ps * ps)
        rho = tf * (hc - a - hmin) / R
        ua = a * ((n_a - 1) / y_max)
        ia = min(max(int(ua), 0), n_a - 2)
        ta = ua - ia
        us = phi / rho * (n_s - 1)
        is_ = min(max(int(us), 0), n_s - 2)
        ts = us - is_
        ual = np.arctan2(ps, th) * (n_alpha / (2.0 * np.pi))
        ual = ual % n_alpha
        ial = min(int(ual), n_alpha - 1)
        tal = ual - ial
        blk = 1 if y >= 0.0 else 0
        v0 = kom * (hc - a)
        U = np.arcsinh(vmax / v0)
        u = np.arcsinh(yd / v0) / U
        uu = (u + 1.0) * (0.5 * (L - 1))
        k = min(max(int(uu), 0), L - 2)
        tu = uu - k
        for H, t in ((H0, ta), (H1, ts), (H2, tal)):
            t2 = t * t
            t3 = t2 * t
            H[0] = 1.0 - 3.0 * t2 + 2.0 * t3
            H[1] = t - 2.0 * t2 + t3
            H[2] = 3.0 * t2 - 2.0 * t3
            H[3] = t3 - t2
        acc[:] = 0.0
        for c0 in range(2):
            for c1 in range(2):
                for c2 in range(2):
                    node = ((blk * n_a + ia + c0) * n_s + is_ + c1) * n_alpha + (
                        (ial + c2) % n_alpha)  # fmt: skip
                    block = data[node, k : k + 2].reshape(2, 8 * 13)  # contiguous
                    for o in range(8):
                        b0, b1, b2 = o >> 2, (o >> 1) & 1, o & 1
                        W[o] = H0[2 * c0 + b0] * H1[2 * c1 + b1] * H2[2 * c2 + b2]
                    for lv in range(2):
                        for o in range(8):
                            w = W[o]
                            for ch in range(13):
                                acc[lv * 13 + ch] += w * block[lv, 13 * o + ch]
        g = 1.0 - (y / hc) ** 2
        w3 = g * g * g
        t = tu
        t2 = t * t
        t3 = t2 * t
        h00 = 1.0 - 3.0 * t2 + 2.0 * t3
        h01 = (t - 2.0 * t2 + t3) * du
        h10 = 3.0 * t2 - 2.0 * t3
        h11 = (t3 - t2) * du
        for i in range(3):
            c_th = (1.0 - t) * acc[6 + 2 * i] + t * acc[13 + 6 + 2 * i]
            c_ps = (1.0 - t) * acc[7 + 2 * i] + t * acc[13 + 7 + 2 * i]
            dF = h00 * acc[i] + h01 * acc[3 + i] + h10 * acc[13 + i] + h11 * acc[13 + 3 + i]
            out[n, i] = (dF - c_th * thd - c_ps * psd) / w3
            if want_jacobian:
                d00 = 6.0 * t2 - 6.0 * t
                d01 = (3.0 * t2 - 4.0 * t + 1.0) * du
                d10 = 6.0 * t - 6.0 * t2
                d11 = (3.0 * t2 - 2.0 * t) * du
                dR = (d00 * acc[i] + d01 * acc[3 + i] + d10 * acc[13 + i]
                      + d11 * acc[13 + 3 + i]
                      - (acc[13 + 6 + 2 * i] - acc[6 + 2 * i]) * thd
                      - (acc[13 + 7 + 2 * i] - acc[7 + 2 * i]) * psd)  # fmt: skip
                du_dyd = 1.0 / (U * np.sqrt(v0 * v0 + yd * yd))
                out[n, 4 + 3 * i] = dR * du_dyd / du / w3
                out[n, 5 + 3 * i] = -c_th / w3
                out[n, 6 + 3 * i] = -c_ps / w3
        out[n, 3] = (1.0 - t) * acc[12] + t * acc[13 + 12]
