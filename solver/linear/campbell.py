"""Campbell diagram: damped modes versus spin speed, tracked by MAC (SPEC §5)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from solver.fe.assembly import assemble_structure, linear_system
from solver.linear.mac import track
from solver.linear.modal import classify_direction, modal_analysis
from solver.model.rotor import RotorModel

EXTRA_CANDIDATES = 6  # modes computed beyond n_modes so tracks can swap across crossings


@dataclass(frozen=True)
class CampbellResult:
    """Tracked modes over speeds. Arrays (n_speeds, n_modes) unless noted.

    ``whirl`` is +1 forward / −1 backward per point; ``critical_speeds_rad_s`` lists for each
    track the speeds where its damped frequency crosses the 1X line (empty if none).
    """

    speed_rad_s: np.ndarray  # (n_speeds,)
    frequency_hz: np.ndarray
    h: np.ndarray
    whirl: np.ndarray
    mac: np.ndarray
    direction: list[list[str]]
    critical_speeds_rad_s: list[list[float]]

    @property
    def speed_rpm(self) -> np.ndarray:
        return self.speed_rad_s * 60.0 / (2 * np.pi)


def campbell(
    model: RotorModel,
    speeds_rad_s: np.ndarray,
    n_modes: int = 12,
    progress: Callable[[int, int], None] | None = None,
) -> CampbellResult:
    """Modes at each speed (journal coefficients interpolated), tracked by MAC."""
    speeds = np.asarray(speeds_rad_s, float)
    st = assemble_structure(model)
    results = []
    for i, s in enumerate(speeds):
        results.append(
            modal_analysis(linear_system(model, s, st), n_modes=n_modes + EXTRA_CANDIDATES)
        )
        if progress is not None:
            progress(i + 1, speeds.size)
    n_modes = min(n_modes, min(len(r) for r in results))
    index, macs = track([r.shapes for r in results], n_modes)
    take = lambda f: np.array([f(r)[index[k]] for k, r in enumerate(results)])
    freq = take(lambda r: r.frequency_hz)
    h = take(lambda r: r.h)
    whirl = np.sign(take(lambda r: r.whirl_ratio))
    direction = [
        [classify_direction(r.energy_share[j]) for j in index[k]] for k, r in enumerate(results)
    ]
    crit = []
    one_x = speeds / (2 * np.pi)
    for j in range(n_modes):
        d = freq[:, j] - one_x
        cs = []
        for k in np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0):
            t = d[k] / (d[k] - d[k + 1])
            cs.append(float(speeds[k] + t * (speeds[k + 1] - speeds[k])))
        crit.append(cs)
    return CampbellResult(speeds, freq, h, whirl, macs, direction, crit)
