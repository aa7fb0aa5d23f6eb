"""One tab's control panel (``client.gui``) and the texts it shows.

:class:`Panel` builds the folders of a tab — operating point, mode shape, thrust bearing
(models with one), plots, export — and forwards what the *user* does to a :class:`Handlers`
(the tab's session); values the server assigns (``event.client is None``) are echoes and are
not forwarded. What a model lacks is not shown: without a thrust bearing there is no load
slider, no force model, no pad controls, only the Campbell plot and no equilibrium export.

The ``*_text`` functions turn solver results into the markdown the panel shows (pure, so the
tests read the same words as the browser). Units: SI inside, µm/kN/rpm/MPa on screen.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from explorer import plots
from explorer.motion import DEFAULT_AMPLITUDE_UM, DEFAULT_MAGNIFICATION, ModeMotion
from explorer.scene import (
    COLOUR_MAP,
    COLOUR_RANGE,
    DEFAULT_PAD_TILT_EXAGGERATION,
    PRESSURE_SCALE_MIN_PA,
)

RPM = 60.0 / (2.0 * math.pi)  # rpm per rad/s
AMPLITUDE_RANGE_UM = (0.5, 200.0, 0.5)  # min, max, step
MAGNIFICATION_RANGE = (50.0, 5000.0, 50.0)
ANIMATION_RANGE_HZ = (0.05, 3.0, 0.05)
DEFAULT_ANIMATION_HZ = 0.5
TILT_RANGE = (1.0, 100.0, 1.0)
EXPORTS = (  # (kind, button label, coupled only)
    ("screenshot", "Screenshot (PNG)", False),
    ("modes_json", "Modes (JSON)", False),
    ("modes_csv", "Modes (CSV)", False),
    ("equilibrium_json", "Equilibrium (JSON)", True),
    ("plots_zip", "Plots (PNG, zip)", False),
)
WHIRL_TEXT = {  # solver.linear.modal.classify_whirl labels as the page says them
    "forward": "forward whirl",
    "backward": "backward whirl",
    "mixed": "mixed whirl (parts forward, parts backward)",
    "planar": "planar (flat orbits: no whirl)",
    "axial": "axial (no whirl)",
}

# The explorer's page script (run once per page from an HTML element, the only way the
# explorer can add one) mends two things of viser 1.1.1's page:
# - a slider's <label for=...> names the slider's root element, so the thumb (role=slider)
#   and its number box have no accessible name: the script copies each label's text onto
#   the thumb and the number box as aria-label;
# - the keyboard camera controls (a keydown listener on the document) skip only INPUT,
#   TEXTAREA and SELECT targets, so an arrow key on a slider thumb (a div) also turns the
#   camera, and the frame that draws it holds the page for 0.5 s before the busy state shows:
#   a keydown listener on the body (React has handled the key at its root below it) keeps
#   arrow keys on a slider thumb from reaching the document.
PAGE_SCRIPT_HTML = """<img alt="" style="display:none" src="data:," onerror="
if (!window.__ssvPage) { window.__ssvPage = true;
  const name = (el) => { const root = el.closest('[id]');
    const sel = 'label[for=&quot;' + CSS.escape(root ? root.id : '') + '&quot;]';
    const lab = root && document.querySelector(sel);
    return lab ? lab.textContent.trim() : null; };
  const fix = () => document.querySelectorAll('[role=slider]').forEach((t) => {
    const n = name(t); if (!n) return;
    if (t.getAttribute('aria-label') !== n) t.setAttribute('aria-label', n);
    const box = t.closest('.mantine-Flex-root')?.querySelector('input:not([type=hidden])');
    const v = n + ' value';
    if (box && box.getAttribute('aria-label') !== v) box.setAttribute('aria-label', v);
  });
  new MutationObserver(fix).observe(document.body, {subtree: true, childList: true});
  fix();
  document.body.addEventListener('keydown', (e) => {
    if (e.code.startsWith('Arrow') && e.target instanceof Element
        && e.target.closest('[role=slider]')) e.stopPropagation(); }); }">"""


def units(msg: str) -> str:
    """Solver messages as the page writes them (µm, not um)."""
    return re.sub(r"(\d)\s?um\b", r"\1 µm", msg)


# ------------------------------------------------------------------------------ texts


def mode_option(modes, i: int) -> str:
    """Dropdown entry of mode i: number, damped frequency, damping, direction, whirl."""
    d, w = modes.direction[i], modes.whirl[i]
    kind = d if w in (d, "axial") else f"{d}, {w}"
    return f"{i + 1}: {modes.frequency_hz[i]:.2f} Hz, h={modes.h[i]:.3f}, {kind}"


def point_text(p, force_model: str) -> str:
    """One line on the point the scene shows."""
    rpm = p.speed_rad_s * RPM
    if not p.coupled:
        return f"**{rpm:.0f} rpm**, thrust-free rotor on its journal bearings"
    txt = (
        f"**{p.load_n / 1e3:.0f} kN, {rpm:.0f} rpm** ({force_model}): "
        f"y = {p.y_m * 1e6:.1f} µm, θ = {p.theta_rad * 1e6:.1f} µrad, "
        f"ψ = {p.psi_rad * 1e6:.1f} µrad, M_x = {p.mx_nm:.0f} N·m"
    )
    if p.bearing is not None:
        txt += f", min film {p.bearing.min_film_m * 1e6:.1f} µm"
    if p.modes is not None and len(p.modes):
        txt += f"; axial mode {p.modes.frequency_hz[p.axial_mode]:.2f} Hz"
    if str(p.status) != "ok":
        txt += f" — status {p.status}: {units(p.message)}"
    return txt


def status_text(
    shown, placeholder: bool, requested, failure, force_model: str, coupled: bool
) -> str:
    """What the scene shows, what is being computed, what failed: never more, never less.

    ``shown`` the point on screen, ``placeholder`` True when it is the thrust-free point
    shown while the coupled one computes, ``requested`` the key being computed (or None),
    ``failure`` the last failed entry (or None); ``coupled``: the model has a thrust bearing."""
    lines = [f"Showing {point_text(shown, force_model)}"]
    if placeholder:
        lines[0] += " (placeholder)"
    if requested is not None:
        what = f"{requested.speed_rpm:.0f} rpm"
        if coupled:
            what = f"{requested.load_kn:.0f} kN, {what}"
        line = f"⏳ computing {what} …"
        if (
            coupled
            and requested.force_model != force_model
            and (
                abs(requested.load_n - shown.load_n) < 1.0
                and abs(requested.speed_rad_s - shown.speed_rad_s) < 1e-6
            )
        ):  # the surrogate's preview is on screen (explorer.compute.fast_force_model)
            line = f"⏳ computing {what} with {requested.force_model} (preview: {force_model}) …"
        lines.append(line)
    if failure is not None:
        k = failure.key
        what = f"{k.speed_rpm:.0f} rpm"
        if coupled:
            what = f"{k.load_kn:.0f} kN, {what} ({k.force_model})"
        lines.append(
            f"❌ {what} failed ({failure.outcome_text}): "
            f"{units(failure.message)} — the scene keeps the point above"
        )
    return "  \n".join(lines)


def amplitude_text(m: ModeMotion, magnification: float) -> str:
    ref = {"collar": "at the collar", "node": "peak (the collar is near a node of this mode)"}
    ref = ref.get(m.reference, "peak")
    txt = (
        f"amplitude {m.amplitude_m * 1e6:.1f} µm {ref}; peak {m.peak_m * 1e6:.1f} µm at node "
        f"{m.peak_node}; drawn ×{magnification:g}"
        + (" (films too)" if m.reference != "peak" else "")
    )
    if m.limited:
        txt += (
            f"; limited from {m.requested_m * 1e6:.1f} µm: the collar rim moves "
            f"{m.collar_excursion_m * 1e6:.1f} µm of a {m.film_m * 1e6:.1f} µm film"
        )
    return txt


def mode_text(modes, k: int, motion: ModeMotion | None, magnification: float,
              mac_value: float | None = None) -> str:  # fmt: skip
    w, d = modes.whirl[k], modes.direction[k]
    kind = WHIRL_TEXT.get(w, w) if w == d else f"{d}, {WHIRL_TEXT.get(w, w)}"
    txt = (
        f"Mode {k + 1}: **{modes.frequency_hz[k]:.2f} Hz**, h = {modes.h[k]:.3f}, "
        f"{kind}, axial participation "
        f"{100 * modes.axial_participation[k]:.1f} %"
    )
    if mac_value is not None:
        txt += f" (followed by MAC {mac_value:.2f})"
    if motion is not None:
        txt += "  \n" + amplitude_text(motion, magnification)
    return txt


def pad_text(bearing, side: str, k: int, row: int) -> str:
    """Readout of pad k of a side (``row`` its index in the solver's per-pad arrays)."""
    f = (
        None
        if bearing.fields is None
        else next((f for f in bearing.fields if f.side == side), None)
    )
    peak = "n/a" if f is None else f"{f.pressure_pa[k].max() / 1e6:.2f} MPa"
    return (
        f"**{side} pad {k + 1}**: tilt {bearing.tilt_rad[row] * 1e3:.3f} mrad, "
        f"load {bearing.load_n[row] / 1e3:.2f} kN, min film "
        f"{bearing.pad_min_film_m[row] * 1e6:.1f} µm, peak pressure {peak}"
    )


def progress_text(campbell, sweep) -> tuple[float, str]:
    """Progress bar value (0–100) and line of the background work."""
    parts, done, total = [], 0, 0
    if campbell is not None and campbell.n_speeds:
        done += campbell.done_speeds if not campbell.finished else campbell.n_speeds
        total += campbell.n_speeds
        if campbell.error and campbell.error != "cancelled":
            parts.append(f"Campbell failed: {units(campbell.error)}")
        elif not campbell.finished:
            parts.append(f"Campbell {campbell.done_speeds}/{campbell.n_speeds}")
    if sweep is not None:
        n = len(sweep.results)
        total += n
        done += n if sweep.finished else sweep.n_done
        bad = sweep.failed
        rpm = sweep.speed_rad_s * RPM
        if sweep.error:
            parts.append(f"load sweep at {rpm:.0f} rpm stopped: {units(sweep.error)}")
        elif sweep.finished:
            txt = f"load sweep at {rpm:.0f} rpm done: {n - len(bad)}/{n} loads"
            if bad:
                txt += f", {len(bad)} failed ({', '.join(f'{r.key.load_kn:.0f} kN' for r in bad)})"
            parts.append(txt)
        else:
            txt = f"load sweep at {rpm:.0f} rpm: {sweep.n_done}/{n}"
            if bad:
                txt += f" ({len(bad)} failed)"
            parts.append(txt)
    if not parts:
        parts.append("background work done")
    return (100.0 * done / total if total else 100.0), "; ".join(parts)


# ------------------------------------------------------------------------------ panel

_COLOURBARS = plots.RenderCache()


def colourbar(scale_pa: float) -> np.ndarray:
    """The pressure colour bar (0 … ``scale_pa``, MPa) of the scene's colour map."""
    return _COLOURBARS.get(
        ("colourbar", scale_pa),
        lambda: plots.pressure_colourbar_figure(scale_pa, COLOUR_MAP, *COLOUR_RANGE),
    )


class Handlers(Protocol):
    """What a panel forwards (the session implements it)."""

    def set_load_kn(self, v: float) -> None: ...
    def set_speed_rpm(self, v: float) -> None: ...
    def set_force_model(self, name: str) -> None: ...
    def select_mode(self, k: int) -> None: ...
    def set_play(self, on: bool) -> None: ...
    def set_amplitude_um(self, v: float) -> None: ...
    def set_magnification(self, v: float) -> None: ...
    def set_animation_hz(self, v: float) -> None: ...
    def set_view(self, view: str) -> None: ...
    def set_exploded(self, on: bool) -> None: ...
    def set_tilt_exaggeration(self, v: float) -> None: ...
    def export(self, kind: str) -> None: ...


@dataclass(frozen=True)
class PanelSpec:
    """What the model offers the panel."""

    coupled: bool
    load_range_kn: tuple[float, float]
    speed_range_rpm: tuple[float, float]
    speed_rpm: float
    export_dir: str
    force_models: tuple[str, ...] = ("reynolds",)


def _user(fn: Callable) -> Callable:
    """A callback that forwards only what the user did (server assignments echo with
    ``client`` None)."""

    def cb(event) -> None:
        if event.client is not None:
            fn(event.target.value)

    return cb


def _slider(gui, label: str, rng: tuple[float, float, float], initial: float,
            handler: Callable[[float], None], hint: str | None = None):  # fmt: skip
    """A slider over ``rng`` (min, max, step) that forwards what the user sets to
    ``handler``."""
    lo, hi, step = rng
    h = gui.add_slider(label, min=lo, max=hi, step=step, initial_value=initial, hint=hint)
    h.on_update(_user(handler))
    return h


class Panel:
    """The GUI of one tab; handles are attributes (``load``, ``speed``, ``status``, …)."""

    def __init__(self, gui, spec: PanelSpec, on: Handlers, placeholder_image: np.ndarray):
        self.gui = gui
        self.spec = spec
        gui.configure_theme(control_width="large")
        gui.add_html(PAGE_SCRIPT_HTML)
        self.load = self.force_model = None
        with gui.add_folder("Operating point"):
            if spec.coupled:
                lo, hi = spec.load_range_kn
                self.load = gui.add_slider(
                    "Axial load (kN)", min=lo, max=hi, step=1.0, initial_value=0.0,
                    hint="static axial load; negative presses the collar onto the direct pads",
                )  # fmt: skip
                self.load.on_update(_user(on.set_load_kn))
            lo, hi = spec.speed_range_rpm
            self.speed = gui.add_slider(
                "Speed (rpm)", min=lo, max=hi, step=10.0, initial_value=spec.speed_rpm
            )
            self.speed.on_update(_user(on.set_speed_rpm))
            if spec.coupled and len(spec.force_models) > 1:
                self.force_model = gui.add_dropdown(
                    "Force model", spec.force_models, initial_value=spec.force_models[0],
                    hint="collar-force model of the equilibrium (solver.forces)",
                )  # fmt: skip
                self.force_model.on_update(_user(on.set_force_model))
            self.status = gui.add_markdown("starting …")
            self.progress = gui.add_progress_bar(0.0, animated=True)
            self.progress_md = gui.add_markdown("")
        with gui.add_folder("Mode shape"):
            self.mode = gui.add_dropdown("Mode", ("…",))
            self.mode.on_update(
                lambda e: (
                    e.client is not None
                    and e.target.value in e.target.options
                    and on.select_mode(e.target.options.index(e.target.value))
                )
            )
            self.play = gui.add_checkbox("Play", True)
            self.play.on_update(_user(on.set_play))
            self.amplitude = _slider(
                gui, "Amplitude at collar (µm)" if spec.coupled else "Amplitude, peak (µm)",
                AMPLITUDE_RANGE_UM, DEFAULT_AMPLITUDE_UM, on.set_amplitude_um,
                hint="physical peak displacement of the mode at the collar (limited so that "
                "the collar stays inside its film)",
            )  # fmt: skip
            self.magnification = _slider(
                gui, "Magnification ×", MAGNIFICATION_RANGE, DEFAULT_MAGNIFICATION,
                on.set_magnification,
                hint="drawn displacements (and thrust films) = physical × this",
            )  # fmt: skip
            self.animation = _slider(
                gui, "Animation (cycles/s)", ANIMATION_RANGE_HZ, DEFAULT_ANIMATION_HZ,
                on.set_animation_hz,
            )  # fmt: skip
            self.mode_md = gui.add_markdown("")
        with gui.add_folder("View"):
            self.frame_machine = gui.add_button("Machine view")
            self.frame_machine.on_click(lambda e: on.set_view("machine"))
            self.bearing_view = self.explode = self.tilt = self.pad_md = None
            if spec.coupled:
                self.bearing_view = gui.add_button("Thrust bearing view")
                self.bearing_view.on_click(lambda e: on.set_view("bearing"))
                self.explode = gui.add_checkbox(
                    "Exploded pads", True,
                    hint="pad rings turned toward the camera beside the collar: both "
                    "working faces and their pressure fields in view",
                )  # fmt: skip
                self.explode.on_update(_user(on.set_exploded))
                self.tilt = _slider(
                    gui, "Pad tilt ×", TILT_RANGE, DEFAULT_PAD_TILT_EXAGGERATION,
                    on.set_tilt_exaggeration,
                )  # fmt: skip
                self.colourbar = gui.add_image(colourbar(PRESSURE_SCALE_MIN_PA), format="png")
                self.colourbar_scale_pa = PRESSURE_SCALE_MIN_PA
                self.pad_md = gui.add_markdown("Click a pad for its tilt, load, film, pressure.")
        self.plots = {}  # the interactive plots: explorer.linear_panels.PlotsUI fills the folder
        self.plots_folder = gui.add_folder("Plots")
        with gui.add_folder("Export"):
            self.exports = {}
            for kind, label, coupled_only in EXPORTS:
                if coupled_only and not spec.coupled:
                    continue
                b = gui.add_button(label)
                b.on_click(lambda e, kind=kind: on.export(kind))
                self.exports[kind] = b
            gui.add_markdown(
                f"Files download in the browser; server copies in `{spec.export_dir}`."
            )
