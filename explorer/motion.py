"""What the animation draws: a mode at a physical amplitude, magnified, the collar kept in its film.

A mode shape is known up to a factor. The explorer fixes that factor in physical units: the
peak displacement of the collar (largest of its u, w and axial amplitudes) is
``amplitude_m``; when the collar sits near a node of the mode (its translation below
``COLLAR_NODE_FRACTION`` of the shape's peak) the peak displacement of the whole rotor is
used instead, and the readout says so. The drawing multiplies every displacement, the
collar's and the film gaps of the thrust pads alike, by one ``magnification``, so the collar
moves between its pads exactly as far, relative to the film, as it physically would.

A linear mode is only meaningful while the collar stays inside its film: the amplitude is
limited so that the collar's axial excursion at its rim, ``|y| + r_c (|θ| + |ψ|)``, stays
below ``FILM_FRACTION`` of the smallest pad film of the equilibrium (SPEC §3 film, the
equilibrium's ``pad_min_film_m``). Everything here is numpy on solver results; no viser.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from explorer.geometry import bone_poses

DEFAULT_AMPLITUDE_UM = 20.0  # physical peak displacement at the collar shown at first
DEFAULT_MAGNIFICATION = 1000.0  # drawn displacements and films = physical × this
FILM_FRACTION = 0.8  # the collar's rim excursion at most this share of the smallest film
COLLAR_NODE_FRACTION = 0.02  # collar translation below this share of the peak: use the peak


@dataclass(frozen=True)
class ModeMotion:
    """A mode at a physical amplitude: complex station values in metres (and rad/m slopes)
    per ``e^{iωt}``, shapes (n_bones,), and how the amplitude was fixed."""

    u_m: np.ndarray
    w_m: np.ndarray
    du_dy: np.ndarray
    dw_dy: np.ndarray
    axial_m: complex
    amplitude_m: float  # peak displacement at the reference, after the film limit
    requested_m: float  # the amplitude asked for
    reference: str  # "collar"; "node" (collar near a node of the mode: the peak); "peak"
    peak_m: float  # largest translation amplitude anywhere on the rotor
    peak_node: int
    collar_excursion_m: float  # |y| + r_c (|θ| + |ψ|) at the collar (NaN without collar)
    film_m: float  # smallest pad film of the equilibrium (NaN without thrust bearing)

    @property
    def limited(self) -> bool:
        """True when the film limit lowered the amplitude."""
        return self.amplitude_m < self.requested_m * (1.0 - 1e-9)


def node_translations(shape: np.ndarray, n_nodes: int) -> np.ndarray:
    """(n_nodes, 3) complex u, w and (rigid) axial amplitude at each node."""
    q = np.asarray(shape)
    ax = np.full(n_nodes, q[-1] if q.size > 4 * n_nodes else 0.0, complex)
    return np.stack([q[0 : 4 * n_nodes : 4], q[1 : 4 * n_nodes : 4], ax], 1)


def mode_motion(
    shape: np.ndarray,
    operators: dict[str, np.ndarray],
    n_nodes: int,
    amplitude_m: float,
    *,
    collar_node: int | None = None,
    collar_radius_m: float | None = None,
    min_film_m: float | None = None,
) -> ModeMotion:
    """Scale a mode shape (n_dof,) complex, DOFs ``[u, w, θ, ψ]`` per node then the axial DOF,
    to ``amplitude_m`` at the collar (see the module docstring) and interpolate it to the
    bone stations with the Hermite ``operators`` of :func:`explorer.geometry.hermite_operators`."""
    q = np.asarray(shape, complex)
    tr = np.abs(node_translations(q, n_nodes))
    per_node = tr.max(axis=1)
    peak_node = int(np.argmax(per_node))
    peak = float(per_node[peak_node]) or 1.0
    reference, ref = "peak", peak
    excursion_unit = math.nan
    if collar_node is not None:
        c = collar_node
        at_collar = float(per_node[c])
        if at_collar >= COLLAR_NODE_FRACTION * peak:
            reference, ref = "collar", at_collar
        else:
            reference = "node"
        r_c = collar_radius_m or 0.0
        excursion_unit = float(abs(q[-1]) + r_c * (abs(q[4 * c + 2]) + abs(q[4 * c + 3])))
    scale = amplitude_m / ref
    film = math.nan if min_film_m is None else float(min_film_m)
    if math.isfinite(film) and excursion_unit > 0:
        scale = min(scale, FILM_FRACTION * film / excursion_unit)
    return ModeMotion(
        u_m=scale * (operators["u"] @ q),
        w_m=scale * (operators["w"] @ q),
        du_dy=scale * (operators["du_dy"] @ q),
        dw_dy=scale * (operators["dw_dy"] @ q),
        axial_m=complex(scale * q[-1]),
        amplitude_m=scale * ref,
        requested_m=float(amplitude_m),
        reference=reference,
        peak_m=scale * peak,
        peak_node=peak_node,
        collar_excursion_m=scale * excursion_unit,
        film_m=film,
    )


def motion_pose(
    motion: ModeMotion, station_y_m: np.ndarray, phase_rad: float, magnification: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bone positions (n, 3) and wxyz (n, 4) at an animation phase: ``Re(x e^{iφ})`` of the
    physical motion, magnified."""
    e = np.exp(1j * phase_rad)
    return bone_poses(
        station_y_m,
        (motion.u_m * e).real,
        (motion.w_m * e).real,
        (motion.du_dy * e).real,
        (motion.dw_dy * e).real,
        (motion.axial_m * e).real,
        magnification,
    )


def pad_gaps_m(
    pivot_film_m: np.ndarray | None, n_pads: int, rest_gap_m: float, magnification: float
) -> np.ndarray:
    """Drawn gap between each pad face and the collar face at rest: the pad's film at its
    pivot (the equilibrium's ``pivot_film_m``; the centred collar's ``cl/2`` without one),
    magnified like the displacements."""
    h = np.full(n_pads, rest_gap_m) if pivot_film_m is None else np.asarray(pivot_film_m, float)
    return magnification * h
