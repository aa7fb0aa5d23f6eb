"""Static axial equilibrium, linearized 3x3 coefficients, and curves versus static load.

Static equilibrium (SPEC §3): for a static axial load ``F_s`` on the rotor (negative =
toward -y, pressing the collar onto the direct pads) and a collar tilt (theta, psi), find y
with ``F_y(y, theta, psi) + F_s = 0``. ``F_y`` decreases monotonically with y (the direct
film opens, the reverse film closes), so the root is unique; it is bracketed and found by
Brent's method (:func:`solver.forces.statics.axial_equilibrium`, shared with every force
model), starting from the aligned-pad similarity estimate
``F_y ~ C_D/(cl/2 + y)^2 - C_R/(cl/2 - y)^2``.

Linearization: generalized coordinates ``q = (y, theta, psi)`` and loads
``Q = (F_y, M_x, M_z)`` (the orders of :mod:`solver.collar`); about an equilibrium
``Q = Q0 - K dq - C qdot`` with
``K_ij = -dQ_i/dq_j``, ``C_ij = -dQ_i/dqdot_j``, all nine terms, tilt-relaxed (the pads
re-equilibrate; they are quasi-static, no betadot). Two methods:

- ``"exact"`` (default, issue 10): the derivative of the discrete solution at the state
  with the cavitated sets held (:func:`solver.thrust.bearing.force_gradient`): one
  evaluation and one more factorization per pad instead of 13 evaluations. It agrees with
  the central differences to their truncation error (tested: 1e-3 on the diagonal terms);
  where a cavitated set changes inside the difference steps the two differ by that change.
- ``"fd"``: central differences (SPEC §3; :func:`force_jacobian`, the reference and the
  fallback where the base state failed). Steps: ``DY_STEP`` in y, the same collar-edge
  displacement in the tilts (``DY_STEP / R_collar``), ``DV_STEP`` in ydot and
  ``DV_STEP / R_collar`` in the tilt rates. With films of 30-300 um the truncation error is
  (0.5 um / h)^2 < 3e-4 relative; pressures are linear in the rates except where the
  cavitated set changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from solver._blas import single_threaded
from solver.status import Outcome, Status
from solver.thrust import bearing, pad
from solver.thrust.spec import ThrustBearingSpec

DY_STEP = 0.5e-6  # m, central-difference step in y (and collar-edge motion for tilts)
DV_STEP = 1e-4  # m/s, central-difference step in ydot (and collar-edge speed for rates)


@dataclass(frozen=True)
class Equilibrium:
    """Static equilibrium at one load and tilt."""

    load_n: float
    theta_rad: float
    psi_rad: float
    y_m: float
    result: bearing.BearingResult | None  # bearing state at the root
    status: Status  # ok; the root's film failure status; no_root
    message: str
    evaluations: int
    reynolds_solves: int

    @property
    def outcome(self) -> Outcome:
        return Outcome(
            self.status,
            self.message,
            {"evaluations": self.evaluations, "reynolds_solves": self.reynolds_solves},
        )


@dataclass(frozen=True)
class Linearization:
    """K and C (3x3, rows F_y, M_x, M_z; columns y, theta, psi: :mod:`solver.collar`)."""

    q0: np.ndarray  # (y, theta, psi)
    forces0: np.ndarray  # (F_y, M_x, M_z)
    K: np.ndarray  # N/m, N/rad, N m/m, N m/rad
    C: np.ndarray
    failed: bool
    evaluations: int
    reynolds_solves: int

    @property
    def k_yy(self) -> float:
        """Axial film stiffness −∂F_y/∂y, N/m."""
        return float(self.K[0, 0])

    @property
    def c_yy(self) -> float:
        """Axial film damping −∂F_y/∂ẏ, N s/m."""
        return float(self.C[0, 0])

    @property
    def k_tilt(self) -> float:
        """Tilt stiffness −∂M_x/∂θ, N m/rad."""
        return float(self.K[1, 1])


@single_threaded
def side_constants(spec: ThrustBearingSpec, speed_rad_s: float) -> tuple[float, float]:
    """``C_side = W h_pivot^2`` (N m^2) of each side with aligned pads (exact similarity)."""
    out = []
    for side in spec.sides:
        grid = bearing.side_grid(spec, side)
        h = np.array([0.5 * spec.clearance_m])
        z = np.zeros(1)
        sol = pad.solve_pads(grid, (h, z, z, z, z, z), speed_rad_s, spec.oil.viscosity_along_arc)
        out.append(float(side.n_pads * sol.load_n[0] * h[0] ** 2))
    return out[0], out[1]


def similarity_y(spec: ThrustBearingSpec, speed_rad_s: float, load_n: float) -> float:
    """Equilibrium y of the aligned bearing from the similarity law (a first guess)."""
    cd, cr = side_constants(spec, speed_rad_s)
    half = 0.5 * spec.clearance_m
    f = lambda y: cd / (half + y) ** 2 - cr / (half - y) ** 2 + load_n  # noqa: E731
    e = 1e-3 * half
    return float(brentq(f, -half + e, half - e, xtol=1e-12))


def static_equilibrium(
    spec: ThrustBearingSpec,
    load_n: float,
    speed_rad_s: float,
    theta_rad: float = 0.0,
    psi_rad: float = 0.0,
    *,
    y_guess: float | None = None,
    beta0=None,
) -> Equilibrium:
    """Axial position y (m) where ``F_y(y, theta, psi) + load_n = 0`` on the Reynolds film.

    The bracketed Brent search of :func:`solver.forces.statics.axial_equilibrium` (the one
    axial-equilibrium mechanism, for every force model) on the direct solver, the pad tilts
    warm-started from state to state (from ``beta0`` first); adds the bearing state at the
    root and the work counters."""
    from solver.forces.reynolds import ReynoldsForceModel
    from solver.forces.statics import axial_equilibrium

    model = ReynoldsForceModel(spec, beta0=beta0)
    root = axial_equilibrium(model, spec, load_n, speed_rad_s, theta_rad, psi_rad,
                             y_guess=y_guess)  # fmt: skip
    if root.status is Status.NO_ROOT:
        return Equilibrium(load_n, theta_rad, psi_rad, math.nan, None, root.status,
                           root.message, root.evaluations, model.reynolds_solves)  # fmt: skip
    res = model.last_result  # the evaluation at the root
    return Equilibrium(load_n, theta_rad, psi_rad, root.y_m, res, res.status, res.message,
                       root.evaluations, model.reynolds_solves)  # fmt: skip


def force_jacobian(
    spec: ThrustBearingSpec,
    state,
    speed_rad_s: float,
    columns,
    steps,
    *,
    central: bool = True,
    base: bearing.BearingResult | None = None,
    beta0=None,
) -> tuple[np.ndarray, int, int, bool]:
    """Finite-difference Jacobian ``∂(F_y, M_x, M_z)/∂state[columns]`` (3, len(columns)).

    The one finite-difference mechanism of the film forces (issue 9): central differences
    for the linearized coefficients, forward differences from a known ``base`` result for
    Newton tangents. The pads re-equilibrate at every perturbed state, starting from
    ``beta0`` (default: the base tilts). Returns ``(J, evaluations, reynolds_solves,
    failed)``.
    """
    x0 = np.zeros(6)
    s = np.asarray(state, float).ravel()
    x0[: s.size] = s
    n_eval = n_sol = 0
    failed = False
    if base is None and not central:
        base = bearing.evaluate(spec, x0, speed_rad_s, beta0=beta0)
        n_eval += 1
        n_sol += base.reynolds_solves
        failed |= base.failed
    b0 = beta0 if beta0 is not None else (None if base is None else base.tilt_rad)
    J = np.empty((3, len(columns)))
    for k, (j, h) in enumerate(zip(columns, steps, strict=True)):
        vals = []
        for sgn in (1.0, -1.0) if central else (1.0,):
            x = x0.copy()
            x[j] += sgn * h
            r = bearing.evaluate(spec, x, speed_rad_s, beta0=b0)
            n_eval += 1
            n_sol += r.reynolds_solves
            failed |= r.failed
            vals.append(r.forces)
        J[:, k] = (vals[0] - vals[1]) / (2.0 * h) if central else (vals[0] - base.forces) / h
    return J, n_eval, n_sol, failed


def stiffness_fd(
    spec: ThrustBearingSpec, coords, speed_rad_s: float, base: bearing.BearingResult, steps
) -> tuple[np.ndarray, int, int]:
    """Tangent stiffness ``K = −∂F/∂(y, θ, ψ)`` by forward differences from ``base`` (Newton)."""
    J, n_eval, n_sol, _ = force_jacobian(
        spec, coords, speed_rad_s, (0, 1, 2), steps, central=False, base=base
    )
    return -J, n_eval, n_sol


def linearize(
    spec: ThrustBearingSpec,
    y_m: float,
    speed_rad_s: float,
    theta_rad: float = 0.0,
    psi_rad: float = 0.0,
    *,
    beta0=None,
    method: str = "exact",
) -> Linearization:
    """Full 3x3 K and C over (y, theta, psi) about a static state (module docstring).

    ``method``: ``"exact"`` (sensitivities, default) or ``"fd"`` (central differences);
    a base state that is not ``ok`` is always differenced (its failure is reported)."""
    if method not in ("exact", "fd"):
        raise ValueError(f"method must be 'exact' or 'fd', got {method!r}")
    q0 = np.array([y_m, theta_rad, psi_rad])
    base = bearing.evaluate(spec, q0, speed_rad_s, beta0=beta0)
    if method == "exact" and base.status is Status.OK:
        J, solves = bearing.force_gradient(spec, base)
        return Linearization(
            q0, base.forces, -J[:, :3], -J[:, 3:], False, 1, base.reynolds_solves + solves
        )
    R = spec.collar_outer_radius_m
    dq = (DY_STEP, DY_STEP / R, DY_STEP / R)
    dv = (DV_STEP, DV_STEP / R, DV_STEP / R)
    Jq, n1, s1, f1 = force_jacobian(spec, q0, speed_rad_s, (0, 1, 2), dq, base=base)
    Jv, n2, s2, f2 = force_jacobian(spec, q0, speed_rad_s, (3, 4, 5), dv, base=base)
    failed = base.failed or f1 or f2
    return Linearization(
        q0, base.forces, -Jq, -Jv, bool(failed), 1 + n1 + n2, base.reynolds_solves + s1 + s2
    )


def axial_frequency(k_yy: float, c_yy: float, mass_kg: float):
    """Damped frequency (Hz) and damping ratio of ``m yddot + c ydot + k y = 0``.

    Returns (f_d, zeta, f_n); f_d is 0 when overdamped."""
    wn = math.sqrt(max(k_yy, 0.0) / mass_kg)
    zeta = c_yy / (2.0 * mass_kg * wn) if wn > 0 else math.inf
    wd = wn * math.sqrt(max(1.0 - zeta**2, 0.0))
    return wd / (2 * math.pi), zeta, wn / (2 * math.pi)


@dataclass(frozen=True)
class CurvePoint:
    load_n: float
    y_m: float
    K: np.ndarray
    C: np.ndarray
    forces: np.ndarray  # (F_y, M_x, M_z) at the equilibrium
    min_film_m: float
    axial_frequency_hz: float
    axial_damping_ratio: float
    status: Status


@dataclass(frozen=True)
class LoadCurve:
    """Equilibria and coefficients versus static load (S-curve)."""

    theta_rad: float
    psi_rad: float
    speed_rad_s: float
    points: tuple[CurvePoint, ...]
    evaluations: int
    reynolds_solves: int

    def array(self, name: str) -> np.ndarray:
        return np.array([getattr(p, name) for p in self.points])


def default_loads_n(n: int = 26) -> np.ndarray:
    """Static loads from -200 kN to +50 kN (SPEC §4), N."""
    return np.linspace(-200e3, 50e3, n)


def load_curve(
    spec: ThrustBearingSpec,
    speed_rad_s: float,
    loads_n=None,
    theta_rad: float = 0.0,
    psi_rad: float = 0.0,
    *,
    coefficients: bool = True,
    mass_kg: float | None = None,
) -> LoadCurve:
    """Equilibrium y (and K, C when ``coefficients``) at each static load (N).

    ``mass_kg`` is the axial inertia (the rotor's total mass, from its model file) for the
    axial frequency of each point; without it the frequency is NaN."""
    loads = default_loads_n() if loads_n is None else np.asarray(loads_n, float)
    pts = []
    nev = nsol = 0
    beta = None
    for f in loads:
        eq = static_equilibrium(spec, float(f), speed_rad_s, theta_rad, psi_rad, beta0=beta)
        nev += eq.evaluations
        nsol += eq.reynolds_solves
        K = np.full((3, 3), np.nan)
        C = np.full((3, 3), np.nan)
        forces = np.full(3, np.nan)
        hmin = math.nan
        status = eq.status
        if eq.result is not None:
            beta = eq.result.tilt_rad
            forces = eq.result.forces
            hmin = eq.result.min_film_m
            if coefficients:
                lin = linearize(spec, eq.y_m, speed_rad_s, theta_rad, psi_rad, beta0=beta)
                K, C = lin.K, lin.C
                nev += lin.evaluations
                nsol += lin.reynolds_solves
                if lin.failed and status is Status.OK:
                    status = Status.FILM_FAILURE
        fd, zeta, _ = axial_frequency(K[0, 0], C[0, 0], mass_kg) if (
            coefficients and mass_kg is not None) else (
            math.nan, math.nan, math.nan)  # fmt: skip
        pts.append(CurvePoint(float(f), eq.y_m, K, C, forces, hmin, fd, zeta, status))
    return LoadCurve(theta_rad, psi_rad, speed_rad_s, tuple(pts), nev, nsol)
