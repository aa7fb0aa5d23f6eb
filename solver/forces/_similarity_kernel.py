r"""The compiled evaluation of the ``similarity`` model: one fused loop over states and pads.

Private helper of :mod:`solver.forces.similarity` (docs/similarity.md, "Cost"). The numpy
path of the model (``TableSet.interpolate`` and the model's ``_evaluate_numpy``) does the
same arithmetic as a sequence of array passes; for a single state that is ~100 small numpy
calls (≈ 1 µs each of interpreter and dispatch overhead for 29 × 5 × 4 numbers of work),
for a batch it is memory traffic through (4, 29, N)-sized temporaries. This kernel does, per
state and pad, in registers:

1. the pivot film and the four table variables from the state (the probed affine maps of
   :class:`solver.forces.similarity._Pads`),
2. the cell on each sinh-spaced axis (a bucket of the float32 bits and one node comparison,
   the numpy path's ``asinh`` formula near nodes: :func:`cell`) and the Kuhn simplex
   (sorted cell coordinates),
3. the five-corner gathers of (load, moment, min film, equilibrium indicator) and, for the
   Jacobian, the interpolant's gradient (constant on the simplex),
4. the load scale, the pad's contribution to (F_y, M_x, M_z) through the linear map of
   :func:`solver.thrust.film.collar_loads`, the chain rule of the Jacobian to the state,
5. the pad's minimum film (loaded: table; unloaded: the plane at the solver's start tilt,
   or the middle of its tilt bracket, minimum over the grid's node rows, as
   ``_similarity_table.start_tilt_min_film``) and the state's minimum,

and flags per state what the status logic needs (barrel screen, table variable outside its
table, film at or below the failure film, no tilt equilibrium); the caller writes the
messages of the (rare) flagged states.

It reproduces the numpy path's float32 arithmetic of the interpolant operation by operation
(cell search, local coordinates, weights, sequential five-term sums: the same rounding) and
its tie-breaking of the simplex sort (stable descending order for small calls, as
``np.argsort``; the sorting network with strict comparisons for large ones), so the two
paths agree to rounding in the float64 sums (≈ 1e-15 relative), not merely to the tables'
accuracy. Compiled with ``cache=True`` (:func:`solver.thrust.reynolds.jit`); the model
decides when to use it (:func:`solver.forces.similarity.use_compiled`).
"""

from __future__ import annotations

import math

import numpy as np

from solver.forces._similarity_table import EQUILIBRIUM, LOAD, MIN_FILM, MOMENT
from solver.thrust import reynolds as rey

# columns of the per-pad float64 constants ``pf`` (P, N_PF)
R_M, R_O, R_I, R_O4, B0 = range(5)
VAR0 = 5  # 5 columns: (h_p, g_xi r_o, ḣ_p, ġ_xi r_o, ġ_eta r_o) at q = 0
VAR_MAP = VAR0 + 5  # 5 x 6 columns: ∂(those)/∂q, row-major (variable, state)
PLANE0 = VAR_MAP + 30  # 3 columns: (h0, g_xi, g_eta) at q = 0
DPLANE = PLANE0 + 3  # 6 x 6 columns: ∂plane/∂q, row-major (plane, state)
LOAD_MAP = DPLANE + 36  # 3 columns: (F_y, M_x, M_z) per unit pad load
MOMENT_MAP = LOAD_MAP + 3  # 3 columns: (F_y, M_x, M_z) per unit ∫ p ξ dA
N_PF = MOMENT_MAP + 3
# per-pad, per-axis float32 constants ``tf`` (P, 4, N_TF)
INV_SCALE, V_LO, INV_DV, J_MAX, LO, HI = range(6)
N_TF = 6
# per-pad int64 constants ``ti`` (P, 13): node offsets (4), strides (4), table offset,
# rows of the axes' padded node lists in ``search`` (4)
NODE_OFF, STRIDE, TAB_OFF, SEARCH_OFF = 0, 4, 8, 9
#: the bucket search's cell is the numpy path's (sinh-map formula in float32) wherever the
#: cell coordinate is inside (EDGE, 1 - EDGE): the two differ only within a few float32
#: roundings of u (~1e-5) of a node; nearer to a node the kernel evaluates the formula
EDGE = np.float32(1e-3)
KEY_SHIFT = 19  # a float32's bucket: its top 13 bits (sign, exponent, 4 mantissa bits)

# state flags (uint8, OR-ed): what the caller's status logic looks at
SCREEN = 1  # outside the barrel's |state| limits or edge film (the domain names it)
TABLE = 2  # a table variable outside its table
THIN = 4  # the state's minimum film <= the failure film
NO_EQ = 8  # a pad nearer to nodes without tilt equilibrium (indicator < threshold)

_NETWORK = ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2))  # 4-input sorting network


@rey.jit
def cell(x32, a, row, node_off, bucket, search, n_steps, nodes, inv_width, bits_f, bits_u):
    """The cell ``j`` of float32 ``x32`` on one table axis (``a``: its ``tf`` row; ``row``:
    its ``bucket``/``search`` row; ``node_off``: its first node in ``nodes``), its node
    index ``kk`` and cell coordinate ``t``, exactly as ``TableSet.interpolate`` finds them:
    ``j = ⌊clamp((asinh(x/c) − v_lo)/dv, 0, n − 2)⌋`` in float32.

    The formula costs an ``asinhf`` (≈ 30 ns, half the kernel); instead the last node <= x
    comes from the bucket of x's float32 bits (sign, exponent, leading mantissa bits) and at
    most ``n_steps`` node comparisons. The two agree except where float32 rounding of the
    formula puts x on the other side of a node, within ~1e-5 of it in cell units: where the
    cell coordinate is not inside (EDGE, 1 − EDGE) (or is NaN) the formula decides."""
    bits_f[0] = x32
    j = np.int64(bucket[row, bits_u[0] >> KEY_SHIFT])
    for _ in range(n_steps):
        j += search[row, j + 1] <= x32
    kk = j + node_off
    t = (x32 - nodes[kk]) * inv_width[kk]
    if t > EDGE and t < np.float32(1.0) - EDGE:
        return j, kk, t
    zero32 = np.float32(0.0)
    if x32 == zero32:  # asinh(±0) = ±0 exactly
        u = (zero32 - a[V_LO]) * a[INV_DV]
    else:
        u = (np.float32(math.asinh(x32 * a[INV_SCALE])) - a[V_LO]) * a[INV_DV]
    u = u if u < a[J_MAX] else a[J_MAX]  # fmin (NaN -> the last cell)
    u = u if u > zero32 else zero32  # fmax
    j = np.int64(u)
    kk = j + node_off
    return j, kk, (x32 - nodes[kk]) * inv_width[kk]


@rey.jit
def plane_min_film(h0, g_xi, g, cos_rows, sin_rows, r_i, r_o):
    """Minimum node film of the plane ``h0 + g_xi ξ + g η`` over a pad's node rows (cos, sin
    of ``u = ϑ_p − ϑ_j``): on a row ``h0 + r (g_xi cos u + g sin u)``, smallest at r_i or
    r_o (``_similarity_table._plane_min_film`` finds the same row analytically)."""
    f = np.inf
    for r in range(cos_rows.size):
        fr = g_xi * cos_rows[r] + g * sin_rows[r]
        if fr < f:
            f = fr
    return h0 + (r_o if f < 0 else r_i) * f


@rey.jit
def evaluate_states(q, speed, mu_speed, pf, rows, tf, ti, nodes, inv_width, bucket, search,
                    n_steps, values, screen, h_floor_fraction, h_fail, min_eq, small, F, J,
                    hmin, kmin, flags):  # fmt: skip
    """Fill forces ``F`` (N, 3), the Jacobian ``J`` (N, 3, 6; pass (0, 3, 6) for none),
    the minimum film ``hmin`` (N,), its pad ``kmin`` (N,) and the flags (N,) uint8 of
    states ``q`` (N, 6) at ``speed``; returns the flags' OR over the states (outputs are
    arguments: a call returns no arrays, whose boxing costs µs).

    ``mu_speed`` = μ_ref Ω; ``pf``, ``tf``, ``ti``: per-pad constants (the module constants
    name the columns); ``rows`` (2, P, n_t + 1): cos, sin of the pad grid's node rows;
    ``nodes``, ``inv_width``: the axes' nodes and inverse cell widths (float32, all axes
    concatenated); ``bucket``, ``search``, ``n_steps``: the cell search (:func:`cell`,
    :func:`cell_buckets`); ``values`` (M, 4) float32: (load, moment, min film, equilibrium)
    at every node of both tables; ``screen`` (9,): |state| limits (6), half clearance,
    collar radius, edge film limit; ``small``: order ties as ``np.argsort`` (the numpy
    path's few-point branch), else as its sorting network."""
    N = q.shape[0]
    P = pf.shape[0]
    n_rows = rows.shape[2]
    bits_f = np.empty(1, np.float32)
    bits_u = bits_f.view(np.uint32)
    jacobian = J.shape[0] > 0
    F[:] = 0.0
    J[:] = 0.0
    worst = 0
    inv_speed = 1.0 / speed
    zero32, one32 = np.float32(0.0), np.float32(1.0)
    x = np.empty(4)
    kn = np.empty(4, np.int64)
    ts = np.empty(4, np.float32)
    ss = np.empty(4, np.int64)
    ids = np.empty(4, np.int64)
    corner = np.empty(5, np.int64)
    w = np.empty(5, np.float32)
    G = np.empty((4, 5), np.float32)
    grad = np.zeros((2, 4))
    d = np.zeros((2, 6))
    v = np.empty(5)
    for n in range(N):
        fl = np.uint8(0)
        qn = q[n]
        for k in range(6):
            if abs(qn[k]) > screen[k]:
                fl |= SCREEN
        edge = screen[6] - abs(qn[0]) - screen[7] * math.hypot(qn[1], qn[2])
        if edge <= screen[8]:
            fl |= SCREEN
        best = np.inf
        k_best = 0
        nan_seen = False
        for p in range(P):
            c = pf[p]
            # --- pivot film and table variables (an affine map of the state)
            for i in range(5):
                acc = 0.0
                for k in range(6):
                    acc += c[VAR_MAP + 6 * i + k] * qn[k]
                v[i] = acc + c[VAR0 + i]
            h_p = v[0]
            inv_h = 1.0 / h_p
            x[0] = v[1] * inv_h
            for k in range(1, 4):
                x[k] = (v[k + 1] * inv_h) * inv_speed
            # --- cell search (float32, as the numpy path)
            base = ti[p, TAB_OFF]
            for k in range(4):
                a = tf[p, k]
                x32 = np.float32(x[k])
                if not (x32 >= a[LO] and x32 <= a[HI]):
                    fl |= TABLE
                j, kk, tk = cell(x32, a, row=ti[p, SEARCH_OFF + k], node_off=ti[p, NODE_OFF + k],
                                 bucket=bucket, search=search, n_steps=n_steps, nodes=nodes,
                                 inv_width=inv_width, bits_f=bits_f, bits_u=bits_u)  # fmt: skip
                kn[k] = kk
                base += j * ti[p, STRIDE + k]
                ts[k] = tk
                ss[k] = ti[p, STRIDE + k]
                ids[k] = k
            # --- the simplex: cell coordinates in decreasing order
            if small:  # stable insertion sort (np.argsort(-t) of 4 items)
                for i in range(1, 4):
                    tv, sv, iv = ts[i], ss[i], ids[i]
                    m = i
                    while m > 0 and tv > ts[m - 1]:
                        ts[m], ss[m], ids[m] = ts[m - 1], ss[m - 1], ids[m - 1]
                        m -= 1
                    ts[m], ss[m], ids[m] = tv, sv, iv
            else:
                for a_, b_ in _NETWORK:
                    if ts[a_] < ts[b_]:
                        ts[a_], ts[b_] = ts[b_], ts[a_]
                        ss[a_], ss[b_] = ss[b_], ss[a_]
                        ids[a_], ids[b_] = ids[b_], ids[a_]
            corner[0] = base
            for i in range(4):
                corner[i + 1] = corner[i] + ss[i]
            w[0] = one32 - ts[0]
            for i in range(3):
                w[i + 1] = ts[i] - ts[i + 1]
            w[4] = ts[3]
            for o in range(4):
                acc32 = zero32
                for i in range(5):
                    g = values[corner[i], o]
                    G[o, i] = g
                    acc32 += g * w[i]
                v[o] = np.float64(acc32)  # v reused: interpolated outputs
            load, moment, film_ratio, eq = v[0], v[1], v[2], v[3]
            if eq < min_eq:
                fl |= NO_EQ
            # --- forces: (W, ∫pξ) = S (w̃, r_o s̃)
            S = mu_speed * c[R_O4] / (h_p * h_p)
            S_m = S * c[R_O]
            W = load * S
            M = moment * S_m
            for i in range(3):
                F[n, i] += W * c[LOAD_MAP + i] + M * c[MOMENT_MAP + i]
            # --- the pad's minimum film
            if load <= 0.0:  # unloaded: the plane at the solver's start tilt, node rows
                pl0 = 0.0
                pl1 = 0.0
                pl2 = 0.0
                for k in range(6):
                    pl0 += c[DPLANE + k] * qn[k]
                    pl1 += c[DPLANE + 6 + k] * qn[k]
                    pl2 += c[DPLANE + 12 + k] * qn[k]
                pl0 += c[PLANE0]
                pl1 += c[PLANE0 + 1]
                pl2 += c[PLANE0 + 2]
                cos_r, sin_r = rows[0, p], rows[1, p]
                h = plane_min_film(pl0, pl1, pl2 + c[B0] * h_p / c[R_O], cos_r, sin_r,
                                   c[R_I], c[R_O])  # fmt: skip
                floor = h_floor_fraction * h_p
                if h <= floor:  # the middle of the tilt bracket keeping every node film
                    lo = -np.inf  # above the floor (the solver's start there)
                    hi = np.inf
                    for r in range(n_rows):
                        for rad in (c[R_I], c[R_O]):
                            xi = rad * cos_r[r]
                            eta = rad * sin_r[r]
                            room = pl0 + pl1 * xi + pl2 * eta - floor
                            if eta < 0:
                                hi = min(hi, room / -eta)
                            elif eta > 0:
                                lo = max(lo, -room / eta)
                    h = plane_min_film(pl0, pl1, pl2 + 0.5 * (lo + hi), cos_r, sin_r, c[R_I],
                                       c[R_O])  # fmt: skip
            else:
                h = h_p * film_ratio
            if not nan_seen:  # np.argmin: the first minimum, or the first NaN
                if h != h:
                    nan_seen = True
                    best = h
                    k_best = p
                elif h < best:
                    best = h
                    k_best = p
            if not jacobian:
                continue
            # --- Jacobian: ∂(w̃, s̃)/∂x (constant on the simplex), chain rule to the state
            for o in range(2):
                for r in range(4):
                    grad[o, ids[r]] = (np.float64(G[o, r + 1] - G[o, r])
                                       * np.float64(inv_width[kn[ids[r]]]))  # fmt: skip
            r_o_h = c[R_O] * inv_h
            r_o_hs = r_o_h / speed
            inv_hs = inv_h / speed
            for o in range(2):
                sc = S if o == 0 else S_m
                val = load if o == 0 else moment
                xg = 0.0
                for k in range(4):
                    xg += x[k] * grad[o, k]
                d_h = sc * (-2.0 * val - xg) * inv_h
                d_hd = sc * grad[o, 1] * inv_hs
                d[o, 0] = d_h
                d[o, 1] = c[R_M] * d_h + sc * grad[o, 0] * r_o_h
                d[o, 3] = d_hd
                d[o, 4] = c[R_M] * d_hd + sc * grad[o, 2] * r_o_hs
                d[o, 5] = sc * grad[o, 3] * r_o_hs
            for k in range(6):
                aw = 0.0
                am = 0.0
                for jp in range(6):
                    if jp == 2:  # ∂/∂g_eta = 0: the tilt absorbs it
                        continue
                    dp = c[DPLANE + 6 * jp + k]
                    aw += d[0, jp] * dp
                    am += d[1, jp] * dp
                for i in range(3):
                    J[n, i, k] += aw * c[LOAD_MAP + i] + am * c[MOMENT_MAP + i]
        hmin[n] = best
        kmin[n] = k_best
        if best <= h_fail:
            fl |= THIN
        flags[n] = fl
        worst |= fl
    return worst


def cell_buckets(axes):
    """The cell search's tables for ``axes``: ``bucket`` (len(axes), 2**(32 - KEY_SHIFT))
    uint8, the index of the last node <= the lowest float32 of each bucket of bit patterns
    (clamped to the cells 0 … n − 2; a bucket of positive floats starts at its smallest, one
    of negative floats at its most negative value), ``search`` (len(axes), W) float32, the
    nodes but the last padded with +inf, and ``n_steps``, the most nodes inside one bucket:
    the last node <= x is ``bucket[key(x)]`` plus the count of the next ``n_steps`` nodes
    that are <= x (float32 order is monotone within a bucket)."""
    keys = np.arange(1 << (32 - KEY_SHIFT), dtype=np.uint64)
    low_bits = np.uint64((1 << KEY_SHIFT) - 1)
    negative = keys >= (1 << (31 - KEY_SHIFT))
    first = (keys << np.uint64(KEY_SHIFT)).astype(np.uint32)
    last = first | np.uint32(low_bits)
    lo = np.where(negative, last, first).view(np.float32)  # lowest value of the bucket
    hi = np.where(negative, first, last).view(np.float32)  # highest
    finite = np.isfinite(lo) & np.isfinite(hi)  # NaN buckets: the exact formula decides
    bucket = np.zeros((len(axes), keys.size), np.uint8)
    n_steps = 1
    for r, ax in enumerate(axes):
        if ax.n - 1 > 255:
            raise ValueError(f"table axis {ax.name} has {ax.n} nodes; the kernel takes <= 256")
        inner = ax.nodes[:-1].astype(np.float32)  # as TableSet.nodes
        j_lo = np.clip(np.searchsorted(inner, lo, side="right") - 1, 0, ax.n - 2)
        j_hi = np.clip(np.searchsorted(inner, hi, side="right") - 1, 0, ax.n - 2)
        bucket[r] = np.where(finite, j_lo, 0)
        n_steps = max(n_steps, int(np.max(np.where(finite, j_hi - j_lo, 0))))
    width = max(ax.n for ax in axes) + n_steps
    search = np.full((len(axes), width), np.inf, np.float32)
    for r, ax in enumerate(axes):
        search[r, : ax.n - 1] = ax.nodes[:-1].astype(np.float32)
    return bucket, search, n_steps


def pack(pads, table_set):
    """The kernel's constant arrays from the model's :class:`_Pads` and :class:`TableSet`
    (the same numbers the numpy path uses, rearranged pad by pad)."""
    P = pads.P
    pf = np.zeros((P, N_PF))
    pf[:, R_M] = pads.r_m[:, 0]
    pf[:, R_O] = pads.r_o[:, 0]
    pf[:, R_I] = pads.r_i[:, 0]
    pf[:, R_O4] = (pads.r_o**4)[:, 0]  # as load_scale computes it
    pf[:, B0] = pads.b0[:, 0]
    pf[:, VAR0 : VAR0 + 5] = pads.var0[:, :, 0].T
    pf[:, VAR_MAP : VAR_MAP + 30] = pads.var_map.reshape(5, P, 6).transpose(1, 0, 2).reshape(P, 30)
    pf[:, PLANE0 : PLANE0 + 3] = pads.plane0[:3, :, 0].T
    pf[:, DPLANE : DPLANE + 36] = pads.dplane.transpose(2, 0, 1).reshape(P, 36)
    pf[:, LOAD_MAP : LOAD_MAP + 3] = pads.load_map
    pf[:, MOMENT_MAP : MOMENT_MAP + 3] = pads.moment_map
    rows = np.ascontiguousarray(np.stack([pads.cos_rows, pads.sin_rows]))
    ts = table_set
    tf = np.stack([ts.inv_scale, ts.v_lo, ts.inv_dv, ts.j_max, ts.lo, ts.hi], axis=-1)
    tf = np.ascontiguousarray(tf[:, :, 0, :].transpose(1, 0, 2), dtype=np.float32)  # (P, 4, 6)
    search_row = 4 * np.asarray(pads.table)[:, None] + np.arange(4)  # (P, 4)
    ti = np.concatenate([ts.node_off[:, :, 0].T, ts.stride[:, :, 0].T, ts.tab_off, search_row],
                        axis=1)  # fmt: skip
    bucket, search, n_steps = cell_buckets([ax for tab in ts.tables for ax in tab.axes])
    outputs = (LOAD, MOMENT, MIN_FILM, EQUILIBRIUM)
    values = np.ascontiguousarray(np.stack([ts.values[k] for k in outputs], axis=1))
    return {
        "pf": np.ascontiguousarray(pf),
        "rows": rows,
        "tf": tf,
        "ti": np.ascontiguousarray(ti, dtype=np.int64),
        "nodes": np.ascontiguousarray(ts.nodes, dtype=np.float32),
        "inv_width": np.ascontiguousarray(ts.inv_width, dtype=np.float32),
        "bucket": bucket,
        "search": search,
        "n_steps": n_steps,
        "values": values,
    }


def warm() -> None:
    """Compile :func:`evaluate_states` (or load it from numba's cache) for the one signature
    the model calls it with, on zero states."""
    pf = np.zeros((1, N_PF))
    rows = np.zeros((2, 1, 2))
    tf = np.zeros((1, 4, N_TF), np.float32)
    ti = np.zeros((1, 13), np.int64)
    ax = np.zeros(1, np.float32)
    values = np.zeros((1, 4), np.float32)
    bucket = np.zeros((1, 2), np.uint8)
    search = np.zeros((1, 2), np.float32)
    evaluate_states(np.zeros((0, 6)), 1.0, 1.0, pf, rows, tf, ti, ax, ax.copy(), bucket, search,
                    1, values, np.zeros(9), 0.01, 0.0, 0.5, True, np.empty((0, 3)),
                    np.empty((0, 3, 6)), np.empty(0), np.empty(0, np.int64),
                    np.empty(0, np.uint8))  # fmt: skip
