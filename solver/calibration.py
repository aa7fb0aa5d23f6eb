"""Calibration of the representative W501D model against the reference study (SPEC §1).

Reference: damped modes at 3600 rpm without the thrust bearing (frequency, h, shape) and
the static collar rotation under gravity. :func:`calibration_table` matches each reference
mode to a model mode one-to-one (Hungarian assignment on frequency error plus penalties
for a wrong direction or region), so a table row never borrows a mode of another shape.
"""

from __future__ import annotations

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
    ReferenceMode(
        8,
        "coupling deflection + generator tilting + exciter, vertical",
        77.65,
        0.06,
        "vertical",
        None,
        0.10,
    ),
    ReferenceMode(9, "double bending, horizontal", 84.99, 0.08, "horizontal", None, 0.10),
    ReferenceMode(10, "complex, vertical", 89.52, 0.15, "vertical", None, 0.10),
    ReferenceMode(11, "complex, horizontal", 113.66, 0.11, "horizontal", None, 0.10),
)
REFERENCE_COLLAR_ROTATION_RAD = {22: 1.06e-4, 18: 1.42e-4}  # SPEC §1, gravity, no thrust bearing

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

    @property
    def error(self) -> float:
        return self.frequency_hz / self.ref.frequency_hz - 1.0

    @property
    def ok(self) -> bool:
        dir_ok = self.direction == self.ref.direction
        reg_ok = self.ref.region is None or self.region == self.ref.region
        return abs(self.error) <= self.ref.tolerance and dir_ok and reg_ok


@dataclass(frozen=True)
class CalibrationResult:
    rows: tuple[CalibrationRow, ...]
    collar_rotation_rad: dict[int, float]  # node -> |rotation| under gravity

    @property
    def ok(self) -> bool:
        rot_ok = abs(self.collar_rotation_rad[22] / REFERENCE_COLLAR_ROTATION_RAD[22] - 1) <= 0.10
        return rot_ok and all(r.ok for r in self.rows)


def calibration_table(model: RotorModel | str | Path) -> CalibrationResult:
    """Model versus SPEC §1 at the model's operating speed (thrust bearing absent)."""
    if not isinstance(model, RotorModel):
        model = load_rotor(model)
    st = assemble_structure(model)
    modes = modal_analysis(linear_system(model, structure=st), n_modes=N_CANDIDATES)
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
        rows.append(
            CalibrationRow(
                REFERENCE_MODES[i],
                int(k) + 1,
                float(modes.frequency_hz[k]),
                float(modes.h[k]),
                modes.direction[k],
                dom[k][0],
                float(dom[k][1]),
            )
        )
    sr = static_deflection(model, st)
    rot = {
        n: float(np.hypot(sr.theta_rad[n], sr.psi_rad[n]))
        for n in REFERENCE_COLLAR_ROTATION_RAD
        if n < model.n_nodes
    }
    return CalibrationResult(tuple(rows), rot)


def calibration_residuals(model: RotorModel | str | Path, h_weight: float = 1.0) -> np.ndarray:
    """Residuals for a least-squares fit: log frequency ratios, h errors, log rotation ratio."""
    res = calibration_table(model)
    r = []
    for row in res.rows:
        r.append(np.log(row.frequency_hz / row.ref.frequency_hz) / row.ref.tolerance * 0.05)
        r.append(h_weight * (row.h - row.ref.h))
        r.append(0.3 * (row.direction != row.ref.direction))
        if row.ref.region is not None:
            r.append(0.3 * (row.region != row.ref.region))
    r.append(np.log(res.collar_rotation_rad[22] / REFERENCE_COLLAR_ROTATION_RAD[22]))
    return np.array(r)
