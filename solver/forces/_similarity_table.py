r"""Reduction of a pad to its similarity variables, the per-pad tables and their interpolant.

Private helper of :mod:`solver.forces.similarity` (derivation: ``docs/similarity.md``).

A pad's film without its tilt is the plane ``h = h0 + g_xi ξ + g_eta η`` with the rate
``ḣ = ḣ0 + ġ_xi ξ + ġ_eta η`` (:func:`solver.thrust.film.pad_planes`). With the pivot film
``h_p = h0 + g_xi r_m`` (``r_m`` the mean radius, the point where the solver reports it)
and its rate ``ḣ_p = ḣ0 + ġ_xi r_m``, a pad in tilt equilibrium is a function of

    x = (a, ρ0, ρ1, ρ2) = (g_xi r_o / h_p,  ḣ_p/(Ω h_p),  ġ_xi r_o/(Ω h_p),  ġ_eta r_o/(Ω h_p))

only, up to the scales ``S = μ_ref Ω r_o⁴ / h_p²`` (load), ``S r_o`` (moment) and ``h_p``
(films), ``h_p / r_o`` (tilt):

    W = S w̃(x),   ∫p ξ dA = S r_o s̃(x),   ∫p η dA = 0,   min h = h_p m̃(x),
    β = b̃(x) h_p / r_o − g_eta.

The tables hold ``(w̃, s̃, m̃, b̃)`` on a tensor grid of ``x`` per pad shape. Each axis has
nodes ``x_j = c·sinh(v_j)`` (``v`` uniform: dense near zero, wide ranges reachable) and the
interpolant is piecewise linear *in x itself* on the Kuhn simplices of each cell (affine
functions are reproduced exactly, which matters for the squeeze rates: at large ``|ρ0|`` the
load grows linearly with ``ρ0``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

#: Table variables (axis order) and what each is.
AXES = ("slope", "squeeze", "slope_rate_xi", "slope_rate_eta")
AXIS_SYMBOLS = {
    "slope": "g_xi r_o/h_p",
    "squeeze": "hdot_p/(Omega h_p)",
    "slope_rate_xi": "gdot_xi r_o/(Omega h_p)",
    "slope_rate_eta": "gdot_eta r_o/(Omega h_p)",
}
#: Table outputs (last axis): load, radial moment, minimum film, tilt (dimensionless).
OUTPUTS = ("load", "moment_xi", "min_film", "tilt")
LOAD, MOMENT, MIN_FILM, TILT = range(4)
EQUILIBRIUM = len(OUTPUTS)  # derived output: 1 where the node has a tilt equilibrium, else 0
#: outputs the force evaluation needs (the tilt is for :meth:`pad_results` only)
FORCE_OUTPUTS = (LOAD, MOMENT, MIN_FILM, EQUILIBRIUM)
#: a point is served where the interpolated equilibrium indicator is at least this (the
#: weight of its cell's corners with an equilibrium); below it: ``not_converged``
MIN_EQUILIBRIUM_WEIGHT = 0.5
SMALL_BATCH = 2048  # points (pads x states) up to which the simplex search uses argsort

H_REF_M = 100e-6  # m: pivot film at which the tables are solved (any value: exact similarity)


@dataclass(frozen=True)
class Axis:
    """Nodes ``x_j = scale · sinh(v_j)``, ``v`` uniform on ``[asinh(lo/s), asinh(hi/s)]``."""

    name: str
    lo: float
    hi: float
    n: int
    scale: float

    def __post_init__(self) -> None:
        if not (self.lo < self.hi and self.n >= 2 and self.scale > 0):
            raise ValueError(f"bad table axis {self}")

    @property
    def v_lo(self) -> float:
        return math.asinh(self.lo / self.scale)

    @property
    def dv(self) -> float:
        return (math.asinh(self.hi / self.scale) - self.v_lo) / (self.n - 1)

    @cached_property
    def nodes(self) -> np.ndarray:
        x = self.scale * np.sinh(self.v_lo + self.dv * np.arange(self.n))
        x[0], x[-1] = self.lo, self.hi
        return x

    def as_dict(self) -> dict:
        return {"name": self.name, "lo": self.lo, "hi": self.hi, "n": self.n,
                "scale": self.scale, "nodes": "scale*sinh(linspace(asinh(lo/scale), "
                "asinh(hi/scale), n))"}  # fmt: skip


@dataclass(frozen=True, eq=False)
class PadTable:
    """The tables of one pad shape: ``values`` (n_0, n_1, n_2, n_3, len(OUTPUTS)) on ``axes``.

    NaN loads mark nodes where the pad solver found no tilt equilibrium (the solver's data,
    as stored); the interpolant uses :attr:`filled`."""

    side: str
    axes: tuple[Axis, Axis, Axis, Axis]
    values: np.ndarray

    def __post_init__(self) -> None:
        shape = tuple(a.n for a in self.axes) + (len(OUTPUTS),)
        if self.values.shape != shape:
            raise ValueError(f"{self.side} table has shape {self.values.shape}, axes say {shape}")

    @cached_property
    def filled(self) -> np.ndarray:
        """Values (n_0, …, n_3, len(OUTPUTS) + 1) for the interpolant: at nodes without a tilt
        equilibrium, load, moment and tilt take the mean of their axis neighbours (repeated
        sweeps, outward from the solved nodes) and the minimum film stays the solver's (its
        last iterate, typically at the film floor: such cells read as thin films); the last
        column is the equilibrium indicator (1 solved, 0 filled)."""
        v = np.array(self.values, dtype=float)
        missing = np.isnan(v[..., LOAD])
        ok = (~missing).astype(float)
        film = v[..., MIN_FILM].copy()  # kept: the film the solver's iterate reached
        v[missing] = np.nan
        known = ~missing
        while not known.all():
            acc = np.zeros(v.shape)
            cnt = np.zeros(known.shape)
            for ax in range(4):
                for step in (1, -1):
                    src = [slice(None)] * 4
                    dst = [slice(None)] * 4
                    if step == 1:
                        src[ax], dst[ax] = slice(0, -1), slice(1, None)
                    else:
                        src[ax], dst[ax] = slice(1, None), slice(0, -1)
                    k = known[tuple(src)]
                    acc[tuple(dst)] += np.where(k[..., None], np.nan_to_num(v[tuple(src)]), 0.0)
                    cnt[tuple(dst)] += k
            new = ~known & (cnt > 0)
            if not new.any():
                raise ValueError(f"{self.side} table has no node with a tilt equilibrium")
            v[new] = acc[new] / cnt[new][:, None]
            known = known | new
        v[..., MIN_FILM] = film
        return np.concatenate([v, ok[..., None]], axis=-1)

    @property
    def strides(self) -> np.ndarray:
        """Node-index strides of the axes in the C-ordered table (4,)."""
        n = [a.n for a in self.axes]
        return np.array([n[1] * n[2] * n[3], n[2] * n[3], n[3], 1], dtype=np.intp)


class TableSet:
    """Piecewise-linear interpolant of several pad tables at once, pad by pad.

    ``pad_table[p]`` names the table of pad p; queries are (4, P, N) arrays (table
    variable, pad, state), so the whole bearing is one vectorized pass. Each cell of the tensor
    grid is split into the 4! = 24 simplices of the Kuhn (Freudenthal) triangulation and the
    interpolant is linear on each: with the cell's local coordinates ``t`` sorted
    decreasingly, ``t_(1) ≥ … ≥ t_(4)``, the value is
    ``(1 − t_(1)) f(c0) + Σ_k (t_(k) − t_(k+1)) f(c_k)`` (``t_(5) = 0``) with ``c_k`` the
    corner reached by stepping the k largest axes (Weiser & Zarantonello, Math. Comp. 50
    (1988) 189). Five corners instead of the sixteen of multilinear interpolation; continuous,
    exact for affine functions, same order of accuracy (``O(Δx²)``)."""

    def __init__(self, tables, pad_table):
        self.tables = tuple(tables)
        pt = np.asarray(pad_table, dtype=np.intp)
        P = pt.size
        filled = [t.filled for t in self.tables]
        self.n_outputs = filled[0].shape[-1]
        sizes = [f[..., 0].size for f in filled]
        tab_off = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.intp)
        #: per output: the tables' values, float32, concatenated (one array per output keeps a
        #: gather cache-friendly)
        self.values = [
            np.concatenate([f[..., k].ravel() for f in filled]).astype(np.float32)
            for k in range(self.n_outputs)
        ]
        nodes, inv_w, node_off = [], [], []
        for t in self.tables:
            for ax in t.axes:
                node_off.append(sum(len(a) for a in nodes))
                nodes.append(ax.nodes)
                inv_w.append(np.append(1.0 / np.diff(ax.nodes), 0.0))
        # the cell search runs in float32 (t to ~1e-6: far below the tables' accuracy)
        self.nodes = np.concatenate(nodes).astype(np.float32)
        self.inv_width = np.concatenate(inv_w).astype(np.float32)

        def per(f, dtype=np.float32):
            """(4, P, 1) array of an axis property, pad by pad."""
            v = np.array([[f(ti, k, ax) for k, ax in enumerate(t.axes)]
                          for ti, t in enumerate(self.tables)])  # fmt: skip
            return v[pt].T[:, :, None].astype(dtype)

        self.inv_scale = per(lambda ti, k, ax: 1.0 / ax.scale)
        self.v_lo = per(lambda ti, k, ax: ax.v_lo)
        self.inv_dv = per(lambda ti, k, ax: 1.0 / ax.dv)
        self.j_max = per(lambda ti, k, ax: float(ax.n - 2))
        self.lo = per(lambda ti, k, ax: ax.lo)
        self.hi = per(lambda ti, k, ax: ax.hi)
        self.node_off = per(lambda ti, k, ax: node_off[4 * ti + k], np.intp)
        self.stride = per(lambda ti, k, ax: self.tables[ti].strides[k], np.intp)
        self.tab_off = tab_off[pt][:, None]
        self.P = P
        self._pad_index = np.arange(P)[:, None]

    def interpolate(self, x: np.ndarray, outputs, *, gradient: int = 0):
        """Values at ``x`` (4, P, N) (table variable, pad, state).

        Returns ``(values (K, P, N), inside, grad)``: ``inside`` (4, P, N) bool, or None when
        every point is inside the tables (a point outside an axis is clamped into the edge
        cell: callers flag it); ``grad`` (gradient, 4, P, N) is ∂value/∂x of the
        interpolant (constant on each simplex) for the first ``gradient`` outputs, or None."""
        x = x.astype(np.float32)
        u = (np.arcsinh(x * self.inv_scale) - self.v_lo) * self.inv_dv
        j = np.fmax(np.fmin(u, self.j_max), np.float32(0.0)).astype(np.intp)  # NaN -> a cell
        kn = j + self.node_off
        t = (x - self.nodes[kn]) * self.inv_width[kn]
        # inside the tables <=> 0 <= t <= 1 in the (clamped) cell; the bounds decide the rest
        if t.min() >= 0.0 and t.max() <= 1.0:
            inside = None  # every point inside its cell: inside the tables
        else:
            inside = (x >= self.lo) & (x <= self.hi)
        base = self.tab_off + (j * self.stride).sum(axis=0)
        if base.size <= SMALL_BATCH:  # few points: one argsort beats the network's 25 calls
            order = np.argsort(-t, axis=0)
            rows = np.arange(base.shape[1])
            ts = t[order, self._pad_index, rows]
            ss = self.stride[order, self._pad_index, 0]
        else:
            tl, sl = list(t), list(self.stride)  # strides (P, 1); (P, N) after a swap
            ids = [np.full(base.shape, k, np.intp) for k in range(4)] if gradient else None
            for a, b in ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2)):  # sorting network
                swap = tl[a] < tl[b]
                tl[a], tl[b] = np.maximum(tl[a], tl[b]), np.minimum(tl[a], tl[b])
                sl[a], sl[b] = np.where(swap, sl[b], sl[a]), np.where(swap, sl[a], sl[b])
                if gradient:
                    ids[a], ids[b] = (np.where(swap, ids[b], ids[a]),
                                      np.where(swap, ids[a], ids[b]))  # fmt: skip
            ts, ss = np.stack(tl), np.stack(sl)
            order = np.stack(ids) if gradient else None
        corners = np.empty((5,) + base.shape, np.intp)  # c_k: the k largest axes stepped
        corners[0] = base
        np.cumsum(ss, axis=0, out=corners[1:])
        corners[1:] += base
        w = np.empty((5,) + base.shape, np.float32)
        np.subtract(np.float32(1.0), ts[0], out=w[0])
        np.subtract(ts[:-1], ts[1:], out=w[1:4])
        w[4] = ts[3]
        G = np.empty((len(outputs),) + corners.shape, np.float32)
        for i, k in enumerate(outputs):
            self.values[k].take(corners, out=G[i])
        vals = np.einsum("kcpn,cpn->kpn", G, w).astype(float)
        grad = None
        if gradient:  # d value / d t of the axis at rank r is G[c_(r+1)] - G[c_r]
            rows = np.arange(base.shape[1])
            n_g = int(gradient)
            grad = np.empty((n_g, 4) + base.shape)
            for k in range(n_g):
                grad[k][order, self._pad_index, rows] = G[k, 1:] - G[k, :-1]
            grad *= self.inv_width[kn]
        return vals, inside, grad


# ----------------------------------------------------------------------------- reduction


def pad_variables(r_m, r_o, planes, speed_rad_s: float):
    """Similarity variables of pads from their planes (:func:`solver.thrust.film.pad_planes`).

    ``r_m``, ``r_o``: the pads' mean and outer radii (scalars or arrays broadcasting with the
    planes). Returns ``(h_p, x)``: the pivot film (..., n) m and the table variables
    (4, ..., n)."""
    h0, g_xi, g_eta, h0d, g_xid, g_etad = planes
    h_p = h0 + g_xi * r_m
    inv = 1.0 / h_p
    k = r_o / speed_rad_s * inv
    x = np.stack([g_xi * r_o * inv, (h0d + g_xid * r_m) * inv / speed_rad_s, g_xid * k,
                  g_etad * k])  # fmt: skip
    return h_p, x


def canonical_planes(side, x: np.ndarray, speed_rad_s: float, h_ref: float = H_REF_M):
    """The planes of pads with pivot film ``h_ref`` and no tangential slope at table points
    ``x`` (4, M): the inverse of :func:`pad_variables`."""
    r_m, r_o = side.pivot_radius_m, side.r_outer_m
    a, r0, r1, r2 = (np.asarray(v, float) for v in x)
    g_xi = a * h_ref / r_o
    g_xid = r1 * speed_rad_s * h_ref / r_o
    g_etad = r2 * speed_rad_s * h_ref / r_o
    h0 = h_ref - g_xi * r_m
    h0d = r0 * speed_rad_s * h_ref - g_xid * r_m
    return h0, g_xi, np.zeros_like(a), h0d, g_xid, g_etad


def load_scale(r_o, mu_ref: float, speed_rad_s: float, h_p):
    """``S = μ_ref Ω r_o⁴ / h_p²`` (N)."""
    return mu_ref * speed_rad_s * r_o**4 / (h_p * h_p)


def table_values(sol, side, mu_ref: float, speed_rad_s: float, h_ref: float = H_REF_M):
    """Dimensionless outputs (M, 4) of a :class:`solver.thrust.pad.PadSolution` at canonical
    planes; NaN load and moment where the pad did not converge."""
    S = load_scale(side.r_outer_m, mu_ref, speed_rad_s, h_ref)
    out = np.empty((sol.beta.shape[0], len(OUTPUTS)))
    out[:, LOAD] = sol.load_n / S
    out[:, MOMENT] = sol.s_xi / (S * side.r_outer_m)
    out[:, MIN_FILM] = sol.min_film_m / h_ref
    out[:, TILT] = sol.beta * side.r_outer_m / h_ref
    out[~sol.converged, LOAD] = np.nan
    out[~sol.converged, MOMENT] = np.nan
    return out


# ------------------------------------------------------------------------- table ranges


def barrel_ranges(spec, side, domain, min_speed_rad_s: float) -> dict[str, tuple[float, float]]:
    """Ranges of the table variables that hold every barrel state of ``domain`` at speeds
    ``>= min_speed_rad_s`` (closed-form bounds; ``docs/similarity.md``).

    Slope: on the side whose collar gap is ``e = cl/2 ± y`` the tilt is at most
    ``φ = (min(e, cl − e) − h_min)/R``; ``a = ±φ r_o/(e ± φ r_m)`` is extreme at ``e = cl/2``.
    Rates: ``|ḣ_p| ≤ ẏ_max + √2 r_m θ̇_max``, ``|ġ| ≤ √2 θ̇_max`` over the smallest pivot film
    ``h_p ≥ e_min (1 − r_m/R) + h_min r_m/R``, ``e_min = cl/2 − y_max``."""
    e, R, hmin = domain.half_clearance_m, domain.collar_radius_m, domain.h_min_m
    r_m, r_o = side.pivot_radius_m, side.r_outer_m
    phi = (e - hmin) / R
    a_lo = -phi * r_o / (e - phi * r_m)
    a_hi = phi * r_o / (e + phi * r_m)
    e_min = e - domain.y_max_m
    hp_min = e_min * (1.0 - r_m / R) + hmin * r_m / R
    g_rate = math.sqrt(2.0) * domain.tilt_rate_max_rad_s
    hp_rate = domain.ydot_max_m_s + r_m * g_rate
    r0 = hp_rate / (min_speed_rad_s * hp_min)
    r1 = g_rate * r_o / (min_speed_rad_s * hp_min)
    return {"slope": (a_lo, a_hi), "squeeze": (-r0, r0), "slope_rate_xi": (-r1, r1),
            "slope_rate_eta": (-r1, r1)}  # fmt: skip


def _plane_min_film(h0, g_xi, g, r_i, r_o, theta_p, d_theta, n_t):
    """Minimum node film of the plane ``h0 + g_xi ξ + g η`` over a pad's grid nodes.

    On node row ``j`` (``ϑ_j = j dϑ``, ``u = ϑ_p − ϑ_j``) the film is
    ``h0 + r (g_xi cos u + g sin u)``: linear in r (minimum at r_i or r_o) and
    ``C cos(u − δ)`` in u, whose minimum over the rows is at an end row or a row next to
    ``u = δ + π``."""
    u_star = np.arctan2(g, g_xi) + np.pi
    u_mid = theta_p - 0.5 * n_t * d_theta
    u_star = u_star - 2.0 * np.pi * np.rint((u_star - u_mid) / (2.0 * np.pi))
    j_star = (theta_p - u_star) / d_theta
    f_min = None
    for j in (np.zeros_like(j_star), np.full_like(j_star, n_t), np.floor(j_star),
              np.ceil(j_star)):  # fmt: skip
        u = theta_p - np.clip(j, 0, n_t) * d_theta
        f = g_xi * np.cos(u) + g * np.sin(u)
        f_min = f if f_min is None else np.minimum(f_min, f)
    return h0 + np.where(f_min < 0, r_o, r_i) * f_min


def start_tilt_min_film(h0, g_xi, g_eta, h_p, b0, r_i, r_o, theta_p, d_theta, n_t,
                        floor_fraction):  # fmt: skip
    """Minimum node film of pads at the pad solver's start tilt (1-D arrays, m): the tilt an
    unloaded pad keeps (:mod:`solver.thrust.pad`), ``β = b0 h_p / r_o`` in the pad frame, or
    the middle of the tilt bracket that keeps every node film above ``floor_fraction · h_p``
    where that start leaves it (as the solver does)."""
    h = _plane_min_film(h0, g_xi, g_eta + b0 * h_p / r_o, r_i, r_o, theta_p, d_theta, n_t)
    floor = floor_fraction * h_p
    out = h <= floor
    if out.any():
        k = np.flatnonzero(out)
        sub = lambda a: np.broadcast_to(a, h.shape)[k][:, None, None]  # noqa: E731
        r = np.stack([sub(r_i)[..., 0], sub(r_o)[..., 0]], axis=-1)  # (m, 1, 2)
        u = sub(theta_p) - np.arange(n_t + 1)[None, :, None] * sub(d_theta)  # (m, n_t+1, 1)
        xi, eta = r * np.cos(u), r * np.sin(u)
        room = sub(h0) + sub(g_xi) * xi + sub(g_eta) * eta - sub(floor)
        with np.errstate(divide="ignore", invalid="ignore"):
            hi = np.where(eta < 0, room / -eta, np.inf).min(axis=(1, 2))
            lo = np.where(eta > 0, -room / eta, -np.inf).max(axis=(1, 2))
        beta = 0.5 * (lo + hi)
        bc = lambda a: np.broadcast_to(a, h.shape)[k]  # noqa: E731
        h[k] = _plane_min_film(bc(h0), bc(g_xi), bc(g_eta) + beta, bc(r_i), bc(r_o),
                               bc(theta_p), bc(d_theta), n_t)  # fmt: skip
    return h
