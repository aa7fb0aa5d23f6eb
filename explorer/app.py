"""The viser app: scene, controls, background computations, animation, export.

Threads: viser runs its own event loop; GUI callbacks run in viser's thread pool and only
record requests. One *worker* thread computes operating points (debounced, latest request
wins), one *sweep* thread runs the Campbell and load sweeps with a progress bar, one
*animation* thread pushes the mode-shape frames (bone poses only, inside
``server.atomic()``). Nothing long ever runs on the event loop, so the page never freezes;
a failed computation shows its message and leaves the previous state on screen.
"""

from __future__ import annotations

import io
import math
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from explorer import compute, export, plots
from explorer.geometry import MachineGeometry, build_geometry, unit_cylinder_y

FRAME_RATE_HZ = 45.0  # animation frames pushed per second (target)
DEBOUNCE_S = 0.25  # quiet time after the last slider move before recomputing
PRESSURE_SCALE_PA = 5e6  # colour map top: SPEC §3 peak-pressure guideline (5 MPa)
DEFAULT_EXAGGERATION_PCT = 3.0  # peak mode displacement drawn, % of the rotor length
DEFAULT_PAD_TILT_EXAGGERATION = 20.0  # pad tilts (~3 mrad) magnified to be visible
EXPLODE_FRACTION = 1.5  # exploded view: pads moved this many collar radii off the collar
SCREENSHOT_SIZE = (720, 1280)  # (height, width) of the screenshot render
RENDER_TIMEOUT_S = 30.0
BACKGROUND_COLOUR = (250, 250, 252)


@dataclass
class _Anim:
    """Complex bone-station values of the selected mode (precomputed per selection)."""

    u: np.ndarray
    w: np.ndarray
    du_dy: np.ndarray
    dw_dy: np.ndarray
    axial: complex


class _Cancelled(Exception):
    pass


def _pressure_colours(p_pa: np.ndarray) -> np.ndarray:
    from matplotlib import colormaps

    t = np.clip(np.asarray(p_pa, float) / PRESSURE_SCALE_PA, 0.0, 1.0)
    return (255 * colormaps["inferno"](0.1 + 0.85 * t)[..., :3]).astype(np.uint8)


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
        self.export_dir = Path(export_dir)
        self.sweep_points = sweep_points
        self.campbell_speeds = campbell_speeds
        self.frame_rate_hz = frame_rate_hz
        import viser  # lazily: the solver stays importable without the UI stack

        self.server = viser.ViserServer(host=host, port=port, verbose=verbose)
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._cv = threading.Condition()
        self._pending: tuple[float, float, float] | None = None  # (load, speed, t_request)
        self._quiet_gui = False
        self._anim: _Anim | None = None
        self._phase = 0.0
        self.point: compute.OperatingPoint | None = None
        self.selected = 0
        self.campbell = None
        self.sweep = None
        self.errors: list[str] = []
        self.frames = 0  # animation frames pushed
        self.applied = 0  # operating points applied to the scene
        self.last_latency_s = math.nan  # slider event -> scene and GUI updated
        self.last_compute_s = math.nan
        self._sweep_gen = 0
        self._sweep_threads: list[threading.Thread] = []
        self.frame_push_s: list[float] = []  # wall time of the last pushes (benchmark)
        self._figs: dict[str, object] = {}
        self.server.scene.set_up_direction("+z")
        self._build_scene()
        self._build_gui()
        self._frame_machine(self.server.initial_camera)
        # thrust-free modes first (a fraction of a second): the scene is live at once
        self._apply_point(
            compute.compute_point(_thrust_free(self.am), 0.0, self.am.rotor.speed_rad_s), None
        )
        self._threads = [
            threading.Thread(target=self._worker_loop, name="explorer-worker", daemon=True),
            threading.Thread(target=self._animation_loop, name="explorer-animation", daemon=True),
        ]
        for t in self._threads:
            t.start()
        if self.am.coupled:
            self.request(self.load_slider.value * 1e3, self.speed_rad_s)
        self.start_sweeps()

    # ----------------------------------------------------------------------------- info

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    @property
    def speed_rad_s(self) -> float:
        return float(self.speed_slider.value) * 2 * math.pi / 60.0

    def wait_idle(self, timeout: float = 60.0) -> bool:
        """Block until no operating-point request is pending or running."""
        t_end = time.monotonic() + timeout
        with self._cv:
            while self._pending is not None or self._busy:
                left = t_end - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(min(left, 0.1))
        return True

    # ---------------------------------------------------------------------------- scene

    def _build_scene(self) -> None:
        sc = self.server.scene
        g = self.geom
        st = g.stations
        rest_pos = np.stack([np.zeros(len(st)), st.y_m, np.zeros(len(st))], 1)
        rest_q = np.tile([1.0, 0.0, 0.0, 0.0], (len(st), 1))
        self.shaft_handles = []
        for part in g.shaft:
            h = sc.add_mesh_skinned(
                f"/rotor/{part.name}",
                part.vertices,
                part.faces,
                bone_wxyzs=rest_q[part.bones],
                bone_positions=rest_pos[part.bones],
                skin_weights=part.skin_weights,
                color=part.colour,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )
            self.shaft_handles.append(h)
        self.disk_handle = None
        if g.disks:
            cyl = unit_cylinder_y()
            scales = np.array([[d.radius_m, d.thickness_m, d.radius_m] for d in g.disks])
            self.disk_handle = sc.add_batched_meshes_simple(
                "/rotor/disks",
                cyl.vertices,
                cyl.faces,
                batched_wxyzs=rest_q[g.disk_bones],
                batched_positions=rest_pos[g.disk_bones],
                batched_scales=scales,
                batched_colors=np.array([d.colour for d in g.disks], np.uint8),
                lod="off",
                cast_shadow=False,
                receive_shadow=False,
            )
        for h in g.housings:
            sc.add_mesh_simple(
                f"/housings/{h.name}",
                h.mesh.vertices,
                h.mesh.faces,
                color=(120, 170, 230),
                opacity=0.35,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )
        self.pad_handles = {}
        self.pivot_handles = {}
        for s in g.pads:
            pos, q = s.transforms(np.zeros(s.n_pads))
            self.pad_handles[s.side] = sc.add_batched_meshes_simple(
                f"/thrust/pads_{s.side}",
                s.vertices,
                s.faces,
                batched_wxyzs=q,
                batched_positions=pos,
                batched_colors=_pressure_colours(np.zeros(s.n_pads)),
                lod="off",
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )
            self.pivot_handles[s.side] = sc.add_line_segments(
                f"/thrust/pivots_{s.side}", s.pivot_lines(), colors=(20, 20, 20), thickness=0.006
            )
        self.pressure_handle = None
        for lab in g.labels:
            sc.add_label(
                f"/labels/{lab.name}", lab.text, position=lab.position, anchor="bottom-center"
            )
        r = g.max_radius_m
        sc.add_grid(
            "/floor",
            width=2 * r * 4,
            height=g.length_m * 1.2,
            plane="xy",
            position=(0.0, g.length_m / 2, -1.5 * r),
            cell_size=0.5 if g.length_m > 5 else 0.05,
            section_size=2.0 if g.length_m > 5 else 0.25,
        )

    def _frame_machine(self, cam) -> None:
        L = self.geom.length_m
        look = np.array([0.0, 0.58 * L, 0.0])  # right of centre: the GUI panel covers the right
        d = np.array([1.0, -0.32, 0.42])
        cam.position = look + 0.78 * L * d / np.linalg.norm(d)
        cam.look_at = look

    def _frame_thrust(self, cam) -> None:
        c = self.geom.collar
        if c is None:
            return self._frame_machine(cam)
        y = float(self.am.rotor.node_y_m[c.node])
        look = np.array([0.0, y, 0.0])
        d = np.array([0.8, 0.5, 0.42])  # from the coupling side: the compressor disks are big
        cam.position = look + 7.0 * c.radius_m * d / np.linalg.norm(d)
        cam.look_at = look

    # ------------------------------------------------------------------------------ GUI

    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="large")
        rotor = self.am.rotor
        with gui.add_folder("Operating point"):
            self.load_slider = gui.add_slider(
                "Axial load (kN)",
                min=compute.LOAD_RANGE_N[0] / 1e3, max=compute.LOAD_RANGE_N[1] / 1e3, step=1.0,
                 initial_value=0.0, disabled=not self.am.coupled,
                hint="static axial load; negative presses the collar onto the direct pads",
            )  # fmt: skip
            sp = compute.campbell_speeds(rotor, 2) * 60 / (2 * math.pi)
            lo, hi = 10.0 * math.ceil(sp[0] / 10), 10.0 * math.floor(sp[-1] / 10)
            self.speed_slider = gui.add_slider(
                "Speed (rpm)", min=lo, max=hi, step=10.0,
                initial_value=float(round(rotor.speed_rad_s * 60 / (2 * math.pi))),
            )  # fmt: skip
            self.status_md = gui.add_markdown("starting…")
            self.progress = gui.add_progress_bar(0.0, animated=True)
            self.progress_md = gui.add_markdown("")
        with gui.add_folder("Mode shape"):
            self.mode_dropdown = gui.add_dropdown("Mode", ("…",))
            self.play = gui.add_checkbox("Play", True)
            self.exaggeration = gui.add_slider(
                "Amplitude (% of length)",
                min=0.0,
                max=10.0,
                step=0.1,
                initial_value=DEFAULT_EXAGGERATION_PCT,
            )
            self.anim_speed = gui.add_slider(
                "Animation (cycles/s)", min=0.05, max=3.0, step=0.05, initial_value=0.5
            )
            self.mode_md = gui.add_markdown("")
        with gui.add_folder("View"):
            b_machine = gui.add_button("Frame machine")
            b_thrust = gui.add_button("Frame thrust bearing", disabled=self.geom.collar is None)
            self.tilt_exag = gui.add_slider(
                "Pad tilt ×",
                min=1.0,
                max=200.0,
                step=1.0,
                initial_value=DEFAULT_PAD_TILT_EXAGGERATION,
            )
            self.explode = gui.add_checkbox(
                "Exploded thrust bearing",
                False,
                hint="move the pads off the collar to see the pressure fields",
            )
            gui.add_markdown(
                f"Pad colour: mean pressure, 0 … {PRESSURE_SCALE_PA / 1e6:g} MPa (inferno)."
            )
        with gui.add_folder("Export"):
            b_shot = gui.add_button("Screenshot (PNG)")
            b_mj = gui.add_button("Modes (JSON)")
            b_mc = gui.add_button("Modes (CSV)")
            b_eq = gui.add_button("Equilibrium (JSON)")
            b_pl = gui.add_button("Plots (PNG)")
        tabs = gui.add_tab_group()
        self.plot_images = {}
        blank = np.full(
            (int(plots.FIGSIZE_IN[1] * plots.DPI), int(plots.FIGSIZE_IN[0] * plots.DPI), 3),
            255,
            np.uint8,
        )
        for name in plots.PLOT_NAMES:
            with tabs.add_tab(
                plots.PLOT_TITLES[name].split()[0] if name != "axial_frequency" else "Axial f"
            ):
                self.plot_images[name] = gui.add_image(blank, format="png")

        self.load_slider.on_update(
            lambda _: self.request(self.load_slider.value * 1e3, self.speed_rad_s)
        )
        self.speed_slider.on_update(lambda _: self._on_speed())
        self.mode_dropdown.on_update(lambda _: self._on_mode())
        self.exaggeration.on_update(lambda _: None)
        self.tilt_exag.on_update(lambda _: self._update_pads())
        self.explode.on_update(lambda _: self._update_pads())
        b_machine.on_click(lambda e: self._frame_machine(e.client.camera))
        b_thrust.on_click(lambda e: self._frame_thrust(e.client.camera))
        b_shot.on_click(lambda e: self._guard(lambda: self.screenshot(e.client), e.client))
        b_mj.on_click(
            lambda e: self._download(e.client, "modes.json", lambda: export.modes_json(self.point))
        )
        b_mc.on_click(
            lambda e: self._download(e.client, "modes.csv", lambda: export.modes_csv(self.point))
        )
        b_eq.on_click(
            lambda e: self._download(
                e.client, "equilibrium.json", lambda: export.equilibrium_json(self.point)
            )
        )
        b_pl.on_click(lambda e: self._guard(lambda: self.export_plots(e.client), e.client))

    def _guard(self, fn: Callable[[], object], client=None) -> None:
        """Run a user action; report a failure in the page instead of losing it."""
        try:
            fn()
        except Exception as exc:  # noqa: BLE001 - shown to the user, the app goes on
            self._report_error(f"{type(exc).__name__}: {exc}", client)

    def _report_error(self, msg: str, client=None) -> None:
        self.errors.append(msg)
        targets = [client] if client is not None else list(self.server.get_clients().values())
        for c in targets:
            c.add_notification("Explorer error", msg, color="red", auto_close_seconds=10.0)
        self.status_md.content = f"**Error:** {msg}"

    # ------------------------------------------------------------------------- requests

    def request(self, load_n: float, speed_rad_s: float) -> None:
        """Ask for an operating point; the worker takes the latest after ``DEBOUNCE_S``."""
        if (
            not self.am.coupled
            and abs(speed_rad_s - (self.point.speed_rad_s if self.point else -1)) < 1e-9
        ):
            return
        with self._cv:
            self._pending = (float(load_n), float(speed_rad_s), time.perf_counter())
            self._cv.notify_all()

    _busy = False

    def _on_speed(self) -> None:
        self.request(self.load_slider.value * 1e3, self.speed_rad_s)
        self.start_sweeps()

    def _worker_loop(self) -> None:
        while not self._stop.is_set():
            with self._cv:
                while self._pending is None and not self._stop.is_set():
                    self._cv.wait(0.2)
                if self._stop.is_set():
                    return
                while time.perf_counter() - self._pending[2] < DEBOUNCE_S:  # debounce
                    self._cv.wait(DEBOUNCE_S)
                    if self._stop.is_set():
                        return
                load, speed, t_req = self._pending
                self._pending = None
                self._busy = True
            try:
                self.status_md.content = (
                    f"computing {load / 1e3:.0f} kN, {speed * 60 / (2 * math.pi):.0f} rpm …"
                )
                start = self.point if (self.point is not None and self.point.coupled) else None
                p = compute.compute_point(self.am, load, speed, start)
                self.last_compute_s = p.elapsed_s
                self._apply_point(p, t_req)
            except Exception as exc:  # noqa: BLE001 - any solver failure: report, keep going
                traceback.print_exc()
                self._report_error(
                    f"operating point {load / 1e3:.0f} kN failed: {type(exc).__name__}: {exc}"
                )
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()

    # ------------------------------------------------------------------- apply results

    def _apply_point(self, p: compute.OperatingPoint, t_request: float | None) -> None:
        with self._lock:
            prev_shape = None
            if self.point is not None and len(self.point.modes) > self.selected:
                prev_shape = self.point.modes.shapes[self.selected]
            k, m = compute.follow_mode(prev_shape, p.modes, self.selected)
            self.point = p
            self.selected = k
            self._quiet_gui = True
            try:
                opts = tuple(self._mode_label(i) for i in range(len(p.modes)))
                self.mode_dropdown.options = opts
                self.mode_dropdown.value = opts[k]
            finally:
                self._quiet_gui = False
            self._set_anim()
            self._update_pads()
            self._update_status(m)
            self.applied += 1
            if t_request is not None:
                self.last_latency_s = time.perf_counter() - t_request
        self._update_plots()

    def _mode_label(self, i: int) -> str:
        m = self.point.modes
        return (
            f"{i + 1}: {m.frequency_hz[i]:.2f} Hz, h={m.h[i]:.3f}, {m.direction[i]}, "
            f"axial {100 * m.axial_participation[i]:.0f}%"
        )

    def _on_mode(self) -> None:
        if self._quiet_gui or self.point is None:
            return
        with self._lock:
            opts = self.mode_dropdown.options
            if self.mode_dropdown.value in opts:
                self.selected = opts.index(self.mode_dropdown.value)
                self._set_anim()
                self._update_status(None)

    def select_mode(self, k: int) -> None:
        """Select mode k (as the dropdown does)."""
        self.mode_dropdown.value = self.mode_dropdown.options[k]

    def _set_anim(self) -> None:
        ops = self.geom.operators
        q = self.point.modes.shapes[self.selected]
        self._anim = _Anim(
            ops["u"] @ q, ops["w"] @ q, ops["du_dy"] @ q, ops["dw_dy"] @ q, complex(q[-1])
        )

    def _update_status(self, mac_value: float | None) -> None:
        p = self.point
        m = p.modes
        k = self.selected
        if p.coupled:
            eq = (
                f"**{p.load_n / 1e3:.0f} kN, {p.speed_rad_s * 60 / (2 * math.pi):.0f} rpm** — "
                f"y = {p.y_m * 1e6:.1f} µm, θ = {p.theta_rad * 1e6:.1f} µrad, "
                f"ψ = {p.psi_rad * 1e6:.1f} µrad, "
                f"M_x = {p.mx_nm:.0f} N·m; axial mode {p.modes.frequency_hz[p.axial_mode]:.2f} Hz "
                f"(computed in {p.elapsed_s:.1f} s; {p.status})"
            )
            if p.bearing is not None:
                eq += f"; min film {p.bearing.min_film_m * 1e6:.1f} µm"
        else:
            rpm = p.speed_rad_s * 60 / (2 * math.pi)
            eq = f"**{rpm:.0f} rpm** — thrust-free modes ({p.message or 'rotor only'})"
        self.status_md.content = eq
        txt = (
            f"Mode {k + 1}: **{m.frequency_hz[k]:.2f} Hz**, h = {m.h[k]:.3f}, {m.direction[k]}, "
            f"{m.whirl[k]} whirl, axial participation {100 * m.axial_participation[k]:.1f} %"
        )
        if mac_value is not None and self.applied > 0:
            txt += f" (followed by MAC {mac_value:.2f})"
        self.mode_md.content = txt

    def _update_pads(self) -> None:
        p = self.point
        if not self.geom.pads or p is None:
            return
        b = p.bearing
        exag = float(self.tilt_exag.value)
        c = self.geom.collar
        offset = EXPLODE_FRACTION * c.radius_m if self.explode.value else 0.0
        fields = []
        i0 = 0
        with self.server.atomic():
            for s in self.geom.pads:
                n = s.n_pads
                tilt = np.zeros(n) if b is None else b.tilt_rad[i0 : i0 + n]
                pos, q = s.transforms(tilt, exag, offset)
                h = self.pad_handles[s.side]
                h.batched_positions = pos
                h.batched_wxyzs = q
                if b is not None:
                    area = 0.5 * s.arc_rad * (s.r_outer_m**2 - s.r_inner_m**2)
                    h.batched_colors = _pressure_colours(b.load_n[i0 : i0 + n] / area)
                self.pivot_handles[s.side].points = s.pivot_lines(offset)
                if b is not None and b.fields is not None:
                    f = next((f for f in b.fields if f.side == s.side), None)
                    if f is not None:
                        fields.append(_pressure_field_mesh(s, f, pos, q))
                i0 += n
        if fields:
            import trimesh

            mesh = trimesh.util.concatenate(fields)
            self.pressure_handle = self.server.scene.add_mesh_trimesh("/thrust/pressure", mesh)

    # --------------------------------------------------------------------------- sweeps

    def start_sweeps(self) -> None:
        """(Re)start the background Campbell + load sweep; a running one is cancelled."""
        with self._lock:
            self._sweep_gen += 1
            gen = self._sweep_gen
        t = threading.Thread(
            target=self._sweep_loop,
            args=(gen, self.speed_rad_s),
            name="explorer-sweep",
            daemon=True,
        )
        self._sweep_threads.append(t)
        t.start()

    def _sweep_loop(self, gen: int, speed: float) -> None:
        def prog(label: str, base: float, share: float):
            def cb(i: int, n: int) -> None:
                if gen != self._sweep_gen or self._stop.is_set():
                    raise _Cancelled
                self.progress.value = 100.0 * (base + share * i / n)
                self.progress_md.content = f"{label}: {i}/{n}"

            return cb

        try:
            n_sw = self.sweep_points if self.am.coupled else 0
            share_c = 0.15 if n_sw else 1.0
            if self.campbell is None and self.campbell_speeds > 0:
                self.campbell = compute.compute_campbell(
                    self.am, self.campbell_speeds, prog("Campbell", 0.0, share_c)
                )
                if self._stop.is_set():
                    return
                self._update_plots()
            if n_sw:
                self.sweep = None
                self._update_plots()
                sw = compute.compute_sweep(
                    self.am,
                    compute.sweep_loads(n_sw),
                    speed,
                    prog("load sweep", share_c, 1 - share_c),
                )
                if gen == self._sweep_gen:
                    self.sweep = sw
            if self._stop.is_set():
                return
            self.progress.value = 100.0
            self.progress_md.content = "background sweeps done"
            self._update_plots()
        except _Cancelled:
            return
        except Exception as exc:  # noqa: BLE001 - reported in the page; the app stays usable
            traceback.print_exc()
            self._report_error(f"background sweep failed: {type(exc).__name__}: {exc}")

    # ---------------------------------------------------------------------------- plots

    def figures(self) -> dict[str, object]:
        """The five plots at the current state (matplotlib Figures)."""
        p = self.point
        load = p.load_n if p is not None else 0.0
        speed = p.speed_rad_s if p is not None else self.am.rotor.speed_rad_s
        out = {}
        if self.campbell is not None:
            out["campbell"] = plots.campbell_figure(self.campbell, speed)
        else:
            out["campbell"] = plots.placeholder_figure(
                "Campbell diagram", "computing in the background …"
            )
        sw = self.sweep
        for name in plots.PLOT_NAMES[1:]:
            title = plots.PLOT_TITLES[name]
            if not self.am.coupled:
                out[name] = plots.placeholder_figure(
                    title, "no thrust bearing in this model:\nno load sweep"
                )
            elif sw is None:
                out[name] = plots.placeholder_figure(
                    title, "load sweep computing in the background …"
                )
            elif name == "sensitivity":
                out[name] = plots.sensitivity_figure(sw, load)
            elif name == "stability":
                out[name] = plots.stability_figure(sw, load)
            elif name == "s_curve":
                out[name] = plots.s_curve_figure(sw, load, p.y_m if p is not None else math.nan)
            else:
                f_now = (
                    p.modes.frequency_hz[p.axial_mode]
                    if (p is not None and p.coupled)
                    else math.nan
                )
                out[name] = plots.axial_frequency_figure(sw, load, f_now)
        return out

    def _update_plots(self) -> None:
        if self._stop.is_set():
            return
        try:
            figs = self.figures()
            self._figs = figs
            for name, fig in figs.items():
                self.plot_images[name].image = plots.to_array(fig)
        except Exception as exc:  # noqa: BLE001
            traceback.print_exc()
            self._report_error(f"plot failed: {type(exc).__name__}: {exc}")

    # --------------------------------------------------------------------------- export

    def _save(self, name: str, data: bytes) -> Path:
        self.export_dir.mkdir(parents=True, exist_ok=True)
        stamp = time.strftime("%Y%m%d-%H%M%S")
        path = self.export_dir / f"{Path(name).stem}-{stamp}{Path(name).suffix}"
        path.write_bytes(data)
        return path

    def _download(self, client, name: str, make: Callable[[], bytes]) -> None:
        def run():
            data = make()
            self._save(name, data)
            client.send_file_download(name, data)

        self._guard(run, client)

    def screenshot(
        self, client, size: tuple[int, int] = SCREENSHOT_SIZE
    ) -> tuple[Path, np.ndarray]:
        """PNG of the client's current 3D view: saved under ``export_dir`` and downloaded."""
        from PIL import Image

        img = client.get_render(
            height=size[0], width=size[1], transport_format="png", timeout=RENDER_TIMEOUT_S
        )
        buf = io.BytesIO()
        Image.fromarray(img).save(buf, format="PNG")
        data = buf.getvalue()
        path = self._save("screenshot.png", data)
        client.send_file_download("screenshot.png", data)
        return path, img

    def export_plots(self, client=None) -> list[Path]:
        out = []
        for name, fig in self.figures().items():
            data = plots.to_png(fig)
            out.append(self._save(f"{name}.png", data))
            if client is not None:
                client.send_file_download(f"{name}.png", data)
        return out

    # ------------------------------------------------------------------------ animation

    def pose(self, phase: float) -> tuple[np.ndarray, np.ndarray]:
        """Bone positions and wxyz of the selected mode at an animation phase (rad)."""
        from explorer.geometry import bone_poses

        a = self._anim
        st = self.geom.stations
        e = np.exp(1j * phase)
        scale = float(self.exaggeration.value) / 100.0 * self.geom.length_m
        return bone_poses(
            st.y_m,
            (a.u * e).real,
            (a.w * e).real,
            (a.du_dy * e).real,
            (a.dw_dy * e).real,
            (a.axial * e).real,
            scale,
        )

    def push_frame(self, phase: float) -> None:
        """Send one animation frame: bone poses of every shaft part, disk/collar poses."""
        t0 = time.perf_counter()
        pos, q = self.pose(phase)
        with self.server.atomic():
            for part, h in zip(self.geom.shaft, self.shaft_handles, strict=True):
                for j, g in enumerate(part.bones):
                    bone = h.bones[j]
                    bone.position = pos[g]
                    bone.wxyz = q[g]
            if self.disk_handle is not None:
                bones = self.geom.disk_bones
                self.disk_handle.batched_positions = pos[bones]
                self.disk_handle.batched_wxyzs = q[bones]
        self.frames += 1
        self.frame_push_s = self.frame_push_s[-199:] + [time.perf_counter() - t0]

    def _animation_loop(self) -> None:
        dt = 1.0 / self.frame_rate_hz
        t_next = time.perf_counter()
        t_last = t_next
        while not self._stop.is_set():
            now = time.perf_counter()
            if self.play.value:
                self._phase = (
                    self._phase + 2 * math.pi * float(self.anim_speed.value) * (now - t_last)
                ) % (2 * math.pi)
            t_last = now
            try:
                if self._anim is not None:
                    self.push_frame(self._phase)
            except Exception:  # noqa: BLE001 - a frame lost at shutdown or mid-update
                if self._stop.is_set():
                    return
                traceback.print_exc()
            t_next += dt
            delay = t_next - time.perf_counter()
            if delay > 0:
                self._stop.wait(delay)
            else:
                t_next = time.perf_counter()

    # --------------------------------------------------------------------------- control

    def stop(self) -> None:
        """Stop the threads and the server (frees the port)."""
        self._stop.set()
        with self._cv:
            self._cv.notify_all()
        for t in self._threads + self._sweep_threads:
            t.join(timeout=5.0)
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


def _pressure_field_mesh(s, f, pos: np.ndarray, q: np.ndarray):
    """Coloured pressure fields of one side's pads on their working faces (world frame)."""
    import trimesh

    from explorer.geometry import quat_rotate

    r = f.r_m
    th = f.theta_rad
    a = s.pivot_fraction * s.arc_rad - th  # canonical angle from the pivot line
    R, A = np.meshgrid(r, a)  # (n_t+1, n_r+1)
    lift = -s.body_sign * 1e-3  # 1 mm in front of the face, toward the collar
    local = np.stack([R * np.cos(A), np.full_like(R, lift), R * np.sin(A)], -1).reshape(-1, 3)
    nt, nr = R.shape
    idx = np.arange(nt * nr).reshape(nt, nr)
    quads = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], -1).reshape(-1, 4)
    tri = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    meshes = []
    for k in range(s.n_pads):
        v = quat_rotate(np.repeat(q[k : k + 1], local.shape[0], 0), local) + pos[k]
        col = np.concatenate(
            [
                _pressure_colours(f.pressure_pa[k].reshape(-1)),
                np.full((local.shape[0], 1), 255, np.uint8),
            ],
            1,
        )
        faces = np.concatenate([tri, tri[:, ::-1]])  # both sides
        meshes.append(trimesh.Trimesh(v, faces, vertex_colors=col, process=False))
    return trimesh.util.concatenate(meshes)
