"""Campbell diagram: damped modes versus spin speed, tracked by MAC (SPEC §5)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from solver.fe.assembly import assemble_structure, linear_system
from solver.linear.mac import take_tracked, track
from solver.linear.modal import classify_direction, modal_analysis
from solver.model.rotor import RotorModel

EXTRA_CANDIDATES = 2  # modes computed beyond n_modes so tracks can continue across crossings


@dataclass(frozen=True)
class CampbellResult:
    """Tracked modes over speeds. Arrays (n_speeds, n_tracks) unless noted; NaN where a
    track is absent (a mode appears when it starts to oscillate or enters the lowest
    ``n_modes``, and its track closes when it leaves them: issue 9).

    ``whirl`` is +1 forward / −1 backward (sign of the whirl ratio) per point, ``whirl_class``
    the honest label (forward, backward, mixed, planar, axial); ``critical_speeds_rad_s``
    lists for each track the speeds where its damped frequency crosses the 1X line.
    """

    speed_rad_s: np.ndarray  # (n_speeds,)
    frequency_hz: np.ndarray
    h: np.ndarray
    whirl: np.ndarray
    mac: np.ndarray
    direction: list[list[str]]
    critical_speeds_rad_s: list[list[float]]
    whirl_class: list[list[str]] = field(default_factory=list)

    @property
    def speed_rpm(self) -> np.ndarray:
        return self.speed_rad_s * 60.0 / (2 * np.pi)

    @property
    def n_tracks(self) -> int:
        return self.frequency_hz.shape[1]


def crossings(speeds_rad_s: np.ndarray, freq_hz: np.ndarray, order: float = 1.0) -> list[float]:
    """Speeds where a tracked frequency (NaN gaps allowed) crosses ``order`` × speed, by linear
    interpolation between consecutive present points."""
    d = freq_hz - order * speeds_rad_s / (2 * np.pi)
    out = []
    for k in range(d.size - 1):
        a, b = d[k], d[k + 1]
        if np.isfinite(a) and np.isfinite(b) and a * b < 0:
            t = a / (a - b)
            out.append(float(speeds_rad_s[k] + t * (speeds_rad_s[k + 1] - speeds_rad_s[k])))
    return out


def campbell(
    model: RotorModel,
    speeds_rad_s: np.ndarray,
    n_modes: int = 12,
    progress: Callable[[int, int], None] | None = None,
) -> CampbellResult:
    """Modes at each speed (journal coefficients interpolated), tracked by MAC; tracks open
    and close as modes enter and leave the lowest ``n_modes`` oscillating modes."""
    speeds = np.asarray(speeds_rad_s, float)
    st = assemble_structure(model)
    results = []
    for i, s in enumerate(speeds):
        results.append(
            modal_analysis(linear_system(model, s, st), n_modes=n_modes + EXTRA_CANDIDATES)
        )
        if progress is not None:
            progress(i + 1, speeds.size)
    index, macs = track([r.shapes for r in results], n_modes)
    freq = take_tracked([r.frequency_hz for r in results], index)
    h = take_tracked([r.h for r in results], index)
    whirl = np.sign(take_tracked([r.whirl_ratio for r in results], index))
    label = lambda seq, k, j: seq[j] if j >= 0 else ""  # noqa: E731
    direction = [
        [label([classify_direction(e) for e in r.energy_share], k, j) for j in index[k]]
        for k, r in enumerate(results)
    ]
    whirl_class = [[label(r.whirl, k, j) for j in index[k]] for k, r in enumerate(results)]
    crit = [crossings(speeds, freq[:, j]) for j in range(freq.shape[1])]
    return CampbellResult(speeds, freq, h, whirl, macs, direction, crit, whirl_class)
