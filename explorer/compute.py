"""The explorer's one door into the solver: load a model, compute an operating point,
precompute the sweeps. Everything the app shows comes through these functions.

With a thrust bearing in the model (``[thrust_collar] bearing_file``) an operating point is
the coupled model of SPEC §4 (:func:`solver.coupled.analyze_load`: equilibrium of rotor and
film at the static axial load, bearing K and C in the global matrices, coupled modes with
the axial DOF active) and the load sweep is :func:`solver.coupled.load_sweep`. Without one
(e.g. ``assets/examples/two_disk``) the point is the thrust-free rotor's modes and there
is no load sweep.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from solver.linear.campbell import CampbellResult, campbell
from solver.linear.mac import mac
from solver.linear.modal import ModalResult
from solver.model.rotor import RotorModel, load_rotor
from solver.operating import N_MODES, OperatingPoint, journal_speed_range_rad_s, operating_point

__all__ = ["N_MODES", "OperatingPoint"]
LOAD_RANGE_N = (-200e3, 50e3)  # SPEC §4 static axial load range
SWEEP_POINTS = 26  # loads in the background sweep (10 kN apart over the range)
CAMPBELL_SPEEDS = 25  # speeds in the background Campbell sweep
CAMPBELL_MAX_FACTOR = 4.0 / 3.0  # Campbell up to this multiple of the operating speed


@dataclass(frozen=True)
class AppModel:
    """The model the explorer shows: the rotor and, when it has one, the thrust machine."""

    rotor: RotorModel
    machine: Any | None  # solver.coupled.Machine, or None without a thrust bearing
    path: Path

    @property
    def thrust(self):
        return None if self.machine is None else self.machine.thrust

    @property
    def coupled(self) -> bool:
        return self.machine is not None


def load_app_model(path: str | Path) -> AppModel:
    """Load and validate the model (raises ``ModelError`` with the loader's message)."""
    rotor = load_rotor(path)
    machine = None
    if rotor.collar_node is not None and rotor.thrust_bearing_path is not None:
        from solver.coupled import load_machine

        machine = load_machine(path)
        rotor = machine.rotor
    return AppModel(rotor=rotor, machine=machine, path=Path(path))


def compute_point(
    am: AppModel, load_n: float, speed_rad_s: float, start: OperatingPoint | None = None
) -> OperatingPoint:
    """Equilibrium + modes at a load and speed: :func:`solver.operating.operating_point`
    (coupled when the model has a thrust bearing; raises on a failed computation)."""
    return operating_point(
        am.rotor, am.machine, load_n if am.coupled else None, speed_rad_s,
        n_modes=N_MODES, start=start, fields=True,
    )  # fmt: skip


def follow_mode(
    prev_shape: np.ndarray | None, modes: ModalResult, fallback: int = 0
) -> tuple[int, float]:
    """Index of the mode in ``modes`` that continues ``prev_shape`` (largest MAC) and the MAC."""
    if prev_shape is None or len(modes) == 0:
        return min(fallback, max(len(modes) - 1, 0)), 1.0
    m = mac(prev_shape[None, :], modes.shapes)[0]
    k = int(np.argmax(m))
    return k, float(m[k])


def campbell_speeds(rotor: RotorModel, n: int = CAMPBELL_SPEEDS) -> np.ndarray:
    """Speeds of the Campbell sweep, rad/s, within every journal table's range."""
    lo, hi = journal_speed_range_rad_s(rotor)
    hi = min(hi, CAMPBELL_MAX_FACTOR * rotor.speed_rad_s)
    return np.linspace(max(lo, 0.02 * hi), hi, n)


def compute_campbell(
    am: AppModel,
    n_speeds: int = CAMPBELL_SPEEDS,
    progress: Callable[[int, int], None] | None = None,
) -> CampbellResult:
    """Campbell diagram of the rotor on its journal bearings (thrust-free)."""
    return campbell(
        am.rotor, campbell_speeds(am.rotor, n_speeds), n_modes=N_MODES, progress=progress
    )


def sweep_loads(n: int = SWEEP_POINTS) -> np.ndarray:
    return np.linspace(LOAD_RANGE_N[0], LOAD_RANGE_N[1], n)


def compute_sweep(
    am: AppModel,
    loads_n: np.ndarray,
    speed_rad_s: float,
    progress: Callable[[int, int], None] | None = None,
):
    """Coupled load sweep (``solver.coupled.LoadSweep``), or None for a thrust-free model."""
    if am.machine is None:
        return None
    from solver.coupled import load_sweep

    return load_sweep(
        am.machine, loads_n, speed_rad_s=speed_rad_s, n_modes=N_MODES, progress=progress
    )
