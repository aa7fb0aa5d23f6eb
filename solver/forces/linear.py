"""``linear``: the film linearized at the equilibrium of a chosen static load (SPEC §7.1),

    F = F₀ − K (q − q₀) − C q̇,

with K, C over (y, θ, ψ) from :func:`solver.thrust.linearize` (tilt-relaxed, central
differences). Its domain is the barrel at the linearization's speed only."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.collar import as_states
from solver.forces.base import BarrelDomain, ForceBatch
from solver.status import SolverError, Status
from solver.thrust import ThrustBearingSpec, linearize, static_equilibrium


@dataclass(frozen=True)
class LinearForceModel:
    """``F = f0 − K (q − q0) − C q̇`` (exact Jacobian ``[−K, −C]``)."""

    q0: np.ndarray  # (3,) (y, θ, ψ) of the linearization
    f0: np.ndarray  # (3,) (F_y, M_x, M_z) there
    K: np.ndarray  # (3, 3)
    C: np.ndarray  # (3, 3)
    domain: BarrelDomain
    load_n: float = float("nan")
    name: str = "linear"

    def evaluate(self, states, speed_rad_s: float, *, jacobian: bool = False) -> ForceBatch:
        q = as_states(states)
        F = self.f0[None, :] - (q[:, :3] - self.q0[None, :]) @ self.K.T - q[:, 3:] @ self.C.T
        codes, msgs = self.domain.check(q, speed_rad_s)
        F[codes != 0] = np.nan
        J = None
        if jacobian:
            J = np.broadcast_to(np.hstack([-self.K, -self.C]), (q.shape[0], 3, 6)).copy()
        return ForceBatch(F, codes, msgs, {"evaluations": q.shape[0]}, J)


def linear_force_model(
    spec: ThrustBearingSpec,
    load_n: float,
    speed_rad_s: float,
    theta_rad: float = 0.0,
    psi_rad: float = 0.0,
) -> LinearForceModel:
    """Linearize the bearing at its static equilibrium under ``load_n`` (N) and a tilt."""
    eq = static_equilibrium(spec, load_n, speed_rad_s, theta_rad, psi_rad)
    if eq.status is not Status.OK:
        raise SolverError(f"linear force model at {load_n / 1e3:.1f} kN: {eq.message}", eq.status)
    lin = linearize(spec, eq.y_m, speed_rad_s, theta_rad, psi_rad, beta0=eq.result.tilt_rad)
    if lin.failed:
        raise SolverError(f"linear force model: the film failed while linearizing at "
                          f"{load_n / 1e3:.1f} kN", Status.FILM_FAILURE)  # fmt: skip
    dom = BarrelDomain.of(spec, speed_min_rad_s=speed_rad_s, speed_max_rad_s=speed_rad_s)
    return LinearForceModel(lin.q0, lin.forces0, lin.K, lin.C, dom, float(load_n))
