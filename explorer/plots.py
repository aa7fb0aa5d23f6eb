"""The explorer's plots: interactive figures of the shown state (:mod:`explorer.figures`).

Each ``*_figure`` takes solver results and the current operating point and returns a
:class:`explorer.figures.FigureSpec` (its data); the panel shows it as a Plotly figure
(:class:`Rendered` keeps the spec and its Plotly JSON, shared by the tabs at the same
state through :class:`RenderCache`), and exports render the same data at print resolution
(:func:`to_png`, 300 dpi) or as CSV (:func:`to_csv`). Results still being computed give a
placeholder that says so; loads whose point failed are marked (red ×) on the load axis of
every sweep plot. A model without thrust bearing has only the thrust-free plots
(:func:`plot_names`). The pressure colour bar of the bearing view stays a small image.
"""

from __future__ import annotations

import io
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from explorer import figures
from explorer.figures import FigureSpec

DPI = 100
PLOT_NAMES = (
    "campbell", "unbalance", "axial_frf", "sensitivity", "stability", "s_curve",
    "axial_frequency",
)  # fmt: skip
PLOT_TITLES = {
    "campbell": "Campbell",
    "unbalance": "Unbalance",
    "axial_frf": "Axial FRF",
    "sensitivity": "Sensitivity",
    "stability": "Stability",
    "s_curve": "S-curve",
    "axial_frequency": "Axial freq.",
}
FREE_PLOTS = ("campbell", "unbalance")  # what a thrust-free model has
LOAD_PLOTS = ("sensitivity", "stability", "s_curve", "axial_frequency")  # over static load
COLOURBAR_SIZE_IN = (3.6, 0.62)
RENDER_CACHE_ENTRIES = 48  # rendered plots kept (tabs at the same state share them)
_LOCK = threading.Lock()  # Agg is not re-entrant across threads for fonts/caches


def plot_names(coupled: bool) -> tuple[str, ...]:
    """The plots a model has: the load plots and the axial FRF only with a thrust bearing."""
    return PLOT_NAMES if coupled else FREE_PLOTS


def placeholder_figure(title: str, text: str) -> FigureSpec:
    return figures.placeholder(title, text)


def campbell_figure(c, speed_rad_s: float) -> FigureSpec:
    """Damped frequencies vs speed (thrust-free rotor) with the 1X and 2X lines, the
    critical speeds and their separation margins from ``speed_rad_s`` (table in
    ``meta['table_md']``)."""
    from explorer.compute import critical_speed_markdown, critical_speeds

    rows = critical_speeds(c, speed_rad_s)
    spec = figures.campbell_figure(c, speed_rad_s, critical=rows)
    spec.meta["critical_speeds"] = rows
    spec.meta["table_md"] = critical_speed_markdown(rows, speed_rad_s)
    return spec


def sensitivity_figure(sw, load_n: float) -> FigureSpec:
    """Coupled damped frequencies vs static load, tracked by MAC."""
    return figures.sensitivity_figure(sw, load_n)


def stability_figure(sw, load_n: float) -> FigureSpec:
    """Non-dimensional damping h vs static load."""
    return figures.stability_figure(sw, load_n)


def s_curve_figure(sw, load_n: float, y_m: float) -> FigureSpec:
    """Equilibrium axial position of the collar vs static load."""
    return figures.s_curve_figure(sw, load_n, y_m)


def axial_frequency_figure(sw, load_n: float, f_now: float) -> FigureSpec:
    """Damped frequency of the axial mode (largest axial participation) vs static load."""
    return figures.axial_frequency_figure(sw, load_n, f_now)


def pressure_colourbar_figure(
    scale_pa: float, cmap: str = "inferno", lo: float = 0.1, hi: float = 0.95
) -> Figure:
    """Colour bar of the pad pressure colours: 0 … ``scale_pa`` in MPa, the part ``lo..hi``
    of the colour map that the scene uses."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import ListedColormap, Normalize

    fig = Figure(figsize=COLOURBAR_SIZE_IN, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    part = ListedColormap(colormaps[cmap](np.linspace(lo, hi, 256)))
    sm = ScalarMappable(Normalize(0.0, scale_pa / 1e6), part)
    cb = fig.colorbar(sm, cax=ax, orientation="horizontal")
    cb.set_label("film pressure [MPa] (pads: mean, faces: field)", fontsize=8)
    cb.ax.tick_params(labelsize=7)
    return fig


@dataclass(frozen=True)
class Rendered:
    """A figure ready for the panel: its data and its Plotly figure (small and large)."""

    spec: FigureSpec
    plotly: object  # plotly.graph_objects.Figure

    def large(self):
        return figures.to_plotly(self.spec, large=True)


def render(obj) -> Rendered | np.ndarray:
    """A :class:`FigureSpec` → :class:`Rendered`; a matplotlib figure → RGB array."""
    if isinstance(obj, FigureSpec):
        return Rendered(obj, figures.to_plotly(obj))
    return to_array(obj)


class RenderCache:
    """Rendered plots by a key that names what they show; least recent out. Figure specs
    become :class:`Rendered`, matplotlib figures RGB arrays (the colour bar)."""

    def __init__(self, max_entries: int = RENDER_CACHE_ENTRIES) -> None:
        self._lock = threading.Lock()
        self._items: OrderedDict[tuple, object] = OrderedDict()
        self.max_entries = max_entries

    def get(self, key: tuple, make):
        with self._lock:
            if key in self._items:
                self._items.move_to_end(key)
                return self._items[key]
        out = render(make())
        with self._lock:
            self._items[key] = out
            while len(self._items) > self.max_entries:
                self._items.popitem(last=False)
        return out


def to_array(fig) -> np.ndarray:
    """RGB uint8 (H, W, 3) of a matplotlib figure (or of a spec drawn at screen dpi)."""
    if isinstance(fig, FigureSpec):
        fig = figures.to_matplotlib(fig, dpi=DPI)
    with _LOCK:
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def to_png(fig, dpi: int = figures.PRINT_DPI) -> bytes:
    """PNG bytes: a spec at print resolution, a matplotlib figure at its own dpi."""
    if isinstance(fig, FigureSpec):
        return figures.to_png(fig, dpi=dpi)
    with _LOCK:
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        return buf.getvalue()


def to_csv(spec: FigureSpec) -> bytes:
    return figures.to_csv(spec)
