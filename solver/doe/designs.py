"""Designs of experiments over the collar's feasible domain (SPEC §7, issue 10).

A design is data (:class:`DesignPart`, parsed from a short text such as
``lhs:80000,factorial:9x9x9x4x4x4``); its points are drawn in **barrel-normalized
coordinates** ``u ∈ [-1, 1]^d`` (``d = 6``, or 7 with the speed as an input) by a pure,
seeded sampler, then mapped to physical states by :meth:`DesignSpace.to_states`.

The mapping ``u → (y, θ, ψ, ẏ, θ̇, ψ̇[, Ω])`` (SPEC §3 "barrel"):

- ``y = y_max · w(u_y)`` with the part's warp ``w``: ``uniform`` ``w(u) = u``; ``ends``
  ``w(u) = sin(π u / 2)`` (arcsine density ``∝ 1/√(1 − (y/y_max)²)``, denser toward the
  clearance ends ``|y| → y_max``: a third of the points lie beyond ``|y| = 140 µm``
  against an eighth for ``uniform``); ``walls`` ``w(u) = ±(W + (1 − W)|u|)``, ``W = 3/4``
  (:data:`WALL_FRACTION`): uniform in the two bands next to the walls, ``|y| ≥ 120 µm``
  (the clearance ends, where most states are film failures and a surrogate needs the
  ``ok`` ones densely);
- ``(θ, ψ)``: the square ``(u_θ, u_ψ) ∈ [-1, 1]²`` is mapped onto the tilt section of the
  barrel at that ``y``, the square ``|θ|, |ψ| ≤ θ_max`` cut by the disc
  ``φ = √(θ² + ψ²) ≤ ρ(y) = (cl/2 − |y| − h_min − margin)/R``, by radial scaling along
  rays: with ``t = max(|u_θ|, |u_ψ|)`` and ``e = (u_θ, u_ψ)/t`` on the unit square's
  boundary, the ray through ``e`` leaves the section at ``L(e) = min(θ_max |e|, ρ(y))``
  and the point is ``t · L(e) · e/|e|``. Where the disc holds the whole square
  (``√2 θ_max ≤ ρ``) this is plain scaling ``(θ, ψ) = θ_max (u_θ, u_ψ)``; the map is a
  continuous bijection onto the section, so strata in ``u`` stay strata of the section;
- rates ``ẏ = ẏ_max u``, ``θ̇ = θ̇_max u``, ``ψ̇ = θ̇_max u``;
- speed (7th input) ``Ω = Ω_lo + (u + 1)/2 · (Ω_hi − Ω_lo)``.

Samplers (each part its own stream ``SeedSequence(seed).spawn(n_parts)[i]``):
Latin hypercube (one point per stratum of each input, uniform inside the stratum; McKay,
Beckman & Conover 1979), full factorial (``linspace(-1, 1, L)`` levels per input, every
combination), uniform random (the independent test set).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from solver.collar import STATE, as_states
from solver.forces import BarrelDomain

#: SPEC §3: |θ|, |ψ| ≤ 2e-4 rad before the barrel's film cut.
TILT_MAX_RAD = 2e-4
#: Keeps the barrel's strict inequality ``cl/2 − |y| − R φ > h_min`` on the design's
#: boundary (factorial corners): the collar edge keeps h_min + 0.5 µm there.
EDGE_MARGIN_M = 0.5e-6
#: Largest design the parser accepts (a typo guard: 10 million states is weeks of Reynolds).
MAX_STATES = 10_000_000


# --------------------------------------------------------------------------- samplers
def latin_hypercube(n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """(n, d) Latin hypercube on [-1, 1]^d: column j puts exactly one point in each of the
    n strata ``[-1 + 2k/n, -1 + 2(k+1)/n)``, uniformly inside it (McKay et al. 1979)."""
    perm = np.argsort(rng.random((d, n)), axis=1).T  # (n, d): a permutation per column
    return -1.0 + 2.0 * (perm + rng.random((n, d))) / n


def full_factorial(levels: Sequence[int]) -> np.ndarray:
    """(∏ L_j, d) every combination of ``linspace(-1, 1, L_j)`` (a single level is 0);
    the first input varies slowest."""
    axes = [np.linspace(-1.0, 1.0, L) if L > 1 else np.zeros(1) for L in levels]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def uniform_random(n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """(n, d) independent uniform points on [-1, 1]^d."""
    return rng.uniform(-1.0, 1.0, (n, d))


# ------------------------------------------------------------------------ warps of y
#: ``walls`` designs: |y| from this fraction of y_max to y_max (120–160 µm on the W501D)
WALL_FRACTION = 0.75


def _walls(u: np.ndarray) -> np.ndarray:
    """``y/y_max = ±(W + (1 − W)|u|)``: uniform in the two bands ``W ≤ |y/y_max| ≤ 1``."""
    return np.where(u < 0, -1.0, 1.0) * (WALL_FRACTION + (1 - WALL_FRACTION) * np.abs(u))


def _unwalls(w: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_walls` on its image (|w| ≥ W)."""
    return np.where(w < 0, -1.0, 1.0) * (np.abs(w) - WALL_FRACTION) / (1 - WALL_FRACTION)


WARPS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "uniform": lambda u: u,
    "ends": lambda u: np.sin(0.5 * math.pi * u),  # arcsine density, dense at |y| = y_max
    "walls": _walls,
}
_UNWARPS = {
    "uniform": lambda w: w,
    "ends": lambda w: np.arcsin(np.clip(w, -1, 1)) * 2 / math.pi,
    "walls": _unwalls,
}


@dataclass(frozen=True)
class DesignKind:
    """One sampler and the warp of y it is used with (a new variant is a new entry)."""

    sampler: str  #: "lhs", "factorial" or "random"
    warp: str  #: a key of :data:`WARPS`
    doc: str


#: The kinds the design text accepts (``KIND:ARG``).
DESIGN_KINDS: dict[str, DesignKind] = {
    "lhs": DesignKind("lhs", "uniform", "Latin hypercube of N states"),
    "ends": DesignKind("lhs", "ends", "Latin hypercube of N states, y denser near ±y_max"),
    "walls": DesignKind("lhs", "walls",
                        "Latin hypercube of N states with 3/4 y_max <= |y| <= y_max"),
    "factorial": DesignKind("factorial", "uniform",
                            "full factorial: L levels per input, or L1xL2x... per input"),
    "factorial-ends": DesignKind("factorial", "ends",
                                 "full factorial, y levels denser near ±y_max"),
    "random": DesignKind("random", "uniform", "N independent uniform states (a test set)"),
}  # fmt: skip


@dataclass(frozen=True)
class DesignPart:
    """One part of a design: ``kind`` (a key of :data:`DESIGN_KINDS`) with ``n`` states
    (samplers) or ``levels`` per input (factorials; ``(L,)`` means L for every input)."""

    kind: str
    n: int | None = None
    levels: tuple[int, ...] | None = None

    @property
    def name(self) -> str:
        """The part's text, e.g. ``lhs:80000``, ``factorial:9x9x9x4x4x4``."""
        if self.levels is not None:
            return f"{self.kind}:" + "x".join(str(L) for L in self.levels)
        return f"{self.kind}:{self.n}"

    def size(self, d: int) -> int:
        if self.levels is None:
            return int(self.n)
        return math.prod(self.levels_for(d))

    def levels_for(self, d: int) -> tuple[int, ...]:
        lv = self.levels or ()
        if len(lv) == 1:
            return lv * d
        if len(lv) != d:
            raise ValueError(
                f"design part {self.name!r}: {len(lv)} levels for {d} inputs "
                f"({', '.join(input_names(d))})"
            )
        return lv


def input_names(d: int) -> tuple[str, ...]:
    return STATE + (("speed",) if d == 7 else ())


def parse_design(text: str) -> tuple[DesignPart, ...]:
    """Parts of a design text ``KIND:ARG[,KIND:ARG...]`` (see :data:`DESIGN_KINDS`):
    ``lhs:N``, ``ends:N``, ``random:N``, ``factorial:L`` or ``factorial:L1xL2x...``,
    ``factorial-ends:...``. Raises ValueError naming the bad part."""
    parts = []
    for raw in text.split(","):
        item = raw.strip()
        kind, sep, arg = item.partition(":")
        if not sep or kind not in DESIGN_KINDS:
            raise ValueError(
                f"design part {item!r}: expected KIND:ARG with KIND one of "
                f"{', '.join(DESIGN_KINDS)}"
            )
        try:
            nums = tuple(int(a) for a in arg.lower().split("x"))
        except ValueError:
            raise ValueError(f"design part {item!r}: {arg!r} is not N or L1xL2x...") from None
        if DESIGN_KINDS[kind].sampler == "factorial":
            if any(L < 1 for L in nums):
                raise ValueError(f"design part {item!r}: levels must be >= 1")
            parts.append(DesignPart(kind, levels=nums))
        else:
            if len(nums) != 1 or nums[0] < 1:
                raise ValueError(f"design part {item!r}: expected a positive count N")
            parts.append(DesignPart(kind, n=nums[0]))
    return tuple(parts)


def design_text(parts: Sequence[DesignPart]) -> str:
    """The canonical text of parts (inverse of :func:`parse_design`)."""
    return ",".join(p.name for p in parts)


# --------------------------------------------------------------------------- the space
@dataclass(frozen=True)
class DesignSpace:
    """The barrel (a :class:`solver.forces.BarrelDomain`) with the design's box limits and
    speed range ``(lo, hi)`` rad/s (``lo == hi``: a fixed speed, 6 inputs; else the speed
    is the 7th input)."""

    domain: BarrelDomain
    speed_rad_s: tuple[float, float]
    tilt_max_rad: float = TILT_MAX_RAD
    edge_margin_m: float = EDGE_MARGIN_M

    @classmethod
    def of(cls, spec, speed_rad_s: float | tuple[float, float], **kw) -> DesignSpace:
        """The space of a bearing spec at a speed or over a speed range (rad/s)."""
        lo, hi = (speed_rad_s, speed_rad_s) if np.isscalar(speed_rad_s) else speed_rad_s
        if not 0 < lo <= hi:
            raise ValueError(f"speed range must satisfy 0 < lo <= hi rad/s, got ({lo}, {hi})")
        dom = BarrelDomain.of(spec, speed_min_rad_s=float(lo), speed_max_rad_s=float(hi))
        return cls(dom, (float(lo), float(hi)), **kw)

    @property
    def n_inputs(self) -> int:
        return 6 if self.speed_rad_s[0] == self.speed_rad_s[1] else 7

    def tilt_radius_rad(self, y_m) -> np.ndarray:
        """ρ(y) = (cl/2 − |y| − h_min − margin)/R, the largest tilt keeping the edge film."""
        d = self.domain
        edge = d.half_clearance_m - np.abs(y_m) - d.h_min_m - self.edge_margin_m
        return np.maximum(edge, 0.0) / d.collar_radius_m

    def to_states(self, u, warp: str = "uniform") -> tuple[np.ndarray, np.ndarray]:
        """Physical ``(states (N, 6), speeds (N,))`` of normalized points ``u`` (N, d)."""
        u = np.atleast_2d(np.asarray(u, float))
        if u.shape[1] != self.n_inputs:
            raise ValueError(f"expected {self.n_inputs} normalized inputs, got {u.shape[1]}")
        d = self.domain
        q = np.empty((u.shape[0], 6))
        q[:, 0] = d.y_max_m * WARPS[warp](u[:, 0])
        a, b = u[:, 1], u[:, 2]
        t = np.maximum(np.abs(a), np.abs(b))
        safe = np.where(t > 0, t, 1.0)
        ea, eb = a / safe, b / safe  # on the unit square's boundary (|e|_inf = 1)
        norm_e = np.where(t > 0, np.hypot(ea, eb), 1.0)  # in [1, √2]
        L = np.minimum(self.tilt_max_rad * norm_e, self.tilt_radius_rad(q[:, 0]))
        q[:, 1] = t * L * ea / norm_e
        q[:, 2] = t * L * eb / norm_e
        q[:, 3] = d.ydot_max_m_s * u[:, 3]
        q[:, 4:6] = d.tilt_rate_max_rad_s * u[:, 4:6]
        lo, hi = self.speed_rad_s
        if self.n_inputs == 6:
            return q, np.full(u.shape[0], lo)
        return q, lo + 0.5 * (u[:, 6] + 1.0) * (hi - lo)

    def to_unit(self, states, speeds=None, warp: str = "uniform") -> np.ndarray:
        """Inverse of :meth:`to_states`: normalized points (N, d) of physical states."""
        q = as_states(states)
        d = self.domain
        u = np.empty((q.shape[0], self.n_inputs))
        u[:, 0] = _UNWARPS[warp](q[:, 0] / d.y_max_m)
        th, ps = q[:, 1], q[:, 2]
        r = np.hypot(th, ps)
        inf = np.maximum(np.abs(th), np.abs(ps))
        safe = np.where(inf > 0, inf, 1.0)
        ea, eb = th / safe, ps / safe
        norm_e = np.where(inf > 0, np.hypot(ea, eb), 1.0)
        L = np.minimum(self.tilt_max_rad * norm_e, self.tilt_radius_rad(q[:, 0]))
        t = np.where(inf > 0, r / np.where(L > 0, L, 1.0), 0.0)
        u[:, 1], u[:, 2] = t * ea, t * eb
        u[:, 3] = q[:, 3] / d.ydot_max_m_s
        u[:, 4:6] = q[:, 4:6] / d.tilt_rate_max_rad_s
        if self.n_inputs == 7:
            lo, hi = self.speed_rad_s
            u[:, 6] = 2 * (np.asarray(speeds, float) - lo) / (hi - lo) - 1
        return u


# ------------------------------------------------------------------------- the points
@dataclass(frozen=True)
class DesignPoints:
    """The states of a design: ``states`` (N, 6) SI, ``speed_rad_s`` (N,), ``part`` (N,)
    index into ``part_names``, ``unit`` (N, d) normalized coordinates (None for explicit
    states), the ``text`` and ``seed`` that made them."""

    states: np.ndarray
    speed_rad_s: np.ndarray
    part: np.ndarray
    part_names: tuple[str, ...]
    text: str
    seed: int | None
    unit: np.ndarray | None = None

    def __len__(self) -> int:
        return self.states.shape[0]


def _sample(part: DesignPart, d: int, rng: np.random.Generator) -> np.ndarray:
    sampler = DESIGN_KINDS[part.kind].sampler
    if sampler == "lhs":
        return latin_hypercube(part.n, d, rng)
    if sampler == "random":
        return uniform_random(part.n, d, rng)
    return full_factorial(part.levels_for(d))


def build_design(parts: Sequence[DesignPart] | str, space: DesignSpace, seed: int) -> DesignPoints:
    """The points of a design (parts in order), reproducible from ``seed``."""
    if isinstance(parts, str):
        parts = parse_design(parts)
    d = space.n_inputs
    total = sum(p.size(d) for p in parts)
    if total > MAX_STATES:
        raise ValueError(f"design of {total} states exceeds {MAX_STATES}")
    streams = np.random.SeedSequence(int(seed)).spawn(len(parts))
    units, states, speeds, idx = [], [], [], []
    for i, (part, ss) in enumerate(zip(parts, streams, strict=True)):
        u = _sample(part, d, np.random.default_rng(ss))
        q, w = space.to_states(u, DESIGN_KINDS[part.kind].warp)
        units.append(u)
        states.append(q)
        speeds.append(w)
        idx.append(np.full(len(u), i, np.int16))
    return DesignPoints(
        states=np.concatenate(states),
        speed_rad_s=np.concatenate(speeds),
        part=np.concatenate(idx),
        part_names=tuple(p.name for p in parts),
        text=design_text(parts),
        seed=int(seed),
        unit=np.concatenate(units),
    )


def explicit_design(states, speed_rad_s, name: str = "custom") -> DesignPoints:
    """A design of given states (N, 6) at a speed (scalar or (N,)), e.g. states near the
    wall; the dataset's fingerprint is then the states' own hash."""
    q = as_states(states)
    w = np.broadcast_to(np.asarray(speed_rad_s, float), (q.shape[0],)).copy()
    return DesignPoints(q, w, np.zeros(q.shape[0], np.int16), (name,), name, None)


def concat_designs(*designs: DesignPoints) -> DesignPoints:
    """Rows of several designs in order (parts renumbered; seeds must agree or be None)."""
    seeds = {d.seed for d in designs if d.seed is not None}
    if len(seeds) > 1:
        raise ValueError(f"designs made with different seeds {sorted(seeds)}")
    names, parts, off = [], [], 0
    for d in designs:
        names.extend(d.part_names)
        parts.append(d.part + off)
        off += len(d.part_names)
    units = [d.unit for d in designs]
    same_d = all(u is not None for u in units) and len({u.shape[1] for u in units}) == 1
    return DesignPoints(
        states=np.concatenate([d.states for d in designs]),
        speed_rad_s=np.concatenate([d.speed_rad_s for d in designs]),
        part=np.concatenate(parts).astype(np.int16),
        part_names=tuple(names),
        text=",".join(d.text for d in designs),
        seed=seeds.pop() if seeds else None,
        unit=np.concatenate(units) if same_d else None,
    )
