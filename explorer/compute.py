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

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from solver.fe.assembly import linear_system
from solver.linear.campbell import CampbellResult, campbell
from solver.linear.mac import mac
from solver.linear.modal import ModalResult, modal_analysis
from solver.model.rotor import RotorModel, load_rotor

N_MODES = 12  # modes listed and tracked (SPEC §4: the first 12)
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


@dataclass(frozen=True)
class OperatingPoint:
    """Equilibrium and modes at one (static axial load, speed).

    Equilibrium fields are NaN and ``bearing`` None for a thrust-free model. ``state`` is
    the solver's own result (a ``LoadPoint``) used as the start of the next computation.
    """

    load_n: float
    speed_rad_s: float
    modes: ModalResult
    coupled: bool
    y_m: float = math.nan
    theta_rad: float = math.nan
    psi_rad: float = math.nan
    mx_nm: float = math.nan
    mz_nm: float = math.nan
    bearing: Any | None = None  # solver.thrust.BearingResult with fields
    status: str = "ok"
    message: str = ""
    elapsed_s: float = 0.0
    state: Any | None = field(default=None, repr=False)

    @property
    def axial_mode(self) -> int:
        return int(np.argmax(self.modes.axial_participation))


def compute_point(
    am: AppModel, load_n: float, speed_rad_s: float, start: OperatingPoint | None = None
) -> OperatingPoint:
    """Equilibrium + modes at a load and speed (raises on a failed computation)."""
    t0 = time.perf_counter()
    if am.machine is None:
        modes = modal_analysis(linear_system(am.rotor, speed_rad_s), n_modes=N_MODES)
        return OperatingPoint(
            load_n, speed_rad_s, modes, False, message="no thrust bearing in the model",
            elapsed_s=time.perf_counter() - t0,
        )  # fmt: skip
    from solver.coupled import analyze_load

    prev = start.state if start is not None else None
    pt = analyze_load(
        am.machine, load_n, speed_rad_s=speed_rad_s, start=prev, n_modes=N_MODES, fields=True
    )
    eq = pt.equilibrium
    return OperatingPoint(
        load_n=load_n,
        speed_rad_s=speed_rad_s,
        modes=pt.modes,
        coupled=True,
        y_m=eq.y_m,
        theta_rad=eq.theta_rad,
        psi_rad=eq.psi_rad,
        mx_nm=eq.mx_nm,
        mz_nm=eq.mz_nm,
        bearing=eq.bearing,
        status=eq.status,
        message=eq.message,
        elapsed_s=time.perf_counter() - t0,
        state=pt,
    )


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
    hi = CAMPBELL_MAX_FACTOR * rotor.speed_rad_s
    lo = 0.0
    for b in rotor.bearings:
        s0, s1 = b.table.speed_range_rad_s
        if b.table.speed_rad_s.size > 1:
            lo, hi = max(lo, s0), min(hi, s1)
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
