"""Background work of the explorer: the shared cache of operating points, the worker queues
and the sweeps. Nothing here draws; every result comes from :mod:`explorer.compute`.

- :class:`PointCache`: operating points by (load, speed, force model), shared by every tab
  and by the sweeps; each key is computed once (a second asker waits for the first), and a
  failure is kept as a failed entry with its status and message, never raised at the asker.
- :class:`LatestQueue`: one thread running at most one job per owner, the latest submitted
  after its delay (debounce: a slider moved five times computes once).
- :class:`Background`: one thread for long jobs (Campbell, load sweeps) that yields to the
  interactive queue between steps (``checkpoint``), pauses while a new tab builds its scene
  (``pause_for``) and stops at once when cancelled.
- :class:`Sweeps`: the Campbell diagram and one load sweep per (speed, force model) that
  some tab needs, point by point through the cache: a failed load is marked and skipped,
  the continuation goes on from the last good point, and the sweep always finishes.

Threads only: the solver's kernels are numpy and release the GIL in their heavy parts.
"""

from __future__ import annotations

import math
import threading
import time
import traceback
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field

import numpy as np

from explorer import compute
from solver.status import SolverError, Status

LOAD_KEY_RESOLUTION_N = 1.0  # loads closer than this share a cache entry
SPEED_KEY_RESOLUTION_RAD_S = 1e-6
CACHE_MAX_ENTRIES = 512  # operating points kept (a few MB each at most)
JOIN_TIMEOUT_S = 5.0


class Cancelled(Exception):
    """A background job was cancelled (or the app is stopping)."""


@dataclass(frozen=True, order=True)
class PointKey:
    """What identifies an operating point: static axial load (N), speed (rad/s), force model."""

    load_n: float
    speed_rad_s: float
    force_model: str = compute.DEFAULT_FORCE_MODEL

    @classmethod
    def make(
        cls, load_n: float, speed_rad_s: float, force_model: str = compute.DEFAULT_FORCE_MODEL
    ):
        return cls(
            round(float(load_n) / LOAD_KEY_RESOLUTION_N) * LOAD_KEY_RESOLUTION_N,
            round(float(speed_rad_s) / SPEED_KEY_RESOLUTION_RAD_S) * SPEED_KEY_RESOLUTION_RAD_S,
            force_model,
        )

    @property
    def load_kn(self) -> float:
        return self.load_n / 1e3

    @property
    def speed_rpm(self) -> float:
        return self.speed_rad_s * 60.0 / (2.0 * math.pi)


@dataclass(frozen=True)
class PointResult:
    """One cache entry: the point (None when it failed), its status and message."""

    key: PointKey
    point: compute.OperatingPoint | None
    status: Status = Status.OK
    message: str = ""
    elapsed_s: float = 0.0
    error_type: str = ""  # the exception's class when the failure is not a solver outcome

    @property
    def ok(self) -> bool:
        return self.point is not None

    @property
    def outcome_text(self) -> str:
        """``no_root``, ``outside_domain``, … or the exception class (e.g. a missing file)."""
        return self.error_type or str(self.status)


def _failure(key: PointKey, exc: BaseException, elapsed_s: float) -> PointResult:
    if isinstance(exc, SolverError):
        return PointResult(key, None, exc.status, str(exc), elapsed_s)
    traceback.print_exception(exc)
    return PointResult(key, None, Status.NOT_CONVERGED, str(exc), elapsed_s, type(exc).__name__)


class PointCache:
    """Operating points by :class:`PointKey`, computed once each, shared by all tabs."""

    def __init__(self, am: compute.AppModel, max_entries: int = CACHE_MAX_ENTRIES) -> None:
        self.am = am
        self.max_entries = max_entries
        self._lock = threading.Condition()
        self._entries: dict[PointKey, PointResult] = {}
        self._in_flight: set[PointKey] = set()
        self.hits = 0
        self.computed = 0

    def get(self, key: PointKey) -> PointResult | None:
        with self._lock:
            return self._entries.get(key)

    def __len__(self) -> int:
        with self._lock:
            return len(self._entries)

    def nearest(self, key: PointKey) -> PointResult | None:
        """The successful entry at the same speed and force model nearest in load: the
        start of a continuation step."""
        with self._lock:
            same = [
                r for k, r in self._entries.items()
                if r.ok and k.speed_rad_s == key.speed_rad_s and k.force_model == key.force_model
            ]  # fmt: skip
        return min(same, key=lambda r: abs(r.key.load_n - key.load_n), default=None)

    def get_or_compute(
        self, key: PointKey, start: compute.OperatingPoint | None = None
    ) -> PointResult:
        """The entry for ``key``: cached, awaited from another thread computing it, or
        computed here (``compute.compute_point``; a failure becomes a failed entry)."""
        with self._lock:
            while key in self._in_flight:
                self._lock.wait()
            hit = self._entries.get(key)
            if hit is not None:
                self.hits += 1
                return hit
            self._in_flight.add(key)
        t0 = time.perf_counter()
        try:
            if start is None or not start.coupled:
                near = self.nearest(key)
                start = near.point if near is not None else None
            p = compute.compute_point(
                self.am, key.load_n, key.speed_rad_s, start if (start and start.coupled) else None,
                key.force_model,
            )  # fmt: skip
            res = PointResult(key, p, p.status, p.message, time.perf_counter() - t0)
        except Exception as exc:  # noqa: BLE001 - every failure becomes a marked entry
            res = _failure(key, exc, time.perf_counter() - t0)
        with self._lock:
            self._in_flight.discard(key)
            self._entries[key] = res
            self.computed += 1
            while len(self._entries) > self.max_entries:
                self._entries.pop(next(iter(self._entries)))
            self._lock.notify_all()
        return res


class LatestQueue:
    """One worker thread; per owner only the latest job is kept, run after its delay.

    ``submit(owner, fn, delay_s)`` replaces the owner's job that has not started yet.
    ``busy`` is set while any job is queued or running (the background yields to it)."""

    def __init__(self, name: str, stop: threading.Event) -> None:
        self._stop = stop
        self._cv = threading.Condition()
        self._jobs: dict[Hashable, tuple[float, Callable[[], None]]] = {}
        self._running: Hashable | None = None
        self.idle = threading.Event()
        self.idle.set()
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(self, owner: Hashable, fn: Callable[[], None], delay_s: float = 0.0) -> None:
        with self._cv:
            self._jobs[owner] = (time.monotonic() + delay_s, fn)
            self.idle.clear()
            self._cv.notify_all()

    def cancel(self, owner: Hashable) -> None:
        with self._cv:
            self._jobs.pop(owner, None)
            self._update_idle()

    def pending(self, owner: Hashable) -> bool:
        """True while the owner has a job queued or running."""
        with self._cv:
            return owner in self._jobs or self._running == owner

    def wait_owner(self, owner: Hashable, timeout: float) -> bool:
        t_end = time.monotonic() + timeout
        with self._cv:
            while owner in self._jobs or self._running == owner:
                left = t_end - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(min(left, 0.2))
        return True

    def _update_idle(self) -> None:
        if not self._jobs and self._running is None:
            self.idle.set()

    def _loop(self) -> None:
        while not self._stop.is_set():
            with self._cv:
                owner = fn = None
                while fn is None and not self._stop.is_set():
                    now = time.monotonic()
                    due = [(t, o) for o, (t, _) in self._jobs.items()]
                    if due:
                        t, o = min(due, key=lambda x: x[0])
                        if t <= now:
                            owner, (_, fn) = o, self._jobs.pop(o)
                            self._running = owner
                            break
                        self._cv.wait(t - now)
                    else:
                        self._cv.wait()  # nothing queued: sleep until a submit (no polling)
                if fn is None:
                    return
            try:
                fn()
            except Exception:  # noqa: BLE001 - a job reports its own failures; never lose the thread
                traceback.print_exc()
            finally:
                with self._cv:
                    self._running = None
                    self._update_idle()
                    self._cv.notify_all()

    def stop(self, timeout_s: float = JOIN_TIMEOUT_S) -> None:
        """Wake the worker (its ``stop`` event is set by the owner) and wait for the running
        job at most ``timeout_s``: the thread is a daemon, a job still running is abandoned."""
        with self._cv:
            self._cv.notify_all()
        self._thread.join(max(timeout_s, 0.0))


def guarded(fn: Callable[[], object], fail: Callable[[str], None]):
    """``fn()`` of a background job, its failure said rather than raised: an exception
    calls ``fail("Type: message")`` (shown in the page instead of a plot) and gives None; a
    cancel calls ``fail("cancelled")`` and goes on up (the job ends)."""
    try:
        return fn()
    except Cancelled:
        fail("cancelled")
        raise
    except Exception as exc:  # noqa: BLE001 - shown in the page instead of a plot
        traceback.print_exc()
        fail(f"{type(exc).__name__}: {exc}")
        return None


@dataclass
class BackgroundJob:
    """A long job for :class:`Background`: ``run(checkpoint)`` calls ``checkpoint()``
    between its steps (it raises :class:`Cancelled`)."""

    name: str
    run: Callable[[Callable[[], None]], None]
    cancelled: threading.Event = field(default_factory=threading.Event)
    done: threading.Event = field(default_factory=threading.Event)

    def cancel(self) -> None:
        self.cancelled.set()


class Background:
    """One thread running long jobs in order; between steps it waits while the interactive
    queue is busy (a tab's request goes first on a two-core machine) and stops a cancelled
    job at its next step."""

    def __init__(self, stop: threading.Event, yield_to: LatestQueue | None = None) -> None:
        self._stop = stop
        self._yield_to = yield_to
        self._cv = threading.Condition()
        self._queue: list[BackgroundJob] = []
        self.current: BackgroundJob | None = None
        self._resume_at = 0.0  # monotonic time before which no step starts (pause_for)
        self._thread = threading.Thread(target=self._loop, name="explorer-background", daemon=True)
        self._thread.start()

    def submit(self, job: BackgroundJob) -> BackgroundJob:
        with self._cv:
            self._queue.append(job)
            self._cv.notify_all()
        return job

    def idle(self) -> bool:
        with self._cv:
            return not self._queue and self.current is None

    def pause_for(self, seconds: float) -> None:
        """Start no new step for ``seconds`` (a tab that connects builds its scene first)."""
        with self._cv:
            self._resume_at = max(self._resume_at, time.monotonic() + seconds)

    def _checkpoint(self, job: BackgroundJob) -> Callable[[], None]:
        def check() -> None:
            while True:
                if job.cancelled.is_set() or self._stop.is_set():
                    raise Cancelled
                wait = self._resume_at - time.monotonic()
                if wait > 0:
                    self._stop.wait(min(wait, 0.2))
                    continue
                if self._yield_to is None or self._yield_to.idle.wait(0.2):
                    break
            if job.cancelled.is_set() or self._stop.is_set():
                raise Cancelled

        return check

    def _loop(self) -> None:
        while not self._stop.is_set():
            with self._cv:
                while not self._queue and not self._stop.is_set():
                    self._cv.wait()
                if self._stop.is_set():
                    return
                job = self.current = self._queue.pop(0)
            try:
                if not job.cancelled.is_set():
                    job.run(self._checkpoint(job))
            except Cancelled:
                pass
            except Exception:  # noqa: BLE001 - the job records its own failure
                traceback.print_exc()
            finally:
                job.done.set()
                with self._cv:
                    self.current = None
                    self._cv.notify_all()

    def stop(self, timeout_s: float = JOIN_TIMEOUT_S) -> None:
        """Cancel the queued and the running job; wait for it at most ``timeout_s``."""
        with self._cv:
            for j in self._queue:
                j.cancel()
            if self.current is not None:
                self.current.cancel()
            self._cv.notify_all()
        self._thread.join(max(timeout_s, 0.0))


# ------------------------------------------------------------------------------- sweeps


@dataclass
class CampbellState:
    """The Campbell sweep (thrust-free, all speeds): progress, then the result or an error."""

    n_speeds: int
    done_speeds: int = 0
    result: object | None = None  # solver.linear.campbell.CampbellResult
    error: str = ""
    finished: bool = False


@dataclass
class LoadSweepState:
    """One load sweep at a speed and force model: per load the cache entry (None until
    computed); ``view`` once finished (what the plots draw)."""

    speed_rad_s: float
    force_model: str
    loads_n: np.ndarray
    results: list[PointResult | None]
    view: compute.SweepView | None = None
    error: str = ""
    finished: bool = False
    cancelled: bool = False
    job: BackgroundJob | None = field(default=None, repr=False)

    @property
    def n_done(self) -> int:
        return sum(r is not None for r in self.results)

    @property
    def failed(self) -> list[PointResult]:
        return [r for r in self.results if r is not None and not r.ok]


SweepListener = Callable[[object], None]  # called with a CampbellState or LoadSweepState


class Sweeps:
    """The Campbell diagram (once) and the load sweeps that tabs need, in the background."""

    def __init__(
        self,
        am: compute.AppModel,
        cache: PointCache,
        background: Background,
        *,
        sweep_points: int,
        campbell_speeds: int,
    ) -> None:
        self.am = am
        self.cache = cache
        self.background = background
        self.sweep_points = sweep_points if am.coupled else 0
        self._lock = threading.RLock()
        self._listeners: list[SweepListener] = []
        self._loads: dict[tuple[float, str], LoadSweepState] = {}
        self._wanted: dict[tuple[float, str], set[Hashable]] = {}
        self.campbell = CampbellState(campbell_speeds)
        if campbell_speeds > 0:
            background.submit(BackgroundJob("campbell", self._run_campbell))
        else:
            self.campbell.finished = True

    # listeners ------------------------------------------------------------------------

    def subscribe(self, fn: SweepListener) -> None:
        with self._lock:
            self._listeners.append(fn)

    def unsubscribe(self, fn: SweepListener) -> None:
        with self._lock:
            if fn in self._listeners:
                self._listeners.remove(fn)

    def _notify(self, state: object) -> None:
        """Tell every listener (never with this object's lock held: listeners take their own)."""
        with self._lock:
            listeners = list(self._listeners)
        for fn in listeners:
            try:
                fn(state)
            except Exception:  # noqa: BLE001 - a listener's failure must not stop the sweep
                traceback.print_exc()

    # campbell -------------------------------------------------------------------------

    def _run_campbell(self, checkpoint: Callable[[], None]) -> None:
        st = self.campbell

        def progress(i: int, n: int) -> None:
            st.done_speeds = i
            self._notify(st)
            checkpoint()

        def fail(msg: str) -> None:
            st.error = msg

        try:
            checkpoint()
            st.result = guarded(
                lambda: compute.compute_campbell(self.am, st.n_speeds, progress), fail
            )
        finally:
            st.finished = True
            self._notify(st)

    # load sweeps ----------------------------------------------------------------------

    def load_sweep(self, speed_rad_s: float, force_model: str) -> LoadSweepState | None:
        with self._lock:
            return self._loads.get((PointKey.make(0.0, speed_rad_s).speed_rad_s, force_model))

    def want(self, owner: Hashable, speed_rad_s: float, force_model: str) -> LoadSweepState | None:
        """Ask for the load sweep at this speed (and force model) on behalf of ``owner``;
        the owner's previous wish is released (a sweep nobody wants any more is cancelled)."""
        if not self.sweep_points:
            return None
        key = (PointKey.make(0.0, speed_rad_s).speed_rad_s, force_model)
        with self._lock:
            self.release(owner, keep=key)
            self._wanted.setdefault(key, set()).add(owner)
            st = self._loads.get(key)
            if st is None or st.cancelled:
                loads = compute.sweep_loads(self.sweep_points)
                st = LoadSweepState(key[0], force_model, loads, [None] * loads.size)
                st.job = BackgroundJob(
                    f"load sweep {key[0]:.3f} rad/s", lambda cp, st=st: self._run_load_sweep(st, cp)
                )
                self._loads[key] = st
                self.background.submit(st.job)
        self._notify(st)
        return st

    def release(self, owner: Hashable, keep: tuple[float, str] | None = None) -> None:
        """Drop the owner's wishes (but ``keep``); cancel unfinished sweeps nobody wants."""
        with self._lock:
            for key, owners in list(self._wanted.items()):
                if key == keep:
                    continue
                owners.discard(owner)
                st = self._loads.get(key)
                if not owners and st is not None and not st.finished:
                    st.cancelled = True
                    if st.job is not None:
                        st.job.cancel()
                    del self._loads[key]

    def _run_load_sweep(self, st: LoadSweepState, checkpoint: Callable[[], None]) -> None:
        paths = compute.continuation_paths(st.loads_n)
        try:
            for b, path in enumerate(paths):
                # the second branch continues from the first point of the first (nearest 0)
                first = st.results[paths[0][0]] if b > 0 else None
                prev = first.point if (first is not None and first.ok) else None
                for i in path:
                    checkpoint()
                    key = PointKey.make(st.loads_n[i], st.speed_rad_s, st.force_model)
                    res = self.cache.get_or_compute(key, prev)
                    st.results[i] = res
                    if res.ok:
                        prev = res.point  # a failed load is skipped: go on from the last good
                    self._notify(st)
            pts = [r.point if (r is not None and r.ok) else None for r in st.results]
            msgs = [r.message if r is not None else "" for r in st.results]
            st.view = compute.sweep_view(st.loads_n, pts, msgs, st.speed_rad_s)
        except Cancelled:
            st.cancelled = True
            raise
        except Exception as exc:  # noqa: BLE001 - the plots say so instead of waiting forever
            traceback.print_exc()
            st.error = f"{type(exc).__name__}: {exc}"
        finally:
            st.finished = True
            self._notify(st)

    def idle(self) -> bool:
        return self.background.idle()
