"""One browser tab: its operating point, selection, view and camera, apart from every other.

A :class:`Session` holds what a tab asked for (load, speed, force model, mode, amplitude,
view …) and what it shows (one cache entry of :class:`explorer.jobs.PointCache`). Requests
go to the shared compute queue (debounced, latest wins per tab); results come back as cache
entries. A failed entry never replaces the point on screen: the tab reverts its inputs to the
point it shows and says what failed, so panel, sliders and scene always agree. The panel and
the scene of a tab (``client.gui``, ``client.scene``) are attached by :meth:`attach`; a
session without them (``ExplorerApp.open_session()``) keeps the same state and texts, for
tests and scripts.
"""

from __future__ import annotations

import math
import threading
import time
import traceback
from dataclasses import dataclass, replace

import numpy as np

from explorer import compute, export, linear_panels, plots
from explorer.animation import Animator
from explorer.geometry import MachineGeometry
from explorer.jobs import LatestQueue, PointCache, PointKey, PointResult, Sweeps
from explorer.motion import DEFAULT_AMPLITUDE_UM, DEFAULT_MAGNIFICATION, mode_motion, motion_pose
from explorer.panels import (
    DEFAULT_ANIMATION_HZ,
    RPM,
    WHIRL_TEXT,
    Panel,
    PanelSpec,
    colourbar,
    mode_option,
    mode_text,
    pad_text,
    progress_text,
    status_text,
    units,
)
from explorer.scene import (
    DEFAULT_FOV_RAD,
    DEFAULT_PAD_TILT_EXAGGERATION,
    SessionScene,
    apply_camera,
    machine_camera,
)

DEBOUNCE_S = 0.1  # quiet time after the last slider move before a new point is computed
# (above viser's 50 ms throttle of a dragged slider's updates, so a drag still coalesces)
SEND_GAP_S = 0.003  # after a flush: viser's send loop takes what is queued as its own batch
PLOT_DELAY_S = 0.05  # plots re-rendered this long after the last change
SCREENSHOT_SIZE = (720, 1280)  # (height, width) of the screenshot render
RENDER_TIMEOUT_S = 30.0
ERROR_NOTICE_S = 10.0
LABEL_REFRESH_S = (2.0, 6.0)  # labels re-created this long after connect (viser label quirk)
SWEEP_RUNNING_TEXT = "load sweep running in the background\n(progress above)"


@dataclass
class Shared:
    """What every tab shares: the model, its geometry, the cache, the queues and sweeps."""

    am: compute.AppModel
    geom: MachineGeometry
    cache: PointCache
    compute_queue: LatestQueue
    plot_queue: LatestQueue
    sweeps: Sweeps
    exporter: export.Exporter
    renders: plots.RenderCache
    animator: Animator
    initial: PointResult  # shown before the first point of a tab is computed
    initial_is_placeholder: bool  # the thrust-free point of a coupled model
    speed_range_rpm: tuple[float, float]
    default_speed_rpm: float
    placeholder_image: np.ndarray
    sim_queue: LatestQueue | None = None  # simulations of every tab (explorer.run_panels)
    refine_queue: LatestQueue | None = None  # Reynolds points after their surrogate preview
    linear: object | None = None  # explorer.linear_panels.LinearResponses


class Session:
    """The state of one tab (see the module docstring). Public ``set_*`` methods are what the
    panel calls; they return at once (the work goes to the queues)."""

    def __init__(self, shared: Shared, sid: int, client=None) -> None:
        self.s = shared
        self.id = sid
        self.client = client
        self.panel: Panel | None = None
        self.scene: SessionScene | None = None
        self.closed = False
        self._lock = threading.RLock()
        am = shared.am
        self.coupled = am.coupled
        # what the tab asks for
        self.load_kn = 0.0
        self.speed_rpm = shared.default_speed_rpm
        self.force_model = compute.DEFAULT_FORCE_MODEL
        self.play = True
        self.amplitude_um = DEFAULT_AMPLITUDE_UM
        self.magnification = DEFAULT_MAGNIFICATION
        self.animation_hz = DEFAULT_ANIMATION_HZ
        self.tilt_exaggeration = DEFAULT_PAD_TILT_EXAGGERATION
        self.exploded = True
        self.view = "machine"
        # what it shows
        self.shown: PointResult = shared.initial
        self.placeholder = shared.initial_is_placeholder
        self.point = compute.shown_point(shared.initial.point)
        self.selected = 0
        self.motion = None
        self.phase = 0.0
        self.picked: tuple[str, int] | None = None
        self.requested: PointKey | None = None
        self.failure: PointResult | None = None
        self._mac: float | None = None
        self._t_request = math.nan
        self._pose_dirty = True
        # texts (the panel shows the same)
        self.status_md = self.mode_md = self.progress_md = self.pad_md = ""
        self.progress_value = 0.0
        # counters
        self.errors: list[str] = []
        self.applied = 0
        self.previews = 0  # surrogate previews shown while a Reynolds point computes
        self.last_preview_latency_s = math.nan
        self.frames = 0
        self.exports: list = []
        self.last_latency_s = math.nan
        self.frame_push_s: list[float] = []
        self.sim = None  # explorer.run_panels.SimulationTab, attached with the panel
        self._update_motion()
        shared.sweeps.subscribe(self._on_sweep)
        if shared.linear is not None:  # the unbalance response, when it is done
            shared.linear.subscribe(self._refresh_plots)
        shared.sweeps.want(self.id, self.speed_rad_s, self.force_model)
        self._request()
        self._texts()
        shared.animator.add(self)

    # ------------------------------------------------------------------------- facts

    @property
    def speed_rad_s(self) -> float:
        return self.speed_rpm / RPM

    def key(self) -> PointKey:
        """The point the tab's inputs ask for."""
        load = self.load_kn * 1e3 if self.coupled else 0.0
        return PointKey.make(load, self.speed_rad_s, self.force_model)

    @property
    def busy(self) -> bool:
        return self.requested is not None

    def wait_idle(self, timeout: float = 60.0) -> bool:
        """Block until the tab's request (if any) has been computed and applied."""
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if self.requested is None and not self.s.compute_queue.pending(self.id):
                return True
            time.sleep(0.02)
        return False

    def wait_plots(self, timeout: float = 60.0) -> bool:
        return self.s.plot_queue.wait_owner(self.id, timeout)

    # ---------------------------------------------------------------------- attaching

    def attach(self, client) -> None:
        """Build this tab's scene and panel in ``client.scene`` / ``client.gui``."""
        am = self.s.am
        self.client = client
        scene = SessionScene(client.scene, self.s.geom, atomic=client.atomic)
        scene.on_pad_click(self.pick_pad)
        with client.atomic():
            apply_camera(client.camera, machine_camera(self.s.geom))
        lo, hi = compute.LOAD_RANGE_N
        spec = PanelSpec(
            coupled=am.coupled,
            load_range_kn=(lo / 1e3, hi / 1e3),
            speed_range_rpm=self.s.speed_range_rpm,
            speed_rpm=self.speed_rpm,
            export_dir=str(self.s.exporter.export_dir),
            force_models=compute.FORCE_MODEL_CHOICES,
        )
        panel = Panel(client.gui, spec, self, self.s.placeholder_image)
        linear_panels.attach_plots(self, client.gui, panel)  # after the scene, in the plot worker
        with self._lock:
            self.scene, self.panel = scene, panel
            self._show_point()
        self._relabel(0)
        self._refresh_plots()
        from explorer.run_panels import SimulationTab

        self.sim = SimulationTab(self, client)
        self.s.animator.wake()

    def _relabel(self, i: int) -> None:
        """Re-create the scene's labels after the delays of ``LABEL_REFRESH_S``."""
        if i >= len(LABEL_REFRESH_S):
            return

        def job() -> None:
            with self._lock:
                if self.closed or self.scene is None:
                    return
                self.scene.add_labels()
            self._relabel(i + 1)

        self.s.plot_queue.submit((self.id, "labels"), job, LABEL_REFRESH_S[i])

    def close(self) -> None:
        with self._lock:
            self.closed = True
        if self.sim is not None:
            self.sim.close()
        self.s.animator.remove(self)
        self.s.compute_queue.cancel(self.id)
        self.s.plot_queue.cancel(self.id)
        if self.s.refine_queue is not None:
            self.s.refine_queue.cancel(self.id)
        if self.s.linear is not None:
            self.s.linear.unsubscribe(self._refresh_plots)
        self.s.plot_queue.cancel((self.id, "labels"))
        self.s.sweeps.unsubscribe(self._on_sweep)
        self.s.sweeps.release(self.id)

    # ------------------------------------------------------------------------- inputs

    def set_load_kn(self, v: float) -> None:
        with self._lock:
            self.load_kn = float(v)
            self._sync_input("load", self.load_kn)
            self._request()

    def set_speed_rpm(self, v: float) -> None:
        with self._lock:
            self.speed_rpm = float(v)
            self._sync_input("speed", self.speed_rpm)
            self._request()
        self._want_sweep()
        self._refresh_plots()

    def set_force_model(self, name: str) -> None:
        with self._lock:
            self.force_model = str(name)
            self._sync_input("force_model", self.force_model)
            self._request()
        self._want_sweep()
        self._refresh_plots()

    def select_mode(self, k: int) -> None:
        with self._lock:
            n = len(self.point.modes)
            self.selected = int(np.clip(k, 0, n - 1))
            self._mac = None
            self._update_motion()
            self._texts()
            if self.panel is not None:
                opts = self.panel.mode.options
                if len(opts) > self.selected:
                    self.panel.mode.value = opts[self.selected]
                self.panel.mode_md.content = self.mode_md

    def set_play(self, on: bool) -> None:
        with self._lock:
            self.play = bool(on)
            self._pose_dirty = True
            self._sync_input("play", self.play)
        self.s.animator.wake()

    def set_amplitude_um(self, v: float) -> None:
        with self._lock:
            self.amplitude_um = float(v)
            self._sync_input("amplitude", self.amplitude_um)
            self._update_motion()
            self._texts()
            if self.panel is not None:
                self.panel.mode_md.content = self.mode_md

    def set_magnification(self, v: float) -> None:
        with self._lock:
            self.magnification = float(v)
            self._sync_input("magnification", self.magnification)
            self._pose_dirty = True
            self._texts()
            if self.panel is not None:
                self.panel.mode_md.content = self.mode_md
            self._show_pads()
        self.s.animator.wake()

    def set_animation_hz(self, v: float) -> None:
        with self._lock:
            self.animation_hz = float(v)
            self._sync_input("animation", self.animation_hz)

    def set_tilt_exaggeration(self, v: float) -> None:
        with self._lock:
            self.tilt_exaggeration = float(v)
            self._sync_input("tilt", self.tilt_exaggeration)
            self._show_pads()

    def set_exploded(self, on: bool) -> None:
        with self._lock:
            self.exploded = bool(on)
            self._sync_input("explode", self.exploded)
            self._show_pads()
            if self.view == "bearing":
                self._place_camera()

    def set_view(self, view: str) -> None:
        """``machine`` or ``bearing`` (only with a thrust bearing)."""
        if view == "bearing" and self.s.geom.collar is None:
            return
        with self._lock:
            self.view = view
            if self.scene is not None:
                self.scene.set_view(view)
            self._show_pads()
            self._place_camera()

    def pick_pad(self, side: str, k: int) -> None:
        """Show pad k of a side in the readout (a click on a pad)."""
        with self._lock:
            self.picked = (side, int(k))
            self._show_pick()

    def _want_sweep(self) -> None:
        """The load sweep at the tab's speed and force model (called without the tab's lock:
        the sweeps notify every tab)."""
        with self._lock:
            speed, fm = self.speed_rad_s, self.force_model
        self.s.sweeps.want(self.id, speed, fm)

    def _sync_input(self, name: str, value) -> None:
        """Show a value set here (not by the user) in the panel's input (lock held)."""
        h = None if self.panel is None else getattr(self.panel, name, None)
        if h is not None and h.value != value:
            h.value = value  # an echo: Panel forwards only what the user does

    # ----------------------------------------------------------------------- requests

    def _request(self) -> None:
        """Ask for the point of the inputs (lock held)."""
        key = self.key()
        if key == self.requested:
            return
        if key == self.shown.key and not self.placeholder:
            self.s.compute_queue.cancel(self.id)
            self.requested = None
            self._texts()
            self._show_status()
            return
        if self.failure is not None and key == self.failure.key and self.requested is None:
            return  # the inputs were reverted to the shown point after this failure
        self.requested = key
        self._t_request = time.perf_counter()
        self._texts()
        self._show_status()  # busy at once, before any computation starts
        self._send_gui()
        delay = 0.0 if self.s.cache.get(key) is not None else DEBOUNCE_S
        self.s.compute_queue.submit(self.id, lambda: self._compute(key), delay)

    def _compute(self, key: PointKey) -> None:
        with self._lock:
            start = self.shown.point if self.shown.point.coupled else None
        fast = compute.fast_force_model(self.s.am, key.force_model)
        if fast is not None and self.s.refine_queue is not None and self.s.cache.get(key) is None:
            # the surrogate's point first (shown, marked), the Reynolds point after it
            pre = self.s.cache.get_or_compute(replace(key, force_model=fast), start)
            if pre.ok:
                self._apply(pre, preview=True)
                self.s.refine_queue.submit(self.id, lambda: self._refine(key, pre.point))
                return
        res = self.s.cache.get_or_compute(key, start)
        self._apply(res)

    def _refine(self, key: PointKey, start) -> None:
        """The Reynolds point after its preview: once no tab's request is computing, and
        only while the tab still asks for it."""
        while not self.s.compute_queue.idle.wait(0.2):
            if self.closed or self.requested != key:
                return
        if self.closed or self.requested != key:
            return
        res = self.s.cache.get_or_compute(key, start)
        if self.requested == key:  # else it stays cached; the newer preview is on screen
            self._apply(res)

    def _apply(self, res: PointResult, preview: bool = False) -> None:
        with self._lock:
            if self.closed:
                return
            latest = self.requested == res.key
            if latest:
                self.requested = None
            if res.ok:
                prev = None
                if self.point is not None and len(self.point.modes) > self.selected:
                    prev = self.point.modes.shapes[self.selected]
                self.shown, self.placeholder = res, False
                self.point = compute.shown_point(res.point)
                self.failure = None
                k, m = compute.follow_mode(prev, self.point.modes, self.selected)
                self.selected, self._mac = k, m
                if preview:  # counted apart: ``applied`` counts the points asked for
                    self.previews += 1
                    self.last_preview_latency_s = time.perf_counter() - self._t_request
                else:
                    self.applied += 1
                if latest:
                    self.last_latency_s = time.perf_counter() - self._t_request
                self._update_motion()
            else:
                self.failure = res
                what = _key_text(res.key, self.coupled)
                msg = f"{what} failed ({res.outcome_text}): {units(res.message)}"
                self.errors.append(msg)
                self._notify("Operating point failed", msg)
                if self.requested is None:  # no newer request: back to what the scene shows
                    k = self.shown.key
                    self.load_kn = k.load_kn if not self.placeholder else self.load_kn
                    if not self.coupled or not self.placeholder:
                        self.speed_rpm = round(k.speed_rpm, 6)
                    self.force_model = k.force_model
            self._texts()
            self._show_point()
            if (
                self.requested is None
                and self.key() != res.key
                and (self.placeholder or self.key() != self.shown.key)
            ):
                self._request()  # the inputs moved on while this point computed
        if not res.ok:
            self._want_sweep()  # the inputs may have gone back to another speed
        self._refresh_plots()

    # ---------------------------------------------------------------------- showing

    def _update_motion(self) -> None:
        """The selected mode at the tab's amplitude (lock held)."""
        modes = self.point.modes
        if modes is None or len(modes) == 0:
            self.motion = None
            return
        self.selected = min(self.selected, len(modes) - 1)
        g = self.s.geom
        c = g.collar
        b = self.point.bearing
        self.motion = mode_motion(
            modes.shapes[self.selected], g.operators, self.s.am.rotor.n_nodes,
            self.amplitude_um * 1e-6,
            collar_node=c.node if c is not None else None,
            collar_radius_m=c.radius_m if c is not None else None,
            min_film_m=float(np.min(b.pad_min_film_m)) if b is not None else None,
        )  # fmt: skip
        self._pose_dirty = True
        self.s.animator.wake()

    def _texts(self) -> None:
        """The panel's texts from the state (lock held)."""
        self.status_md = status_text(
            self.point, self.placeholder, self.requested, self.failure, self.shown.key.force_model,
            self.coupled,
        )  # fmt: skip
        m = self.point.modes
        self.mode_md = mode_text(m, self.selected, self.motion, self.magnification, self._mac)
        sw = self.s.sweeps
        self.progress_value, self.progress_md = progress_text(
            sw.campbell, sw.load_sweep(self.speed_rad_s, self.force_model)
        )

    def _show_status(self) -> None:
        if self.panel is not None:
            self.panel.status.content = self.status_md

    def _send_gui(self) -> None:
        """Send the GUI updates queued so far as a message batch of their own (lock held,
        so that no animation frame joins it). viser's page applies a batch of only GUI
        updates when it arrives, but one that also carries scene updates (pads, bone
        poses) at its next drawn frame — 0.1–0.9 s later in a browser that renders WebGL
        in software: busy state and status line go first, the scene follows."""
        if self.client is not None:
            self.client.flush()
            time.sleep(SEND_GAP_S)

    def _show_point(self) -> None:
        """Push the shown point to the panel and the scene (lock held)."""
        p = self.panel
        if p is not None:
            opts = tuple(mode_option(self.point.modes, i) for i in range(len(self.point.modes)))
            p.mode.options = opts
            p.mode.value = opts[self.selected]
            p.status.content = self.status_md
            p.mode_md.content = self.mode_md
            self._show_progress()
            if self.requested is None:  # inputs show the point on screen
                if p.load is not None:
                    p.load.value = self.load_kn
                p.speed.value = self.speed_rpm
                if p.force_model is not None:
                    p.force_model.value = self.force_model
            self._send_gui()  # the new modes on the page before the scene follows
        self._show_pads()
        if self.picked is not None:
            self._show_pick()

    def _show_progress(self) -> None:
        if self.panel is not None:
            self.panel.progress.value = self.progress_value
            self.panel.progress.animated = self.progress_value < 100.0
            self.panel.progress_md.content = self.progress_md

    def _show_pads(self) -> None:
        if self.scene is None or not self.s.geom.pads or (self.sim and self.sim.owns_scene):
            return
        self.scene.show_pads(
            self.point.bearing, magnification=self.magnification,
            tilt_exaggeration=self.tilt_exaggeration,
            exploded=self.exploded and self.view == "bearing",
            fields=self.view == "bearing",  # pressure meshes only where they are looked at
        )  # fmt: skip
        if self.picked is not None:  # its label follows the pad, in the bearing view
            side, k = self.picked if self.view == "bearing" else (None, 0)
            self.scene.mark_pad(side, k, _pad_name(*self.picked))
        p = self.panel
        if p is not None and p.colourbar_scale_pa != self.scene.pressure_scale_pa:
            p.colourbar_scale_pa = self.scene.pressure_scale_pa
            p.colourbar.image = colourbar(p.colourbar_scale_pa)

    def _show_pick(self) -> None:
        b = self.point.bearing
        side, k = self.picked
        if b is None:
            self.pad_md = "no film solved at this point (thrust-free placeholder)"
        else:
            row = self.s.geom.pad_slices()[side].start + k
            self.pad_md = pad_text(b, side, k, row)
        if self.panel is not None and self.panel.pad_md is not None:
            self.panel.pad_md.content = self.pad_md
        if self.scene is not None:
            self.scene.mark_pad(side if self.view == "bearing" else None, k, _pad_name(side, k))

    def _place_camera(self) -> None:
        if self.scene is None or self.client is None:
            return
        cam = self.client.camera
        if self.view == "bearing":
            fov = getattr(cam, "fov", DEFAULT_FOV_RAD) or DEFAULT_FOV_RAD
            try:
                aspect = cam.image_width / max(cam.image_height, 1)
            except (AttributeError, AssertionError):
                aspect = 1.6
            pose = self.scene.bearing_pose(fov, aspect)
        else:
            pose = machine_camera(self.s.geom)
        with self.client.atomic():
            apply_camera(cam, pose)

    def _notify(self, title: str, msg: str) -> None:
        if self.client is not None:
            try:
                self.client.add_notification(
                    title, msg, color="red", auto_close_seconds=ERROR_NOTICE_S
                )
            except Exception:  # noqa: BLE001 - the tab may be gone
                traceback.print_exc()

    def _on_sweep(self, state) -> None:
        """Progress of the background work (Campbell, this tab's load sweep)."""
        from explorer.jobs import CampbellState

        if not isinstance(state, CampbellState) and (
            abs(state.speed_rad_s - self.key().speed_rad_s) > 1e-9
            or state.force_model != self.force_model
        ):
            return
        with self._lock:
            if self.closed:
                return
            sw = self.s.sweeps
            self.progress_value, self.progress_md = progress_text(
                sw.campbell, sw.load_sweep(self.speed_rad_s, self.force_model)
            )
            self._show_progress()
        if state.finished:
            self._refresh_plots()

    # ------------------------------------------------------------------------ plots

    def figure_specs(self) -> dict[str, tuple[tuple, object]]:
        """Per plot of the model: (render key, figure maker) at the tab's state."""
        p = self.point
        load, speed = p.load_n, p.speed_rad_s
        out: dict[str, tuple[tuple, object]] = {}

        def placeholder(name: str, text: str):
            title = plots.PLOT_TITLES[name]
            return ("placeholder", title, text), lambda: plots.placeholder_figure(title, text)

        camp = self.s.sweeps.campbell
        if camp.result is not None:
            r = camp.result
            out["campbell"] = (
                ("campbell", id(r), round(speed, 3)),
                lambda: plots.campbell_figure(r, speed),
            )
        elif camp.finished:
            out["campbell"] = placeholder("campbell", f"Campbell failed:\n{units(camp.error)}")
        else:
            out["campbell"] = placeholder("campbell", "computing in the background …")
        out.update(linear_panels.figure_specs(self.s.linear, p, self.coupled))
        if not self.coupled:
            return out
        st = self.s.sweeps.load_sweep(self.speed_rad_s, self.force_model)
        for name in plots.LOAD_PLOTS:
            if st is None or not st.finished:
                out[name] = placeholder(
                    name, "load sweep running in the background\n(progress above)"
                )
            elif st.error or st.view is None:
                out[name] = placeholder(name, f"load sweep stopped:\n{units(st.error)}")
            elif st.view.load_n.size == 0:
                out[name] = placeholder(name, "no load of the sweep has an equilibrium")
            else:
                v = st.view
                y = p.y_m if p.coupled else math.nan
                f = p.modes.frequency_hz[p.axial_mode] if p.coupled else math.nan
                make = {
                    "sensitivity": lambda v=v: plots.sensitivity_figure(v, load),
                    "stability": lambda v=v: plots.stability_figure(v, load),
                    "s_curve": lambda v=v, y=y: plots.s_curve_figure(v, load, y),
                    "axial_frequency": lambda v=v, f=f: plots.axial_frequency_figure(v, load, f),
                }[name]
                out[name] = ((name, id(v), load, y, f), make)
        return out

    def _refresh_plots(self) -> None:
        if self.panel is not None and not self.closed:
            self.s.plot_queue.submit(self.id, self._render_plots, PLOT_DELAY_S)

    def _render_plots(self) -> None:
        specs = self.figure_specs()
        for name, (key, make) in specs.items():
            if self.closed:
                return
            img = self.s.renders.get(key, make)
            handle = self.panel.plots.get(name)
            if handle is not None:
                handle.show(key, img)

    # ---------------------------------------------------------------------- animation

    def wants_frames(self) -> bool:
        if self.sim is not None and self.sim.owns_scene:  # a run's playback has the scene
            return self.scene is not None and self.sim.wants_frames()
        return (
            self.scene is not None and self.motion is not None and (self.play or self._pose_dirty)
        )

    def pose(self, phase: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Bone positions and wxyz of the selected mode at an animation phase (rad)."""
        with self._lock:
            m, ph, mag = self.motion, self.phase if phase is None else phase, self.magnification
        return motion_pose(m, self.s.geom.stations.y_m, ph, mag)

    def frame(self, dt_s: float) -> None:
        """Advance the phase (when playing) and send one pose to the tab's scene."""
        t0 = time.perf_counter()
        if self.sim is not None and self.sim.owns_scene:
            return self.sim.frame(dt_s)
        with self._lock:
            if self.closed or self.scene is None:
                return
            if self.play:
                self.phase = (self.phase + 2 * math.pi * self.animation_hz * dt_s) % (2 * math.pi)
            self._pose_dirty = False
        pos, q = self.pose()
        with self._lock, self.client.atomic():  # not inside a GUI batch (_send_gui)
            self.scene.push_pose(pos, q)
        self.frames += 1
        self.frame_push_s = self.frame_push_s[-199:] + [time.perf_counter() - t0]

    # ------------------------------------------------------------------------ export

    def _tag(self) -> str:
        p = self.point
        rpm = f"{p.speed_rad_s * RPM:.0f}rpm"
        return f"{p.load_n / 1e3:+.0f}kN-{rpm}" if p.coupled else rpm

    def caption(self) -> str:
        """What a screenshot shows: model, point, mode, amplitude, phase."""
        p, m, k = self.point, self.point.modes, self.selected
        where = (
            f"{p.load_n / 1e3:.0f} kN, {p.speed_rad_s * RPM:.0f} rpm ({self.shown.key.force_model})"
            if p.coupled
            else f"{p.speed_rad_s * RPM:.0f} rpm, thrust-free"
        )
        w = WHIRL_TEXT.get(m.whirl[k], m.whirl[k])
        kind = w if m.whirl[k] == m.direction[k] else f"{m.direction[k]}, {w}"
        txt = f"{self.s.am.rotor.name} — {where} — mode {k + 1}: {m.frequency_hz[k]:.2f} Hz, {kind}"
        if self.motion is not None:
            ref = "at collar" if self.motion.reference == "collar" else "peak"
            txt += (
                f" — {self.motion.amplitude_m * 1e6:.1f} µm {ref} ×{self.magnification:g}, "
                f"phase {math.degrees(self.phase):.0f}°"
            )
        return txt

    def export_data(self, kind: str) -> tuple[str, bytes]:
        """(download name, bytes) of an export at the tab's state (``screenshot`` excluded)."""
        base = f"{export.slug(self.s.am.rotor.name)}-{self._tag()}"
        if kind == "modes_json":
            return f"{base}-modes.json", export.modes_json(self.point)
        if kind == "modes_csv":
            return f"{base}-modes.csv", export.modes_csv(self.point)
        if kind == "equilibrium_json":
            if not self.point.coupled:
                raise ValueError("no coupled equilibrium on screen yet (placeholder shown)")
            return f"{base}-equilibrium.json", export.equilibrium_json(self.point)
        if kind == "plots_zip":
            files = {
                f"{name}.png": plots.to_png(make())
                for name, (_, make) in self.figure_specs().items()
            }
            return f"{base}-plots.zip", export.zip_files(files)
        raise ValueError(f"unknown export {kind!r}")

    def export(self, kind: str) -> None:
        """Download an export in the tab's browser and keep the server copy."""
        try:
            if kind == "screenshot":
                self.screenshot()
                return
            name, data = self.export_data(kind)
            self.exports.append(self.s.exporter.deliver(self.client, name, data))
        except Exception as exc:  # noqa: BLE001 - shown to the user, the tab goes on
            traceback.print_exc()
            msg = f"export {kind} failed: {type(exc).__name__}: {units(str(exc))}"
            self.errors.append(msg)
            self._notify("Export failed", msg)

    def screenshot(self, size: tuple[int, int] = SCREENSHOT_SIZE):
        """The tab's 3D view with a caption (PNG): downloaded and saved; (path, RGBA image)."""
        img = self.client.get_render(
            height=size[0], width=size[1], transport_format="png", timeout=RENDER_TIMEOUT_S
        )
        name = f"{export.slug(self.s.am.rotor.name)}-{self._tag()}-screenshot.png"
        path = self.s.exporter.deliver(self.client, name, export.captioned_png(img, self.caption()))
        self.exports.append(path)
        return path, img


def _pad_name(side: str, k: int) -> str:
    return f"{side[0].upper()}{k + 1}"  # D6: direct pad 6


def _key_text(k: PointKey, coupled: bool) -> str:
    if coupled:
        return f"{k.load_kn:.0f} kN, {k.speed_rpm:.0f} rpm ({k.force_model})"
    return f"{k.speed_rpm:.0f} rpm"
