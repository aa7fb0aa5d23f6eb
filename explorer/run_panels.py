"""A tab's simulation: its controls, the run in the background, the playback, plots, exports.

:class:`SimulationTab` joins the parts for one :class:`explorer.session.Session`:

- :class:`RunPanel` — the GUI folders *Simulation* (force model, excitations, thrust
  damping, duration, Simulate / Cancel, a progress bar in simulated time, the outcome),
  *Playback* (play/pause, time scrubber, rate from real time to 1/1000, back to the modes),
  *Run plots* (time trace of any channel, orbit, labelled spectrum, spectrogram, the
  previous run overlaid) and *Run export*; every control has a visible label, which is its
  accessible name;
- :class:`explorer.simulation.Simulator` — the runs on the shared simulation queue;
- :class:`explorer.playback.PlaybackData` / :class:`~explorer.playback.PlaybackScene` — the
  record played in the tab's own scene: while a run is shown the tab's animation frames are
  the playback's (the session hands them over, :attr:`SimulationTab.owns_scene`);
- :mod:`explorer.figures` — the interactive figures (plotly), their CSV and print PNG.

Threads: GUI callbacks only record what the user asked; the run goes to the simulation
queue, plots to the plot queue, frames come from the animation clock. A tab without a
browser (``SimulationTab(session)`` on ``ExplorerApp.open_session()``) has the same state
and texts, for tests and benchmarks.
"""

from __future__ import annotations

import io
import math
import tempfile
import threading
import time
import traceback
import zipfile
from pathlib import Path

import numpy as np

from explorer import export, figures
from explorer.playback import PlaybackData, PlaybackScene, recorded_playback_html
from explorer.simulation import (
    DEFAULT_DURATION_S,
    DEFAULT_RUN_FORCE_MODEL,
    DEFAULT_START_S,
    DURATION_RANGE_S,
    FORCE_MODEL_LABELS,
    UNBALANCE_SCALE_RANGE,
    RunSettings,
    SimRun,
    Simulator,
    duration_text,
    estimate_wall_s,
    reynolds_rate,
)

RATES = {"real time": 1.0, "1/10": 0.1, "1/100": 0.01, "1/1000": 0.001}
DEFAULT_RATE = "1/100"
SCRUBBER_PERIOD_S = 0.25  # the time slider follows the playback at most this often
PAD_PERIOD_S = 0.1  # pads re-solved (Reynolds, ~10 ms) at most this often while playing
RUN_PLOTS = ("time", "orbit", "spectrum", "spectrogram")
RUN_PLOT_TITLES = {
    "time": "Time trace",
    "orbit": "Orbit",
    "spectrum": "Spectrum",
    "spectrogram": "Spectrogram",
}
DEFAULT_CHANNEL = "y_collar"
PLOT_ASPECT = 1.25
SCREENSHOT_SIZE = (720, 1280)
RENDER_TIMEOUT_S = 30.0
LABEL_REFRESH_S = 2.0  # the playback's labels re-created this long after it is built


def _user(fn):
    def cb(event) -> None:
        if event.client is not None:
            fn(event.target.value)

    return cb


def record_bytes(record, suffix: str) -> bytes:
    """The record in the ``ssv-time-history`` format (``.npz`` or ``.csv``) as bytes."""
    from solver.signals.records import write_time_history

    with tempfile.TemporaryDirectory(prefix="ssv-record-") as d:
        path = write_time_history(Path(d) / f"record{suffix}", record)
        return path.read_bytes()


def run_figures(run: SimRun, previous: SimRun | None, channel: str, station: str,
                compare: bool) -> dict[str, figures.FigureSpec]:  # fmt: skip
    """The run's figures (:mod:`explorer.figures`): time trace of ``channel``, orbit at
    ``station`` (u, w), labelled spectrum of ``channel`` (peaks named as combinations of the
    record's excitations by :func:`solver.signals.label_spectrum`), spectrogram; with
    ``compare`` and a previous run the first three overlay it."""
    rec = run.record
    if rec is None:
        msg = run.outcome_text()
        return {k: figures.placeholder(RUN_PLOT_TITLES[k], msg, k) for k in RUN_PLOTS}
    if channel not in rec.channel_names:
        channel = DEFAULT_CHANNEL
    st = station.lower()
    uw = (f"u_{st}", f"w_{st}")
    out = {
        "time": figures.time_traces(rec, [channel]),
        "orbit": figures.orbit(rec, *uw) if uw[0] in rec.channel_names else
        figures.placeholder("Orbit", f"no orbit recorded at {station}", "orbit"),
        "spectrum": figures.record_spectrum(rec, channel)[0],
        "spectrogram": figures.record_spectrogram(rec, channel),
    }  # fmt: skip
    prev = previous.record if (compare and previous is not None) else None
    if prev is not None and channel in prev.channel_names:
        names = (run_name(previous), run_name(run))
        out["time"] = figures.overlay_records(prev, rec, channel, names, kind="time")
        out["spectrum"] = figures.overlay_records(prev, rec, channel, names, kind="spectrum")
        if uw[0] in prev.channel_names and uw[0] in rec.channel_names:
            out["orbit"] = figures.overlay_records(prev, rec, ",".join(uw), names, kind="orbit")
    return out


def run_name(run: SimRun) -> str:
    return f"run {run.number} ({FORCE_MODEL_LABELS.get(run.settings.force_model, '?')})"


class RunPanel:
    """The simulation's GUI folders in ``gui`` (handles as attributes)."""

    def __init__(self, gui, tab: SimulationTab, stations: tuple[str, ...]) -> None:
        self.gui = gui
        with gui.add_folder("Simulation"):
            self.force_model = gui.add_dropdown(
                "Simulation force model", tab.force_model_options(),
                initial_value=tab.force_model_label(DEFAULT_RUN_FORCE_MODEL),
                hint="thrust-film model integrated in time (solver.forces)",
            )  # fmt: skip
            self.force_model.on_update(_user(tab.set_force_model_label))
            self.estimate_md = gui.add_markdown("")
            self.unbalance = gui.add_checkbox("Unbalance", True, hint="the model's unbalances")
            self.unbalance.on_update(_user(lambda v: tab.set("unbalance", bool(v))))
            lo, hi = UNBALANCE_SCALE_RANGE
            self.unbalance_scale = gui.add_slider(
                "Unbalance scale ×", min=lo, max=hi, step=0.1, initial_value=1.0,
                hint="the model's unbalances multiplied by this",
            )  # fmt: skip
            self.unbalance_scale.on_update(_user(lambda v: tab.set("unbalance_scale", float(v))))
            self.sine_kn = gui.add_number("Axial sine amplitude (kN)", 0.0, min=0.0, step=0.5)
            self.sine_kn.on_update(_user(lambda v: tab.set("axial_sine_n", 1e3 * float(v))))
            self.sine_hz = gui.add_number("Axial sine frequency (Hz)", 25.0, min=0.1, step=0.5)
            self.sine_hz.on_update(_user(lambda v: tab.set("axial_sine_hz", float(v))))
            self.axial_noise = gui.add_number("Axial noise RMS (kN)", 0.0, min=0.0, step=0.5,
                                              hint="band-limited 5–120 Hz")  # fmt: skip
            self.axial_noise.on_update(_user(lambda v: tab.set("axial_noise_n", 1e3 * float(v))))
            self.radial_station = gui.add_dropdown(
                "Radial noise station", stations, initial_value=stations[0]
            )
            self.radial_station.on_update(_user(lambda v: tab.set("radial_noise_station", v)))
            self.radial_noise = gui.add_number("Radial noise RMS (kN)", 0.0, min=0.0, step=0.5,
                                               hint="u and w, each this RMS, 5–120 Hz")  # fmt: skip
            self.radial_noise.on_update(_user(lambda v: tab.set("radial_noise_n", 1e3 * float(v))))
            self.start = gui.add_number(
                "Excitations start (s)", DEFAULT_START_S, min=0.0, step=0.01,
                hint="axial sine and noises switch on here",
            )  # fmt: skip
            self.start.on_update(_user(lambda v: tab.set("start_s", float(v))))
            self.damping = gui.add_checkbox(
                "Thrust damping", True, hint="film damping (off: models with that option)"
            )
            self.damping.on_update(_user(lambda v: tab.set("thrust_damping", bool(v))))
            lo, hi = DURATION_RANGE_S
            self.duration = gui.add_number("Duration (s)", DEFAULT_DURATION_S, min=lo, max=hi,
                                           step=0.01, hint="simulated time")  # fmt: skip
            self.duration.on_update(_user(lambda v: tab.set("duration_s", float(v))))
            self.simulate = gui.add_button("Simulate")
            self.simulate.on_click(lambda e: tab.simulate())
            self.cancel = gui.add_button("Cancel", disabled=True)
            self.cancel.on_click(lambda e: tab.cancel())
            self.progress = gui.add_progress_bar(0.0, animated=False)
            self.status = gui.add_markdown("No run yet.")
        with gui.add_folder("Playback"):
            self.play = gui.add_checkbox("Play run", True, disabled=True)
            self.play.on_update(_user(tab.set_playing))
            self.time = gui.add_slider("Run time (s)", min=0.0, max=DEFAULT_DURATION_S,
                                       step=5e-4, initial_value=0.0, disabled=True)  # fmt: skip
            self.time.on_update(_user(tab.seek))
            self.rate = gui.add_dropdown("Playback rate", tuple(RATES), initial_value=DEFAULT_RATE,
                                         hint="simulated seconds per wall second")  # fmt: skip
            self.rate.on_update(_user(tab.set_rate))
            self.modes = gui.add_button("Show mode shapes", disabled=True)
            self.modes.on_click(lambda e: tab.release_scene())
            self.frame_orbits = gui.add_button(
                "Frame orbits", disabled=True,
                hint="camera square onto the row of orbit plots (the playback's first view)",
            )  # fmt: skip
            self.frame_orbits.on_click(lambda e: tab.frame_orbits())
            self.playback_md = gui.add_markdown("")
        self.plots = {}  # built at the first run's plots (ensure_plots)
        self._tab = tab
        self.plots_folder = gui.add_folder("Run plots")
        with self.plots_folder:
            self.channel = gui.add_dropdown("Trace channel", (DEFAULT_CHANNEL,),
                                            initial_value=DEFAULT_CHANNEL)  # fmt: skip
            self.channel.on_update(_user(tab.set_channel))
            brgs = tuple(s for s in stations if s.upper().startswith("BRG")) or stations
            self.orbit_station = gui.add_dropdown("Orbit station", brgs, initial_value=brgs[0])
            self.orbit_station.on_update(_user(tab.set_orbit_station))
            self.compare = gui.add_checkbox(
                "Compare with previous", False,
                hint="overlay the previous run (time, orbit, spectrum)",
            )  # fmt: skip
            self.compare.on_update(_user(tab.set_compare))
        with gui.add_folder("Run export"):
            self.exports = {}
            for kind, label in (
                ("record_npz", "Record (npz)"),
                ("record_csv", "Record (CSV)"),
                ("run_plots", "Run plots (PNG + CSV, zip)"),
                ("run_screenshot", "Run screenshot (PNG)"),
                ("playback_html", "Recorded playback (HTML)"),
            ):
                b = gui.add_button(label, disabled=True)
                b.on_click(lambda e, kind=kind: tab.export(kind))
                self.exports[kind] = b

    def ensure_plots(self) -> dict:
        """The run plots' tabs (a Plotly figure each), built when the first run's plots are
        drawn, not with the page: the first Plotly figure sends plotly.js (~3 MB) to the
        page, and four of them would hold up the first view of the scene for a tab that has
        no run to plot yet."""
        if not self.plots:
            from explorer.linear_panels import PlotPanel  # large view, PNG, CSV

            tab, gui = self._tab, self.gui
            with self.plots_folder:
                tabs = gui.add_tab_group()
                for name in RUN_PLOTS:
                    with tabs.add_tab(RUN_PLOT_TITLES[name]):
                        self.plots[name] = PlotPanel(
                            gui, name, deliver=tab.deliver, popup_gui=gui,
                            base_name=tab.base_name, aspect=PLOT_ASPECT,
                            title=RUN_PLOT_TITLES[name],
                        )  # fmt: skip
        return self.plots


class SimulationTab:
    """One tab's simulations (see the module docstring)."""

    def __init__(self, session, client=None) -> None:
        self.session = session
        self.s = session.s
        self.client = client
        am = self.s.am
        queue = getattr(self.s, "sim_queue", None)
        if queue is None:  # an app without one (older callers): a private queue
            from explorer.jobs import LatestQueue

            queue = LatestQueue(f"explorer-simulate-{session.id}", threading.Event())
        self.simulator = Simulator(am, queue, (session.id, "simulate"), self._on_run)
        self.stations = self.simulator.stations() if am.coupled else ("—",)
        p = session.point
        self.settings = RunSettings(
            load_n=p.load_n if p.coupled else 0.0, speed_rad_s=p.speed_rad_s,
            radial_noise_station=self.stations[0],
        )  # fmt: skip
        self._lock = threading.RLock()
        self.closed = False
        self.status_md = "No run yet."
        self.progress_value = 0.0
        self.reynolds_rate_s = math.nan
        # playback
        self.data: PlaybackData | None = None
        self.pscene: PlaybackScene | None = None
        self.owns_scene = False
        self._orbits_framed = False  # the first playback of the tab frames its orbits
        self.playing = True
        self.rate = RATES[DEFAULT_RATE]
        self.t_play = 0.0
        self._dirty = False
        self._scrub_t = 0.0
        self._pad_t = -math.inf
        self.running = False  # a run computes: the scene holds still (the cores go to it)
        self.frames = 0
        self.pad_failures = 0
        # plots
        self.channel = DEFAULT_CHANNEL
        self.orbit_station = next((s for s in self.stations if s.upper().startswith("BRG")),
                                  self.stations[0])  # fmt: skip
        self.compare = False
        self.specs: dict[str, figures.FigureSpec] = {}
        self.plots_version = 0
        # timings (benchmarks/explorer.py): click -> run done -> playback ready -> first frame
        self.t_click = self.t_done = self.t_ready = self.t_first_frame = math.nan
        self.errors: list[str] = []
        self.exports: list = []
        self.panel: RunPanel | None = None
        if client is not None and am.coupled:
            self.panel = RunPanel(client.gui, self, self.stations)
        if am.coupled:
            self.s.plot_queue.submit((session.id, "reynolds_rate"), self._measure_rate)

    # ------------------------------------------------------------------------ inputs

    def force_model_label(self, name: str) -> str:
        lab = FORCE_MODEL_LABELS[name]
        if name == "reynolds" and math.isfinite(self.reynolds_rate_s):
            est = estimate_wall_s(self.reynolds_rate_s, self.settings.duration_s)
            lab += f" (≈ {duration_text(est)})"
        return lab

    def force_model_options(self) -> tuple[str, ...]:
        return tuple(self.force_model_label(n) for n in FORCE_MODEL_LABELS)

    def set_force_model_label(self, label: str) -> None:
        name = next((n for n, lab in FORCE_MODEL_LABELS.items() if label.startswith(lab)), None)
        if name is not None:
            self.set("force_model", name)

    def set(self, field: str, value) -> None:
        """Change one run setting (checked when the run starts)."""
        from dataclasses import replace

        with self._lock:
            self.settings = replace(self.settings, **{field: value})
            if field == "duration_s":
                self._show_estimate()

    def _measure_rate(self) -> None:
        p = self.session.point
        state = np.array([p.y_m, p.theta_rad, p.psi_rad]) if p.coupled else np.zeros(3)
        try:
            self.reynolds_rate_s = reynolds_rate(self.s.am.thrust, state, p.speed_rad_s)
        except Exception:  # noqa: BLE001 - the estimate is optional
            traceback.print_exc()
        self._show_estimate()

    def estimate_text(self) -> str:
        if not math.isfinite(self.reynolds_rate_s):
            return "Reynolds: time estimate being measured …"
        d = self.settings.duration_s
        est = estimate_wall_s(self.reynolds_rate_s, d)
        return (f"Reynolds: ≈ {duration_text(est)} for {d:g} s simulated "
                f"({1e3 * self.reynolds_rate_s:.1f} ms per film solve, measured here)")  # fmt: skip

    def _show_estimate(self) -> None:
        pn = self.panel
        if pn is None or self.closed:
            return
        name = self.settings.force_model
        # only what changed is sent: rewriting the options closes a list the user has open
        options = tuple(self.force_model_options())
        if tuple(pn.force_model.options) != options:
            pn.force_model.options = options
        label = self.force_model_label(name)
        if pn.force_model.value != label:
            pn.force_model.value = label
        text = self.estimate_text()
        if pn.estimate_md.content != text:
            pn.estimate_md.content = text

    # -------------------------------------------------------------------------- runs

    def simulate(self) -> SimRun | None:
        """Start a run at the tab's operating point with the panel's settings."""
        from dataclasses import replace

        p = self.session.point
        with self._lock:
            self.running = True  # no frame of an older run from here on (timings below)
            self.t_click = time.perf_counter()
            self.t_done = self.t_ready = self.t_first_frame = math.nan
            self.settings = replace(self.settings, load_n=self.session.load_kn * 1e3,
                                    speed_rad_s=p.speed_rad_s)  # fmt: skip
            settings = self.settings
        try:
            run = self.simulator.start(settings)
            with self._lock:
                self.running = True
                self.owns_scene = True  # the mode animation stops; the playback follows
            return run
        except Exception as exc:  # noqa: BLE001 - bad settings: said in the panel
            self.running = False
            msg = f"cannot start: {exc}"
            self.errors.append(msg)
            self.status_md = msg
            if self.panel is not None:
                self.panel.status.content = msg
            return None

    def cancel(self) -> None:
        self.simulator.cancel()

    def wait(self, timeout: float = 600.0) -> SimRun | None:
        """Block until the current run is done and its playback (if any) is ready."""
        run = self.simulator.wait(timeout)
        t_end = time.monotonic() + timeout
        while run is not None and run.record is not None and time.monotonic() < t_end:
            if self.data is not None and self.data.result is run.result:
                break
            if run.error:
                break
            time.sleep(0.02)
        return run

    def _on_run(self, run: SimRun) -> None:
        """Progress and the end of a run (simulation queue thread)."""
        if self.closed:
            return
        self.progress_value = 100.0 * run.progress
        self.status_md = run.outcome_text()
        pn = self.panel
        if pn is not None:
            pn.progress.value = self.progress_value
            pn.progress.animated = run.state == "running"
            pn.status.content = self.status_md
            pn.cancel.disabled = run.state == "done"
        if run.state == "done" and run is self.simulator.current:
            self.t_done = time.perf_counter()
            self.running = False
            if run.record is not None:
                self._load_playback(run)
            elif self.data is None:
                self.release_scene()  # nothing to play: back to the modes
            else:
                self._dirty = True
                self.s.animator.wake()
            self._refresh_plots()

    # ---------------------------------------------------------------------- playback

    def caption(self, t_s: float | None = None) -> str:
        """Model, operating point, run, time (the view's label and screenshot captions)."""
        run = self.simulator.current
        if run is None:
            return self.s.am.rotor.name
        st = run.settings
        rpm = st.speed_rad_s * 60 / (2 * math.pi)
        txt = (f"{self.s.am.rotor.name} — {st.load_n / 1e3:.0f} kN, {rpm:.0f} rpm — "
               f"{FORCE_MODEL_LABELS[st.force_model]} run {run.number}")  # fmt: skip
        if t_s is not None:
            txt += f" — t = {t_s:.4f} s — ×{self.session.magnification:g}"
        return txt

    def _load_playback(self, run: SimRun) -> None:
        try:
            data = PlaybackData(run.result, self.s.am.machine, self.s.geom)
        except Exception as exc:  # noqa: BLE001 - the record stays exportable
            traceback.print_exc()
            self.errors.append(f"playback: {type(exc).__name__}: {exc}")
            return
        s = self.session
        cap = self.caption()
        with self._lock:
            if self.closed:
                return
            if self.pscene is not None:
                self.pscene.remove()
                self.pscene = None
            self.data = data
            self.t_play = 0.0
            self.playing = True
            if s.scene is not None:
                self.pscene = PlaybackScene(s.client.scene, data, cap)
            self.owns_scene = True
            self._dirty = True
            first_view = not self._orbits_framed and s.view == "machine"
            self._orbits_framed = True
            self.t_ready = time.perf_counter()
            self.t_first_frame = math.nan  # a frame of the previous run may have come since
        pn = self.panel
        if pn is not None:
            pn.time.max = max(data.duration_s, 1e-3)
            pn.time.value = 0.0
            pn.time.disabled = False
            pn.play.disabled = False
            pn.play.value = True
            pn.modes.disabled = False
            pn.frame_orbits.disabled = False
            for b in pn.exports.values():
                b.disabled = False
            pn.playback_md.content = self.playback_text()
            chans = tuple(run.record.channel_names)
            pn.channel.options = chans
            pn.channel.value = self.channel if self.channel in chans else DEFAULT_CHANNEL
        if first_view:  # a tab's first run: the orbits readable without looking for them
            self.frame_orbits()
        s.s.animator.wake()
        self.s.plot_queue.submit((s.id, "playback-labels"), self._relabel, LABEL_REFRESH_S)

    def _relabel(self) -> None:
        """The playback's labels once more (see :meth:`PlaybackScene.add_labels`)."""
        with self._lock:
            if self.pscene is not None and not self.closed:
                self.pscene.add_labels(visible=self.owns_scene)

    def frame_orbits(self) -> None:
        """Put the tab's camera square onto the row of orbit plots."""
        d, client = self.data, self.client
        if d is None or client is None:
            return
        from explorer.scene import apply_camera

        cam = client.camera
        try:
            fov, aspect = cam.fov, cam.image_width / max(cam.image_height, 1)
        except (AttributeError, AssertionError):  # no camera message from the page yet
            fov, aspect = None, 1.6
        with client.atomic():
            apply_camera(cam, d.orbit_camera(fov, aspect))

    def playback_text(self) -> str:
        d = self.data
        if d is None:
            return ""
        scales = ", ".join(
            f"{name} {d.orbit_divs_m[k] * 1e6:g} µm (peak {d.orbit_peaks_m[k] * 1e6:.3g})"
            for k, (name, _, _) in enumerate(d.orbits)
        )
        return (f"Shaft, collar and pad gaps ×{self.session.magnification:g} (the magnification "
                f"of the mode view); orbit plots above the machine, one grid division: "
                f"{scales}; pads tilted and coloured by their mean film "
                f"pressure from the Reynolds solution at the recorded collar state.")  # fmt: skip

    def set_playing(self, on: bool) -> None:
        with self._lock:
            self.playing = bool(on)
            if on and not self.owns_scene and self.data is not None:
                self._take_scene()
        self.s.animator.wake()

    def set_rate(self, label: str) -> None:
        self.rate = RATES.get(label, self.rate)

    def seek(self, t_s: float) -> None:
        """Show the frame at ``t_s`` (the scrubber)."""
        with self._lock:
            if self.data is None:
                return
            self.t_play = float(np.clip(t_s, 0.0, self.data.duration_s))
            self._dirty = True
            if not self.owns_scene:
                self._take_scene()
        self.s.animator.wake()

    def _take_scene(self) -> None:
        self.owns_scene = True
        self._dirty = True
        if self.pscene is not None:
            self.pscene.set_visible(True)
        if self.panel is not None:
            self.panel.modes.disabled = False

    def release_scene(self) -> None:
        """Back to the mode-shape animation (the run and its playback are kept)."""
        s = self.session
        with self._lock:
            self.owns_scene = False
            if self.pscene is not None:
                self.pscene.set_visible(False)
            if self.panel is not None:
                self.panel.modes.disabled = True
        with s._lock:
            s._pose_dirty = True
            s._show_pads()
        s.s.animator.wake()

    def wants_frames(self) -> bool:
        if self.running or self.data is None:
            return False
        return self.playing or self._dirty or self.session._pose_dirty

    def frame_at(self, t_s: float):
        """The playback frame at ``t_s`` with the tab's magnification (no drawing)."""
        return self.data.frame(t_s, self.session.magnification)

    def frame(self, dt_s: float) -> None:
        """Advance the playback clock (when playing) and push one frame to the scene."""
        s = self.session
        with self._lock:
            d = self.data
            if d is None or self.closed or self.running:
                return
            if self.playing:
                self.t_play += dt_s * self.rate
                if self.t_play > d.duration_s:
                    self.t_play = 0.0  # loop
            still = self._dirty or s._pose_dirty or not self.playing
            self._dirty = False
            s._pose_dirty = False
            t = self.t_play
        fr = self.frame_at(t)
        pads = None
        now = time.monotonic()
        if still or now - self._pad_t >= PAD_PERIOD_S:
            self._pad_t = now
            try:
                pads = d.pad_frame(fr.index)
                if not pads.ok:
                    self.pad_failures += 1
            except Exception:  # noqa: BLE001 - the pads keep their last pose
                self.pad_failures += 1
                traceback.print_exc()
        opts = dict(magnification=s.magnification, tilt_exaggeration=s.tilt_exaggeration,
                    exploded=s.exploded and s.view == "bearing")  # fmt: skip
        if s.scene is not None and self.pscene is not None:
            with s.client.atomic():
                self.pscene.push(fr, s.scene, pads, opts)
        self.frames += 1
        if math.isnan(self.t_first_frame):
            self.t_first_frame = time.perf_counter()
        pn = self.panel
        if pn is not None and now - self._scrub_t >= SCRUBBER_PERIOD_S:
            self._scrub_t = now
            pn.time.value = round(t, 4)

    # ------------------------------------------------------------------------- plots

    def set_channel(self, name: str) -> None:
        self.channel = str(name)
        self._refresh_plots()

    def set_orbit_station(self, name: str) -> None:
        self.orbit_station = str(name)
        self._refresh_plots()

    def set_compare(self, on: bool) -> None:
        self.compare = bool(on)
        self._refresh_plots()

    def _refresh_plots(self) -> None:
        if not self.closed:
            self.s.plot_queue.submit((self.session.id, "run_plots"), self._render_plots, 0.05)

    def figure_specs(self) -> dict[str, figures.FigureSpec]:
        run = self.simulator.current
        if run is None:
            return {}
        return run_figures(run, self.simulator.previous, self.channel, self.orbit_station,
                           self.compare)  # fmt: skip

    def _render_plots(self) -> None:
        try:
            specs = self.figure_specs()
        except Exception as exc:  # noqa: BLE001 - said in the panel instead of a plot
            traceback.print_exc()
            self.errors.append(f"run plots: {type(exc).__name__}: {exc}")
            return
        self.specs = specs
        pn = self.panel
        if pn is not None and not self.closed:
            plots = pn.ensure_plots() if specs else pn.plots
            for name, spec in specs.items():
                plots[name].show_spec(spec)
        self.plots_version += 1

    # ------------------------------------------------------------------------ export

    def base_name(self) -> str:
        """File-name stem of the current run's exports (model, load, force model, run)."""
        return self._base() if self.simulator.current is not None else "run"

    def deliver(self, name: str, data: bytes) -> None:
        """A download in the tab's browser and the server copy (a plot's PNG or CSV)."""
        try:
            self.exports.append(self.s.exporter.deliver(self.client, name, data))
        except Exception as exc:  # noqa: BLE001 - shown to the user
            traceback.print_exc()
            self.errors.append(f"download {name} failed: {type(exc).__name__}: {exc}")
            self.session._notify("Download failed", str(exc))

    def _base(self) -> str:
        run = self.simulator.current
        st = run.settings
        return (f"{export.slug(self.s.am.rotor.name)}-{st.load_n / 1e3:+.0f}kN-"
                f"{st.force_model}-run{run.number}")  # fmt: skip

    def export_data(self, kind: str) -> tuple[str, bytes]:
        """(download name, bytes) of a run export (``run_screenshot`` excluded)."""
        run = self.simulator.current
        if run is None or run.record is None:
            raise ValueError("no run with a record yet")
        base = self._base()
        if kind == "record_npz":
            return f"{base}.npz", record_bytes(run.record, ".npz")
        if kind == "record_csv":
            return f"{base}.csv", record_bytes(run.record, ".csv")
        if kind == "run_plots":
            specs = self.specs or self.figure_specs()
            files = {}
            for name, spec in specs.items():
                files[f"{name}.png"] = figures.to_png(spec)
                files[f"{name}.csv"] = figures.to_csv(spec)
            return f"{base}-plots.zip", export.zip_files(files)
        if kind == "playback_html":
            if self.data is None:
                raise ValueError("the run has no playback")
            cam = None
            if self.client is not None:
                from explorer.scene import CameraPose

                c = self.client.camera
                cam = CameraPose(np.array(c.position), np.array(c.look_at),
                                 np.array(c.up_direction), 0.0)  # fmt: skip
            html = recorded_playback_html(
                self.data, self.caption(), self.session.magnification,
                tilt_exaggeration=self.session.tilt_exaggeration, camera=cam,
            )  # fmt: skip
            return f"{base}-playback.html", html
        raise ValueError(f"unknown run export {kind!r}")

    def export(self, kind: str) -> threading.Thread:
        """Download a run export in the tab's browser (server copy kept); built in a thread
        of its own (a recorded playback takes seconds; the plot queue stays free)."""

        def job() -> None:
            try:
                if kind == "run_screenshot":
                    self.screenshot()
                    return
                name, data = self.export_data(kind)
                self.exports.append(self.s.exporter.deliver(self.client, name, data))
            except Exception as exc:  # noqa: BLE001 - shown to the user
                traceback.print_exc()
                msg = f"export {kind} failed: {type(exc).__name__}: {exc}"
                self.errors.append(msg)
                self.session._notify("Export failed", msg)

        th = threading.Thread(target=job, name=f"explorer-run-export-{kind}", daemon=True)
        th.start()
        return th

    def screenshot(self, size: tuple[int, int] = SCREENSHOT_SIZE):
        img = self.client.get_render(height=size[0], width=size[1], transport_format="png",
                                     timeout=RENDER_TIMEOUT_S)  # fmt: skip
        cap = self.caption(self.t_play)
        path = self.s.exporter.deliver(self.client, f"{self._base()}-screenshot.png",
                                       export.captioned_png(img, cap))  # fmt: skip
        self.exports.append(path)
        return path, img

    # ------------------------------------------------------------------------- close

    def close(self) -> None:
        self.closed = True
        self.simulator.cancel()


def zip_names(data: bytes) -> list[str]:
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        return z.namelist()
