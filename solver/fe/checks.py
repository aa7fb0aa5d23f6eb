"""Model checks: element length against the SPEC §2 criterion."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.fe.elements import circle_area_inertia, critical_length
from solver.model.rotor import RotorModel

#: an element is flagged when L exceeds this fraction of π (EI/(ω² m))^¼ ("L ≪ ...")
LENGTH_RATIO_LIMIT = 0.25


@dataclass(frozen=True)
class ElementCheck:
    length_m: np.ndarray  # (n_el,)
    critical_length_m: np.ndarray  # (n_el,)
    ok: np.ndarray  # (n_el,) bool
    omega_rad_s: float
    limit_ratio: float

    @property
    def max_ratio(self) -> float:
        return float(np.max(self.length_m / self.critical_length_m))


def element_length_check(model: RotorModel, omega_rad_s: float | None = None) -> ElementCheck:
    """Per element ``L / (π (E I_s / (ω² ρ A_m))^¼)`` at the highest excitation ω (default: 1X).

    The critical length is the half-wavelength of a free bending wave at ω; a cubic element
    is accurate while it spans a small fraction of it.
    """
    w = model.speed_rad_s if omega_rad_s is None else omega_rad_s
    els = model.elements
    L = np.array([e.length_m for e in els])
    A_m, _ = circle_area_inertia([e.od_m for e in els], [e.id_m for e in els])
    _, I_s = circle_area_inertia([e.od_stiff_m for e in els], [e.id_stiff_m for e in els])
    E = np.array([e.material.E_pa for e in els])
    rho = np.array([e.material.rho_kg_m3 for e in els])
    Lc = critical_length(E, I_s, rho * A_m, w)
    return ElementCheck(L, Lc, L / Lc <= LENGTH_RATIO_LIMIT, float(w), LENGTH_RATIO_LIMIT)
