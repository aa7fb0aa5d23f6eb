"""Conventions of the collar: the one order of its states, coordinates and forces.

Every thrust-force model, equilibrium, linearization, dataset and time integration uses
these orders (issue 9); no module converts between private orders.

- **coordinates** ``q = (y, θ, ψ)``: axial position of the collar (m, positive toward +y,
  the reverse pads) and its rotations about x and z (rad, Lalanne & Ferraris: θ = ∂w/∂y,
  ψ = −∂u/∂y);
- **state** ``(y, θ, ψ, ẏ, θ̇, ψ̇)`` (m, rad, rad, m/s, rad/s, rad/s), shape (6,) or (N, 6);
- **forces** of the film on the collar ``(F_y, M_x, M_z)`` (N, N m, N m), shape (3,) or
  (N, 3), work-conjugate to the coordinates;
- **linearization** ``F = F₀ − K Δq − C q̇`` with K, C (3, 3) indexed [force row, coordinate
  column] in these orders: ``K[0, 0] = −∂F_y/∂y``, ``K[1, 1] = −∂M_x/∂θ``, ….

Global rotor DOFs of the coordinates: the axial DOF, then the collar node's θ and ψ
(:attr:`solver.coupled.Machine.thrust_dofs`).
"""

from __future__ import annotations

import numpy as np

COORDINATES = ("y", "theta", "psi")
STATE = ("y", "theta", "psi", "ydot", "thetadot", "psidot")
FORCES = ("fy", "mx", "mz")
#: SI unit of each coordinate / force
COORDINATE_UNITS = ("m", "rad", "rad")
FORCE_UNITS = ("N", "N m", "N m")

Y, THETA, PSI = 0, 1, 2  # indices into coordinates (and, by conjugacy, forces)


def coordinate_index(name: str) -> int:
    """Index of a coordinate by name (``y``/``axial``, ``theta``, ``psi``)."""
    key = "y" if name == "axial" else name
    if key not in COORDINATES:
        raise ValueError(f"unknown collar coordinate {name!r}; expected one of {COORDINATES}")
    return COORDINATES.index(key)


def as_states(states) -> np.ndarray:
    """States as an (N, 6) float array; omitted trailing entries (rates) are zero."""
    q = np.atleast_2d(np.asarray(states, dtype=float))
    if q.ndim != 2 or q.shape[1] > 6:
        raise ValueError(
            f"collar states must have shape (N, <=6) in the order {STATE}, got {q.shape}"
        )
    if q.shape[1] < 6:
        q = np.hstack([q, np.zeros((q.shape[0], 6 - q.shape[1]))])
    return q
