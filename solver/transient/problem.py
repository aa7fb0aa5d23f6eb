"""The transient problem: a rotor operator in state space with the thrust film on the collar.

Equations of motion (SPEC §8) on the operator's coordinates q (physical DOFs, or
Craig–Bampton coordinates with ``x_phys = H q``):

    M q̈ + C q̇ + K q = Hᵀ f_static + Hᵀ f_ext(t) + Rᵀ F(R q, R q̇),

with R (3, n) the map to the collar coordinates (y, θ, ψ) (:mod:`solver.collar`), F the
film's (F_y, M_x, M_z) from the force model and ``f_static`` the static loads: gravity W,
the journals' static reactions and the static axial load F_s on the axial DOF. The operator
is the thrust-free rotor on its journals (the film is entirely in the force model).

The journals' coefficients describe motion about their static position: at the coupled
static line q₀ (journals as hinges, SPEC §2) the journal displacements are zero, so the
static reactions enter as constant loads and q₀ is an equilibrium of the equations above.
The integrators work on the deviation ``x = [q − q₀; q̇]`` (2n,):

    ẋ = A₀ x + B_f (F(s₀ + C_c x) − F₀) + B_s s(t) + d,

``A₀ = [[0, I], [−M⁻¹K, −M⁻¹C]]``, ``B_f = [0; M⁻¹Rᵀ]``, ``C_c = blkdiag(R, R)`` (6, 2n),
``s₀`` the collar state at rest, ``F₀ = F(s₀)``, ``B_s`` the projected excitation patterns
and ``d = −[0; M⁻¹ δ]`` with the static residual ``δ = K q₀ − Rᵀ F₀ − Hᵀ f_static``. δ is
the equilibrium's tolerance on the full model and the reduction's error of the static line
on a reduced one; ``static_correction`` drops it, so that a run without excitation stays
exactly at rest (its size is reported).

For the exponential methods the film is split about its linearization at s₀,
``F ≈ F₀ + J (state − s₀)`` (J = ∂F/∂state, (3, 6)): ``A = A₀ + B_f J C_c`` is integrated
exactly and only ``N(x) = F − F₀ − J C_c x`` is explicit — the same equations.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from solver.fe.assembly import RotorOperator
from solver.forces.base import OK, STATUS_CODES, ForceModel, fd_jacobian
from solver.transient.excitations import Load, merge_loads
from solver.transient.integrators import StopIntegration


@dataclass(frozen=True)
class TransientProblem:
    """Frozen state-space data of one run (shapes with n coordinates, m load channels).

    ``A0`` (2n, 2n), ``Bf`` (2n, 3) (or (2n, 0) without a film), ``Cc`` (6, 2n), ``Bs``
    (2n, m) with ``loads`` (m,) their signals and channels, ``d`` (2n,) the constant term,
    ``q0`` (n,) the static coordinates, ``s0`` (6,) the collar state there, ``F0`` (3,) the
    film forces there, ``J`` (3, 6) the film Jacobian at s0 (None: not needed/known),
    ``static_residual`` ``|δ| / |Hᵀ f_static|``.
    """

    operator: RotorOperator
    A0: np.ndarray = field(repr=False)
    Bf: np.ndarray = field(repr=False)
    Cc: np.ndarray = field(repr=False)
    Bs: np.ndarray = field(repr=False)
    d: np.ndarray = field(repr=False)
    loads: tuple[Load, ...]
    force_model: ForceModel | None
    speed_rad_s: float
    q0: np.ndarray = field(repr=False)
    s0: np.ndarray
    F0: np.ndarray
    J: np.ndarray | None = None
    static_residual: float = 0.0
    collar_dofs: tuple[int, int, int] | None = None

    @property
    def n(self) -> int:
        return self.operator.n_dof

    @property
    def has_film(self) -> bool:
        return self.force_model is not None

    def signals(self, t) -> np.ndarray:
        """Load signals at times t (k,) -> (m, k), N."""
        t = np.atleast_1d(np.asarray(t, float))
        if not self.loads:
            return np.zeros((0, t.size))
        return np.array([np.broadcast_to(ld.signal(t), t.shape) for ld in self.loads])

    def with_jacobian(self, J: np.ndarray) -> TransientProblem:
        from dataclasses import replace

        return replace(self, J=np.asarray(J, float))


def transient_problem(
    op: RotorOperator,
    *,
    q0: np.ndarray | None = None,
    f_static: np.ndarray | None = None,
    force_model: ForceModel | None = None,
    collar_dofs: tuple[int, int, int] | None = None,
    loads=(),
    speed_rad_s: float | None = None,
    static_correction: bool = True,
) -> TransientProblem:
    """Assemble the state-space problem of an operator (module docstring).

    ``q0`` (n,) the static coordinates (default 0), ``f_static`` (n_phys,) the static
    physical loads (default 0), ``force_model`` with ``collar_dofs`` the physical DOFs of
    (y, θ, ψ), ``loads`` :class:`Load` values (merged by channel name)."""
    n = op.n_dof
    speed = op.speed_rad_s if speed_rad_s is None else float(speed_rad_s)
    q0 = np.zeros(n) if q0 is None else np.asarray(q0, float)
    Minv = np.linalg.inv(op.M)
    A0 = np.zeros((2 * n, 2 * n))
    A0[:n, n:] = np.eye(n)
    A0[n:, :n] = -Minv @ op.K
    A0[n:, n:] = -Minv @ op.C
    f_gen = np.zeros(n) if f_static is None else op.project(np.asarray(f_static, float))
    if force_model is not None:
        if collar_dofs is None:
            raise ValueError("a force model needs the collar DOFs (y, θ, ψ)")
        R = op.rows(collar_dofs)
        Cc = np.zeros((6, 2 * n))
        Cc[:3, :n] = R
        Cc[3:, n:] = R
        s0 = Cc @ np.concatenate([q0, np.zeros(n)])
        fb = force_model.evaluate(s0, speed)
        if not fb.ok[0]:
            raise StopIntegration(fb.status[0], f"the initial state: {fb.messages[0]}", s0)
        F0 = fb.forces[0].copy()
        Bf = np.zeros((2 * n, 3))
        Bf[n:] = Minv @ R.T
        film0 = R.T @ F0
    else:
        Cc = np.zeros((0, 2 * n))
        s0 = np.zeros(0)
        F0 = np.zeros(0)
        Bf = np.zeros((2 * n, 0))
        film0 = np.zeros(n)
    delta = op.K @ q0 - film0 - f_gen
    ref = max(float(np.linalg.norm(f_gen)), float(np.linalg.norm(film0)), 1e-300)
    d = np.zeros(2 * n)
    if not static_correction:
        d[n:] = -Minv @ delta
    merged = merge_loads(loads)
    Bs = np.zeros((2 * n, len(merged)))
    for j, ld in enumerate(merged):
        Bs[n:, j] = Minv @ op.project(ld.vector)
    return TransientProblem(
        operator=op, A0=A0, Bf=Bf, Cc=Cc, Bs=Bs, d=d, loads=merged, force_model=force_model,
        speed_rad_s=speed, q0=q0, s0=s0, F0=F0, J=None,
        static_residual=float(np.linalg.norm(delta)) / ref,
        collar_dofs=None if collar_dofs is None else tuple(int(i) for i in collar_dofs),
    )  # fmt: skip


class FilmForces:
    """The force model as the integrators call it: states (k, 6) → forces (k, 3), raising
    :class:`StopIntegration` with the batch's status and message on the first flagged row;
    counts evaluations and the wall time spent in the model."""

    def __init__(self, problem: TransientProblem):
        self.model = problem.force_model
        self.speed = problem.speed_rad_s
        self.evaluations = 0
        self.calls = 0
        self.wall_s = 0.0
        self.reynolds_solves = 0

    def __call__(self, states: np.ndarray, jacobian: bool = False):
        clock = time.perf_counter()
        fb = self.model.evaluate(states, self.speed, jacobian=jacobian)
        self.wall_s += time.perf_counter() - clock
        self.calls += 1
        counters = fb.counters
        if counters:
            self.evaluations += int(counters.get("evaluations", len(fb)))
            self.reynolds_solves += int(counters.get("reynolds_solves", 0))
        else:
            self.evaluations += len(fb)
        if (fb.codes != OK).any():
            i = fb.first_failure()
            st = np.atleast_2d(states)[i]
            raise StopIntegration(fb.status[i], fb.messages[i], st)
        return fb

    def fd(self, state: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """∂F/∂state (3, 6) by central differences (for models without a Jacobian)."""
        clock = time.perf_counter()
        J, codes, n = fd_jacobian(self.model, state, self.speed, steps)
        self.wall_s += time.perf_counter() - clock
        self.evaluations += n
        if codes[0] != 0:
            raise StopIntegration(STATUS_CODES[codes[0]],
                                  "the film Jacobian could not be computed", state)  # fmt: skip
        return J[0]


def rhs_function(problem: TransientProblem, film: FilmForces | None):
    """``f(t, x)`` of the first-order system for explicit methods."""
    A0, Bf, Cc, Bs, d = problem.A0, problem.Bf, problem.Cc, problem.Bs, problem.d
    s0, F0 = problem.s0, problem.F0
    has_loads = Bs.shape[1] > 0
    signals = [ld.signal for ld in problem.loads]
    const = d if np.any(d) else None

    def f(t: float, x: np.ndarray) -> np.ndarray:
        dx = A0 @ x
        if film is not None:
            F = film(s0 + Cc @ x).forces[0]
            dx += Bf @ (F - F0)
        if has_loads:  # scalar t: the signals are numpy ufunc expressions, cheap on floats
            dx += Bs @ np.array([float(sig(t)) for sig in signals])
        if const is not None:
            dx += const
        return dx

    return f
