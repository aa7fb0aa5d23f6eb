"""Oil viscosity versus temperature (SPEC §3, viscosity modes 1 and 2).

Walther's law (ASTM D341), fitted through two kinematic viscosities (ISO VG 32: 32 cSt at
40 °C and 5.4 cSt at 100 °C)::

    log10(log10(nu_cSt + 0.7)) = A - B * log10(T_K)

Density falls linearly with temperature, ``rho(T) = rho_ref * (1 - alpha * (T - T_ref))``;
``mu = rho * nu``. For ISO VG 32 this gives nu(60 °C) = 15.3 cSt and mu(60 °C) = 0.0129 Pa s,
the SPEC's 15.2 cSt / 0.013 Pa s.

Mode 1 (``isothermal``): one viscosity at the mean film temperature. Mode 2 (``linear``):
temperature rises linearly along the flow from the inlet (leading edge, theta = 0) to the
exit temperature (trailing edge, theta = arc), viscosity from the law at each point.
"""

from __future__ import annotations

import math

import numpy as np

_WALTHER_SHIFT = 0.7  # cSt; the ASTM D341 constant for nu > 2 cSt
_KELVIN = 273.15


def walther_coefficients(t1_c: float, nu1_cst: float, t2_c: float, nu2_cst: float):
    """(A, B) of Walther's law through (t1, nu1) and (t2, nu2); temperatures in °C."""
    w1 = math.log10(math.log10(nu1_cst + _WALTHER_SHIFT))
    w2 = math.log10(math.log10(nu2_cst + _WALTHER_SHIFT))
    l1 = math.log10(t1_c + _KELVIN)
    l2 = math.log10(t2_c + _KELVIN)
    b = (w1 - w2) / (l2 - l1)
    a = w1 + b * l1
    return a, b


def kinematic_viscosity_cst(t_c, a: float, b: float):
    """Walther's law: kinematic viscosity (cSt) at temperature ``t_c`` (°C, array ok)."""
    w = a - b * np.log10(np.asarray(t_c, dtype=float) + _KELVIN)
    return 10.0 ** (10.0**w) - _WALTHER_SHIFT


def density_kg_m3(t_c, rho_ref: float, t_ref_c: float, alpha_per_k: float):
    """Linear density law rho_ref * (1 - alpha (T - T_ref)), kg/m^3."""
    return rho_ref * (1.0 - alpha_per_k * (np.asarray(t_c, dtype=float) - t_ref_c))


def linear_temperature_c(theta_frac, t_in_c: float, t_out_c: float):
    """Mode 2 temperature (°C) at fraction ``theta_frac`` (0 leading .. 1 trailing) of the arc."""
    return t_in_c + (t_out_c - t_in_c) * np.asarray(theta_frac, dtype=float)
