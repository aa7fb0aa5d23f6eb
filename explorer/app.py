"""The explorer app: one viser server, one session per browser tab, shared background work.

:class:`ExplorerApp` only composes the parts:

- :mod:`explorer.jobs` — the cache of operating points by (load, speed, force model), the
  compute queue (tab requests, debounced, latest wins per tab), the plot queue and the
  background thread (Campbell, load sweeps) that yields to the compute queue;
- :mod:`explorer.session` — a tab's state, built on connect (``client.scene``,
  ``client.gui``) and dropped on disconnect;
- :mod:`explorer.scene`, :mod:`explorer.panels`, :mod:`explorer.export` — what a tab
  draws, shows and downloads; :mod:`explorer.animation` — the frame clock (asleep while no
  tab plays).

Threads: viser runs its own event loop; GUI callbacks run in viser's thread pool and only
record requests; nothing long ever runs on the event loop, so the page never freezes.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from pathlib import Path

from explorer import compute, export, jobs, plots
from explorer.animation import FRAME_RATE_HZ, Animator
from explorer.geometry import MachineGeometry, build_geometry
from explorer.jobs import Background, LatestQueue, PointCache, PointKey, PointResult, Sweeps
from explorer.linear_panels import LinearResponses
from explorer.panels import RPM
from explorer.scene import apply_camera, machine_camera
from explorer.session import Session, Shared

HEADLESS_SESSION_IDS = 1_000_000  # ids of sessions without a browser start here
CONNECT_GRACE_S = 5.0  # background sweeps start no new point this long after a tab connects


class ExplorerApp:
    """The explorer on one model. ``ExplorerApp(path, port=0)`` starts serving at once."""

    def __init__(
        self,
        model_path: str | Path,
        host: str = "127.0.0.1",
        port: int = 8080,
        *,
        export_dir: str | Path = "explorer-export",
        sweep_points: int = compute.SWEEP_POINTS,
        campbell_speeds: int = compute.CAMPBELL_SPEEDS,
        frame_rate_hz: float = FRAME_RATE_HZ,
        verbose: bool = False,
    ) -> None:
        self.am = compute.load_app_model(model_path)  # ModelError before any server starts
        self.geom: MachineGeometry = build_geometry(self.am.rotor, self.am.thrust)
        self._stop = threading.Event()
        self.cache = PointCache(self.am)
        self.compute_queue = LatestQueue("explorer-compute", self._stop)
        self.plot_queue = LatestQueue("explorer-plots", self._stop)
        self.sim_queue = LatestQueue("explorer-simulate", self._stop)  # explorer.run_panels
        self.refine_queue = LatestQueue("explorer-refine", self._stop)  # Reynolds after preview
        self.background = Background(self._stop, yield_to=self.compute_queue)
        self.animator = Animator(self._stop, frame_rate_hz)
        self.exporter = export.Exporter(export_dir)
        rotor = self.am.rotor
        sp = compute.campbell_speeds(rotor, 2) * RPM
        speed_rpm = float(round(rotor.speed_rad_s * RPM))
        self.default_key = PointKey.make(0.0, speed_rpm / RPM)
        # the thrust-free modes first (a fraction of a second): a tab is live at once
        t0 = time.perf_counter()
        free = compute.compute_point(_thrust_free(self.am), 0.0, self.default_key.speed_rad_s)
        initial = PointResult(self.default_key, free, elapsed_s=time.perf_counter() - t0)
        if not self.am.coupled:
            initial = self.cache.get_or_compute(self.default_key)  # the real point, cached
        self.sweeps = Sweeps(
            self.am, self.cache, self.background,
            sweep_points=sweep_points, campbell_speeds=campbell_speeds,
        )  # fmt: skip
        self.linear = LinearResponses(self.am, self.background)  # after Campbell, before sweeps
        if self.am.coupled:  # load the preview surrogate before the first load change
            self.refine_queue.submit("warm", lambda: compute.fast_force_model(self.am, "reynolds"))
        self.shared = Shared(
            am=self.am, geom=self.geom, cache=self.cache, compute_queue=self.compute_queue,
            plot_queue=self.plot_queue, sweeps=self.sweeps, exporter=self.exporter,
            renders=plots.RenderCache(), animator=self.animator, initial=initial,
            initial_is_placeholder=self.am.coupled,
            speed_range_rpm=(10.0 * math.ceil(sp[0] / 10), 10.0 * math.floor(sp[-1] / 10)),
            default_speed_rpm=speed_rpm,
            placeholder_image=plots.to_array(plots.placeholder_figure("", "computing …")),
            sim_queue=self.sim_queue, refine_queue=self.refine_queue, linear=self.linear,
        )  # fmt: skip
        if self.am.coupled:  # the default point before any tab asks for it
            self.compute_queue.submit("app", lambda: self.cache.get_or_compute(self.default_key))
            self.sweeps.want("app", self.default_key.speed_rad_s, compute.DEFAULT_FORCE_MODEL)
        self.sessions: dict[int, Session] = {}
        self._sessions_lock = threading.Lock()
        self._headless_ids = itertools.count(HEADLESS_SESSION_IDS)
        import viser  # lazily: the solver stays importable without the UI stack

        self.server = viser.ViserServer(host=host, port=port, verbose=verbose)
        apply_camera(self.server.initial_camera, machine_camera(self.geom))
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)

    # ----------------------------------------------------------------------------- info

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    @property
    def export_dir(self) -> Path:
        return self.exporter.export_dir

    @property
    def errors(self) -> list[str]:
        """Every tab's reported errors (failed points, failed exports)."""
        with self._sessions_lock:
            return [e for s in self.sessions.values() for e in s.errors]

    def session_for(self, client) -> Session | None:
        with self._sessions_lock:
            return self.sessions.get(client.client_id)

    def wait_session(self, client_id: int | None = None, timeout: float = 60.0) -> Session:
        """The session of a browser tab once its scene and panel are built (the first
        browser session when ``client_id`` is None)."""
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            with self._sessions_lock:
                for sid, s in self.sessions.items():
                    if (client_id is None or sid == client_id) and s.panel is not None:
                        if client_id is not None or sid < HEADLESS_SESSION_IDS:
                            return s
            time.sleep(0.05)
        raise TimeoutError(f"no browser session {client_id or ''} after {timeout:g} s")

    def wait_background(self, timeout: float = 120.0) -> bool:
        """Block until the Campbell and every wanted load sweep are done."""
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if self.background.idle() and self.compute_queue.idle.is_set():
                return True
            time.sleep(0.05)
        return False

    # ------------------------------------------------------------------------- sessions

    def open_session(self) -> Session:
        """A session without browser (same state and texts as a tab; for tests, scripts)."""
        s = Session(self.shared, next(self._headless_ids))
        with self._sessions_lock:
            self.sessions[s.id] = s
        return s

    def _on_connect(self, client) -> None:
        # on two cores a running sweep would slow the new tab's page load: it goes first
        self.background.pause_for(CONNECT_GRACE_S)
        s = Session(self.shared, client.client_id, client)
        with self._sessions_lock:
            self.sessions[s.id] = s
        s.attach(client)

    def _on_disconnect(self, client) -> None:
        with self._sessions_lock:
            s = self.sessions.pop(client.client_id, None)
        if s is not None:
            s.close()

    # --------------------------------------------------------------------------- control

    def stop(self) -> None:
        """Stop the threads and the server (frees the port)."""
        self._stop.set()
        with self._sessions_lock:
            sessions = list(self.sessions.values())
        for s in sessions:
            s.close()
        # one deadline for all workers (daemon threads: a job still computing is abandoned),
        # so Ctrl-C stops the server within seconds however many jobs are running
        deadline = time.monotonic() + jobs.JOIN_TIMEOUT_S
        for q in (self.background, self.compute_queue, self.plot_queue, self.sim_queue,
                  self.refine_queue):  # fmt: skip
            q.stop(deadline - time.monotonic())
        self.animator.stop()
        self.server.stop()

    def serve_forever(self) -> None:
        """Block until Ctrl-C, then stop cleanly."""
        try:
            while not self._stop.is_set():
                time.sleep(0.5)
        except KeyboardInterrupt:
            pass
        finally:
            self.stop()


def _thrust_free(am: compute.AppModel) -> compute.AppModel:
    return compute.AppModel(rotor=am.rotor, machine=None, path=am.path)


__all__ = ["ExplorerApp", "Session"]
