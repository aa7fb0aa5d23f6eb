"""``interpolator``: static collar forces interpolated in 3-D plus a rate part (SPEC §7.2,
the reference study's interpolator model; issue 10)

    F(y, θ, ψ, ẏ, θ̇, ψ̇) = F_static(y, θ, ψ) + ΔF(y, θ, ψ, ẏ) − C_t(y, θ, ψ, ẏ) (θ̇, ψ̇)

(damping ``"state"``, the default: the squeeze response tabulated on the state), or the
reference's ``F_static − C(y) q̇`` (``"load-path"``), or ``F_static`` (``"off"``),

with forces ``(F_y, M_x, M_z)`` and states in the orders of :mod:`solver.collar`.

**Coordinates** (barrel-normalized, SPEC §3 "barrel"): the grid covers ``|y| ≤ y_max``
(160 µm) and the tilt disc ``φ = √(θ² + ψ²) ≤ ρ(y) = f_t (cl/2 − |y| − h_min)/R`` (R the
collar radius, ``f_t`` the grid's tilt fraction, 0.97: on the barrel's own edge the pads of
the direct side, which reach the collar rim, have no converged tilt equilibrium for
−72 µm < y ≤ 0 — a film far below ``h_min`` anyway). A state maps to

- the block ``σ = sign(y)`` (y ≥ 0: +) and ``a = |y| ∈ [0, y_max]``;
- ``s = φ/ρ(y) ∈ [0, 1]`` and ``α = atan2(ψ, θ) ∈ [0, 2π)`` (periodic),

a uniform grid of ``(NY + 1)/2 × NR × NA`` nodes per block (the two blocks share the nodes
at y = 0; in each block ρ is linear in a, so the forces are smooth in (a, s, α), while
across y = 0 the normalization has a kink that the split keeps out of every cell). The
nodes at s = 0 are one state per a (a polar axis): their data are exactly constant in α.

**Scheme** (:mod:`solver.forces._interp_kernel`): tricubic Hermite interpolation (C¹) with
fourth-order finite-difference node derivatives and a Fritsch–Carlson monotonicity limiter
along a and s (no overshoot where the forces rise steeply toward a wall; inactive on
smooth data as the grid is refined, so the scheme keeps its fourth order). Interpolated are
``G = F w(y)`` with ``w = (1 − (y/(cl/2))²)² = (h_D h_R/(cl/2)²)²``: with aligned pads the
similarity law ``F_y = C_D/h_D² − C_R/h_R²`` makes ``G_y`` a quadratic in y, so the
1/h² rise toward both walls costs no accuracy. The fourth channel is the minimum film
(same scheme, no weight): a state whose interpolated film is ≤ ``h_min`` is flagged
``film_failure`` (forces kept, as Reynolds does).

**Damping** (the rate part; ``damping=`` of :func:`load`, one of :data:`DAMPING_MODES`):

- ``"state"`` (the default): the squeeze response **tabulated on the state**. Measured on
  Reynolds: the rate part ``F(q, q̇) − F(q, 0)`` is far from linear in ẏ over |ẏ| ≤ 0.4
  m/s (the squeeze speed of the thinner film, Ω h, is 2–60 mm/s: an opening film
  cavitates and its force collapses, a closing one rises ∝ ẏ/h³), so even the exact
  linearization at the state itself leaves a p95 error of 3.3–3.7 % of the range and
  50–75 % at |y| > 130 µm; the tilt rates (collar-edge speeds ≤ 0.03 m/s) are nearly
  linear. So: on a coarser barrel grid (:class:`RateTables`, default 17 × 7 × 8) and
  ``2n + 1`` levels of ``u = asinh(ẏ/v₀)/asinh(ẏ_max/v₀)``, ``v₀ = Ω (cl/2 − |y|)``
  (:class:`RateAxis`: the turn between the regimes sits at the same u for every y), the
  build stores Reynolds' ``ΔF = F(q, ẏ_k) − F(q, 0)``, the exact ``∂F/∂(ẏ, θ̇, ψ̇)``
  (:func:`solver.thrust.bearing.force_gradient`) and the change of the minimum film. The
  model is ``F = F_static(q) + ΔF(q, ẏ) − C_t(q, ẏ) (θ̇, ψ̇)``: tricubic Hermite in (a, s,
  α) per level (weight ``(1 − (y/(cl/2))²)³``, the 1/h³ of a squeeze film), cubic Hermite
  in u from ``(ΔF, ∂ΔF/∂u)`` at the two levels about the state (C¹ in ẏ), linear in u for
  ``C_t`` and the film change; the film that flags ``film_failure`` stays the static one
  (the tabulated change did not flag better).
- ``"load-path"``: the reference's model ``− C(y) q̇``: the 3×3 C of
  :func:`solver.thrust.linearize` at the static equilibria of the aligned collar (zero
  tilt) — the load path — at ``n_c`` equidistant equilibrium positions over the grid's
  whole y range (their loads −F_y(y) run from −3.47 MN to +0.55 MN and contain −200 …
  +50 kN). Each ``C_ij`` is a not-a-knot cubic spline of ``C_ij(y) w(y)^{3/2}`` (``1/h³``
  squeeze scaling removed). It ignores the tilt and the nonlinearity in the rates.
- ``"off"`` (``damping=False``): F = F_static (the reference's "undamped" study;
  ``--no-thrust-damping`` in the time integration).

**Domain**: the barrel at the grid's speed only (3600 rpm; a speed differing by more than
:data:`SPEED_RTOL` = 1e-6 relative is ``outside_domain``, never extrapolated; within it,
the rounding of a speed computed another way, e.g. float32), rates ``|ẏ| ≤ 0.4 m/s``,
``|θ̇|, |ψ̇| ≤ 0.15 rad/s``, and the grid (φ ≤ ρ(y)); the bounds carry a relative slack of
:data:`EDGE_RTOL` = 1e-9 (a state on a bound up to rounding is inside). States outside are
``outside_domain`` with NaN forces and a message naming the limit with the digits that show
the difference.

**Jacobian** (``analytic_jacobian = True``): ∂F_static/∂(y, θ, ψ) from the interpolant by
the chain rule through (a, s, α) and the weight; the rate part: ``"state"``: analytic in
all six, the position columns from the Hermite basis of the rate tables through (a, s, α),
the level coordinate u(y, ẏ) and the weight ``w₃`` (on the polar axis φ = 0 the tilt
columns of the rate part are the means of opposite directions, as central differences
give: the tables' slope leaving the axis is not exactly odd in α); ``"load-path"``:
``−C(y)`` for the rates and ``−(∂C/∂y) q̇`` in the y column. At y = 0 (the block
boundary, a kink of the interpolant) the derivatives are those of the y ≥ 0 block.

**Evaluation**: one compiled loop over the states
(:func:`solver.forces._interp_kernel.evaluate_states`, numba, cached on disk and compiled
by :mod:`solver._jit`'s background precompile) does the domain test, the static cell sum,
the weight, the damping and the Jacobian; batches of :data:`SORT_MIN_STATES` or more are
visited in the order of the rate grid's y slabs and α cells (the same numbers, less memory
traffic). Until the kernel is loaded (``auto`` mode of :mod:`solver._jit`), calls of at
most ``_jit.NUMPY_MAX_PADS`` states take the numpy path (:func:`use_compiled`; the same
answers to ~1e-12 of a row; ~0.2–0.5 ms for one state).

**Build** (reproducible; docs/interpolator.md):
``python -m solver.forces.interpolator build [--out PATH] [--grid NY NR NA] [--rate-grid
NY NR NA] [--rate-levels N] [--static-from NPZ] [--workers 2]`` evaluates Reynolds at
every node, the rate tables and the linearizations along the load path on the parallel
runner (:mod:`solver.doe.runner`: resumable, Ctrl-C keeps the finished chunks) and writes
``assets/w501d/surrogates/interpolator.npz`` with its metadata (bearing file and sha256,
solver settings, speed, axes, the load path, the command) and a JSON sidecar.
"""

from __future__ import annotations

import copy
import json
import math
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from solver import _jit
from solver.collar import FORCES, STATE, as_states
from solver.forces import _interp_kernel as kernel
from solver.forces.base import (
    FILM,
    OK,
    OUTSIDE,
    SPEED_RTOL,
    BarrelDomain,
    ForceBatch,
    kernel_outputs,
)

FORMAT = "ssv-interpolator"
VERSION = 2
FILE_NAME = "interpolator.npz"
#: exponent p of the static weight w = (h_D h_R/(cl/2)²)^p (similarity: F ~ 1/h²)
STATIC_WEIGHT_POWER = 2
#: exponent of the damping weight (squeeze films: C ~ 1/h³)
DAMPING_WEIGHT_POWER = 3
N_CHANNELS = 4  # (F_y, M_x, M_z, minimum film)
#: a speed within this relative distance of the grid's is the grid's (the barrel's tolerance,
#: :data:`solver.forces.base.SPEED_RTOL`)
#: relative slack of the barrel's and the grid's bounds (|y| ≤ y_max, φ ≤ ρ(y), the rate
#: limits): a state on a bound computed another way (last-bit rounding) is inside; the cell
#: search clamps it to the last cell, an extrapolation by 1e-9 of a cell
EDGE_RTOL = 1e-9
DAMPING_MODES = ("state", "load-path", "off")


# ------------------------------------------------------------------ compiled or numpy path
_SWITCH = _jit.KernelSwitch(
    "interpolator", lambda: bool(kernel.evaluate_states.overloads), kernel.warm
)  # the path choice (solver._jit)
_NO_RATES = np.zeros((1, 2, 8, 13), np.float32)  # its rate tables without damping "state"
_NO_FIT = np.zeros((1, 4, 9))  # its C(y) spline without damping "load-path"
_NO_ORDER = np.zeros(0, np.intp)  # its row order for small calls: as given
#: batches of at least this many states are evaluated in the order of the rate grid's y slabs
#: and α cells (10 000 random states, damping "state": 2.5 -> 1.8 µs CPU per state at a
#: load of 10; the sort costs 0.04 µs per state)
SORT_MIN_STATES = 256


def use_compiled(flag: bool | None = True) -> None:
    """Choose how :meth:`InterpolatorForceModel.evaluate` computes (both give the same
    answers, to rounding; docs/interpolator.md, "Cost"):

    - ``True``: the compiled kernel (:func:`solver.forces._interp_kernel.evaluate_states`),
      compiled or loaded from numba's on-disk cache at the next call if it is not ready yet
      (blocking);
    - ``False``: numpy only;
    - ``None`` (the default): as :mod:`solver._jit`'s mode (``SSV_JIT``; the entry points
      switch to ``auto``): ``compiled`` as True, ``numpy`` as False, ``auto`` the kernel
      once it is loaded or numba's cache is warm and, until then, numpy for calls of at
      most ``_jit.NUMPY_MAX_PADS`` states while ``_jit.warm_in_background``'s process
      (which runs :func:`precompile`) fills the cache, or a thread runs :func:`precompile`
      where no process can start; larger batches wait for the kernel (the mechanism of
      :func:`solver.forces.similarity.use_compiled`)."""
    _SWITCH.set(flag)


# the switch's calls (solver._jit.KernelSwitch): kernel loaded here; compile or load now;
# the path of a call
compiled_ready = _SWITCH.ready
precompile = _SWITCH.precompile
_compiled_now = _SWITCH.now


class InterpolatorError(ValueError):
    """An interpolator file that cannot be used (missing, another bearing, another format)."""


# ------------------------------------------------------------------------ coordinates
@dataclass(frozen=True)
class BarrelGrid:
    """The grid's axes in barrel-normalized coordinates (module docstring).

    ``n_a`` nodes in a = |y| over [0, y_max] per block, ``n_s`` in s over [0, 1], ``n_alpha``
    in α over [0, 2π) (periodic)."""

    half_clearance_m: float
    collar_radius_m: float
    h_min_m: float
    y_max_m: float
    tilt_fraction: float
    n_a: int
    n_s: int
    n_alpha: int

    @property
    def shape(self) -> tuple[int, int, int, int]:
        """Node array shape (blocks, n_a, n_s, n_alpha); block 0: y ≤ 0, block 1: y ≥ 0."""
        return (2, self.n_a, self.n_s, self.n_alpha)

    @property
    def ny(self) -> int:
        """Distinct y levels (the NY of ``--grid``)."""
        return 2 * self.n_a - 1

    def tilt_radius_rad(self, y_m) -> np.ndarray:
        """ρ(y) = f_t (cl/2 − |y| − h_min)/R, the grid's largest tilt at y."""
        return self.tilt_fraction * (self.half_clearance_m - np.abs(y_m) - self.h_min_m) / (
            self.collar_radius_m)  # fmt: skip

    def node_states(self) -> np.ndarray:
        """Physical ``(y, θ, ψ)`` of every node, (2, n_a, n_s, n_alpha, 3)."""
        a = np.linspace(0.0, self.y_max_m, self.n_a)
        s = np.linspace(0.0, 1.0, self.n_s)
        alpha = 2.0 * np.pi * np.arange(self.n_alpha) / self.n_alpha
        out = np.empty(self.shape + (3,))
        for b, sign in enumerate((-1.0, 1.0)):
            y = sign * a
            phi = s[None, :] * self.tilt_radius_rad(y)[:, None]  # (n_a, n_s)
            out[b, ..., 0] = y[:, None, None]
            out[b, ..., 1] = phi[:, :, None] * np.cos(alpha)
            out[b, ..., 2] = phi[:, :, None] * np.sin(alpha)
        out[:, :, 0, :, 1:] = 0.0  # the polar axis: exactly aligned
        return out

    def as_dict(self) -> dict:
        return {
            "coordinates": "block sign(y); a = |y|; s = phi/rho(y); alpha = atan2(psi, theta)",
            "rho": "tilt_fraction * (cl/2 - |y| - h_min) / R",
            "y_max_m": self.y_max_m, "tilt_fraction": self.tilt_fraction,
            "half_clearance_m": self.half_clearance_m, "collar_radius_m": self.collar_radius_m,
            "h_min_m": self.h_min_m, "n_a": self.n_a, "n_s": self.n_s, "n_alpha": self.n_alpha,
            "grid": [self.ny, self.n_s, self.n_alpha],
        }  # fmt: skip

    @classmethod
    def from_dict(cls, d: dict) -> BarrelGrid:
        keys = ("half_clearance_m", "collar_radius_m", "h_min_m", "y_max_m", "tilt_fraction",
                "n_a", "n_s", "n_alpha")  # fmt: skip
        return cls(**{k: d[k] for k in keys})


def static_weight(y_m, half_clearance_m: float):
    """``w = (1 − (y/(cl/2))²)^p`` and ``dw/dy`` (p = STATIC_WEIGHT_POWER)."""
    return _weight(y_m, half_clearance_m, STATIC_WEIGHT_POWER)


def _weight(y, half, p):
    g = 1.0 - (y / half) ** 2
    gp = g ** (p - 1)
    return gp * g, p * gp * (-2.0 * y / half**2)


# ------------------------------------------------------------------- squeeze-rate axis
@dataclass(frozen=True)
class RateAxis:
    """The squeeze-rate coordinate of the rate tables (module docstring, "Damping").

    ``u = asinh(ẏ/v₀(y)) / U(y)`` ∈ [−1, 1] with ``v₀ = κ Ω (cl/2 − |y|)`` (the speed at
    which the squeeze term of the thinner film equals its wedge term, to O(1)) and
    ``U = asinh(ẏ_max/v₀)``; the levels are ``2 n + 1`` equidistant u (0 in the middle). In
    u the response's turn from the wedge-dominated to the squeeze-dominated regime (a
    cavitating film on the opening side) sits at the same place for every y."""

    n_per_sign: int
    ydot_max_m_s: float
    speed_rad_s: float
    half_clearance_m: float
    kappa: float = 1.0

    @property
    def n_levels(self) -> int:
        return 2 * self.n_per_sign + 1

    def levels_u(self) -> np.ndarray:
        return np.linspace(-1.0, 1.0, self.n_levels)

    def scale(self, y_m):
        """``v₀(y)`` m/s and ``U(y)``."""
        v0 = self.kappa * self.speed_rad_s * (self.half_clearance_m - np.abs(y_m))
        return v0, np.arcsinh(self.ydot_max_m_s / v0)

    def ydot_levels(self, y_m) -> np.ndarray:
        """ẏ at the levels for each y, (N, n_levels) (exactly 0 in the middle)."""
        v0, U = self.scale(np.asarray(y_m, float))
        yd = v0[:, None] * np.sinh(self.levels_u()[None, :] * U[:, None])
        yd[:, self.n_per_sign] = 0.0
        return yd

    def as_dict(self) -> dict:
        return {"coordinate": "u = asinh(ydot/v0)/asinh(ydot_max/v0), "
                "v0 = kappa * speed * (cl/2 - |y|)", "n_per_sign": self.n_per_sign,
                "levels_u": self.levels_u().tolist(), "kappa": self.kappa,
                "ydot_max_m_s": self.ydot_max_m_s}  # fmt: skip


#: channels of a rate level: ΔF (3), ∂ΔF/∂u (3), −∂F/∂(θ̇, ψ̇) (3 × 2, row-major), Δh_min
N_RATE_CHANNELS = 13


@dataclass(frozen=True)
class RateTables:
    """The squeeze-rate response on a coarse barrel grid (module docstring, "Damping").

    ``delta_forces`` (2, n_a, n_s, n_alpha, L, 3): ``F(q, ẏ_k) − F(q, 0)`` at the nodes of
    ``grid`` and the levels of ``axis``; ``gradient`` (…, L, 3, 3): ``∂F/∂(ẏ, θ̇, ψ̇)`` there
    (exact, from the discrete Reynolds solution); ``delta_film`` (…, L): the change of the
    minimum film. At load the channels are weighted by ``w₃ = (1 − (y/(cl/2))²)³`` (the
    1/h³ of a squeeze film) and turned into tricubic Hermite node data per level
    (:func:`solver.forces._interp_kernel.node_data`); the ẏ derivative becomes ``∂ΔF/∂u``."""

    grid: BarrelGrid
    axis: RateAxis
    delta_forces: np.ndarray = field(repr=False)
    gradient: np.ndarray = field(repr=False)
    delta_film: np.ndarray = field(repr=False)
    limit: bool = True
    data: np.ndarray = field(init=False, repr=False)  # (nodes, L, 8, 13) float32 node data
    _params: np.ndarray = field(init=False, repr=False)  # of the compiled kernel

    def __post_init__(self) -> None:
        g, ax = self.grid, self.axis
        L = ax.n_levels
        want = g.shape + (L,)
        for name, arr, tail in (("delta_forces", self.delta_forces, (3,)),
                                ("gradient", self.gradient, (3, 3)),
                                ("delta_film", self.delta_film, ())):  # fmt: skip
            if arr.shape != want + tail:
                raise InterpolatorError(f"rate table {name} of shape {arr.shape}, expected "
                                        f"{want + tail}")  # fmt: skip
            if not np.all(np.isfinite(arr)):
                raise InterpolatorError(f"the rate table {name} is not all finite")
        y = g.node_states()[..., 0]  # (2, n_a, n_s, n_alpha)
        w3, _ = _weight(y, g.half_clearance_m, DAMPING_WEIGHT_POWER)
        v0, U = ax.scale(y)
        dydot_du = v0[..., None] * U[..., None] * np.cosh(ax.levels_u() * U[..., None])
        V = np.empty(want + (N_RATE_CHANNELS,))
        V[..., 0:3] = self.delta_forces
        V[..., 3:6] = self.gradient[..., 0] * dydot_du[..., None]
        V[..., 6:12] = -self.gradient[..., 1:].reshape(want + (6,))
        V[..., :12] *= w3[..., None, None]
        V[..., 12] = self.delta_film
        V = V.reshape(g.shape + (L * N_RATE_CHANNELS,))
        blocks = [kernel.node_data(V[b], limit=(self.limit, self.limit), zero_axis1_start=True)
                  for b in range(2)]  # fmt: skip
        D = np.stack(blocks)  # (2, n_a, n_s, n_alpha, 2, 2, 2, L * 13)
        D = D.reshape(-1, 8, L, N_RATE_CHANNELS).transpose(0, 2, 1, 3)
        # float32 node data (rounding 6e-8 relative, far below the interpolation error):
        # the evaluation gathers 16 blocks of 104 values per state, memory-bound
        object.__setattr__(self, "data", np.ascontiguousarray(D, dtype=np.float32))
        object.__setattr__(self, "_params", np.array(
            [g.y_max_m, g.half_clearance_m, g.collar_radius_m, g.h_min_m, g.tilt_fraction,
             ax.kappa * ax.speed_rad_s, ax.ydot_max_m_s, L, g.n_a, g.n_s, g.n_alpha],
            float))  # fmt: skip

    def __call__(self, q: np.ndarray, *, jacobian: bool = False):
        """The rate part at states q (N, 6) inside the grid: ``ΔF(q, ẏ) − C_t(q, ẏ) (θ̇,
        ψ̇)`` (N, 3) and (``jacobian``) its analytic derivative with respect to the state
        (N, 3, 6), else None (numpy, :func:`solver.forces._interp_kernel.rate_part`; the
        compiled evaluation does the same in :func:`~solver.forces._interp_kernel.
        evaluate_states`)."""
        return kernel.rate_part(np.asarray(q, float), self.data, self._params, jacobian)

    @classmethod
    def from_arrays(cls, arrays: dict, meta: dict, speed_rad_s: float, *, limit: bool = True):
        r = meta["rates"]
        grid = BarrelGrid.from_dict(r["grid"])
        axis = RateAxis(int(r["n_per_sign"]), float(r["ydot_max_m_s"]), speed_rad_s,
                        grid.half_clearance_m, float(r["kappa"]))  # fmt: skip
        if not np.allclose(arrays["rate_levels_u"], axis.levels_u(), rtol=0, atol=1e-12):
            raise InterpolatorError("the rate levels of the file are not its metadata's")
        f8 = lambda k: np.asarray(arrays[k], np.float64)  # noqa: E731
        return cls(grid, axis, f8("rate_delta_forces"), f8("rate_gradient"),
                   f8("rate_delta_min_film_m"), limit)  # fmt: skip


# --------------------------------------------------------------------------- damping
@dataclass(frozen=True)
class DampingFit:
    """C(y) (3, 3) on the aligned load path: piecewise cubics on equidistant y nodes."""

    y_nodes_m: np.ndarray  # (n_c,)
    C_nodes: np.ndarray  # (n_c, 3, 3) N s/m ... from linearize
    half_clearance_m: float
    coef: np.ndarray = field(init=False, repr=False)  # (n_c-1, 4, 9), descending powers of dy

    def __post_init__(self) -> None:
        from scipy.interpolate import CubicSpline

        w, _ = _weight(self.y_nodes_m, self.half_clearance_m, DAMPING_WEIGHT_POWER)
        H = self.C_nodes.reshape(-1, 9) * w[:, None]
        sp = CubicSpline(self.y_nodes_m, H, axis=0, bc_type="not-a-knot")
        object.__setattr__(self, "coef", np.ascontiguousarray(np.moveaxis(sp.c, 0, 1)))

    def at(self, y_m: float, *, derivative: bool = True):
        """``C(y)`` and (``derivative``) ``dC/dy`` (3, 3) at one y (scalar arithmetic of
        :meth:`__call__`)."""
        y0, y1 = float(self.y_nodes_m[0]), float(self.y_nodes_m[-1])
        n = len(self.y_nodes_m)
        h = (y1 - y0) / (n - 1)
        i = min(max(int((y_m - y0) / h), 0), n - 2)
        dy = y_m - (y0 + i * h)
        c0, c1, c2, c3 = self.coef[i]
        H = ((c0 * dy + c1) * dy + c2) * dy + c3
        g = 1.0 - (y_m / self.half_clearance_m) ** 2
        w = g**3
        C = H / w
        if not derivative:
            return C.reshape(3, 3)
        dH = (3.0 * c0 * dy + 2.0 * c1) * dy + c2
        dw = 3.0 * g * g * (-2.0 * y_m / self.half_clearance_m**2)
        return C.reshape(3, 3), ((dH - C * dw) / w).reshape(3, 3)

    def __call__(self, y_m: np.ndarray, *, derivative: bool = True):
        """``C(y)`` and (``derivative``) ``dC/dy``, each (N, 3, 3), for y inside the nodes'
        range."""
        y0, y1 = self.y_nodes_m[0], self.y_nodes_m[-1]
        n = len(self.y_nodes_m)
        h = (y1 - y0) / (n - 1)
        i = np.clip(((y_m - y0) / h).astype(np.intp), 0, n - 2)
        dy = (y_m - (y0 + i * h))[:, None]
        c = self.coef[i]  # (N, 4, 9)
        H = ((c[:, 0] * dy + c[:, 1]) * dy + c[:, 2]) * dy + c[:, 3]
        w, dw = _weight(y_m, self.half_clearance_m, DAMPING_WEIGHT_POWER)
        C = H / w[:, None]
        if not derivative:
            return C.reshape(-1, 3, 3)
        dH = (3.0 * c[:, 0] * dy + 2.0 * c[:, 1]) * dy + c[:, 2]
        dC = (dH - C * dw[:, None]) / w[:, None]
        return C.reshape(-1, 3, 3), dC.reshape(-1, 3, 3)


# ----------------------------------------------------------------------------- model
@dataclass(frozen=True)
class InterpolatorForceModel:
    """The interpolator behind the force protocol (:class:`solver.forces.ForceModel`).

    ``values`` (2, n_a, n_s, n_alpha, 4): Reynolds ``(F_y, M_x, M_z, min film)`` at the
    nodes of ``grid``; the rate part: ``rates`` (the tabulated squeeze response, damping
    ``"state"``), else ``damping`` (C(y) of the load path, ``"load-path"``), else none
    (``"off"``). ``available``: the file's (C(y), rate tables), for :meth:`with_damping`."""

    grid: BarrelGrid
    values: np.ndarray = field(repr=False)
    speed_rad_s: float
    damping: DampingFit | None
    domain: BarrelDomain
    metadata: dict = field(default_factory=dict, repr=False)
    limit: bool = True
    name: str = "interpolator"
    analytic_jacobian: bool = True
    rates: RateTables | None = field(default=None, repr=False)
    available: tuple = field(default=(None, None), repr=False)
    cells: np.ndarray = field(init=False, repr=False)  # (n_cells, 4, 64) monomials

    def __post_init__(self) -> None:
        g = self.grid
        if self.values.shape != g.shape + (N_CHANNELS,):
            raise InterpolatorError(f"node values of shape {self.values.shape}, expected "
                                    f"{g.shape + (N_CHANNELS,)}")  # fmt: skip
        if not np.all(np.isfinite(self.values)):
            raise InterpolatorError("the node values are not all finite")
        y = self.grid.node_states()[..., 0]
        w, _ = static_weight(y, g.half_clearance_m)
        G = self.values.copy()
        G[..., :3] *= w[..., None]
        blocks = [
            kernel.cell_coefficients(
                kernel.node_data(G[b], limit=(self.limit, self.limit), zero_axis1_start=True)
            )
            for b in range(2)
        ]
        P = np.stack(blocks).reshape(-1, N_CHANNELS, 64)
        object.__setattr__(self, "cells", np.ascontiguousarray(P))

    @property
    def damping_mode(self) -> str:
        """``"state"``, ``"load-path"`` or ``"off"`` (module docstring, "Damping")."""
        return "state" if self.rates is not None else (
            "load-path" if self.damping is not None else "off")  # fmt: skip

    def with_damping(self, on: bool | str) -> InterpolatorForceModel:
        """The same grid with another damping: a mode of :data:`DAMPING_MODES`, True (the
        file's default, :func:`damping_mode_of`) or False (``"off"``)."""
        fit, tables = self.available
        mode = damping_mode_of(on, tables is not None)
        if mode == "load-path" and fit is None:
            raise InterpolatorError("this interpolator has no load-path damping fit")
        if mode == "state" and tables is None:
            raise InterpolatorError("this interpolator file has no rate tables (damping "
                                    "'state'); rebuild it (docs/interpolator.md)")  # fmt: skip
        other = copy.copy(self)  # shares the cell coefficients (no refit)
        other.__dict__.pop("_kernel_args", None)  # of this mode
        object.__setattr__(other, "damping", fit if mode == "load-path" else None)
        object.__setattr__(other, "rates", tables if mode == "state" else None)
        return other

    # ---------------------------------------------------------------- the protocol
    def evaluate(self, states, speed_rad_s: float, *, jacobian: bool = False) -> ForceBatch:
        """Forces (N, 3) at states (N, 6) (or (6,)); see :class:`solver.forces.ForceBatch`.

        Rows outside the domain (another speed, outside the barrel or the grid, rates
        beyond the damping fit's ranges) are ``outside_domain`` with NaN forces; rows whose
        interpolated minimum film is ≤ h_min are ``film_failure`` with their forces. The
        compiled evaluation (:func:`solver.forces._interp_kernel.evaluate_states`) or, while
        it is not compiled yet, the numpy path (:func:`use_compiled`): the same answers."""
        q = as_states(states)
        n = q.shape[0]
        if self.speed_ok(speed_rad_s) and _compiled_now(n):
            return self._evaluate_compiled(q, speed_rad_s, jacobian)
        return self._evaluate_numpy(q, speed_rad_s, jacobian)

    @cached_property
    def _kernel_args(self) -> tuple:
        """The compiled kernel's constant arguments for this damping mode."""
        g, d = self.grid, self.domain
        slack = 1.0 + EDGE_RTOL
        if self.damping is not None:
            y = self.damping.y_nodes_m
            fit = (float(y[0]), float((y[-1] - y[0]) / (len(y) - 1)), len(y))
            dcoef = self.damping.coef
        else:
            fit, dcoef = (0.0, 1.0, 2), _NO_FIT
        rates = self.rates._params if self.rates is not None else np.ones(11)
        grid = [g.y_max_m, g.half_clearance_m, g.collar_radius_m, g.h_min_m, g.tilt_fraction,
                g.n_a, g.n_s, g.n_alpha, g.y_max_m * slack, d.ydot_max_m_s * slack,
                d.tilt_rate_max_rad_s * slack, slack, d.h_min_m]  # fmt: skip
        params = np.concatenate([grid, fit, rates]).astype(float)  # kernel.N_PARAMS
        mode = {"off": kernel.MODE_OFF, "load-path": kernel.MODE_LOAD_PATH,
                "state": kernel.MODE_STATE}[self.damping_mode]  # fmt: skip
        rdata = self.rates.data if self.rates is not None else _NO_RATES
        return self.cells, rdata, np.ascontiguousarray(dcoef, float), params, mode

    def _evaluate_compiled(self, q, speed_rad_s, jacobian) -> ForceBatch:
        """:meth:`evaluate` by the compiled kernel (one loop over the states); the messages
        of flagged rows (rare) in Python."""
        q, F, J, hmin = kernel_outputs(q, jacobian)
        n = q.shape[0]
        codes = np.empty(n, np.int8)
        order = self._slab_order(q) if n >= SORT_MIN_STATES else _NO_ORDER
        if kernel.evaluate_states(q, order, *self._kernel_args, jacobian, F, J, hmin, codes):
            inside = codes != OUTSIDE
            phi = np.hypot(q[:, 1], q[:, 2])
            rho = self.grid.tilt_radius_rad(np.abs(q[:, 0]))
            msgs = self._messages(q, codes, inside, hmin, speed_rad_s, phi, rho)
        else:
            msgs = ("",) * n
        return ForceBatch(F, codes, msgs, {"evaluations": n}, J if jacobian else None, hmin)

    def _slab_order(self, q) -> np.ndarray:
        """The rows of a batch by y slab and α cell of the rate grid (or of the grid
        without rate tables), stable: the kernel's order (:func:`~solver.forces._interp_kernel.
        evaluate_states`; the same numbers in any order, less memory traffic)."""
        g = self.rates.grid if self.rates is not None else self.grid
        return kernel.slab_order(q, g.n_a, g.n_alpha, g.y_max_m)

    def _slab_order_numpy(self, q) -> np.ndarray:
        """:meth:`_slab_order` in numpy (``np.argsort`` of the key; a test)."""
        g = self.rates.grid if self.rates is not None else self.grid
        y = q[:, 0]
        a = np.fmin(np.abs(y), g.y_max_m)  # NaN and inf rows: any slab (flagged)
        key = (a * ((g.n_a - 1) / g.y_max_m)).astype(np.intp)
        key += (y >= 0.0) * g.n_a
        al = np.arctan2(q[:, 2], q[:, 1]) * (g.n_alpha / (2.0 * np.pi)) + 0.5 * g.n_alpha
        key *= g.n_alpha + 1  # then by α cell: ~80 kB of tables per group, L1/L2-resident
        key += np.fmin(np.fmax(al, 0.0), g.n_alpha).astype(np.intp)
        return np.argsort(key, kind="stable")

    def _evaluate_numpy(self, q, speed_rad_s, jacobian) -> ForceBatch:
        """:meth:`evaluate` as numpy array passes (the static cells, the damping, the rate
        tables' :func:`~solver.forces._interp_kernel.rate_part`)."""
        n = q.shape[0]
        g = self.grid
        y, th, ps = q[:, 0], q[:, 1], q[:, 2]
        a = np.abs(y)
        phi = np.hypot(th, ps)
        rho = g.tilt_radius_rad(a)
        rates = np.abs(q[:, 3:])
        d = self.domain
        speed_ok = self.speed_ok(speed_rad_s)
        slack = 1.0 + EDGE_RTOL
        vmax, tmax = d.ydot_max_m_s * slack, d.tilt_rate_max_rad_s * slack
        inside = (
            (a <= g.y_max_m * slack) & (phi <= rho * slack) & (rates[:, 0] <= vmax)
            & (rates[:, 1] <= tmax) & (rates[:, 2] <= tmax)
        ) if speed_ok else np.zeros(n, bool)  # fmt: skip
        F = np.full((n, 3), np.nan)
        J = np.full((n, 3, 6), np.nan) if jacobian else None
        hmin = np.full(n, np.nan)
        full = bool(inside.all())
        rows = slice(None) if full else np.flatnonzero(inside)
        if full or rows.size:
            f, jac, film = self._interpolate(q[rows], a[rows], phi[rows], rho[rows], jacobian)
            if self.rates is not None:
                df, djac = self.rates(q[rows], jacobian=jacobian)
                f = f + df
                if jacobian:
                    jac[:, :, :3] += djac[:, :, :3]
                    jac[:, :, 3:] = djac[:, :, 3:]
            # the film that flags film_failure stays the static one: the tabulated change of
            # the minimum film (a minimum over the pads, not smooth) flagged more Reynolds-ok
            # states and missed as many failures (measured, docs/interpolator.md "Domain")
            F[rows] = f
            hmin[rows] = film
            if jacobian:
                J[rows] = jac
        codes = np.where(inside, OK, OUTSIDE).astype(np.int8)
        thin = inside & (hmin <= d.h_min_m)
        codes[thin] = FILM
        if full and not thin.any():
            msgs: tuple[str, ...] = ("",) * n
        else:
            msgs = self._messages(q, codes, inside, hmin, speed_rad_s, phi, rho)
        return ForceBatch(F, codes, msgs, {"evaluations": n}, J, hmin)

    def _interpolate(self, q, a, phi, rho, jacobian):
        g = self.grid
        y = q[:, 0]
        pos = y >= 0.0
        ua = a * ((g.n_a - 1) / g.y_max_m)
        ia, ta = kernel.locate(ua, g.n_a)
        s = phi / rho
        us = s * (g.n_s - 1)
        is_, ts = kernel.locate(us, g.n_s)
        alpha = np.arctan2(q[:, 2], q[:, 1])
        ual = alpha * (g.n_alpha / (2.0 * np.pi))
        ial, tal = kernel.locate(ual, g.n_alpha, periodic=True)
        cells = ((pos * (g.n_a - 1) + ia) * (g.n_s - 1) + is_) * g.n_alpha + ial
        w, dw = static_weight(y, g.half_clearance_m)
        if not jacobian:
            G = kernel.evaluate_cells(self.cells, cells, ta, ts, tal)
            F = G[:, :3] / w[:, None]
            if self.damping is not None:
                C = self.damping(y, derivative=False)
                F -= np.einsum("nij,nj->ni", C, q[:, 3:])
            return F, None, G[:, 3]
        # ∂G/∂α divided by s: in the first s cell u_s = t_s, so (t_s^m)/u_s = t_s^(m−1)
        # (the m = 0 coefficients vanish there: the data at s = 0 are constant in α)
        p1, _ = kernel.powers(ts)
        first = is_ == 0
        safe = np.where(first, 1.0, us)
        over = np.where(first[:, None], np.concatenate(
            [np.zeros_like(ts)[:, None], p1[:, :3]], axis=1), p1 / safe[:, None])  # fmt: skip
        G, (Ga, Gs, Gal_s) = kernel.evaluate_cells(
            self.cells, cells, ta, ts, tal, gradient=True, axis2_over_t1=over
        )
        Ga = Ga[:, :3] * ((g.n_a - 1) / g.y_max_m)  # per m of a
        Gs = Gs[:, :3] * (g.n_s - 1)  # per unit s
        Gal_s = Gal_s[:, :3] * (g.n_alpha / (2.0 * np.pi)) * (g.n_s - 1)  # (∂G/∂α)/s
        F = G[:, :3] / w[:, None]
        sign = np.where(pos, 1.0, -1.0)[:, None]
        room = (g.half_clearance_m - a - g.h_min_m)[:, None]
        ca = np.where(phi > 0, q[:, 1] / np.where(phi > 0, phi, 1.0), 1.0)[:, None]
        sa = np.where(phi > 0, q[:, 2] / np.where(phi > 0, phi, 1.0), 0.0)[:, None]
        dG_dy = sign * Ga + Gs * sign * s[:, None] / room
        dG_dth = (Gs * ca - Gal_s * sa) / rho[:, None]
        dG_dps = (Gs * sa + Gal_s * ca) / rho[:, None]
        J = np.zeros((q.shape[0], 3, 6))
        J[:, :, 0] = (dG_dy - F * dw[:, None]) / w[:, None]
        J[:, :, 1] = dG_dth / w[:, None]
        J[:, :, 2] = dG_dps / w[:, None]
        if self.damping is not None:
            C, dC = self.damping(y)
            qd = q[:, 3:]
            F -= np.einsum("nij,nj->ni", C, qd)
            J[:, :, 0] -= np.einsum("nij,nj->ni", dC, qd)
            J[:, :, 3:] = -C
        return F, J, G[:, 3]

    def speed_ok(self, speed_rad_s: float) -> bool:
        """Whether ``speed_rad_s`` is the grid's speed (within :data:`SPEED_RTOL`)."""
        return abs(speed_rad_s - self.speed_rad_s) <= SPEED_RTOL * self.speed_rad_s

    def _messages(self, q, codes, inside, hmin, speed_rad_s, phi, rho) -> tuple[str, ...]:
        msgs = [""] * q.shape[0]
        out = np.flatnonzero(~inside)
        if out.size and not self.speed_ok(speed_rad_s):
            rpm = 30.0 / math.pi
            text = (f"outside the domain: speed {speed_rad_s:.6f} rad/s "
                    f"({speed_rad_s * rpm:.4f} rpm) is not the grid's {self.speed_rad_s:.6f} "
                    f"rad/s ({self.speed_rad_s * rpm:.4f} rpm; relative difference "
                    f"{speed_rad_s / self.speed_rad_s - 1.0:+.2e}, tolerance {SPEED_RTOL:g}); "
                    "the grid is built at one speed (--speed-rpm of its build)")  # fmt: skip
            return (text,) * q.shape[0]
        if out.size:  # at the grid's speed: the geometric or rate limit that is violated
            dcodes, dmsgs = self.domain.check(q[out], self.speed_rad_s)
            ylim = self.grid.y_max_m * (1.0 + EDGE_RTOL)
            for k, i in enumerate(out):
                if abs(q[i, 0]) > ylim:  # digits enough for a state just beyond the bound
                    msgs[i] = (f"outside the domain: |y| = {abs(q[i, 0]) * 1e6:.6f} µm > "
                               f"{self.grid.y_max_m * 1e6:.6f} µm (relative slack "
                               f"{EDGE_RTOL:g})")  # fmt: skip
                elif dcodes[k] != OK:
                    msgs[i] = dmsgs[k]
                else:  # inside the barrel, beyond the grid's tilt fraction
                    msgs[i] = (
                        f"outside the interpolator's grid: tilt {phi[i]:.3e} rad > "
                        f"{rho[i]:.3e} rad ({self.grid.tilt_fraction:.0%} of the barrel's "
                        f"limit at y = {q[i, 0] * 1e6:.1f} µm)"
                    )
        film = np.flatnonzero(codes == FILM)
        text = ("interpolated minimum film %.2f µm <= failure threshold "
                f"{self.domain.h_min_m * 1e6:.2f} µm")  # fmt: skip
        for i, h in zip(film.tolist(), (hmin[film] * 1e6).tolist(), strict=True):
            msgs[i] = text % h
        return tuple(msgs)


# ------------------------------------------------------------------------------ files
def default_path(spec) -> Path:
    """``surrogates/interpolator.npz`` beside the bearing file."""
    from solver.paths import default_model_path

    base = Path(spec.source).parent if spec.source else default_model_path()
    return base / "surrogates" / FILE_NAME


def sidecar_path(path: str | Path) -> Path:
    """The human-readable copy of the metadata beside the npz (``.json``)."""
    return Path(path).with_suffix(".json")


def write_interpolator(path: str | Path, arrays: dict[str, np.ndarray], meta: dict) -> Path:
    """Write the npz (arrays + metadata JSON) atomically, and the JSON sidecar."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(meta, indent=1, sort_keys=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, metadata=np.array(text), **arrays)
    os.replace(tmp, path)
    sidecar_path(path).write_text(text + "\n")
    return path


def read_interpolator(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Arrays and metadata of an interpolator file."""
    path = Path(path)
    if not path.is_file():
        raise InterpolatorError(
            f"{path}: no interpolator file; build one with "
            "`python -m solver.forces.interpolator build` (docs/interpolator.md)"
        )
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays.pop("metadata")))
    if meta.get("format") != FORMAT or meta.get("version") != VERSION:
        raise InterpolatorError(
            f"{path}: format {meta.get('format')!r} version {meta.get('version')!r}, "
            f"expected {FORMAT!r} {VERSION}"
        )
    return arrays, meta


def bearing_sha256(spec) -> str:
    """sha256 of the bearing file's bytes (``spec.source``)."""
    from solver.doe.dataset import file_sha256

    if not spec.source:
        raise InterpolatorError("the bearing spec has no source file (spec.source is empty), "
                                "so the grid's bearing cannot be verified; load it with "
                                "load_thrust_bearing")  # fmt: skip
    return file_sha256(spec.source)


def check_bearing(spec, meta: dict, where: str | Path) -> None:
    """Refuse a grid made for another bearing file or other solver settings."""
    from solver.doe.dataset import solver_settings

    stored = meta.get("bearing", {})
    current = bearing_sha256(spec)
    if stored.get("sha256") != current:
        raise InterpolatorError(
            f"{where} was built for the bearing file {stored.get('path')} (sha256 "
            f"{stored.get('sha256')}), not for {spec.source} (sha256 {current}); build a grid "
            "for this bearing: python -m solver.forces.interpolator build (docs/interpolator.md)"
        )
    built, now = meta.get("solver"), solver_settings(spec)
    if built is not None and built != now:
        diff = sorted(k for k in set(built) | set(now) if built.get(k) != now.get(k))
        raise InterpolatorError(
            f"{where} was built with other solver settings than this bearing spec's ("
            + ", ".join(f"{k}: {built.get(k)} vs {now.get(k)}" for k in diff)
            + ")"
        )


def damping_mode_of(damping: bool | str, has_rate_tables: bool = True) -> str:
    """The damping mode of a ``damping`` option: one of :data:`DAMPING_MODES`, True (the
    default: ``"state"`` where the file has rate tables, else ``"load-path"``) or False
    (``"off"``)."""
    if damping is True:
        return "state" if has_rate_tables else "load-path"
    if damping is False:
        return "off"
    if damping not in DAMPING_MODES:
        raise ValueError(f"interpolator damping {damping!r}: expected one of "
                         f"{', '.join(DAMPING_MODES)} (or True/False)")  # fmt: skip
    return str(damping)


def from_arrays(spec, arrays: dict[str, np.ndarray], meta: dict, *,
                damping: bool | str = True) -> InterpolatorForceModel:  # fmt: skip
    """The model of a file's arrays and metadata for ``spec`` (no bearing check)."""
    grid = BarrelGrid.from_dict(meta["grid"])
    speed = float(meta["speed_rad_s"])
    limit = bool(meta["scheme"]["limiter"])
    fit = DampingFit(arrays["damping_y_m"], arrays["damping_C"], grid.half_clearance_m)
    has_rates = meta.get("rates") is not None
    mode = damping_mode_of(damping, has_rates)
    if mode == "state" and not has_rates:
        raise InterpolatorError("this interpolator file has no rate tables (damping 'state'); "
                                "rebuild it (docs/interpolator.md)")  # fmt: skip
    tables = RateTables.from_arrays(arrays, meta, speed, limit=limit) if has_rates else None
    r = meta["rate_limits"]
    dom = BarrelDomain.of(spec, y_max_m=grid.y_max_m, ydot_max_m_s=float(r["ydot_m_s"]),
                          tilt_rate_max_rad_s=float(r["tilt_rate_rad_s"]),
                          speed_min_rad_s=speed, speed_max_rad_s=speed)  # fmt: skip
    return InterpolatorForceModel(
        grid, arrays["static_values"], speed, fit if mode == "load-path" else None, dom, meta,
        limit=limit, rates=tables if mode == "state" else None, available=(fit, tables),
    )  # fmt: skip


def load(spec, path: str | Path | None = None,
         damping: bool | str = True) -> InterpolatorForceModel:  # fmt: skip
    """The interpolator for the bearing ``spec`` (default: ``surrogates/interpolator.npz``
    beside the bearing file); ``damping=False``: the undamped model F = F_static.

    Raises :class:`InterpolatorError` for a missing file or a grid made for another bearing
    file (both sha256 named) or other solver settings."""
    path = Path(path) if path is not None else default_path(spec)
    arrays, meta = read_interpolator(path)
    check_bearing(spec, meta, path)
    if tuple(meta.get("outputs", ())) != FORCES or tuple(meta.get("states", ())) != STATE:
        raise InterpolatorError(f"{path}: outputs {meta.get('outputs')} / states "
                                f"{meta.get('states')}, expected {FORCES} / {STATE}")  # fmt: skip
    return from_arrays(spec, arrays, meta, damping=damping)


def main(argv=None) -> int:
    """``python -m solver.forces.interpolator build ...`` (see :mod:`._interp_build`)."""
    from solver.forces._interp_build import main as build_main

    return build_main(argv)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())


__all__ = [
    "DAMPING_MODES",
    "BarrelGrid",
    "DampingFit",
    "InterpolatorError",
    "InterpolatorForceModel",
    "RateAxis",
    "RateTables",
    "damping_mode_of",
    "load",
]
