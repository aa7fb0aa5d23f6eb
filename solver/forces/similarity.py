r"""``similarity``: the bearing from per-pad tables in the variables left by the exact
similarity of the isoviscous (or fixed-profile) planar film (SPEC §7.5; docs/similarity.md).

Each pad's film is the collar plane seen in the pad's frame (:mod:`solver.thrust.film`):
``h = h0 + g_xi ξ + (g_eta + β) η``, rate ``ḣ0 + ġ_xi ξ + ġ_eta η`` (quasi-static pads,
β̇ = 0). The free tilt absorbs ``g_eta`` exactly; the Reynolds equation is homogeneous in the
film scale (``h → λh``, ``ḣ → λḣ`` gives ``p → p/λ²``) and in the speed (``p ∝ μΩ`` at fixed
``ḣ/Ω``), and cavitation (``p ≥ 0``) keeps both. A pad in tilt equilibrium is therefore a
function of four numbers (:mod:`solver.forces._similarity_table`)

    x = (g_xi r_o/h_p,  ḣ_p/(Ω h_p),  ġ_xi r_o/(Ω h_p),  ġ_eta r_o/(Ω h_p))

times the load scale ``μ_ref Ω r_o⁴ / h_p²`` (``h_p`` the pivot film, ``μ_ref`` the mid-arc
viscosity of the spec's fixed viscosity profile). The model tabulates load, radial moment,
minimum film and tilt per pad shape (direct, reverse) on a 4-D grid, interpolates piecewise
linearly (Kuhn simplices) and sums the 29 pads (:func:`solver.thrust.film.collar_loads`,
as a probed linear map): every
speed and every barrel state, clearance ends included, at table accuracy, with an analytic
Jacobian (of the interpolant).

Two evaluation paths with the same answers (to rounding): a compiled kernel that fuses the
whole evaluation into one loop over states and pads (:mod:`solver.forces._similarity_kernel`,
numba with an on-disk cache; ≈ 15 µs for one state, ≈ 5 µs per state in large batches) and
the numpy array passes (≈ 200 µs / 15 µs), which serve small calls while the kernel
compiles in :mod:`solver._jit`'s ``auto`` mode; :func:`use_compiled` chooses
(docs/similarity.md, "Cost").

Outcomes per row: ``outside_domain`` outside the barrel, at a speed ≤ 0, or where a table
variable leaves its table (the message names it; no extrapolation); ``film_failure`` where
a pad's minimum film is at or below the failure film; ``not_converged`` where a pad is
nearer to table nodes without a tilt equilibrium than to solved ones. Forces are NaN on
every flagged row. Unloaded (fully cavitated) pads report the film at the pad solver's
start tilt, as the solver keeps it (docs/similarity.md).

Build the tables (deterministic; progress on stderr)::

    python -m solver.forces.similarity build [--out PATH] [--resolution 28,48,7,13]
        [--min-speed-rpm 1800] [--workers 1] [--model DIR_OR_TOML]

(about 4 minutes on 2 processes)

writes ``assets/w501d/surrogates/similarity.npz`` (float32 tables, metadata JSON inside)
and ``similarity.json`` (the same metadata, for reading).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from solver import _jit
from solver.collar import as_states
from solver.forces import _similarity_kernel as _kernel
from solver.forces._similarity_build import (
    DEFAULT_MIN_SPEED_RPM,
    DEFAULT_RESOLUTION,
    bearing_hash,
    build_tables,
    read_tables,
    reference_viscosity,
    save_tables,
    start_tilt_factors,
)
from solver.forces._similarity_table import (
    AXIS_SYMBOLS,
    EQUILIBRIUM,
    LOAD,
    MIN_EQUILIBRIUM_WEIGHT,
    MIN_FILM,
    MOMENT,
    SMALL_BATCH,
    TILT,
    PadTable,
    TableSet,
    load_scale,
    start_tilt_min_film,
)
from solver.forces.base import (
    FILM,
    NOT_CONVERGED,
    OK,
    OUTSIDE,
    BarrelDomain,
    ForceBatch,
    kernel_outputs,
)
from solver.thrust import film
from solver.thrust.pad import H_FLOOR_FRACTION

# ------------------------------------------------------------------ compiled or numpy path
_SWITCH = _jit.KernelSwitch(
    "similarity", lambda: bool(_kernel.evaluate_states.overloads), _kernel.warm
)  # the path choice (solver._jit)


def use_compiled(flag: bool | None = True) -> None:
    """Choose how :meth:`SimilarityForceModel.evaluate` computes (both give the same
    answers, to rounding in the float64 sums; docs/similarity.md, "Cost"):

    - ``True``: the compiled kernel (:mod:`solver.forces._similarity_kernel`), compiled or
      loaded from numba's on-disk cache at the next call if it is not ready yet (blocking);
    - ``False``: numpy only;
    - ``None`` (the default): as :mod:`solver._jit`'s mode (``SSV_JIT``; the entry points
      switch to ``auto``): ``compiled`` as True, ``numpy`` as False, ``auto`` the kernel
      once it is loaded or numba's cache is warm (``_jit.cache_warm``: ~0.3 s to load)
      and, until then, numpy for calls of at most ``_jit.NUMPY_MAX_PADS`` pads (one or two
      states) while ``_jit.warm_in_background``'s process (which runs :func:`precompile`)
      fills the cache, or a thread runs :func:`precompile` where no process can start;
      larger batches wait for the kernel."""
    _SWITCH.set(flag)


# the switch's calls (solver._jit.KernelSwitch): kernel loaded here; compile or load now;
# the path of a call
compiled_ready = _SWITCH.ready
precompile = _SWITCH.precompile
_compiled_now = _SWITCH.now


class SimilarityError(ValueError):
    """A table file that is missing, malformed or made for another bearing."""


@dataclass(frozen=True)
class PadResults:
    """Per-pad results at N states (arrays (N, n_pads), direct pads then reverse)."""

    tilt_rad: np.ndarray
    load_n: np.ndarray
    min_film_m: np.ndarray
    pivot_film_m: np.ndarray


class _Pads:
    """Per-pad constants of the bearing (direct pads then reverse), arrays (P, 1), and the
    two linear maps of :mod:`solver.thrust.film` (the one home of the geometry and signs),
    probed once: the pad planes are affine in the state, the collar loads linear in the pad
    resultants."""

    def __init__(self, spec, start_tilt_factor: Mapping[str, float]):
        def per(f):
            return np.concatenate([np.full(sd.n_pads, f(sd), float) for sd in spec.sides])[:, None]

        self.r_m = per(lambda sd: sd.pivot_radius_m)
        self.r_o = per(lambda sd: sd.r_outer_m)
        self.r_i = per(lambda sd: sd.r_inner_m)
        self.theta_p = per(lambda sd: sd.pivot_fraction * sd.arc_rad)
        self.d_theta = per(lambda sd: sd.arc_rad / spec.grid.n_circumferential)
        self.b0 = per(lambda sd: start_tilt_factor[sd.side])
        self.table = per(lambda sd: 0 if sd.side == "direct" else 1)[:, 0].astype(np.intp)
        # bounds of |ξ − r_m| and |η| over a pad: h >= h_p − |g_xi| xi_reach − |g'| eta_reach
        u_max = per(lambda sd: max(sd.pivot_fraction, 1.0 - sd.pivot_fraction) * sd.arc_rad)
        self.xi_reach = np.maximum(self.r_o - self.r_m, self.r_m - self.r_i * np.cos(u_max))
        self.eta_reach = self.r_o * np.sin(u_max)
        # node rows of the pad grid, u = ϑ_p − ϑ_j: the film on row j is h0 + r (g_xi cos u
        # + g' sin u), smallest at r_i or r_o
        u = self.theta_p - self.d_theta * np.arange(spec.grid.n_circumferential + 1)
        self.cos_rows, self.sin_rows = np.cos(u), np.sin(u)  # (P, n_t + 1)
        self.n_t = spec.grid.n_circumferential
        self.P = spec.n_pads
        # planes (6, P, N) = plane0 + plane_map @ q.T, exact (film.pad_planes is affine in q)
        probe = np.vstack([np.zeros(6), np.eye(6)])
        cols = [np.stack(film.pad_planes(sd, spec.clearance_m, probe)) for sd in spec.sides]
        pl = np.concatenate(cols, axis=2)  # (6 planes, 7 probes, P)
        self.plane0 = pl[:, 0, :, None]  # (6, P, 1)
        self.dplane = pl[:, 1:, :] - pl[:, :1, :]  # (6 planes, 6 states, P)
        self.plane_map = self.dplane.transpose(0, 2, 1).reshape(6 * self.P, 6)
        # forces (N, 3) = W.T @ load_map + S_xi.T @ moment_map (film.collar_loads, S_eta = 0)
        self.load_map, self.moment_map = (np.zeros((self.P, 3)) for _ in range(2))
        off = 0
        for sd in spec.sides:
            e, z = np.eye(sd.n_pads), np.zeros((sd.n_pads, sd.n_pads))
            self.load_map[off : off + sd.n_pads] = np.stack(film.collar_loads(sd, e, z, z), 1)
            self.moment_map[off : off + sd.n_pads] = np.stack(film.collar_loads(sd, z, e, z), 1)
            off += sd.n_pads
        self.force_map = np.vstack([self.load_map, self.moment_map])  # (2P, 3)
        self.pair = np.stack([np.ones_like(self.r_o), self.r_o])  # (2, P, 1): W, ∫pξ scales

        # table variables: (h_p, g_xi r_o, ḣ_p, ġ_xi r_o, ġ_eta r_o) are linear in the planes
        z, one = np.zeros(self.P), np.ones(self.P)
        r_m, r_o = self.r_m[:, 0], self.r_o[:, 0]
        comb = np.array([
            [one, r_m, z, z, z, z],  # h_p = h0 + g_xi r_m
            [z, r_o, z, z, z, z],  # g_xi r_o
            [z, z, z, one, r_m, z],  # ḣ_p = ḣ0 + ġ_xi r_m
            [z, z, z, z, r_o, z],  # ġ_xi r_o
            [z, z, z, z, z, r_o],  # ġ_eta r_o
        ])  # (5, 6 planes, P)  # fmt: skip
        self.var0 = np.einsum("vjp,jp->vp", comb, pl[:, 0, :])[:, :, None]
        lin = np.einsum("vjp,jkp->vkp", comb, self.dplane)  # (5, 6 states, P)
        self.var_map = lin.transpose(0, 2, 1).reshape(5 * self.P, 6)
        # Jacobian: ∂F/∂q = Σ_(plane, pad) ∂(W, S_xi)/∂plane · ∂plane/∂q · (load, moment) maps
        B = np.stack([np.einsum("jkp,pi->jpki", self.dplane, m)
                      for m in (self.load_map, self.moment_map)])  # fmt: skip
        self.jac_map = B.reshape(2 * 6 * self.P, 6 * 3)

    def variables(self, q: np.ndarray, speed: float):
        """Pivot films (P, N) and table variables (4, P, N) of states (N, 6) (the same as
        :func:`pad_variables` of the planes, in one matrix product)."""
        v = (self.var_map @ q.T).reshape(5, self.P, q.shape[0]) + self.var0
        x = v[1:] * (1.0 / v[0])
        x[1:] *= 1.0 / speed
        return v[0], x

    def planes(self, q: np.ndarray) -> np.ndarray:
        """Pad planes ``(h0, g_xi, g_eta, ḣ0, ġ_xi, ġ_eta)`` (6, P, N) of states (N, 6)."""
        return (self.plane_map @ q.T).reshape(6, self.P, q.shape[0]) + self.plane0


@dataclass(frozen=True, eq=False)
class SimilarityForceModel:
    """The bearing from per-pad similarity tables (a :class:`solver.forces.ForceModel`)."""

    spec: Any  # ThrustBearingSpec
    tables: tuple[PadTable, PadTable]  # direct, reverse
    mu_ref_pa_s: float
    start_tilt_factor: Mapping[str, float]
    domain: BarrelDomain
    metadata: Mapping[str, Any] = field(default_factory=dict)
    name: str = "similarity"
    analytic_jacobian: bool = True

    @classmethod
    def from_tables(cls, spec, tables, metadata) -> SimilarityForceModel:
        by = dict(tables) if isinstance(tables, Mapping) else {t.side: t for t in tables}
        b0 = metadata.get("start_tilt_factor") or start_tilt_factors(spec)
        return cls(spec, (by["direct"], by["reverse"]), reference_viscosity(spec), dict(b0),
                   BarrelDomain.of(spec), dict(metadata))  # fmt: skip

    @cached_property
    def _pads(self) -> _Pads:
        return _Pads(self.spec, self.start_tilt_factor)

    @cached_property
    def _limits(self) -> np.ndarray:
        """|state| limits of the barrel (its film condition is checked apart)."""
        d = self.domain
        return np.array([d.y_max_m, np.inf, np.inf, d.ydot_max_m_s, d.tilt_rate_max_rad_s,
                         d.tilt_rate_max_rad_s])  # fmt: skip

    @cached_property
    def _set(self) -> TableSet:
        return TableSet(self.tables, self._pads.table)

    # ------------------------------------------------------------------------- pads
    def _lookup(self, q, speed, outputs, gradient):
        """Pivot films (P, N), table variables (4, P, N) and the interpolant's values
        (K, P, N), inside mask (4, P, N) and gradient at the states."""
        h_p, x = self._pads.variables(q, speed)
        vals, inside, grad = self._set.interpolate(x, outputs, gradient=gradient)
        return h_p, x, vals, inside, grad

    def _min_film(self, q, h_p, load, film_ratio, *, every_pad: bool = False):
        """Pad minimum films (P, N): the table's for loaded pads; for unloaded ones (fully
        cavitated: no tilt equilibrium) the film at the pad solver's start tilt, which the
        Reynolds solver keeps for them (it depends on g_eta, not a table variable).

        Unless ``every_pad``, an unloaded pad whose film bound cannot lower its state's
        minimum gets that bound instead (the state minimum stays exact)."""
        h = h_p * film_ratio
        unloaded = load <= 0.0
        if not unloaded.any():
            return h
        pads = self._pads
        planes = pads.planes(q)
        if h.size <= SMALL_BATCH:  # a few states: every pad's start film, row by row
            g = planes[2] + pads.b0 * h_p / pads.r_o
            f = (planes[1][..., None] * pads.cos_rows[:, None, :]
                 + g[..., None] * pads.sin_rows[:, None, :]).min(axis=-1)  # fmt: skip
            start = planes[0] + np.where(f < 0, pads.r_o, pads.r_i) * f
            if ((start > H_FLOOR_FRACTION * h_p) | ~unloaded).all():
                return np.where(unloaded, start, h)
            need = unloaded  # a start tilt outside the solver's bracket: the general path
        elif every_pad:
            need = unloaded
        else:
            g = np.abs(planes[2] + pads.b0 * h_p / pads.r_o)
            bound = h_p - np.abs(planes[1]) * pads.xi_reach - g * pads.eta_reach
            loaded_min = np.where(unloaded, np.inf, h).min(axis=0)
            need = unloaded & (bound < loaded_min)
            h = np.where(unloaded, bound, h)
        p, n = np.nonzero(need)
        if p.size:
            h[p, n] = start_tilt_min_film(
                planes[0, p, n], planes[1, p, n], planes[2, p, n], h_p[p, n], pads.b0[p, 0],
                pads.r_i[p, 0], pads.r_o[p, 0], pads.theta_p[p, 0], pads.d_theta[p, 0],
                pads.n_t, H_FLOOR_FRACTION,
            )  # fmt: skip
        return h

    def _outside_rows(self, q):
        """Rows the barrel check flags (fast screen, then the domain's own messages)."""
        d = self.domain
        a = np.abs(q)
        edge = d.half_clearance_m - a[:, 0] - d.collar_radius_m * np.hypot(q[:, 1], q[:, 2])
        maybe = (a > self._limits).any(axis=1) | (edge <= d.h_min_m)
        if not maybe.any():
            return (), ()
        rows = np.flatnonzero(maybe)
        codes, msgs = d.check(q[rows], 1.0)
        keep = codes != OK
        return rows[keep], tuple(m for m, k in zip(msgs, keep, strict=True) if k)

    def evaluate(self, states, speed_rad_s: float, *, jacobian: bool = False) -> ForceBatch:
        q = as_states(states)
        N = q.shape[0]
        speed = float(speed_rad_s)
        if not speed > 0:
            msg = f"outside the domain: speed {speed:.3f} rad/s (the tables need a speed > 0)"
            nan = np.full((N, 3), np.nan)
            J = np.full((N, 3, 6), np.nan) if jacobian else None
            return ForceBatch(nan, np.full(N, OUTSIDE, np.int8), (msg,) * N,
                              {"evaluations": N}, J, np.full(N, np.nan))  # fmt: skip
        if _compiled_now(N * self._pads.P):
            return self._evaluate_compiled(q, speed, jacobian)
        return self._evaluate_numpy(q, speed, jacobian)

    def _evaluate_numpy(self, q, speed: float, jacobian: bool) -> ForceBatch:
        """:meth:`evaluate` as numpy array passes over (variable, pad, state) arrays."""
        N = q.shape[0]
        h_p, x, vals, inside, grad = self._lookup(
            q, speed, (LOAD, MOMENT, MIN_FILM, EQUILIBRIUM), 2 if jacobian else 0)  # fmt: skip
        pads = self._pads
        S = load_scale(pads.r_o, self.mu_ref_pa_s, speed, h_p)
        # (W, ∫pξ) = S (w̃, r_o s̃); forces through the stacked maps of film.collar_loads
        F = (vals[:2] * (S * pads.pair)).reshape(2 * pads.P, N).T @ pads.force_map
        h = self._min_film(q, h_p, vals[0], vals[2])
        k_min = np.argmin(h, axis=0)
        hmin = h[k_min, np.arange(N)]

        codes = np.full(N, OK, np.int8)
        msgs = [""] * N
        rows, texts = self._outside_rows(q)
        for i, m in zip(rows, texts, strict=True):
            codes[i], msgs[i] = OUTSIDE, m
        if inside is not None:
            for i in np.flatnonzero(~inside.all(axis=(0, 1)) & (codes == OK)):
                codes[i], msgs[i] = OUTSIDE, self._outside_message(x[..., i], inside[..., i])
        h_fail = self.spec.failure_film_m
        thin = hmin <= h_fail
        if thin.any():
            for i in np.flatnonzero(thin & (codes == OK)):
                pad = self._pad_name(int(k_min[i]))
                codes[i] = FILM
                msgs[i] = (f"minimum film {hmin[i] * 1e6:.2f} µm <= failure threshold "
                           f"{h_fail * 1e6:.2f} µm (pad {pad})")  # fmt: skip
        no_eq = (vals[3] < MIN_EQUILIBRIUM_WEIGHT).any(axis=0)
        if no_eq.any():
            for i in np.flatnonzero(no_eq & (codes == OK)):
                codes[i] = NOT_CONVERGED
                msgs[i] = ("a pad is nearer to table nodes without a tilt equilibrium than "
                           "to nodes with one (the pad solver found none there)")  # fmt: skip
        J = self._jacobian(h_p, x, vals, grad, S, speed) if jacobian else None
        bad = codes != OK
        if bad.any():
            F[bad] = np.nan
            if J is not None:
                J[bad] = np.nan
        counters = {"evaluations": N, "table_lookups": N * pads.P}
        return ForceBatch(F, codes, tuple(msgs), counters, J, hmin)

    @cached_property
    def _kernel_args(self) -> tuple:
        """The compiled kernel's constant arguments (:func:`_similarity_kernel.pack`)."""
        k = _kernel.pack(self._pads, self._set)
        d = self.domain
        screen = np.concatenate([self._limits, [d.half_clearance_m, d.collar_radius_m,
                                                d.h_min_m]])  # fmt: skip
        return (k["pf"], k["rows"], k["tf"], k["ti"], k["nodes"], k["inv_width"], k["bucket"],
                k["search"], k["n_steps"], k["values"],
                screen, float(H_FLOOR_FRACTION), float(self.spec.failure_film_m),
                float(MIN_EQUILIBRIUM_WEIGHT))  # fmt: skip

    def _evaluate_compiled(self, q, speed: float, jacobian: bool) -> ForceBatch:
        """:meth:`evaluate` by the fused kernel; the status messages (rare) in Python."""
        q, F, J, hmin = kernel_outputs(q, jacobian)
        N = q.shape[0]
        P = self._pads.P
        kmin = np.empty(N, np.int64)
        flags = np.empty(N, np.uint8)
        worst = _kernel.evaluate_states(
            q, speed, self.mu_ref_pa_s * speed, *self._kernel_args, N * P <= SMALL_BATCH,
            F, J, hmin, kmin, flags)  # fmt: skip
        if worst:
            codes, msgs = self._statuses(q, speed, hmin, kmin, flags)
            bad = codes != OK
            F[bad] = np.nan
            if jacobian:
                J[bad] = np.nan
        else:
            codes, msgs = np.full(N, OK, np.int8), ("",) * N
        counters = {"evaluations": N, "table_lookups": N * P}
        return ForceBatch(F, codes, msgs, counters, J if jacobian else None, hmin)

    def _statuses(self, q, speed, hmin, kmin, flags):
        """Codes and messages of the rows the kernel flagged, in :meth:`_evaluate_numpy`'s
        order (barrel, table variables, film, equilibrium), row by row on Python values
        (flagged rows are few; a flagged state costs µs, not a numpy pass)."""
        N = q.shape[0]
        codes = np.full(N, OK, np.int8)
        msgs = [""] * N
        rows = np.flatnonzero(flags)
        fl, hm, km = flags[rows].tolist(), hmin[rows].tolist(), kmin[rows].tolist()
        rows = rows.tolist()
        table = [i for i, f in zip(rows, fl, strict=True) if f & _kernel.TABLE]
        if table:  # the variables of those rows, for the messages
            _, x = self._pads.variables(q[table], speed)
            x32 = x.astype(np.float32)
            inside = (x32 >= self._set.lo) & (x32 <= self._set.hi)
            where = {i: r for r, i in enumerate(table)}
        h_fail = self.spec.failure_film_m
        for i, f, h, k in zip(rows, fl, hm, km, strict=True):
            if f & _kernel.SCREEN:
                c, m = self.domain.check(q[i : i + 1], 1.0)
                if c[0] != OK:
                    codes[i], msgs[i] = OUTSIDE, m[0]
                    continue
            if f & _kernel.TABLE:
                r = where[i]
                codes[i], msgs[i] = OUTSIDE, self._outside_message(x[..., r], inside[..., r])
            elif h <= h_fail:
                codes[i] = FILM
                msgs[i] = (f"minimum film {h * 1e6:.2f} µm <= failure threshold "
                           f"{h_fail * 1e6:.2f} µm (pad {self._pad_name(k)})")  # fmt: skip
            elif f & _kernel.NO_EQ:
                codes[i] = NOT_CONVERGED
                msgs[i] = ("a pad is nearer to table nodes without a tilt equilibrium than "
                           "to nodes with one (the pad solver found none there)")  # fmt: skip
        return codes, tuple(msgs)

    def _pad_name(self, k: int) -> str:
        nd = self.spec.direct.n_pads
        return f"direct {k}" if k < nd else f"reverse {k - nd}"

    def _outside_message(self, x_state, inside_state) -> str:
        k, p = map(int, np.argwhere(~inside_state)[0])
        ax = self.tables[self._pads.table[p]].axes[k]
        side = "direct" if p < self.spec.direct.n_pads else "reverse"
        return (f"outside the domain: table variable {ax.name} = {AXIS_SYMBOLS[ax.name]} = "
                f"{x_state[k, p]:.4g} outside the {side} table [{ax.lo:.4g}, {ax.hi:.4g}] "
                f"(pad {self._pad_name(p)})")  # fmt: skip

    def _jacobian(self, h_p, x, vals, grad, S, speed):
        """∂(F_y, M_x, M_z)/∂state (N, 3, 6) from the interpolant's gradient: the chain rule
        through the scales and the table variables to the pad planes (``∂/∂g_eta = 0``: the
        tilt absorbs it), then the two linear maps of :class:`_Pads`."""
        pads = self._pads
        r_m, r_o = pads.r_m, pads.r_o
        g = grad  # (2 [load, moment], 4, P, N)
        scale = np.stack([S, S * r_o])  # (2, P, N)
        inv_h = 1.0 / h_p
        d_h = scale * (-2.0 * vals[:2] - np.einsum("kpn,jkpn->jpn", x, g)) * inv_h
        d_hd = scale * g[:, 1] * (inv_h / speed)
        d = np.stack([
            d_h,  # h0
            r_m * d_h + scale * g[:, 0] * (r_o * inv_h),  # g_xi (h_p = h0 + g_xi r_m)
            np.zeros_like(d_h),  # g_eta
            d_hd,  # h0dot
            r_m * d_hd + scale * g[:, 2] * (r_o * inv_h / speed),  # g_xidot
            scale * g[:, 3] * (r_o * inv_h / speed),  # g_etadot
        ])  # (6 planes, 2, P, N)  # fmt: skip
        N = h_p.shape[1]
        d = d.transpose(1, 0, 2, 3).reshape(2 * 6 * pads.P, N)  # (load|moment, plane, pad)
        return (d.T @ pads.jac_map).reshape(N, 6, 3).transpose(0, 2, 1)

    def pad_results(self, states, speed_rad_s: float) -> PadResults:
        """Per-pad tilt (rad), load (N), minimum and pivot film (m) from the tables (no
        domain check; NaN where :meth:`evaluate` would say ``not_converged``). An unloaded
        pad reports the pad solver's start tilt ``b0 h_p / r_o``."""
        q = as_states(states)
        speed = float(speed_rad_s)
        h_p, _, vals, _, _ = self._lookup(q, speed, (LOAD, MIN_FILM, TILT, EQUILIBRIUM), 0)
        pads = self._pads
        load = load_scale(pads.r_o, self.mu_ref_pa_s, speed, h_p) * vals[0]
        tilt = vals[2] * h_p / pads.r_o - pads.planes(q)[2]
        tilt = np.where(vals[0] <= 0.0, pads.b0 * h_p / pads.r_o, tilt)
        hmin = self._min_film(q, h_p, vals[0], vals[1], every_pad=True)
        bad = vals[3] < MIN_EQUILIBRIUM_WEIGHT
        for a in (tilt, load, hmin):
            a[bad] = np.nan
        return PadResults(tilt.T, load.T, hmin.T, h_p.T)


# ----------------------------------------------------------------------------- loading


def default_path(spec) -> Path:
    """``surrogates/similarity.npz`` beside the bearing file."""
    from solver.paths import default_model_path

    base = Path(spec.source).parent if spec.source else default_model_path()
    return base / "surrogates" / "similarity.npz"


def check_bearing(spec, meta: Mapping[str, Any], where) -> None:
    """Refuse tables made for another bearing file or other solver settings."""
    from solver.doe.dataset import solver_settings

    if not spec.source:
        raise SimilarityError(f"{where}: the bearing spec has no source file (spec.source is "
                              "empty), so the tables' bearing cannot be verified; load it "
                              "with load_thrust_bearing")  # fmt: skip
    current = bearing_hash(spec)
    stored = meta.get("bearing_sha256")
    if stored != current:
        raise SimilarityError(
            f"{where} holds tables for the bearing file {meta.get('bearing_source')} (sha256 "
            f"{stored}), not for {spec.source} (sha256 {current}); build tables for this "
            "bearing: python -m solver.forces.similarity build --model <bearing file>"
        )
    built, now = meta.get("solver"), solver_settings(spec)
    if built != now:
        built = built or {}
        diff = "; ".join(
            f"{k}: {built.get(k)} vs {now.get(k)}"
            for k in sorted(set(built) | set(now))
            if built.get(k) != now.get(k)
        )
        raise SimilarityError(
            f"{where}: tables built with other solver settings than this bearing spec's ({diff})"
        )


def load(spec, *, path: str | Path | None = None) -> SimilarityForceModel:
    """The shipped tables of the bearing ``spec`` (default ``surrogates/similarity.npz``
    beside its file). Raises :class:`SimilarityError` for a missing or malformed file or
    tables made for another bearing (both sha256 named) or other solver settings."""
    path = Path(path) if path is not None else default_path(spec)
    if not path.is_file():
        raise SimilarityError(f"{path}: no similarity tables (build them: python -m "
                              "solver.forces.similarity build)")  # fmt: skip
    try:
        meta, tables = read_tables(path)
    except (OSError, KeyError, ValueError) as exc:
        raise SimilarityError(f"{path}: not a readable similarity table file: {exc}") from None
    check_bearing(spec, meta, path)
    return SimilarityForceModel.from_tables(spec, tables, meta)


# ------------------------------------------------------------------------- command line


def main(argv=None) -> int:
    from solver.paths import default_model_path
    from solver.thrust import load_thrust_bearing

    p = argparse.ArgumentParser(prog="python -m solver.forces.similarity",
                                description="similarity force model: build the tables")  # fmt: skip
    sub = p.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="solve the pads at every table node and write the npz")
    b.add_argument(
        "--model",
        default=None,
        help="bearing TOML or model directory (default: the shipped W501D model)",
    )
    b.add_argument(
        "--out",
        default=None,
        help="output npz (default: surrogates/similarity.npz beside the bearing)",
    )
    b.add_argument("--resolution", default=",".join(map(str, DEFAULT_RESOLUTION)),
                   help="nodes per axis: slope,squeeze,slope_rate_xi,slope_rate_eta "
                   f"(default {','.join(map(str, DEFAULT_RESOLUTION))})")  # fmt: skip
    b.add_argument("--min-speed-rpm", type=float, default=DEFAULT_MIN_SPEED_RPM,
                   help="lowest speed at which every barrel state's rates are inside the "
                   f"tables (default {DEFAULT_MIN_SPEED_RPM:g})")  # fmt: skip
    b.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    args = p.parse_args(argv)
    spec = load_thrust_bearing(args.model or default_model_path())
    try:
        res = tuple(int(v) for v in args.resolution.split(","))
    except ValueError:
        res = ()
    if len(res) != 4 or min(res) < 2:
        p.error(f"--resolution needs 4 integers >= 2, got {args.resolution!r}")
    out = Path(args.out) if args.out else default_path(spec)
    cmd = "python -m solver.forces.similarity " + " ".join(argv if argv is not None
                                                           else sys.argv[1:])  # fmt: skip
    built = build_tables(spec, res, min_speed_rpm=args.min_speed_rpm, workers=args.workers,
                         command=cmd)  # fmt: skip
    save_tables(built, out)
    m = built.metadata
    print(f"wrote {out} ({out.stat().st_size / 1e6:.2f} MB): {m['pad_solves']} pad solves in "
          f"{m['build_seconds']:.0f} s; nodes without equilibrium "
          f"{m['nodes_without_equilibrium']}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
