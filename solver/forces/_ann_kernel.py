"""The compiled evaluation of the ``ann`` force model (issue 10; pure functions, arrays in and
out): the whole model of :mod:`solver.forces.ann` for each state in one loop — the domain
test, the film coordinates, the fused block-diagonal net in float64 (forward mode for the
Jacobian), the gates, the output transform and the learnt film — and a float32 bias-and-tanh
pass for the large batches, which stay on BLAS products.

:func:`evaluate_states` mirrors :meth:`AnnForceModel._one_jacobian` row by row (the same
formulas, the same order of the products' sums as a dot product over the inputs): the same
numbers as the numpy paths to rounding (~1e-15 of a row, a test). The layers are stored
transposed ``(inputs, outputs)`` in one flat array, and each layer's product is restricted
to its diagonal blocks (the three nets of the decomposition: the fused net's hidden and
output layers are block diagonal), so one state costs the three nets' ~6 600
multiply-adds, not the fused matrices' ~14 000; the loop over a block's outputs is
innermost and contiguous (SIMD without reassociating any sum).

:func:`bias_tanh32` is ``a = tanh(a + b)`` in place on a float32 batch with a rational
``tanh`` (:data:`TANH_P`, :data:`TANH_Q`; relative error 2.1e-8 in exact arithmetic, ≤ 3.2e-7
in float32; numpy's float32 ``tanh`` is 7.3 ns per element on the 2.0 GHz EPYC machines,
this 1.8 ns): the batches' forward passes spent 60 % of their time in ``tanh``.
"""

from __future__ import annotations

import math

import numpy as np

from solver.forces.base import FILM, OK, OUTSIDE

#: ``tanh(x) ≈ x P(x²)/Q(x²)`` for ``|x| ≤ TANH_CLAMP`` (1 beyond, where ``1 − tanh`` <
#: 3.1e-8): coefficients of ``P`` and ``Q`` in powers of ``x²`` from a Lawson
#: (iteratively reweighted least-squares) fit of the relative error on 20 000 points of
#: [1e-4, 9]; max relative error 2.08e-8 (a test checks it on 2e6 points).
TANH_P = (0.9999999795519262, 0.13381143917490124, 0.0034957268350191673,
          2.0611286424697135e-05, 1.33575572269784e-08)  # fmt: skip
TANH_Q = (1.0, 0.46714459580400386, 0.02587751457391253, 0.00032858583609357426,
          7.777777445878986e-07)  # fmt: skip
TANH_CLAMP = 9.0

#: ``params`` of :func:`evaluate_states`, by index
(P_H, P_R, P_EH, P_ER, P_YMAX, P_HMIN, P_YDMAX, P_TRMAX, P_HFAIL, P_ASINH, P_C0, P_C1,
 P_C2) = range(13)  # fmt: skip
N_PARAMS = 13


def _jit(fn):
    """``numba.njit``, cached on disk, ``error_model="numpy"``, ``nogil``; strict IEEE
    arithmetic (no fast-math: the sums keep the numpy paths' order, NaN and inf states fail
    the domain test); compiled per process where no cache location is writable."""
    import numba

    opts = {"error_model": "numpy", "nogil": True}
    try:
        return numba.njit(cache=True, **opts)(fn)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return numba.njit(**opts)(fn)


@_jit
def tanh_rational(x):
    """``tanh(x)`` by :data:`TANH_P` / :data:`TANH_Q` (float64 in, float64 out)."""
    c = min(max(x, -TANH_CLAMP), TANH_CLAMP)
    s = c * c
    p = TANH_P[0] + s * (TANH_P[1] + s * (TANH_P[2] + s * (TANH_P[3] + s * TANH_P[4])))
    q = TANH_Q[0] + s * (TANH_Q[1] + s * (TANH_Q[2] + s * (TANH_Q[3] + s * TANH_Q[4])))
    return c * p / q


_P32 = tuple(np.float32(c) for c in TANH_P)
_Q32 = tuple(np.float32(c) for c in TANH_Q)
_CLAMP32 = np.float32(TANH_CLAMP)


@_jit
def bias_tanh32(a, b):
    """``a[i, j] = tanh(a[i, j] + b[j])`` in place, ``a`` (N, m) float32, ``b`` (m,) float32:
    :func:`tanh_rational` in float32 arithmetic (8 SIMD lanes; relative error ≤ 3.2e-7,
    the rounding of the polynomials, against numpy's float32 ``tanh``'s 1.1e-7 and the
    float32 products' ~1e-6; 1.8 ns per element against numpy's 7.3, and 3.4 in float64)."""
    n, m = a.shape
    for i in range(n):
        for j in range(m):
            c = min(max(a[i, j] + b[j], -_CLAMP32), _CLAMP32)
            s = c * c
            p = _P32[0] + s * (_P32[1] + s * (_P32[2] + s * (_P32[3] + s * _P32[4])))
            q = _Q32[0] + s * (_Q32[1] + s * (_Q32[2] + s * (_Q32[3] + s * _Q32[4])))
            a[i, j] = c * p / q


@_jit
def evaluate_states(q, speed, params, lo, hi, w, info, blocks, gidx, ginv, gsat,
                    want_jacobian, F, J, hmin, codes):  # fmt: skip
    """Forces ``F`` (N, 3), the learnt film ``hmin`` (N,), the codes (N,) int8 and, with
    ``want_jacobian``, ``∂F/∂state`` ``J`` (N, 3, 6) of states ``q`` (N, 6) at ``speed``
    (the model's speed range is checked by the caller); returns how many rows are flagged.

    ``params`` (:data:`N_PARAMS`): the film coordinates' half clearance and collar radius,
    the barrel's (the same numbers, from the bearing file) and its bounds (slack included),
    the failure film, the output transform (1 asinh) and its scales; ``lo, hi`` (d) the
    training box of the inputs (slack included; d = 7 with the speed); ``w`` the fused net's
    layers, each transposed (inputs, outputs) row-major, and its biases, flat; ``info`` (L,
    4) per layer the offsets of its weights and biases and its numbers of inputs and
    outputs; ``blocks`` (L, K, 4) per layer its diagonal blocks ``(in_start, in_end,
    out_start, out_end)`` (empty ones allowed); ``gidx, ginv, gsat`` (G) the gates' feature
    columns, inverse scales and saturations (0: linear)."""
    n_states = q.shape[0]
    d = lo.shape[0]
    L = info.shape[0]
    width = 0
    for k in range(L):
        width = max(width, info[k, 3])
    H, R = params[P_H], params[P_R]
    rows = 7 if want_jacobian else 1
    cur = np.zeros((7, max(width, d)))
    nxt = np.zeros((7, max(width, d)))
    seed = np.zeros((7, d))  # the features (row 0) and ∂f/∂q_i (row 1 + i)
    x = np.zeros(d)
    G = gidx.shape[0]
    z = np.zeros(G + 1)
    dz = np.zeros(G + 1)
    g = np.zeros(4)
    dg = np.zeros((4, 6))
    scale = (params[P_C0], params[P_C1], params[P_C2])
    flagged = 0
    for n in range(n_states):
        y, th, ps, yd, thd, psd = q[n, 0], q[n, 1], q[n, 2], q[n, 3], q[n, 4], q[n, 5]
        x[0], x[1], x[2], x[3], x[4], x[5] = y, th, ps, yd, thd, psd
        if d == 7:
            x[6] = speed
        edge = params[P_EH] - abs(y) - params[P_ER] * math.hypot(th, ps)
        inside = (abs(y) <= params[P_YMAX] and edge > params[P_HMIN]
                  and abs(yd) <= params[P_YDMAX] and abs(thd) <= params[P_TRMAX]
                  and abs(psd) <= params[P_TRMAX])  # fmt: skip
        for j in range(d):
            inside = inside and lo[j] <= x[j] <= hi[j]
        if not inside:
            codes[n] = OUTSIDE
            F[n, 0] = F[n, 1] = F[n, 2] = np.nan
            hmin[n] = np.nan
            if want_jacobian:
                J[n, :, :] = np.nan
            flagged += 1
            continue
        # the film coordinates and their derivatives (the forward mode's seed)
        dd = H * H - y * y
        sc = R * H / dd
        ds = 2.0 * R * H * y / (dd * dd)
        for j in range(d):
            seed[0, j] = x[j]
        seed[0, 0] = math.log((H + y) / (H - y))
        seed[0, 1] = th * sc
        seed[0, 2] = ps * sc
        if want_jacobian:
            seed[1:, :] = 0.0
            seed[1, 0] = 2.0 * H / dd
            seed[1, 1] = th * ds
            seed[1, 2] = ps * ds
            seed[2, 1] = sc
            seed[3, 2] = sc
            seed[4, 3] = seed[5, 4] = seed[6, 5] = 1.0
        for r in range(rows):
            for j in range(d):
                cur[r, j] = seed[r, j]
        # the fused net, block by block: value row 0, tangent rows 1..6
        for k in range(L):
            woff, boff, nout = info[k, 0], info[k, 1], info[k, 3]
            for i in range(nout):
                nxt[0, i] = w[boff + i]
            for r in range(1, rows):
                for i in range(nout):
                    nxt[r, i] = 0.0
            for b in range(blocks.shape[1]):
                i0, i1, o0, o1 = blocks[k, b, 0], blocks[k, b, 1], blocks[k, b, 2], blocks[k, b, 3]
                for j in range(i0, i1):
                    wj = w[woff + j * nout + o0 : woff + j * nout + o1]
                    for r in range(rows):  # (slices: a loop LLVM vectorizes, 2.7x faster)
                        a = cur[r, j]
                        dst = nxt[r, o0:o1]
                        for i in range(o1 - o0):
                            dst[i] += a * wj[i]
            if k < L - 1:  # tanh: the tangents scale by 1 − a²
                for i in range(nout):
                    t = math.tanh(nxt[0, i])
                    nxt[0, i] = t
                    s = 1.0 - t * t
                    for r in range(1, rows):
                        nxt[r, i] *= s
            cur, nxt = nxt, cur
        # the gates z = (1, s_k(f_j a_j⁻¹)) and their slopes
        z[0] = 1.0
        for j in range(G):
            u = seed[0, gidx[j]] * ginv[j]
            kk = gsat[j]
            if kk > 0.0:
                z[1 + j] = math.asinh(kk * u) / kk
                dz[1 + j] = ginv[j] / math.sqrt(1.0 + kk * u * kk * u)
            else:
                z[1 + j] = u
                dz[1 + j] = ginv[j]
        for c in range(4):
            acc = 0.0
            for b in range(G + 1):
                acc += z[b] * cur[0, 4 * b + c]
            g[c] = acc
        if want_jacobian:
            for c in range(4):
                for i in range(6):
                    acc = 0.0
                    for b in range(G + 1):
                        acc += z[b] * cur[1 + i, 4 * b + c]
                    for j in range(G):
                        acc += dz[1 + j] * seed[1 + i, gidx[j]] * cur[0, 4 * (1 + j) + c]
                    dg[c, i] = acc
        h = params[P_HFAIL] * math.exp(g[3])
        hmin[n] = h
        wy = dd / (H * H)
        wy = wy * wy
        if h <= params[P_HFAIL]:  # learnt film failure: no forces
            codes[n] = FILM
            F[n, 0] = F[n, 1] = F[n, 2] = np.nan
            if want_jacobian:
                J[n, :, :] = np.nan
            flagged += 1
            continue
        codes[n] = OK
        ky = 4.0 * y / dd  # −w′/w
        for c in range(3):
            if params[P_ASINH] > 0.0:
                Fc = math.sinh(g[c]) * scale[c] / wy
                dG = math.cosh(g[c]) * scale[c] / wy
            else:
                Fc = g[c] / wy
                dG = 1.0 / wy
            F[n, c] = Fc
            if want_jacobian:
                for i in range(6):
                    J[n, c, i] = dg[c, i] * dG
                J[n, c, 0] += Fc * ky
    return flagged


def warm() -> None:
    """Compile :func:`evaluate_states` and :func:`bias_tanh32` (or load them from numba's
    cache) for the signatures the model calls them with, on zero states."""
    L = 3
    evaluate_states(np.zeros((0, 6)), 0.0, np.zeros(N_PARAMS), np.zeros(6), np.zeros(6),
                    np.zeros(1), np.zeros((L, 4), np.int64), np.zeros((L, 3, 4), np.int64),
                    np.zeros(5, np.int64), np.zeros(5), np.zeros(5), False, np.empty((0, 3)),
                    np.empty((0, 3, 6)), np.empty(0), np.empty(0, np.int8))  # fmt: skip
    bias_tanh32(np.zeros((0, 4), np.float32), np.zeros(4, np.float32))
