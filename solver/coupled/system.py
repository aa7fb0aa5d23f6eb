"""Linearized coupled model: the thrust film's 3 x 3 K and C on (θ_c, ψ_c, y) (SPEC §4).

At an equilibrium the bearing force is ``F = F0 − K Δq − C q̇`` over (θ, ψ, y) with forces
(M_x, M_z, F_y); moved to the left-hand side it adds ``Pᵀ K P`` and ``Pᵀ C P`` to the rotor's
matrices, P selecting the collar rotations and the axial DOF. K and C are not symmetric, so
the coupled matrices are not either — exactly in those rows and columns.
"""

from __future__ import annotations

import numpy as np

from solver.coupled.equilibrium import CoupledEquilibrium
from solver.coupled.machine import Machine
from solver.fe.assembly import LinearSystem, Structure, linear_system
from solver.forces.base import ForceModel, fd_jacobian, fd_steps
from solver.forces.reynolds import ReynoldsForceModel
from solver.status import SolverError, Status
from solver.thrust import Linearization


def thrust_matrices(
    machine: Machine, K3: np.ndarray, C3: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The bearing's K and C placed in global (n_dof x n_dof) matrices."""
    n = machine.rotor.n_dof
    idx = np.array(machine.thrust_dofs)
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    K[np.ix_(idx, idx)] = K3
    C[np.ix_(idx, idx)] = C3
    return K, C


def bearing_linearization(
    machine: Machine,
    eq: CoupledEquilibrium,
    speed_rad_s: float | None = None,
    force_model: ForceModel | None = None,
) -> Linearization:
    """3 x 3 K and C of the film at the equilibrium over (y, θ, ψ): the model's exact
    Jacobian where it has one, else central differences (:func:`solver.forces.fd_jacobian`,
    the one finite-difference mechanism; the Reynolds pads re-equilibrate at every state)."""
    omega = machine.rotor.speed_rad_s if speed_rad_s is None else speed_rad_s
    fm = force_model if force_model is not None else ReynoldsForceModel(machine.thrust)
    q = np.concatenate([eq.collar_state, np.zeros(3)])
    base = fm.evaluate(q, omega)
    n_eval, n_sol = 1, int(base.counters.get("reynolds_solves", 0))
    if getattr(fm, "analytic_jacobian", False):
        fb = fm.evaluate(q, omega, jacobian=True)
        J, failed = fb.jacobian[0], not fb.ok[0]
        n_eval += 1
    else:
        Jb, codes, n = fd_jacobian(fm, q, omega, fd_steps(machine.thrust.collar_outer_radius_m))
        J, failed = Jb[0], bool(codes[0] != 0)
        n_eval += n
    if failed or not base.ok[0]:
        raise SolverError(
            f"thrust film ({fm.name}) failed while linearizing at {eq.load_n / 1e3:.1f} kN",
            Status.FILM_FAILURE,
        )
    return Linearization(
        eq.collar_state, base.forces[0], -J[:, :3], -J[:, 3:], False, n_eval, n_sol
    )


def coupled_system(
    machine: Machine,
    lin: Linearization,
    speed_rad_s: float | None = None,
    structure: Structure | None = None,
    operator: LinearSystem | None = None,
) -> LinearSystem:
    """Rotor linear system at a speed with the thrust bearing's K and C added.

    ``operator``: a thrust-free operator to add the film to instead of assembling one, e.g.
    a Craig–Bampton reduction (:mod:`solver.reduction`); the film enters through the collar
    rows ``R = operator.rows(machine.thrust_dofs)`` as ``Rᵀ K R`` and ``Rᵀ C R``."""
    if operator is not None:
        if speed_rad_s is not None and speed_rad_s != operator.speed_rad_s:
            raise ValueError(
                f"speed {speed_rad_s} rad/s differs from the operator's {operator.speed_rad_s}"
            )
        R = operator.rows(machine.thrust_dofs)
        return operator.add(K=R.T @ lin.K @ R, C=R.T @ lin.C @ R)
    sys = linear_system(machine.rotor, speed_rad_s, structure)
    K, C = thrust_matrices(machine, lin.K, lin.C)
    return sys.add(K=K, C=C)
