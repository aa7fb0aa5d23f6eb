"""The plot panels of a tab and the linear responses behind them.

- :class:`LinearResponses` (shared by every tab): the unbalance response of the rotor
  versus speed, computed once in the background thread (:class:`explorer.jobs.Background`,
  after the Campbell diagram), and the axial FRF of each coupled point on screen, computed
  in the plot worker when a tab first shows that point (a direct solve of a few hundred
  frequencies, tens of ms) and kept for the other tabs. Everything is the solver's
  (:func:`explorer.compute.compute_unbalance`, :func:`explorer.compute.compute_axial_frf`).
- :class:`PlotPanel`: one interactive Plotly figure (:mod:`explorer.figures`: hover values,
  box zoom, legend outside the data), a "Large view" that opens the same data in a floating
  window of 960×640 px, and the exports "PNG 300 dpi" (matplotlib re-render of the same
  numbers) and "CSV" (the full-resolution data), both downloaded directly in the browser
  through :class:`explorer.export.Exporter` (server copy in the export folder).
- :class:`UploadUI`: "Your data": upload a time history (``.npz``/``.csv``), pick a channel
  and excitations; spectrum with the intermodulation labels, spectrogram, time trace and
  the peak table (:mod:`explorer.upload`); a bad file is a red notice naming it.
- :class:`PlotsUI`: the tab's "Plots" folder: one tab per plot of the model, then "Your data".

Nothing here computes physics, and nothing runs on viser's event loop: button callbacks run
in viser's thread pool, uploads are analysed in the plot worker.
"""

from __future__ import annotations

import threading
import traceback
from collections import OrderedDict
from collections.abc import Callable

from explorer import compute, export, figures, plots, upload
from explorer.jobs import BackgroundJob, guarded

PLOT_ASPECT = 1.25  # width / height of a plot in the control panel
LARGE_SIZE = (960, 640)  # floating large view, CSS px
FRF_CACHE_ENTRIES = 32
NOTICE_S = 10.0
UPLOAD_PLOTS = ("spectrum", "spectrogram", "time")


# --------------------------------------------------------------------- linear responses


class LinearResponses:
    """Unbalance response (once, in the background) and axial FRFs (per point, cached)."""

    def __init__(self, am: compute.AppModel, background=None) -> None:
        self.am = am
        self.stations = compute.bearing_stations(am.rotor)
        self.unbalance = None  # solver.linear.harmonic.UnbalanceResult once done
        self.unbalance_error = "" if am.rotor.unbalances else "the model defines no unbalances"
        self.unbalance_done = not am.rotor.unbalances
        self._frf: OrderedDict[tuple, object] = OrderedDict()
        self._lock = threading.Lock()
        self._listeners: list[Callable[[], None]] = []
        if am.rotor.unbalances:
            if background is not None:
                background.submit(BackgroundJob("unbalance", self._run_unbalance))
            else:
                self._run_unbalance(lambda: None)

    def subscribe(self, fn: Callable[[], None]) -> None:
        with self._lock:
            self._listeners.append(fn)

    def unsubscribe(self, fn: Callable[[], None]) -> None:
        with self._lock:
            if fn in self._listeners:
                self._listeners.remove(fn)

    def _run_unbalance(self, checkpoint: Callable[[], None]) -> None:
        def fail(msg: str) -> None:
            self.unbalance_error = msg

        try:
            checkpoint()
            self.unbalance = guarded(
                lambda: compute.compute_unbalance(self.am, progress=lambda i, n: checkpoint()), fail
            )
        finally:
            self.unbalance_done = True
            with self._lock:
                listeners = list(self._listeners)
            for fn in listeners:
                try:
                    fn()
                except Exception:  # noqa: BLE001 - one tab's failure must not stop the others
                    traceback.print_exc()

    def axial_frf(self, p) -> compute.AxialFRF:
        """The axial FRF of a coupled point (computed once per point)."""
        key = (id(p.system), p.load_n, p.speed_rad_s)
        with self._lock:
            hit = self._frf.get(key)
        if hit is None:
            hit = compute.compute_axial_frf(self.am, p)
            with self._lock:
                self._frf[key] = hit
                while len(self._frf) > FRF_CACHE_ENTRIES:
                    self._frf.popitem(last=False)
        return hit


def figure_specs(lin: LinearResponses | None, point, coupled: bool) -> dict[str, tuple]:
    """(render key, figure maker) of the linear-response plots at the shown point."""
    if lin is None:
        return {}
    out: dict[str, tuple] = {}
    speed = point.speed_rad_s

    def hold(name: str, text: str):
        title = plots.PLOT_TITLES[name]
        return ("placeholder", name, text), lambda: figures.placeholder(title, text, name)

    if lin.unbalance is not None:
        u = lin.unbalance
        out["unbalance"] = (
            ("unbalance", id(u), round(speed, 3)),
            lambda: figures.unbalance_figure(u, lin.stations, speed),
        )
    elif lin.unbalance_done:
        out["unbalance"] = hold("unbalance", f"no unbalance response: {lin.unbalance_error}")
    else:
        out["unbalance"] = hold("unbalance", "computing in the background …")
    if coupled:
        if point.coupled and point.system is not None:
            p = point

            def make_frf(p=p):
                where = f"{p.load_n / 1e3:.0f} kN, {p.speed_rad_s * figures.RPM:.0f} rpm"
                try:
                    r = lin.axial_frf(p)
                except Exception as exc:  # noqa: BLE001 - the plot says why
                    traceback.print_exc()
                    msg = f"FRF at {where} failed: {exc}"
                    return figures.placeholder("Axial FRF", msg, "axial_frf")
                return figures.frf_figure(
                    r, r.axial_mode_hz, labels=r.labels, title=f"Axial FRF at {where}",
                    unit="m/N; rad/N",
                )  # fmt: skip

            out["axial_frf"] = (("axial_frf", id(p.system), p.load_n, p.speed_rad_s), make_frf)
        else:
            out["axial_frf"] = hold("axial_frf", "waiting for the coupled point …")
    return out


# -------------------------------------------------------------------------- one panel


class PlotPanel:
    """One interactive figure in a GUI container with its large view and exports.

    ``deliver(file_name, bytes)`` sends an export to the browser; ``popup_gui`` (the tab's
    ``client.gui``) hosts the large view; ``base_name()`` gives the file-name stem."""

    def __init__(self, gui, name: str, *, deliver: Callable[[str, bytes], None],
                 popup_gui=None, base_name: Callable[[], str] = lambda: "plot",
                 aspect: float = PLOT_ASPECT, title: str = "") -> None:  # fmt: skip
        self.gui, self.name, self.deliver = gui, name, deliver
        self.popup_gui = popup_gui if popup_gui is not None else gui
        self.base_name = base_name
        self.key: tuple | None = None
        self.rendered: plots.Rendered | None = None
        self._large = None  # (panel handle, plotly handle) while the large view is open
        self._lock = threading.Lock()
        spec = figures.placeholder(title or name, "computing …", name)
        self.plot = gui.add_plotly(
            figures.to_plotly(spec), config=figures.PLOTLY_CONFIG, aspect=aspect
        )
        self.table = gui.add_markdown("", visible=False)
        self.buttons = gui.add_button_group(
            "Plot", ("Large view", "PNG 300 dpi", "CSV"),
            hint="large view in a floating window; print PNG and the data as CSV (downloads)",
        )  # fmt: skip
        self.buttons.on_click(lambda e: self.action(e.target.value))

    def show(self, key: tuple, rendered: plots.Rendered) -> None:
        """Show a rendered figure (nothing is sent when it is the one already shown)."""
        with self._lock:
            if key == self.key:
                return
            self.key, self.rendered = key, rendered
            self.plot.figure = rendered.plotly
            md = rendered.spec.meta.get("table_md", "")
            self.table.content = md
            self.table.visible = bool(md)
            if self._large is not None:
                self._large[1].figure = rendered.large()

    def show_spec(self, spec: figures.FigureSpec) -> None:
        """Show a figure not shared through a render cache (uploaded data)."""
        self.show(("spec", id(spec)), plots.render(spec))

    @property
    def spec(self) -> figures.FigureSpec | None:
        return None if self.rendered is None else self.rendered.spec

    def action(self, what: str) -> None:
        spec = self.spec
        if what == "Large view":
            self.open_large()
        elif spec is None:
            return
        elif what == "PNG 300 dpi":
            self.deliver(f"{self.base_name()}-{spec.name}.png", plots.to_png(spec))
        elif what == "CSV":
            self.deliver(f"{self.base_name()}-{spec.name}.csv", plots.to_csv(spec))

    def open_large(self) -> None:
        """The figure in a floating window (legend to the right), with a close button."""
        with self._lock:
            if self.rendered is None:
                return
            if self._large is not None:
                self._large[1].figure = self.rendered.large()
                return
            g = self.popup_gui
            panel = g.add_panel()
            with panel.add_tab(self.rendered.spec.title[:40] or self.name):
                fig = g.add_plotly(self.rendered.large(), config=figures.PLOTLY_CONFIG,
                                   aspect=LARGE_SIZE[0] / (LARGE_SIZE[1] - 90))  # fmt: skip
                close = g.add_button("Close large view")
            panel.float(x=40, y=40, width=LARGE_SIZE[0], height=LARGE_SIZE[1])
            self._large = (panel, fig)
        close.on_click(lambda e: self.close_large())

    def close_large(self) -> None:
        with self._lock:
            if self._large is not None:
                panel, self._large = self._large[0], None
                panel.remove()


# ------------------------------------------------------------------------ uploaded data


class UploadUI:
    """The "Your data" tab: an uploaded time history's spectrum, labels, spectrogram and trace."""

    def __init__(self, gui, session, make_panel: Callable[..., PlotPanel]) -> None:
        self.session = session
        self.record = None
        self.analysis: upload.UploadAnalysis | None = None
        self.errors: list[str] = []
        gui.add_markdown(
            "Upload a time history (`docs/time_history_format.md`: `.npz` or `.csv`, SI) "
            "for its labelled spectrum, spectrogram and trace."
        )
        self.button = gui.add_upload_button(
            "Upload time history", hint=".npz or .csv in the ssv-time-history layout"
        )
        self.button.on_upload(lambda e: self.receive(e.target.value.name, e.target.value.content))
        self.channel = gui.add_dropdown("Channel", ("(no file)",))
        self.channel.on_update(lambda e: e.client is not None and self._analyse())
        self.excitations = gui.add_text(
            "Excitations (Hz)", "",
            hint="e.g. axial=16,unbalance=60; blank: the file's excitation_hz metadata",
        )  # fmt: skip
        self.excitations.on_update(lambda e: e.client is not None and self._analyse())
        self.status = gui.add_markdown("no file yet")
        self.panels = {k: make_panel(gui, f"upload_{k}") for k in UPLOAD_PLOTS}

    def receive(self, name: str, data: bytes, wait: bool = False) -> None:
        """An uploaded file: read and analysed in the plot worker (``wait``: here, for tests)."""
        if wait:
            self._read(name, data)
            return
        self._submit(lambda: self._read(name, data))

    def _submit(self, job: Callable[[], None]) -> None:
        self.session.s.plot_queue.submit((self.session.id, "upload"), job)

    def _read(self, name: str, data: bytes) -> None:
        try:
            rec = upload.read_upload(name, data)
        except upload.UploadError as exc:
            self._fail("Upload failed", str(exc))
            return
        self.record = rec
        opts = tuple(rec.channel_names)
        self.channel.options = opts
        self.channel.value = opts[0]
        self._analyse(now=True)

    def _analyse(self, now: bool = False) -> None:
        if self.record is None:
            return
        if not now:
            self._submit(lambda: self._analyse(True))
            return
        rec, ch = self.record, self.channel.value
        try:
            exc = upload.parse_excitations(self.excitations.value)
            a = upload.analyse(rec, ch, exc)
        except ValueError as exc:
            self._fail("Analysis failed", f"{rec.source}: {exc}")
            return
        self.analysis = a
        self.status.content = a.table_md
        self.panels["spectrum"].show_spec(a.spectrum)
        self.panels["spectrogram"].show_spec(a.spectrogram)
        self.panels["time"].show_spec(a.time)

    def _fail(self, title: str, msg: str) -> None:
        self.errors.append(msg)
        self.status.content = f"❌ {msg}"
        _notify(self.session, title, msg)


def _notify(session, title: str, msg: str) -> None:
    session.errors.append(msg)
    client = getattr(session, "client", None)
    if client is not None:
        try:
            client.add_notification(title, msg, color="red", auto_close_seconds=NOTICE_S)
        except Exception:  # noqa: BLE001 - the tab may be gone
            traceback.print_exc()


# --------------------------------------------------------------------------- the folder


class PlotsUI:
    """The "Plots" folder of a tab: the model's plots (``plots.plot_names``) in tabs, each a
    :class:`PlotPanel`, then "Your data". ``get(name)`` is the panel of a plot."""

    def __init__(self, session, gui, folder=None) -> None:
        self.session = session
        self.gui = gui
        self.panels: dict[str, PlotPanel] = {}
        ctx = folder if folder is not None else gui.add_folder("Plots")
        with ctx:
            tabs = gui.add_tab_group()
            for name in plots.plot_names(session.coupled):
                with tabs.add_tab(plots.PLOT_TITLES[name]):
                    self.panels[name] = self.make_panel(gui, name)
            with tabs.add_tab("Your data"):
                self.upload = UploadUI(gui, session, self.make_panel)

    def make_panel(self, gui, name: str) -> PlotPanel:
        return PlotPanel(
            gui, name, deliver=self.deliver, popup_gui=self.gui, base_name=self.base_name,
            title=plots.PLOT_TITLES.get(name, name),
        )  # fmt: skip

    def get(self, name: str) -> PlotPanel | None:
        return self.panels.get(name)

    def base_name(self) -> str:
        s = self.session
        p = s.point
        rpm = f"{p.speed_rad_s * figures.RPM:.0f}rpm"
        tag = f"{p.load_n / 1e3:+.0f}kN-{rpm}" if p.coupled else rpm
        return f"{export.slug(s.s.am.rotor.name)}-{tag}"

    def deliver(self, name: str, data: bytes) -> None:
        """Download in the tab's browser, server copy in the export folder."""
        s = self.session
        try:
            s.exports.append(s.s.exporter.deliver(s.client, name, data))
        except Exception as exc:  # noqa: BLE001 - shown to the user, the tab goes on
            traceback.print_exc()
            _notify(s, "Export failed", f"export {name} failed: {type(exc).__name__}: {exc}")


PLOTS_UI_DELAY_S = 1.0  # the plot panels are built this long after a tab's scene and panel


def attach_plots(session, gui, panel, delay_s: float = PLOTS_UI_DELAY_S) -> None:
    """Fill ``panel.plots_folder`` with the tab's :class:`PlotsUI` in the plot worker, after
    ``delay_s``: the first Plotly figure sends plotly.js (~3 MB) to the page, which should
    not hold up the 3D scene; the plots are drawn as soon as the panels exist."""

    def build() -> None:
        if session.closed:
            return
        panel.plots = PlotsUI(session, gui, panel.plots_folder)
        session._render_plots()

    session.s.plot_queue.submit((session.id, "plots-ui"), build, delay_s)
