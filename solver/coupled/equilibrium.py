"""Coupled static equilibrium: rotor under gravity + thrust-bearing film (SPEC §4).

Unknowns: the lateral static line q (journals as hinges, SPEC §2) and the axial position y.
The thrust bearing acts on the collar node's rotations (θ, ψ) with its moments
``M_x, M_z(θ, ψ, y)`` and on the axial DOF with ``F_y(θ, ψ, y)``; the static load F_s acts
on the axial DOF:

    K_ff q_f = W_f + Pᵀ [M_x, M_z](θ_c, ψ_c, y),        F_s + F_y(θ_c, ψ_c, y) = 0.

The shaft is linear, so q is condensed exactly onto the collar: with the hinged
flexibility ``F_cc`` (2 x 2, rad per N m) and the thrust-free rotations ``(θ0, ψ0)``,

    (θ, ψ) − (θ0, ψ0) − F_cc [M_x, M_z] = 0,   F_s + F_y = 0,

three equations in the collar coordinates x = (y, θ, ψ) (:mod:`solver.collar`), solved by
Newton–Raphson from the thrust-free rotations with the bearing's tangent stiffness
(∂(F_y, M_x, M_z)/∂(y, θ, ψ) = −K), reused while it converges (modified Newton) and
refreshed when it does not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.coupled.machine import Machine
from solver.fe.assembly import Structure, gravity_vector
from solver.fe.static import HingedStatics, hinged_statics
from solver.forces.base import ForceBatch, ForceModel
from solver.forces.reynolds import ReynoldsForceModel
from solver.forces.statics import axial_equilibrium
from solver.status import Outcome, SolverError, Status
from solver.thrust import BearingResult

TOL_ROT = 1e-11  # rad: Newton step tolerance on the collar rotations
TOL_Y = 1e-11  # m: Newton step tolerance on y (0.01 nm)
MAX_ITER = 30
REFRESH_AFTER = 4  # modified-Newton iterations before the tangent is refreshed
FD_ROT = 1e-7  # rad, forward-difference step for the tangent
FD_Y = 2e-8  # m
MAX_BACKTRACK = 12  # step halvings when a Newton trial leaves the film


class EquilibriumError(SolverError):
    """No physical coupled equilibrium (film failure, no root, no convergence)."""


@dataclass(frozen=True)
class HingedContext:
    """Speed-independent data of the hinged static problem (built once per machine)."""

    statics: HingedStatics
    W: np.ndarray  # gravity load (n_dof,)
    q0: np.ndarray  # thrust-free static line (n_dof,)
    unit: np.ndarray  # (n_dof, 2): static line per unit M_x, M_z at the collar
    collar_dofs: tuple[int, int]

    @property
    def structure(self) -> Structure:
        return self.statics.structure

    @property
    def flexibility(self) -> np.ndarray:
        """F_cc: collar (θ, ψ) per unit (M_x, M_z), rad / (N m)."""
        a, b = self.collar_dofs
        return self.unit[[a, b], :]


def hinged_context(machine: Machine, structure: Structure | None = None) -> HingedContext:
    rotor = machine.rotor
    hs = hinged_statics(rotor, structure)
    st = hs.structure
    W = gravity_vector(rotor, st)
    c = machine.collar_node
    dofs = (4 * c + 2, 4 * c + 3)
    rhs = np.zeros((st.n_dof, 3))
    rhs[:, 0] = W
    rhs[-1, 0] = 0.0
    for j, d in enumerate(dofs):
        rhs[d, j + 1] = 1.0
    sol = hs.solve(rhs)
    sol[-1] = 0.0  # the axial DOF is not part of the lateral hinged problem
    return HingedContext(hs, W, sol[:, 0].copy(), sol[:, 1:].copy(), dofs)


@dataclass(frozen=True)
class CoupledEquilibrium:
    """Static state of the rotor on journals (hinges) and the thrust film at one load.

    ``q`` (n_dof,) is the full static displacement (lateral line, axial y last);
    ``reactions_n`` (n_bearings, 2) the journal forces on the shaft (F_x, F_z), N.
    """

    load_n: float
    y_m: float
    theta_rad: float
    psi_rad: float
    mx_nm: float
    mz_nm: float
    fy_n: float
    q: np.ndarray
    reactions_n: np.ndarray
    bearing_names: tuple[str, ...]
    bearing: BearingResult | None  # Reynolds pad results at the state (None for surrogates
    #                               unless fields were asked for)
    min_film_m: float  # NaN when the force model does not know the film
    force_model: str
    status: Status
    message: str
    iterations: int
    evaluations: int
    reynolds_solves: int

    @property
    def outcome(self) -> Outcome:
        counters = {
            "newton_iterations": self.iterations,
            "evaluations": self.evaluations,
            "reynolds_solves": self.reynolds_solves,
        }
        return Outcome(self.status, self.message, counters)

    @property
    def collar_state(self) -> np.ndarray:
        """Collar coordinates (y, θ, ψ)."""
        return np.array([self.y_m, self.theta_rad, self.psi_rad])


def coupled_equilibrium(
    machine: Machine,
    load_n: float,
    *,
    speed_rad_s: float | None = None,
    start: CoupledEquilibrium | None = None,
    tangent: np.ndarray | None = None,
    guess: np.ndarray | None = None,
    context: HingedContext | None = None,
    fields: bool = False,
    force_model: ForceModel | None = None,
) -> CoupledEquilibrium:
    """Coupled equilibrium at a static axial load ``load_n`` (N; negative toward −y).

    ``force_model`` is any collar-force model (:mod:`solver.forces`; default the Reynolds
    solver). ``start`` (the previous point of a continuation) gives the initial coordinates
    (y, θ, ψ); ``tangent`` an initial 3 x 3 bearing stiffness K over (y, θ, ψ) (e.g. the last
    linearization); ``guess`` predicted coordinates at this load (e.g. the secant of the two
    previous continuation points), used instead of the robust bracketed predictor. Without a
    start, Newton begins at the thrust-free collar rotations with y from the bearing-only
    equilibrium at that tilt. ``fields`` adds the Reynolds pad fields at the result (for
    views), whatever the model. Raises :class:`EquilibriumError` on a non-physical state
    instead of returning one.
    """
    spec = machine.thrust
    fm = force_model if force_model is not None else ReynoldsForceModel(spec)
    omega = machine.rotor.speed_rad_s if speed_rad_s is None else float(speed_rad_s)
    ctx = context if context is not None else hinged_context(machine)
    a, b = ctx.collar_dofs
    rot0 = ctx.q0[[a, b]]
    Fcc = ctx.flexibility
    n_eval = n_sol = 0

    def bearing_at(x, raise_on_fail=True) -> ForceBatch:
        nonlocal n_eval, n_sol
        fb = fm.evaluate(np.asarray(x, float), omega)
        n_eval += 1
        n_sol += int(fb.counters.get("reynolds_solves", 0))
        if not fb.ok[0] and raise_on_fail:
            st = fb.status[0]
            raise EquilibriumError(Outcome(st,
                f"thrust film ({fm.name}) failed at {load_n / 1e3:.1f} kN (y={x[0] * 1e6:.1f} µm, "
                f"θ={x[1]:.3e} rad, ψ={x[2]:.3e} rad): {fb.messages[0]}"
            ))  # fmt: skip
        return fb

    def axial_root(theta, psi, y_guess):
        """Robust predictor: bracketed bearing-only root in y at fixed tilt."""
        nonlocal n_eval
        e = axial_equilibrium(fm, spec, load_n, omega, float(theta), float(psi), y_guess=y_guess)
        n_eval += e.evaluations
        if e.status is not Status.OK:
            raise EquilibriumError(
                f"no bearing equilibrium at {load_n / 1e3:.1f} kN: {e.message}", Status.NO_ROOT
            )
        return e.y_m

    def fd_tangent(x, r0):
        """K = −∂F/∂(y, θ, ψ): the model's own Jacobian, or forward differences."""
        nonlocal n_eval, n_sol
        if getattr(fm, "analytic_jacobian", False):
            fb = fm.evaluate(x, omega, jacobian=True)
            n_eval += 1
            return -fb.jacobian[0, :, :3]
        steps = (FD_Y, FD_ROT, FD_ROT)
        J = np.empty((3, 3))
        pert = np.repeat(np.asarray(x, float)[None, :], 3, axis=0)
        pert[np.arange(3), np.arange(3)] += steps
        for j in range(3):  # one at a time: single states keep the model's warm start
            fb = bearing_at(pert[j])
            J[:, j] = (fb.forces[0] - r0.forces[0]) / steps[j]
        return -J

    if start is not None:
        x = start.collar_state.copy()
        if guess is not None and bearing_at(guess, raise_on_fail=False).ok[0]:
            x = np.asarray(guess, float).copy()
        elif start.load_n != load_n:  # the film hardens with load: a tangent step overshoots
            x[0] = axial_root(x[1], x[2], x[0])
            tangent = None
    else:
        y0 = axial_root(rot0[0], rot0[1], None)
        x = np.array([y0, rot0[0], rot0[1]])

    def residual(x, r):
        f = r.forces[0]
        return np.concatenate([[load_n + f[0]], x[1:] - rot0 - Fcc @ f[1:]])

    def jacobian(Kb):
        # d(residual)/dx with d(F_y, M_x, M_z)/dx = −Kb
        J = np.empty((3, 3))
        J[0, :] = -Kb[0, :]
        J[1:, :] = np.eye(3)[1:] + Fcc @ Kb[1:, :]
        return J

    r = bearing_at(x)
    Kb = tangent
    if Kb is None:
        Kb = fd_tangent(x, r)
    J = jacobian(Kb)
    since_refresh = 0
    prev_norm = np.inf
    it = 0
    while it < MAX_ITER:
        it += 1
        R = residual(x, r)
        dx = -np.linalg.solve(J, R)
        for _ in range(MAX_BACKTRACK):  # halve steps that leave the film (non-physical trial)
            trial = bearing_at(x + dx, raise_on_fail=False)
            if trial.ok[0]:
                break
            dx = 0.5 * dx
        else:
            bearing_at(x + dx)  # raises with the failure message
        x = x + dx
        r = trial
        done = abs(dx[0]) < TOL_Y and abs(dx[1]) < TOL_ROT and abs(dx[2]) < TOL_ROT
        if done:
            break
        since_refresh += 1
        norm = np.abs(dx / np.array([TOL_Y, TOL_ROT, TOL_ROT])).max()
        if since_refresh >= REFRESH_AFTER or norm > 0.5 * prev_norm:
            J = jacobian(fd_tangent(x, r))
            since_refresh = 0
        prev_norm = norm
    if not done:
        raise EquilibriumError(
            f"coupled equilibrium at {load_n / 1e3:.1f} kN did not converge "
            f"in {MAX_ITER} iterations"
        )
    bearing = None
    if fields or isinstance(fm, ReynoldsForceModel):  # pad results (and fields) for views
        rey = fm if isinstance(fm, ReynoldsForceModel) else ReynoldsForceModel(spec)
        bearing = rey.bearing_result(x, omega, fields=fields)
        n_sol += bearing.reynolds_solves
    f = r.forces[0]
    q = ctx.q0 + ctx.unit @ f[1:]
    q[-1] = x[0]
    ext = ctx.W.copy()
    ext[a] += f[1]
    ext[b] += f[2]
    reactions = ctx.statics.reactions(q, ext)
    rotor = machine.rotor
    return CoupledEquilibrium(
        load_n=float(load_n),
        y_m=float(x[0]),
        theta_rad=float(x[1]),
        psi_rad=float(x[2]),
        mx_nm=float(f[1]),
        mz_nm=float(f[2]),
        fy_n=float(f[0]),
        q=q,
        reactions_n=reactions,
        bearing_names=tuple(bb.name for bb in rotor.bearings),
        bearing=bearing,
        min_film_m=float(r.min_film_m[0]) if r.min_film_m is not None else float("nan"),
        force_model=fm.name,
        status=Status.OK,
        message=f"converged in {it} iterations",
        iterations=it,
        evaluations=n_eval,
        reynolds_solves=n_sol,
    )
