"""Simulations in the explorer: a tab's run settings and the run itself, in the background.

The engine is ``ssv simulate``'s: :func:`solver.transient.simulate` (coupled static
equilibrium with the chosen force model, Craig–Bampton operator ``cb:40``, the exponential
integrator ``etd4i``, record in the ``ssv-time-history`` format). This module only turns
the panel's inputs into its arguments and runs it off the event loop:

- :class:`RunSettings`: what a tab asks for (force model, excitations, duration, thrust
  damping) at its operating point; :meth:`RunSettings.validate` names a bad field and what
  was expected; :meth:`RunSettings.excitations` builds the excitations as
  :mod:`solver.cli.simulate` does (same seeds), the unbalances scaled by
  :class:`ScaledUnbalance` (the model's unbalances × a factor, same phases);
- :func:`force_model_for`: the force model of a run (built once per name, damping option,
  speed and — for ``linear`` — the load it is linearized at);
- :class:`SimRun`: one run (settings, simulated time reached, result, outcome text);
- :class:`Simulator`: a tab's runs on the shared simulation queue
  (:class:`explorer.jobs.LatestQueue`: one worker for every tab, the latest request per tab),
  cancellable (``threading.Event`` handed to ``simulate(cancel=...)``: the run ends
  ``INTERRUPTED`` and keeps its record up to that time);
- :func:`reynolds_rate`: the measured time of one Reynolds film evaluation, from which the
  panel estimates a Reynolds run's duration (:func:`estimate_wall_s`).

Nothing here draws; :mod:`explorer.playback` plays the record in the scene and
:mod:`explorer.run_panels` shows the controls and plots.
"""

from __future__ import annotations

import inspect
import math
import threading
import time
import traceback
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field, replace

import numpy as np

from explorer.jobs import LatestQueue
from solver.status import Status

# name -> label in the panel (solver.forces.FORCE_MODELS, in the order of the issue)
FORCE_MODEL_LABELS = {
    "linear": "Linear",
    "interpolator": "Interpolator",
    "ann": "ANN",
    "similarity": "Similarity",
    "reynolds": "Reynolds",
}
DEFAULT_RUN_FORCE_MODEL = "similarity"
DURATION_RANGE_S = (0.02, 20.0)  # shortest / longest run offered
DEFAULT_DURATION_S = 0.5
DEFAULT_START_S = 0.05  # excitations (sine, noise) switch on here (SPEC §8 uses 0.5 / 1 s)
UNBALANCE_SCALE_RANGE = (0.0, 10.0)
REYNOLDS_RATE_SAMPLES = 4  # film evaluations timed for the Reynolds estimate
PROGRESS_PERIOD_S = 0.1  # at most this often the panel hears of progress
RUN_JOIN_S = 10.0


# ------------------------------------------------------------------------ excitations


@dataclass(frozen=True)
class ScaledUnbalance:
    """The model's unbalances (:class:`solver.transient.Unbalance`) times ``scale``: the
    same rotating loads ``me Ω²`` and phases, each amplitude multiplied (0 switches them
    off but keeps the channels). Duck-typed like the solver's excitations."""

    scale: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.scale) and self.scale >= 0):
            raise ValueError(f"unbalance scale must be finite and >= 0, got {self.scale}")

    def loads(self, model, dofs, speed_rad_s: float, duration_s: float):
        from solver.transient import Unbalance
        from solver.transient.excitations import Load

        s = float(self.scale)
        return tuple(
            Load(ld.name, ld.vector, lambda t, f=ld.signal: s * f(t), ld.unit, ld.offset)
            for ld in Unbalance().loads(model, dofs, speed_rad_s, duration_s)
        )

    def excitation_hz(self, speed_rad_s: float) -> dict[str, float]:
        return {"unbalance": speed_rad_s / (2 * math.pi)}

    def describe(self) -> str:
        return "unbalance (model)" if self.scale == 1.0 else f"unbalance (model) x{self.scale:g}"


@dataclass(frozen=True)
class RunSettings:
    """One run as a tab asks for it. SI units (the panel converts kN)."""

    load_n: float
    speed_rad_s: float
    force_model: str = DEFAULT_RUN_FORCE_MODEL
    duration_s: float = DEFAULT_DURATION_S
    unbalance: bool = True
    unbalance_scale: float = 1.0
    axial_sine_n: float = 0.0  # amplitude (0: off)
    axial_sine_hz: float = 25.0
    axial_noise_n: float = 0.0  # RMS (0: off)
    radial_noise_station: str = ""
    radial_noise_n: float = 0.0  # RMS of u and of w (0: off)
    start_s: float = DEFAULT_START_S
    thrust_damping: bool = True
    seed: int = 0

    def validate(self, stations: tuple[str, ...] = ()) -> RunSettings:
        """Self, or ``ValueError`` naming the field, its value and what was expected."""
        lo, hi = DURATION_RANGE_S
        checks = [
            ("force_model", self.force_model in FORCE_MODEL_LABELS,
             f"one of {', '.join(FORCE_MODEL_LABELS)}"),
            ("duration_s", math.isfinite(self.duration_s) and lo <= self.duration_s <= hi,
             f"{lo:g} to {hi:g} s"),
            ("unbalance_scale", math.isfinite(self.unbalance_scale)
             and UNBALANCE_SCALE_RANGE[0] <= self.unbalance_scale <= UNBALANCE_SCALE_RANGE[1],
             f"{UNBALANCE_SCALE_RANGE[0]:g} to {UNBALANCE_SCALE_RANGE[1]:g}"),
            ("axial_sine_n", math.isfinite(self.axial_sine_n) and self.axial_sine_n >= 0,
             "an amplitude >= 0 N"),
            ("axial_sine_hz", not self.axial_sine_n or (math.isfinite(self.axial_sine_hz)
                                                        and self.axial_sine_hz > 0),
             "a frequency > 0 Hz"),
            ("axial_noise_n", math.isfinite(self.axial_noise_n) and self.axial_noise_n >= 0,
             "an RMS >= 0 N"),
            ("radial_noise_n", math.isfinite(self.radial_noise_n) and self.radial_noise_n >= 0,
             "an RMS >= 0 N"),
            ("radial_noise_station", not self.radial_noise_n
             or (self.radial_noise_station in stations if stations else
                 bool(self.radial_noise_station)),
             f"one of {', '.join(stations)}" if stations else "a station name"),
            ("start_s", math.isfinite(self.start_s) and 0 <= self.start_s < self.duration_s,
             f"0 <= start < duration ({self.duration_s:g} s)"),
        ]  # fmt: skip
        for name, ok, expected in checks:
            if not ok:
                raise ValueError(f"{name} = {getattr(self, name)!r}: expected {expected}")
        return self

    def excitations(self) -> list:
        """The excitations, as ``ssv simulate`` builds them (noise seeds: axial ``seed``,
        radial ``seed + 1``)."""
        from solver.transient import AxialSine, Noise

        out: list = []
        if self.unbalance:
            out.append(ScaledUnbalance(self.unbalance_scale))
        if self.axial_sine_n > 0:
            out.append(AxialSine(self.axial_sine_n, self.axial_sine_hz, self.start_s))
        if self.axial_noise_n > 0:
            out.append(Noise(self.axial_noise_n, self.start_s, seed=self.seed))
        if self.radial_noise_n > 0:
            out.append(Noise(self.radial_noise_n, self.start_s,
                             station=self.radial_noise_station, seed=self.seed + 1))  # fmt: skip
        return out

    def describe(self) -> str:
        """One line: point, model, excitations, duration (captions, status)."""
        rpm = self.speed_rad_s * 60 / (2 * math.pi)
        exc = "; ".join(e.describe() for e in self.excitations()) or "no excitation"
        damp = "" if self.thrust_damping else ", no thrust damping"
        return (f"{self.load_n / 1e3:.0f} kN, {rpm:.0f} rpm, "
                f"{FORCE_MODEL_LABELS.get(self.force_model, self.force_model)}{damp}, "
                f"{self.duration_s:g} s: {exc}")  # fmt: skip


# ------------------------------------------------------------------------ force models

_MODELS: dict[tuple, object] = {}
_MODELS_LOCK = threading.Lock()


def force_model_for(spec, name: str, *, speed_rad_s: float, load_n: float, damping: bool = True):
    """The thrust-force model of a run (:func:`solver.forces.make_force_model`, options of
    :func:`solver.transient.force_model_options`), built once per (bearing, name, damping,
    speed, and for ``linear`` the load it is linearized at) and shared by every tab.
    A model that cannot switch its damping off raises ``ValueError`` saying so."""
    from solver.forces import make_force_model
    from solver.transient import force_model_options

    options = force_model_options(name, damping=damping)
    key = (id(spec), name, bool(damping), round(float(speed_rad_s), 6),
           round(float(load_n)) if name == "linear" else None)  # fmt: skip
    with _MODELS_LOCK:
        if key not in _MODELS:
            _MODELS[key] = make_force_model(name, spec, speed_rad_s=speed_rad_s, load_n=load_n,
                                            **options)  # fmt: skip
        return _MODELS[key]


_RATES: dict[tuple, float] = {}


def reynolds_rate(spec, state: np.ndarray, speed_rad_s: float) -> float:
    """Measured wall seconds of one Reynolds film evaluation near ``state`` (y, θ, ψ, …):
    the median of :data:`REYNOLDS_RATE_SAMPLES` evaluations at small velocity perturbations
    (cached per bearing and speed)."""
    key = (id(spec), round(float(speed_rad_s), 6))
    if key in _RATES:
        return _RATES[key]
    fm = force_model_for(spec, "reynolds", speed_rad_s=speed_rad_s, load_n=0.0)
    s = np.zeros(6)
    s[: min(6, len(state))] = np.asarray(state, float)[:6]
    times = []
    for k in range(REYNOLDS_RATE_SAMPLES):
        x = s.copy()
        x[3] += 1e-5 * k  # a different squeeze velocity each time (no cached answer)
        t0 = time.perf_counter()
        fm.evaluate(x, speed_rad_s)
        times.append(time.perf_counter() - t0)
    _RATES[key] = float(np.median(times))
    return _RATES[key]


def evaluations_per_second() -> float:
    """Film evaluations per simulated second of a Reynolds run: one per step of the fixed
    step ``h`` (:func:`solver.transient.simulate.integrate`) plus a central-difference film
    Jacobian (12 evaluations) every ``JACOBIAN_EVERY`` steps."""
    import importlib

    sim = importlib.import_module("solver.transient.simulate")  # the module, not the function
    stride = max(1, math.ceil(1.0 / (sim.OUTPUT_HZ * sim.MAX_STEP_S) * (1 - 1e-12)))
    h = 1.0 / (sim.OUTPUT_HZ * stride)
    return (1.0 + 12.0 / sim.JACOBIAN_EVERY) / h


def estimate_wall_s(rate_s: float, duration_s: float) -> float:
    """Estimated wall time of a Reynolds run of ``duration_s`` at ``rate_s`` per evaluation."""
    return rate_s * evaluations_per_second() * duration_s


def duration_text(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


# ------------------------------------------------------------------------------- runs


@dataclass
class SimRun:
    """One run of a tab: its settings, how far it got, its result and outcome."""

    number: int
    settings: RunSettings
    state: str = "queued"  # queued, running, done
    t_s: float = 0.0  # simulated time reached
    result: object | None = None  # solver.transient.SimulationResult
    error: str = ""  # an exception that is not a solver outcome (bad settings, …)
    wall_s: float = 0.0
    cpu_s: float = 0.0
    t_started: float = math.nan  # perf_counter when the worker began it (queue wait before)
    cancel: threading.Event = field(default_factory=threading.Event, repr=False)
    done: threading.Event = field(default_factory=threading.Event, repr=False)

    @property
    def record(self):
        return None if self.result is None else self.result.record

    @property
    def status(self) -> Status | None:
        if self.result is not None:
            return self.result.status
        return Status.INTERRUPTED if (self.done.is_set() and self.cancel.is_set()) else None

    @property
    def progress(self) -> float:
        """Share of the simulated time done, 0–1."""
        return min(max(self.t_s / self.settings.duration_s, 0.0), 1.0)

    def outcome_text(self) -> str:
        """What the panel says: queued, running (t of T), ok, stopped with its message, or
        cancelled (with the time reached)."""
        d = self.settings.duration_s
        if self.state == "queued":
            return f"run {self.number}: queued"
        if self.state == "running":
            what = "cancelling" if self.cancel.is_set() else "running"
            return f"run {self.number}: {what}, {self.t_s:.3f} of {d:g} s simulated"
        if self.error:
            return f"run {self.number}: failed: {self.error}"
        res = self.result
        if res is None:
            return f"run {self.number}: cancelled before it started"
        n = 0 if res.record is None else res.record.time_s.size
        kept = f"; record {n} samples" if n else "; no record"
        if res.status is Status.OK:
            return (f"run {self.number}: ok, {res.message} in {self.wall_s:.1f} s "
                    f"({n} samples)")  # fmt: skip
        if res.status is Status.INTERRUPTED:
            return f"run {self.number}: cancelled: {res.message}{kept}"
        return f"run {self.number}: stopped ({res.status}): {res.message}{kept}"


def _has_cancel() -> bool:
    from solver.transient import simulate

    return "cancel" in inspect.signature(simulate).parameters


class Simulator:
    """A tab's simulations on the shared queue (one worker for all tabs, latest per tab).

    ``start(settings)`` returns the :class:`SimRun` at once; the run goes through
    ``queue`` under ``owner``. ``listener(run)`` hears of progress (at most every
    :data:`PROGRESS_PERIOD_S`) and of the end. ``cancel()`` stops the running run at its
    next step (``INTERRUPTED``, record kept) or drops a queued one."""

    def __init__(self, am, queue: LatestQueue, owner: Hashable,
                 listener: Callable[[SimRun], None] | None = None) -> None:  # fmt: skip
        self.am = am
        self.queue = queue
        self.owner = owner
        self.listener = listener
        self.runs: list[SimRun] = []
        self._lock = threading.Lock()
        self._count = 0

    @property
    def current(self) -> SimRun | None:
        with self._lock:
            return self.runs[-1] if self.runs else None

    @property
    def previous(self) -> SimRun | None:
        """The last finished run with a record before the current one (for comparison)."""
        with self._lock:
            done = [r for r in self.runs[:-1] if r.record is not None]
        return done[-1] if done else None

    def stations(self) -> tuple[str, ...]:
        """Station names a radial noise can act on: bearings, then the other stations."""
        rotor = self.am.rotor
        names = [b.name for b in rotor.bearings]
        names += [s for s in rotor.stations if s not in names and s != "thrust"]
        return tuple(names)

    def start(self, settings: RunSettings) -> SimRun:
        """Queue a run (the current one is cancelled first). Bad settings raise here."""
        if self.am.machine is None:
            raise ValueError("this model has no thrust bearing: nothing to simulate")
        settings.validate(self.stations())
        self.cancel()
        with self._lock:
            self._count += 1
            run = SimRun(self._count, settings)
            self.runs = [r for r in self.runs if r.record is not None][-1:] + [run]
        self.queue.submit(self.owner, lambda: self._run(run))
        self._tell(run)
        return run

    def cancel(self) -> None:
        """Stop the current run (running: at its next step; queued: dropped)."""
        run = self.current
        if run is None or run.done.is_set():
            return
        run.cancel.set()
        if run.state == "queued":
            self.queue.cancel(self.owner)
            run.state = "done"
            run.done.set()
            self._tell(run)

    def wait(self, timeout: float = 600.0) -> SimRun | None:
        run = self.current
        if run is not None:
            run.done.wait(timeout)
        return run

    def _tell(self, run: SimRun) -> None:
        if self.listener is not None:
            try:
                self.listener(run)
            except Exception:  # noqa: BLE001 - a listener's failure must not stop the run
                traceback.print_exc()

    def _run(self, run: SimRun) -> None:
        from solver.transient import simulate

        if run.cancel.is_set():
            run.state = "done"
            run.done.set()
            self._tell(run)
            return
        st = run.settings
        run.t_started = time.perf_counter()
        run.state = "running"
        self._tell(run)
        last = [0.0]

        def progress(t_s: float) -> None:
            run.t_s = float(t_s)
            now = time.monotonic()
            if now - last[0] >= PROGRESS_PERIOD_S:
                last[0] = now
                self._tell(run)
            if not use_cancel and run.cancel.is_set():
                raise KeyboardInterrupt  # the integrators keep the record (INTERRUPTED)

        use_cancel = _has_cancel()
        extra = {"cancel": run.cancel} if use_cancel else {}
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            fm = force_model_for(self.am.thrust, st.force_model, speed_rad_s=st.speed_rad_s,
                                 load_n=st.load_n, damping=st.thrust_damping)  # fmt: skip
            run.result = simulate(
                self.am.machine, st.load_n, st.duration_s, force_model=fm, reduction="cb:40",
                excitations=st.excitations(), speed_rad_s=st.speed_rad_s, progress=progress,
                metadata={"thrust_damping": st.thrust_damping, "explorer_run": run.number,
                          "settings": st.describe()},
                **extra,
            )  # fmt: skip
            run.t_s = float(run.result.t_final_s)
        except Exception as exc:  # noqa: BLE001 - shown in the panel, the tab goes on
            traceback.print_exc()
            run.error = f"{type(exc).__name__}: {exc}"
        finally:
            run.wall_s = time.perf_counter() - t0
            run.cpu_s = time.process_time() - c0
            run.state = "done"
            run.done.set()
        self._tell(run)


def settings_with(s: RunSettings, **changes) -> RunSettings:
    return replace(s, **changes)


__all__ = [
    "FORCE_MODEL_LABELS",
    "RunSettings",
    "ScaledUnbalance",
    "SimRun",
    "Simulator",
    "estimate_wall_s",
    "force_model_for",
    "reynolds_rate",
]
