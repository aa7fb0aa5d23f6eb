"""Axial equilibrium of the collar on any force model at a fixed tilt (SPEC §3):
``F_y(y, θ, ψ) + F_s = 0``.

``F_y`` decreases monotonically with y (the direct film opens, the reverse film closes), so
the root is unique; it is bracketed outward from a first guess (the aligned-pad similarity
estimate by default) and found by Brent's method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from solver.forces.base import ForceModel
from solver.status import Status

Y_XTOL = 1e-10  # m, equilibrium tolerance on y
BRACKET_START = 2e-6  # m, half-width of the first bracket about the guess
BISECT_BACK = 8  # halvings back from a bracket end where the model gives no force


@dataclass(frozen=True)
class AxialRoot:
    y_m: float
    status: Status
    message: str
    evaluations: int


def axial_equilibrium(
    model: ForceModel,
    spec,
    load_n: float,
    speed_rad_s: float,
    theta_rad: float = 0.0,
    psi_rad: float = 0.0,
    *,
    y_guess: float | None = None,
) -> AxialRoot:
    """y (m) with ``F_y(y, θ, ψ) + load_n = 0`` on ``model``; ``spec`` gives the clearance."""
    half = 0.5 * spec.clearance_m
    edge = spec.collar_outer_radius_m * math.hypot(theta_rad, psi_rad)
    y_max = half - edge - 0.5 * spec.failure_film_m  # beyond: no film at the collar edge
    count = [0]

    def g(y: float) -> float:
        # a flagged state still brackets when the model gives its force (a film below the
        # failure threshold); the root itself is checked below
        fb = model.evaluate(np.array([y, theta_rad, psi_rad]), speed_rad_s)
        count[0] += 1
        return float(fb.forces[0, 0]) + load_n

    def toward(good: float, bad: float) -> tuple[float, float]:
        """Step back from a point without a force toward the last good one (bisection)."""
        for _ in range(BISECT_BACK):
            mid = 0.5 * (good + bad)
            gm = g(mid)
            if np.isfinite(gm):
                return mid, gm
            bad = mid
        return bad, math.nan

    if y_guess is None:
        from solver.thrust.equilibrium import similarity_y

        y_guess = similarity_y(spec, speed_rad_s, load_n)
    y0 = float(np.clip(y_guess, -y_max * 0.999, y_max * 0.999))
    w = BRACKET_START
    a, b = max(y0 - w, -y_max), min(y0 + w, y_max)
    ga, gb = g(a), g(b)
    while np.isfinite(ga) and np.isfinite(gb) and ga * gb > 0:
        w *= 4.0
        if ga < 0:  # root below a (g decreases with y)
            if a <= -y_max:
                break
            b, gb = a, ga
            a = max(y0 - w, -y_max)
            ga = g(a)
            if not np.isfinite(ga):
                a, ga = toward(b, a)
        else:
            if b >= y_max:
                break
            a, ga = b, gb
            b = min(y0 + w, y_max)
            gb = g(b)
            if not np.isfinite(gb):
                b, gb = toward(a, b)
    if not (np.isfinite(ga) and np.isfinite(gb)) or ga * gb > 0:
        return AxialRoot(
            math.nan, Status.NO_ROOT,
            f"no equilibrium for {load_n / 1e3:.1f} kN inside |y| < {y_max * 1e6:.1f} µm "
            f"({model.name} force model)", count[0],
        )  # fmt: skip
    y = float(brentq(g, a, b, xtol=Y_XTOL, rtol=1e-12))
    fb = model.evaluate(np.array([y, theta_rad, psi_rad]), speed_rad_s)
    count[0] += 1
    if not fb.ok[0]:
        return AxialRoot(y, fb.status[0], fb.messages[0], count[0])
    return AxialRoot(y, Status.OK, "", count[0])
