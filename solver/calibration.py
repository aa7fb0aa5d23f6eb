"""Calibration of the representative W501D model against the reference study (SPEC §1).

Reference: damped modes at 3600 rpm without the thrust bearing (frequency, h, shape) and
the static collar rotation under gravity. :func:`calibration_table` matches each reference
mode to a model mode one-to-one (Hungarian assignment on frequency error plus penalties
for a wrong direction or region), so a table row never borrows a mode of another shape.
:func:`calibration_residuals` turns that table into the smooth least-squares residual of
the model fit (``assets/w501d/build_model.py --fit``): the one residual of the calibration.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from solver.fe.assembly import assemble_structure, linear_system
from solver.fe.static import static_deflection
from solver.linear.modal import modal_analysis, region_shares
from solver.model.rotor import RotorModel, load_rotor


@dataclass(frozen=True)
class ReferenceMode:
    number: int
    shape: str
    frequency_hz: float
    h: float
    direction: str  # "horizontal" / "vertical"
    region: str | None  # dominant region group, None = not checked
    tolerance: float  # relative frequency tolerance of the issue


#: SPEC §1 table (reference study, thrust bearing absent, 3600 rpm).
REFERENCE_MODES = (
    ReferenceMode(
        1, "generator bending, mostly horizontal", 19.58, 0.03, "horizontal", "generator", 0.05
    ),
    ReferenceMode(
        2,
        "turbine+compressor bending, mostly horizontal",
        20.13,
        0.04,
        "horizontal",
        "gas turbine",
        0.05,
    ),
    ReferenceMode(3, "generator bending, vertical", 26.21, 0.05, "vertical", "generator", 0.05),
    ReferenceMode(
        4, "turbine+compressor bending, vertical", 30.86, 0.06, "vertical", "gas turbine", 0.05
    ),
    ReferenceMode(
        5,
        "double bending with coupling deflection, mostly horizontal",
        38.07,
        0.13,
        "horizontal",
        None,
        0.05,
    ),
    ReferenceMode(
        6, "generator tilting, mostly horizontal", 44.61, 0.16, "horizontal", "generator", 0.05
    ),
    ReferenceMode(7, "exciter deflection, horizontal", 76.72, 0.27, "horizontal", "exciter", 0.10),
    ReferenceMode(  # generator tilting carries it: a gas-turbine mode is never this one
        8,
        "coupling deflection + generator tilting + exciter, vertical",
        77.65,
        0.06,
        "vertical",
        "generator",
        0.10,
    ),
    ReferenceMode(9, "double bending, horizontal", 84.99, 0.08, "horizontal", None, 0.10),
    ReferenceMode(10, "complex, vertical", 89.52, 0.15, "vertical", None, 0.10),
    ReferenceMode(11, "complex, horizontal", 113.66, 0.11, "horizontal", None, 0.10),
)
H_TOLERANCE = 0.03  # |h − h_ref| the shipped model meets for reference modes 1..H_CHECKED_MODES
H_CHECKED_MODES = 8  # modes 9–11 (complex shapes) are reported, not held to H_TOLERANCE

#: SPEC §1: static rotation under gravity, thrust bearing absent, at the thrust collar
#: (the model's ``[thrust_collar] node``) and at the reference's studied alternative collar
#: location, node 18 (same shaft diameter).
REFERENCE_GRAVITY_ROTATION_RAD = {"collar": 1.06e-4, "alternative collar": 1.42e-4}
ALTERNATIVE_COLLAR_NODE = 18
COLLAR_ROTATION_TOLERANCE = 0.10  # relative; the alternative node is reported only

#: element-label groups used to name where a mode lives
REGION_GROUPS = {
    "turbine-end shaft": "gas turbine",
    "turbine": "gas turbine",
    "combustor": "gas turbine",
    "compressor": "gas turbine",
    "thrust shaft": "coupling",
    "coupling": "coupling",
    "generator": "generator",
    "exciter": "exciter",
}
N_CANDIDATES = 16  # model modes considered for matching
#: Only resonant modes are matched: a root with h ≥ 1/√2 has no receptance peak, so the
#: reference's modal table (h ≤ 0.27) cannot contain it (e.g. the rigid-body-like bearing
#: modes of a free-free rotor, h ≈ 1).
H_MATCHED_MAX = 2**-0.5


def node_regions(model: RotorModel) -> list[str]:
    """Region group of each node (from the label of the element on its right)."""
    labels = [REGION_GROUPS.get(e.label, e.label or "shaft") for e in model.elements]
    return labels + [labels[-1]]


@dataclass(frozen=True)
class CalibrationRow:
    ref: ReferenceMode
    model_number: int  # 1-based index of the matched model mode (by frequency)
    frequency_hz: float
    h: float
    direction: str
    region: str
    region_share: float
    horizontal_share: float  # horizontal fraction of the lateral kinetic energy
    region_shares: Mapping[str, float]  # translational kinetic-energy share per region

    @property
    def error(self) -> float:
        return self.frequency_hz / self.ref.frequency_hz - 1.0

    @property
    def h_error(self) -> float:
        return self.h - self.ref.h

    @property
    def ok(self) -> bool:
        dir_ok = self.direction == self.ref.direction
        reg_ok = self.ref.region is None or self.region == self.ref.region
        return abs(self.error) <= self.ref.tolerance and dir_ok and reg_ok


@dataclass(frozen=True)
class RotationCheck:
    """Static gravity rotation |(θ, ψ)| at one node against the reference."""

    name: str  # key of REFERENCE_GRAVITY_ROTATION_RAD
    node: int
    model_rad: float
    reference_rad: float
    tolerance: float | None  # relative; None = reported, not checked

    @property
    def error(self) -> float:
        return self.model_rad / self.reference_rad - 1.0

    @property
    def ok(self) -> bool:
        return self.tolerance is None or abs(self.error) <= self.tolerance


@dataclass(frozen=True)
class CalibrationResult:
    rows: tuple[CalibrationRow, ...]
    rotations: tuple[RotationCheck, ...]  # collar first, then the alternative node

    @property
    def collar(self) -> RotationCheck:
        return self.rotations[0]

    @property
    def collar_rotation_rad(self) -> dict[int, float]:
        """node -> |rotation| under gravity, rad."""
        return {r.node: r.model_rad for r in self.rotations}

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.rotations) and all(r.ok for r in self.rows)


def calibration_table(model: RotorModel | str | Path) -> CalibrationResult:
    """Model versus SPEC §1 at the model's operating speed (thrust bearing absent).

    The collar rotation is read at ``model.collar_node``; a model without a
    ``[thrust_collar]`` is an error (the reference rotation belongs to the collar)."""
    if not isinstance(model, RotorModel):
        model = load_rotor(model)
    if model.collar_node is None:
        raise ValueError(
            f"{model.source}: no [thrust_collar] node; the SPEC §1 calibration compares the "
            "gravity rotation at the thrust collar"
        )
    st = assemble_structure(model)
    modes = modal_analysis(
        linear_system(model, structure=st), n_modes=N_CANDIDATES, h_max=H_MATCHED_MAX
    )
    regions = node_regions(model)
    shares = [region_shares(modes.shapes[k], st.M, regions) for k in range(len(modes))]
    dom = [max(s.items(), key=lambda kv: kv[1]) for s in shares]
    cost = np.zeros((len(REFERENCE_MODES), len(modes)))
    for i, ref in enumerate(REFERENCE_MODES):
        for k in range(len(modes)):
            c = abs(np.log(modes.frequency_hz[k] / ref.frequency_hz))
            c += 0.5 * (modes.direction[k] != ref.direction)
            if ref.region is not None:
                c += 0.5 * (dom[k][0] != ref.region)
            cost[i, k] = c
    ri, ci = linear_sum_assignment(cost)
    rows = []
    for i, k in zip(ri, ci, strict=True):
        eh, ev = modes.energy_share[k, 0], modes.energy_share[k, 1]
        rows.append(
            CalibrationRow(
                REFERENCE_MODES[i],
                int(k) + 1,
                float(modes.frequency_hz[k]),
                float(modes.h[k]),
                modes.direction[k],
                dom[k][0],
                float(dom[k][1]),
                float(eh / (eh + ev)),
                shares[k],
            )
        )
    sr = static_deflection(model, st)
    rot = np.hypot(sr.theta_rad, sr.psi_rad)
    checks = [
        RotationCheck(
            "collar",
            model.collar_node,
            float(rot[model.collar_node]),
            REFERENCE_GRAVITY_ROTATION_RAD["collar"],
            COLLAR_ROTATION_TOLERANCE,
        )
    ]
    if ALTERNATIVE_COLLAR_NODE < model.n_nodes and ALTERNATIVE_COLLAR_NODE != model.collar_node:
        checks.append(
            RotationCheck(
                "alternative collar",
                ALTERNATIVE_COLLAR_NODE,
                float(rot[ALTERNATIVE_COLLAR_NODE]),
                REFERENCE_GRAVITY_ROTATION_RAD["alternative collar"],
                None,
            )
        )
    return CalibrationResult(tuple(rows), tuple(checks))


# Weights of the fit residual: each term is (miss / scale), so 1 means "at the scale".
DIRECTION_TARGET = 0.75  # own-plane energy share the fit asks for (classifier: 0.6)
REGION_MARGIN = 0.1  # the reference's region ahead of every other by this share
ALTERNATIVE_ROTATION_WEIGHT = 0.3  # node 18 is reported, so only a weak pull
BAND_USE = 0.8  # a frequency (or checked h) error beyond this share of its tolerance ...
BAND_WEIGHT = 10.0  # ... costs this much more per tolerance: keeps the fit inside the bands


def calibration_residuals(result: CalibrationResult, h_weight: float = 1.0) -> np.ndarray:
    """Least-squares residual of a calibration table (the fit of ``build_model.py --fit``).

    Per matched reference mode: ``log(f/f_ref)/tol``; the own-plane energy share short of
    ``DIRECTION_TARGET`` (/0.15); the reference region's lead short of ``REGION_MARGIN``
    (/0.2); ``h_weight (h − h_ref)/H_TOLERANCE``. Then ``log(rot/rot_ref)`` at the collar
    (/half its tolerance) and, weakly, at the alternative node. Hinges are squared-ramp
    smooth (``max(x, 0)``), so the finite-difference Jacobian is well posed while the
    matching of :func:`calibration_table` holds.
    """
    r = []
    for row in result.rows:
        ref = row.ref
        ef = np.log(row.frequency_hz / ref.frequency_hz) / ref.tolerance
        r += [ef, BAND_WEIGHT * max(abs(ef) - BAND_USE, 0.0)]
        own = row.horizontal_share if ref.direction == "horizontal" else 1 - row.horizontal_share
        r.append(max(DIRECTION_TARGET - own, 0.0) / 0.15)
        if ref.region is not None:
            s = row.region_shares
            other = max(v for g, v in s.items() if g != ref.region)
            r.append(max(other - s.get(ref.region, 0.0) + REGION_MARGIN, 0.0) / 0.2)
        eh = row.h_error / H_TOLERANCE
        r.append(h_weight * eh)
        if ref.number <= H_CHECKED_MODES:
            r.append(h_weight * BAND_WEIGHT * max(abs(eh) - BAND_USE, 0.0))
    for chk in result.rotations:
        if chk.tolerance is not None:
            r.append(np.log(chk.model_rad / chk.reference_rad) / (0.5 * chk.tolerance))
        else:
            r.append(ALTERNATIVE_ROTATION_WEIGHT * np.log(chk.model_rad / chk.reference_rad) / 0.1)
    return np.array(r, float)
