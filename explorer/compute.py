"""The explorer's one door into the solver: load a model, compute an operating point,
precompute the sweeps. Everything the app shows comes through these functions.

With a thrust bearing in the model (``[thrust_collar] bearing_file``) an operating point is
the coupled model of SPEC §4 (:func:`solver.coupled.analyze_load`: equilibrium of rotor and
film at the static axial load, bearing K and C in the global matrices, coupled modes with
the axial DOF active). The explorer's load sweep is point by point through its cache
(:mod:`explorer.jobs`) along :func:`solver.coupled.continuation_order`, so that a failed load
is marked and skipped; :func:`sweep_view` collects the points for the plots, tracked by MAC
as :func:`solver.coupled.load_sweep` tracks them. Without a thrust bearing (e.g.
``assets/examples/two_disk``) the point is the thrust-free rotor's modes and there is no
load sweep.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from solver.coupled.sweep import EXTRA_CANDIDATES, SWEEP_MAC_MIN
from solver.linear.campbell import CampbellResult, campbell
from solver.linear.mac import mac, take_tracked, track
from solver.linear.modal import ModalResult
from solver.model.rotor import RotorModel, load_rotor
from solver.operating import N_MODES, OperatingPoint, journal_speed_range_rad_s, operating_point

__all__ = ["N_MODES", "OperatingPoint"]
LOAD_RANGE_N = (-200e3, 50e3)  # SPEC §4 static axial load range
SWEEP_POINTS = 26  # loads in the background sweep (10 kN apart over the range)
CAMPBELL_SPEEDS = 25  # speeds in the background Campbell sweep
CAMPBELL_MAX_FACTOR = 4.0 / 3.0  # Campbell up to this multiple of the operating speed
# Modes computed per point: the first N_MODES are shown; the extra candidates let the MAC
# tracks of a load sweep cross (as solver.coupled.load_sweep computes them).
COMPUTED_MODES = N_MODES + EXTRA_CANDIDATES
DEFAULT_FORCE_MODEL = "reynolds"
# force models offered in the explorer (solver.forces.FORCE_MODELS less "linear", which needs
# the load it is linearized at): surrogates load their shipped files on first use
FORCE_MODEL_CHOICES = ("reynolds", "interpolator", "ann", "similarity")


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


_FORCE_MODELS: dict[tuple[int, str], Any] = {}
_FORCE_MODELS_LOCK = threading.Lock()


def force_model(am: AppModel, name: str = DEFAULT_FORCE_MODEL):
    """The collar-force model ``name`` for the model's bearing (built once, then shared;
    :func:`solver.forces.make_force_model`), or None for the solver's default (Reynolds)."""
    if name == DEFAULT_FORCE_MODEL or am.thrust is None:
        return None
    from solver.forces import make_force_model

    key = (id(am.thrust), name)
    with _FORCE_MODELS_LOCK:
        if key not in _FORCE_MODELS:
            _FORCE_MODELS[key] = make_force_model(name, am.thrust)
        return _FORCE_MODELS[key]


def compute_point(
    am: AppModel,
    load_n: float,
    speed_rad_s: float,
    start: OperatingPoint | None = None,
    force_model_name: str = DEFAULT_FORCE_MODEL,
) -> OperatingPoint:
    """Equilibrium + modes at a load and speed: :func:`solver.operating.operating_point`
    (coupled when the model has a thrust bearing; raises on a failed computation), with the
    pressure fields and ``COMPUTED_MODES`` modes."""
    return operating_point(
        am.rotor, am.machine, load_n if am.coupled else None, speed_rad_s,
        n_modes=COMPUTED_MODES, start=start, fields=True,
        force_model=force_model(am, force_model_name) if am.coupled else None,
    )  # fmt: skip


def first_modes(modes: ModalResult, n: int = N_MODES) -> ModalResult:
    """The lowest ``n`` modes of a result (the modes are sorted by damped frequency)."""
    if len(modes) <= n:
        return modes
    return replace(
        modes,
        eigenvalues=modes.eigenvalues[:n],
        frequency_hz=modes.frequency_hz[:n],
        h=modes.h[:n],
        shapes=modes.shapes[:n],
        energy_share=modes.energy_share[:n],
        whirl_ratio=modes.whirl_ratio[:n],
        direction=modes.direction[:n],
        whirl=modes.whirl[:n],
    )


def shown_point(p: OperatingPoint) -> OperatingPoint:
    """The point as the explorer shows and exports it: its first ``N_MODES`` modes."""
    return p if p.modes is None else replace(p, modes=first_modes(p.modes))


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


def continuation_paths(loads_n: np.ndarray) -> list[list[int]]:
    """Index paths of the load continuation (from the load nearest zero outward), as
    :func:`solver.coupled.load_sweep` walks them."""
    from solver.coupled import continuation_order

    return continuation_order(np.asarray(loads_n, float))


@dataclass(frozen=True)
class SweepView:
    """A load sweep as the plots read it (the attributes of ``solver.coupled.LoadSweep``
    that ``solver.plots.coupled.draw_*`` use), over the loads whose point succeeded, plus
    the loads that failed. Arrays (n_ok,) ascending in load; per-mode (n_ok, n_tracks)
    tracked by MAC (``solver.linear.mac.track``, as the solver's sweep)."""

    load_n: np.ndarray
    y_m: np.ndarray
    frequency_hz: np.ndarray
    h: np.ndarray
    axial_frequency_hz: np.ndarray
    axial_h: np.ndarray
    mac: np.ndarray
    failed_load_n: np.ndarray
    failed_messages: tuple[str, ...]
    speed_rad_s: float


def sweep_view(
    loads_n: Sequence[float],
    points: Sequence[OperatingPoint | None],
    messages: Sequence[str],
    speed_rad_s: float,
) -> SweepView:
    """Collect the points of a load sweep (None where a load failed, with its message)."""
    order = np.argsort(np.asarray(loads_n, float))
    ok = [int(i) for i in order if points[i] is not None]
    bad = [int(i) for i in order if points[i] is None]
    pts = [points[i] for i in ok]
    if pts:
        idx, macs = track([p.modes.shapes for p in pts], N_MODES, mac_min=SWEEP_MAC_MIN)
    else:
        idx, macs = np.zeros((0, 0), int), np.zeros((0, 0))
    arr = lambda f: np.array([f(p) for p in pts], float)  # noqa: E731
    return SweepView(
        load_n=np.asarray(loads_n, float)[ok],
        y_m=arr(lambda p: p.y_m),
        frequency_hz=take_tracked([p.modes.frequency_hz for p in pts], idx),
        h=take_tracked([p.modes.h for p in pts], idx),
        axial_frequency_hz=arr(lambda p: p.modes.frequency_hz[p.axial_mode]),
        axial_h=arr(lambda p: p.modes.h[p.axial_mode]),
        mac=macs,
        failed_load_n=np.asarray(loads_n, float)[bad],
        failed_messages=tuple(messages[i] for i in bad),
        speed_rad_s=float(speed_rad_s),
    )
