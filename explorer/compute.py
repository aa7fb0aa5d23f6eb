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
# the surrogate shown first while a Reynolds point computes (fast_force_model): at -100 kN on
# the W501D its collar position is within 0.1 nm and its axial frequency within 0.02 Hz of
# Reynolds (docs/interpolator.md has its accuracy over the domain); outside its domain the
# tab waits for the Reynolds point instead
FAST_FORCE_MODELS = ("interpolator", "similarity")  # the first whose shipped file loads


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


_FAST: dict[int, str | None] = {}


def fast_force_model(am: AppModel, name: str) -> str | None:
    """The surrogate that answers first when a tab asks for the Reynolds film (``name`` ==
    ``reynolds``): its point is shown at once, marked, and replaced when the Reynolds point
    is done. The first of ``FAST_FORCE_MODELS`` that loads for the model's bearing (loaded
    once); None when ``name`` is already fast, no surrogate loads, or the model has no
    thrust bearing."""
    if not am.coupled or name != DEFAULT_FORCE_MODEL:
        return None
    key = id(am.thrust)
    if key not in _FAST:
        found = None
        for cand in FAST_FORCE_MODELS:
            try:
                force_model(am, cand)
            except Exception as exc:  # noqa: BLE001 - a missing/old file: try the next one
                print(f"explorer: fast force model {cand!r} unavailable: {exc}")
                continue
            found = cand
            break
        _FAST[key] = found
    return _FAST[key]


_CONTEXTS: dict[int, Any] = {}


def hinged_context(am: AppModel):
    """The rotor's hinged static factorization (:func:`solver.coupled.equilibrium.
    hinged_context`), built once per model: it does not depend on load or speed and is the
    largest share of a surrogate point's time when rebuilt per point."""
    from solver.coupled.equilibrium import hinged_context as build

    with _FORCE_MODELS_LOCK:
        ctx = _CONTEXTS.get(id(am.machine))
    if ctx is None:
        ctx = build(am.machine)
        with _FORCE_MODELS_LOCK:
            _CONTEXTS[id(am.machine)] = ctx
    return ctx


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
        context=hinged_context(am) if am.coupled else None,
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


# ---------------------------------------------------------------------- linear responses

UNBALANCE_SPEEDS = 121  # speeds of the unbalance response (Campbell's speed range)
FRF_POINTS = 600  # frequencies of the axial FRF
FRF_FMAX_FACTOR = 2.5  # the axial FRF up to this multiple of the axial mode's frequency
CRITICAL_ORDERS = (1.0, 2.0)  # the order lines whose crossings are critical speeds


def bearing_stations(rotor: RotorModel) -> list[tuple[str, int]]:
    """(name, node) of every journal bearing: where the unbalance response is shown."""
    return [(b.name, b.node) for b in rotor.bearings]


def compute_unbalance(am: AppModel, n_speeds: int = UNBALANCE_SPEEDS,
                      progress: Callable[[int, int], None] | None = None):  # fmt: skip
    """Steady 1X response of the thrust-free rotor to the model's unbalances over the
    Campbell speed range plus the operating speed (:func:`solver.linear.harmonic.
    unbalance_response`, direct solve). ``ValueError`` when the model has no unbalance."""
    from solver.linear.harmonic import unbalance_response

    if not am.rotor.unbalances:
        raise ValueError(f"{am.rotor.source}: the model defines no unbalances")
    speeds = np.union1d(campbell_speeds(am.rotor, n_speeds), [am.rotor.speed_rad_s])
    return unbalance_response(am.rotor, speeds, progress=progress)


@dataclass(frozen=True)
class AxialFRF:
    """Receptances of the coupled point to a harmonic axial force on the rotor: ``h``
    (3, n_f) = (y/F_y [m/N], θ/F_y, ψ/F_y [rad/N] at the collar) at ``freq_hz``."""

    freq_hz: np.ndarray
    h: np.ndarray
    labels: tuple[str, ...]
    axial_mode_hz: float
    load_n: float
    speed_rad_s: float


def compute_axial_frf(am: AppModel, p: OperatingPoint, n: int = FRF_POINTS) -> AxialFRF:
    """The axial FRF of a coupled operating point (its system: rotor, journals and the
    thrust film's K, C at the equilibrium; :func:`solver.linear.harmonic.frf`), from
    ~0 to ``FRF_FMAX_FACTOR`` × the axial mode's frequency."""
    from solver.fe.assembly import parse_dof
    from solver.linear.harmonic import frf

    if not p.coupled or p.system is None:
        raise ValueError("the axial FRF needs a coupled operating point (thrust film)")
    f_ax = float(p.modes.frequency_hz[p.axial_mode]) if p.modes is not None else 50.0
    fmax = FRF_FMAX_FACTOR * max(f_ax, 1.0)
    f = np.linspace(fmax / n, fmax, n)
    c = am.rotor.collar_node
    outs = [parse_dof(am.rotor, t) for t in ("axial", f"theta@{c}", f"psi@{c}")]
    r = frf(p.system, outs[0], outs, f)
    return AxialFRF(f, r.H.T.copy(), ("y/F_y [m/N]", "θ/F_y [rad/N]", "ψ/F_y [rad/N]"), f_ax,
                    p.load_n, p.speed_rad_s)  # fmt: skip


def critical_speeds(c: CampbellResult, speed_rad_s: float,
                    orders: Sequence[float] = CRITICAL_ORDERS) -> list[dict]:  # fmt: skip
    """Critical speeds of a Campbell diagram: every speed where a track's damped frequency
    crosses an order line (``solver.linear.campbell.crossings``, linear between the
    computed speeds), with the track's damping and whirl there and the separation margin
    ``100 (N_c - N_op) / N_op`` % from the operating speed (API 684 sign: negative below).
    Rows sorted by speed."""
    from solver.linear.campbell import crossings

    rows = []
    sp = c.speed_rad_s
    for j in range(c.frequency_hz.shape[1]):
        for o in orders:
            for s in crossings(sp, c.frequency_hz[:, j], o):
                k = int(np.clip(np.searchsorted(sp, s), 1, sp.size - 1))
                t = (s - sp[k - 1]) / (sp[k] - sp[k - 1])
                h = (1 - t) * c.h[k - 1, j] + t * c.h[k, j]
                near = k if t >= 0.5 else k - 1
                whirl = c.whirl_class[near][j] if c.whirl_class else (
                    "forward" if c.whirl[near, j] > 0 else "backward"
                )  # fmt: skip
                rows.append({
                    "order": float(o), "track": j + 1, "speed_rad_s": float(s),
                    "frequency_hz": float(o * s / (2 * np.pi)), "h": float(h), "whirl": whirl,
                    "margin_pct": float(100.0 * (s - speed_rad_s) / speed_rad_s),
                })  # fmt: skip
    return sorted(rows, key=lambda r: r["speed_rad_s"])


def critical_speed_markdown(rows: Sequence[dict], speed_rad_s: float) -> str:
    """The critical-speed table as the page shows it (rpm, Hz, %)."""
    rpm = 60.0 / (2 * np.pi)
    if not rows:
        return (
            f"No mode crosses the 1X or 2X line between the Campbell speeds "
            f"(operating speed {speed_rad_s * rpm:.0f} rpm)."
        )
    lines = [
        f"**Critical speeds** (separation margin from {speed_rad_s * rpm:.0f} rpm)",
        "",
        "| order | mode | speed [rpm] | f [Hz] | whirl | h | margin |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['order']:g}X | {r['track']} | {r['speed_rad_s'] * rpm:.0f} | "
            f"{r['frequency_hz']:.2f} | {r['whirl']} | {r['h']:.3f} | {r['margin_pct']:+.1f} % |"
        )
    return "\n".join(lines)
