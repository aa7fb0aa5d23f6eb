"""Calibration of the representative bearing against the reference behaviour (SPEC §3).

The targets are the reference study's values with the acceptance bands of issue 3:
equilibrium y at -200 kN and +50 kN (+-10 um), the zero-force position with a collar tilt
of 1e-4 rad (+-10 um), and the damped axial frequency of the rigid rotor on the film,
``m yddot + C_yy ydot + K_yy y = 0`` with m = 48 758 kg, within 15 % of 15.5 Hz at 0 kN
and of 47 Hz at -200 kN. Also reported against design guidelines: mean specific load and
peak pressure at -200 kN (2-3 MPa mean, below 5 MPa peak), the rotational-stiffness
minimum (reference near -15.8 kN) and the pad inertias (reference values vs computed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.thrust import equilibrium as eqm
from solver.thrust.bearing import evaluate
from solver.thrust.spec import ThrustBearingSpec


@dataclass(frozen=True)
class Row:
    quantity: str
    unit: str
    model: float
    reference: float | None
    low: float | None  # acceptance band (None: reported only)
    high: float | None
    guideline: bool = False  # a design guideline reported against its band, not a target

    @property
    def ok(self) -> bool | None:
        if self.low is None or self.high is None:
            return None
        return bool(self.low <= self.model <= self.high)


@dataclass(frozen=True)
class CalibrationReport:
    rows: tuple[Row, ...]
    speed_rad_s: float

    @property
    def all_ok(self) -> bool:
        return all(r.ok is not False for r in self.rows if not r.guideline)


def calibration_report(
    spec: ThrustBearingSpec,
    speed_rad_s: float,
    *,
    mass_kg: float,
    tilt_minimum_loads_n=None,
) -> CalibrationReport:
    """Model versus reference for the calibration targets of issue 3 / SPEC §3."""
    um = 1e6
    rows = []

    def eq_lin(load):
        e = eqm.static_equilibrium(spec, load, speed_rad_s)
        lin = eqm.linearize(spec, e.y_m, speed_rad_s)
        return e, lin

    e200, l200 = eq_lin(-200e3)
    e0, l0 = eq_lin(0.0)
    e50 = eqm.static_equilibrium(spec, 50e3, speed_rad_s)
    et = eqm.static_equilibrium(spec, 0.0, speed_rad_s, 1e-4, 0.0)
    rows.append(Row("y at -200 kN", "um", e200.y_m * um, -103.0, -113.0, -93.0))
    rows.append(Row("y at +50 kN", "um", e50.y_m * um, 124.0, 114.0, 134.0))
    rows.append(Row("y at zero force, tilt 1e-4 rad", "um", et.y_m * um, 78.0, 68.0, 88.0))
    f0, z0, _ = eqm.axial_frequency(l0.k_yy, l0.c_yy, mass_kg)
    f2, z2, fn2 = eqm.axial_frequency(l200.k_yy, l200.c_yy, mass_kg)
    rows.append(Row("axial damped frequency at 0 kN", "Hz", f0, 15.5, 15.5 * 0.85, 15.5 * 1.15))
    rows.append(Row("axial damped frequency at -200 kN", "Hz", f2, 47.0, 47 * 0.85, 47 * 1.15))
    rows.append(Row("axial damping ratio at -200 kN", "-", z2, 0.28, None, None))
    rows.append(Row("axial damping ratio at 0 kN", "-", z0, None, None, None))
    area = spec.direct.n_pads * spec.direct.pad_area_m2
    rows.append(Row("mean specific load at -200 kN", "MPa", 200e3 / area / 1e6, 2.5, 2.0, 3.0,
                    guideline=True))  # fmt: skip
    r200 = evaluate(spec, [e200.y_m, 0, 0], speed_rad_s, fields=True)
    rows.append(Row("peak pressure at -200 kN", "MPa", r200.peak_pressure_pa() / 1e6, 5.0,
                    None, None))  # fmt: skip
    rows.append(Row("min film at -200 kN", "um", r200.min_film_m * um, None, None, None))
    loads = np.linspace(-60e3, 30e3, 19) if tilt_minimum_loads_n is None else tilt_minimum_loads_n
    ktt = []
    for f in loads:
        e = eqm.static_equilibrium(spec, float(f), speed_rad_s)
        ktt.append(eqm.linearize(spec, e.y_m, speed_rad_s).k_tilt)
    ktt = np.asarray(ktt)
    k = int(np.argmin(ktt))
    if 0 < k < len(loads) - 1:  # parabola through the three points about the minimum
        x, yv = np.asarray(loads[k - 1 : k + 2]), ktt[k - 1 : k + 2]
        c2, c1, _ = np.polyfit(x, yv, 2)
        fmin = -c1 / (2 * c2)
    else:
        fmin = float(loads[k])
    rows.append(Row("load at minimum tilt stiffness K_thth", "kN", fmin / 1e3, -15.8, None, None))
    for side in spec.sides:
        rows.append(
            Row(
                f"pad inertia J_P, {side.side}",
                "kg m^2",
                side.computed_inertia_kg_m2(),
                side.reference_inertia_kg_m2,
                None,
                None,
            )
        )
    return CalibrationReport(tuple(rows), speed_rad_s)


def format_report(rep: CalibrationReport) -> list[list]:
    """Rows for a text table: quantity, unit, model, reference, band, verdict."""
    out = []
    for r in rep.rows:
        band = "" if r.low is None else f"{r.low:.4g} .. {r.high:.4g}"
        ref = "" if r.reference is None else f"{r.reference:.4g}"
        verdict = {True: "ok", False: "MISS", None: "info"}[r.ok]
        if r.guideline and r.ok is not None:
            verdict = "within guideline" if r.ok else "outside guideline"
        out.append([r.quantity, r.unit, f"{r.model:.4g}", ref, band, verdict])
    return out
