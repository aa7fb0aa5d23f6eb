"""Double-acting tilting-pad thrust bearing: Reynolds-equation film forces (SPEC §3).

Public API (SI units throughout; states are ``(y, theta, psi, ydot, thetadot, psidot)``):

- :func:`load_thrust_bearing` -> :class:`ThrustBearingSpec` (frozen model data)
- :func:`evaluate` (one state) -> :class:`BearingResult`;
  :func:`evaluate_many` (N states) -> :class:`BatchResult`
- :func:`pad_moments` (pad dynamics: given tilts and tilt rates, the pivot moments)
- :func:`static_equilibrium`, :func:`linearize`, :func:`load_curve`
- :func:`calibration_report`

Modules: ``spec`` (data, loader), ``viscosity``, ``film`` (geometry and signs), ``reynolds``
(FV solver, LCP), ``pad`` (tilt equilibrium), ``bearing``, ``equilibrium``, ``calibration``.
"""

from solver.thrust.bearing import (
    BatchResult,
    BearingResult,
    evaluate,
    evaluate_many,
    pad_moments,
)
from solver.thrust.calibration import calibration_report
from solver.thrust.equilibrium import (
    Equilibrium,
    Linearization,
    LoadCurve,
    force_jacobian,
    linearize,
    load_curve,
    static_equilibrium,
    stiffness_fd,
)
from solver.thrust.spec import ThrustBearingSpec, load_thrust_bearing

__all__ = [
    "BatchResult",
    "BearingResult",
    "Equilibrium",
    "Linearization",
    "LoadCurve",
    "ThrustBearingSpec",
    "calibration_report",
    "evaluate",
    "evaluate_many",
    "force_jacobian",
    "linearize",
    "load_curve",
    "load_thrust_bearing",
    "pad_moments",
    "static_equilibrium",
    "stiffness_fd",
]
