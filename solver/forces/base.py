"""The collar-force protocol: one call, one order, one status vocabulary (issue 10).

Every thrust-force model (``reynolds``, ``linear``, ``interpolator``, ``ann``,
``similarity``) answers

    model.evaluate(states (N, 6), speed_rad_s, *, jacobian=False) -> ForceBatch

with states ``(y, θ, ψ, ẏ, θ̇, ψ̇)`` and forces ``(F_y, M_x, M_z)`` in the orders of
:mod:`solver.collar`, a per-row :class:`solver.status.Status` (``ok``, ``outside_domain``,
``film_failure``, ``not_converged``) with a message, and work counters. Forces are NaN on
rows that could not be computed; a surrogate flags a state outside its training domain
(it never extrapolates silently). Equilibria, linearizations, load sweeps and the time
integration take a model, never a concrete solver.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Protocol, runtime_checkable

import numpy as np

from solver.collar import as_states
from solver.status import Outcome, SolverError, Status

STATUS_CODES = tuple(Status)  #: code i of ForceBatch.codes is STATUS_CODES[i]
_CODE = {s: i for i, s in enumerate(STATUS_CODES)}
OK, OUTSIDE, FILM, NOT_CONVERGED = (
    _CODE[Status.OK], _CODE[Status.OUTSIDE_DOMAIN], _CODE[Status.FILM_FAILURE],
    _CODE[Status.NOT_CONVERGED],
)  # fmt: skip


def status_code(status: Status | str) -> int:
    return _CODE[Status(status)]


@dataclass(frozen=True)
class ForceBatch:
    """Forces of a model at N states.

    ``forces`` (N, 3) ``(F_y, M_x, M_z)`` N, N m (NaN where not computable); ``codes`` (N,)
    int8 indices into :data:`STATUS_CODES`; ``messages`` one string per row ("" when ok);
    ``jacobian`` (N, 3, 6) ``∂F/∂state`` when asked for; ``min_film_m`` (N,) when the model
    knows the film; ``counters`` work done (Reynolds solves, evaluations, …).
    """

    forces: np.ndarray
    codes: np.ndarray
    messages: tuple[str, ...]
    counters: Mapping[str, int | float] = field(default_factory=dict)
    jacobian: np.ndarray | None = None
    min_film_m: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "counters", MappingProxyType(dict(self.counters)))

    def __len__(self) -> int:
        return self.forces.shape[0]

    @property
    def ok(self) -> np.ndarray:
        """(N,) bool: rows computed without any flag."""
        return self.codes == OK

    @property
    def status(self) -> tuple[Status, ...]:
        return tuple(STATUS_CODES[c] for c in self.codes)

    def outcome(self, i: int) -> Outcome:
        return Outcome(STATUS_CODES[self.codes[i]], self.messages[i], self.counters)

    def first_failure(self) -> int | None:
        bad = np.flatnonzero(~self.ok)
        return None if bad.size == 0 else int(bad[0])

    def raise_if_failed(self, what: str = "force evaluation") -> ForceBatch:
        """Raise :class:`SolverError` with the first flagged row's status and message."""
        i = self.first_failure()
        if i is not None:
            st = STATUS_CODES[self.codes[i]]
            raise SolverError(Outcome(st, f"{what}: {self.messages[i]}", self.counters))
        return self


@runtime_checkable
class ForceModel(Protocol):
    """What every collar-force model provides."""

    name: str

    def evaluate(self, states, speed_rad_s: float, *, jacobian: bool = False) -> ForceBatch:
        """Forces at states (N, 6) (or (6,)); see :class:`ForceBatch`."""
        ...


SPEED_RTOL = 1e-6
"""Relative tolerance of a domain's speed limits: a speed that differs by rounding (float32,
rpm printed to a few decimals) is the trained speed; forces scale with Ω, so the error this
admits is ≤ 1e-6 relative. 3600.5 rpm against 3600 rpm (1.4e-4) is outside."""
BOUND_RTOL = 1e-9
"""Relative slack of the barrel's bounds (|y|, |ẏ|, tilt rates): a bound computed another way
(e.g. 160e-6 from µm) is inside; anything really beyond it is outside."""


@dataclass(frozen=True)
class BarrelDomain:
    """The feasible domain of SPEC §3/§7 (the "barrel"): ``|y| ≤ y_max`` and the collar
    edge keeping ``h_min``: ``cl/2 − |y| − R φ > h_min`` with ``φ = √(θ² + ψ²)``; rates
    ``|ẏ| ≤ ydot_max``, ``|θ̇|, |ψ̇| ≤ tilt_rate_max``; speeds in ``[speed_min, speed_max]``
    (rad/s; None: any speed)."""

    half_clearance_m: float
    collar_radius_m: float
    h_min_m: float
    y_max_m: float = 160e-6
    ydot_max_m_s: float = 0.4
    tilt_rate_max_rad_s: float = 0.15
    speed_min_rad_s: float | None = None
    speed_max_rad_s: float | None = None

    @classmethod
    def of(cls, spec, **kw) -> BarrelDomain:
        """The barrel of a :class:`solver.thrust.ThrustBearingSpec`."""
        return cls(0.5 * spec.clearance_m, spec.collar_outer_radius_m, spec.failure_film_m, **kw)

    def edge_film_m(self, states) -> np.ndarray:
        """Film at the collar edge of the thinner side, ``cl/2 − |y| − R φ`` (N,)."""
        q = as_states(states)
        return (
            self.half_clearance_m
            - np.abs(q[:, 0])
            - self.collar_radius_m * np.hypot(q[:, 1], q[:, 2])
        )

    def check(self, states, speed_rad_s: float) -> tuple[np.ndarray, tuple[str, ...]]:
        """Status codes (OK or OUTSIDE) and messages naming the violated limit, per row."""
        q = as_states(states)
        n = q.shape[0]
        codes = np.full(n, OK, np.int8)
        msgs = [""] * n
        speed_msg = ""
        lo, hi = self.speed_min_rad_s, self.speed_max_rad_s
        if lo is not None and speed_rad_s < lo * (1 - SPEED_RTOL):
            speed_msg = (
                f"speed {speed_rad_s:.6f} rad/s ({speed_rad_s * 30 / math.pi:.4f} rpm) "
                f"below the domain's {lo:.6f} rad/s (tolerance {SPEED_RTOL:g})"
            )
        if hi is not None and speed_rad_s > hi * (1 + SPEED_RTOL):
            speed_msg = (
                f"speed {speed_rad_s:.6f} rad/s ({speed_rad_s * 30 / math.pi:.4f} rpm) "
                f"above the domain's {hi:.6f} rad/s (tolerance {SPEED_RTOL:g})"
            )
        edge = self.edge_film_m(q)
        tests = (
            (np.abs(q[:, 0]) > self.y_max_m * (1 + BOUND_RTOL),
             lambda i: f"|y| = {abs(q[i, 0]) * 1e6:.9g} µm > {self.y_max_m * 1e6:.6g} µm"),
            (edge <= self.h_min_m, lambda i: f"collar-edge film {edge[i] * 1e6:.2f} µm <= "
             f"{self.h_min_m * 1e6:.1f} µm (tilt {math.hypot(q[i, 1], q[i, 2]):.3e} rad)"),
            (np.abs(q[:, 3]) > self.ydot_max_m_s * (1 + BOUND_RTOL),
             lambda i: f"|ydot| = {abs(q[i, 3]):.9g} m/s > {self.ydot_max_m_s:g} m/s"),
            (np.abs(q[:, 4:6]).max(axis=1) > self.tilt_rate_max_rad_s * (1 + BOUND_RTOL),
             lambda i: f"tilt rate {np.abs(q[i, 4:6]).max():.9g} rad/s > "
             f"{self.tilt_rate_max_rad_s} rad/s"),
        )  # fmt: skip
        for bad, text in tests:
            for i in np.flatnonzero(bad & (codes == OK)):
                codes[i] = OUTSIDE
                msgs[i] = "outside the domain: " + text(i)
        if speed_msg:
            for i in range(n):
                if codes[i] == OK:
                    codes[i] = OUTSIDE
                    msgs[i] = "outside the domain: " + speed_msg
        return codes, tuple(msgs)


# ------------------------------------------------------------------- compiled kernels
NO_JACOBIAN = np.empty((0, 3, 6))  #: a kernel's Jacobian output when none is asked for


def kernel_outputs(q: np.ndarray, jacobian: bool) -> tuple[np.ndarray, ...]:
    """The states as one compiled kernel signature takes them (C-contiguous, writeable
    float64) and the outputs every force kernel fills: forces (N, 3), the Jacobian
    (N, 3, 6) or :data:`NO_JACOBIAN`, the minimum films (N,)."""
    if not (q.flags.c_contiguous and q.flags.writeable):
        q = np.array(q, order="C")
    n = q.shape[0]
    return q, np.empty((n, 3)), (np.empty((n, 3, 6)) if jacobian else NO_JACOBIAN), np.empty(n)


# -------------------------------------------------------------------- finite differences
FD_Y_M = 0.5e-6  # m: step in y (and the collar-edge motion for tilts, FD_Y_M / R)
FD_V_M_S = 1e-4  # m/s: step in ydot (and the collar-edge speed for tilt rates)


def fd_steps(collar_radius_m: float) -> np.ndarray:
    """Central-difference steps over the state (6,): equal collar-edge motion in y and the
    tilts, equal edge speed in the rates. With films of 30–300 µm the truncation error is
    (0.5 µm / h)² < 3e-4 relative."""
    R = collar_radius_m
    return np.array([FD_Y_M, FD_Y_M / R, FD_Y_M / R, FD_V_M_S, FD_V_M_S / R, FD_V_M_S / R])


def fd_jacobian(
    model: ForceModel, states, speed_rad_s: float, steps, *, central: bool = True
) -> tuple[np.ndarray, np.ndarray, int]:
    """``∂F/∂state`` (N, 3, 6) of any model by finite differences, all rows at once.

    Returns ``(J, codes, evaluations)``; a row whose perturbed states failed gets the worst
    status among them and NaN derivatives."""
    q = as_states(states)
    n = q.shape[0]
    steps = np.asarray(steps, float)
    signs = (1.0, -1.0) if central else (1.0, 0.0)
    pert = []
    for j in range(6):
        for s in signs:
            p = q.copy()
            p[:, j] += s * steps[j]
            pert.append(p)
    fb = model.evaluate(np.concatenate(pert), speed_rad_s)
    F = fb.forces.reshape(6, 2, n, 3)
    C = fb.codes.reshape(6, 2, n)
    denom = steps * (2.0 if central else 1.0)
    J = np.moveaxis((F[:, 0] - F[:, 1]) / denom[:, None, None], 0, -1)  # (n, 3, 6)
    codes = C.max(axis=(0, 1)).astype(np.int8)
    J[codes != OK] = np.nan
    return J, codes, len(fb)
