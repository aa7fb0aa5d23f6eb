"""The explorer's plots: matplotlib figures (Agg, no pyplot state) rendered to arrays/PNG.

The drawing itself is the solver's (``draw_*`` in :mod:`solver.plots.rotor` and
:mod:`solver.plots.coupled`, shared with the CLI's ``--plot``). Each ``*_figure`` takes
solver results and the current operating point and returns a ``Figure``; :func:`to_array`
and :func:`to_png` render it. Results still being computed give a placeholder figure that
says so; loads whose point failed are marked (red ×) on the load axis of every sweep plot.
A model without thrust bearing has only the Campbell diagram (:func:`plot_names`).
"""

from __future__ import annotations

import io
import threading
from collections import OrderedDict

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from solver.plots.coupled import (
    draw_axial_frequency,
    draw_s_curve,
    draw_sensitivity,
    draw_stability,
)
from solver.plots.rotor import draw_campbell

FIGSIZE_IN = (5.2, 3.4)
DPI = 100
PLOT_NAMES = ("campbell", "sensitivity", "stability", "s_curve", "axial_frequency")
PLOT_TITLES = {
    "campbell": "Campbell diagram",
    "sensitivity": "Sensitivity map",
    "stability": "Stability map",
    "s_curve": "S-curve",
    "axial_frequency": "Axial frequency",
}
LOAD_PLOTS = PLOT_NAMES[1:]  # the plots over the static load (models with a thrust bearing)
COLOURBAR_SIZE_IN = (3.6, 0.62)
RENDER_CACHE_ENTRIES = 48  # rendered plots kept (tabs at the same state share them)
_LOCK = threading.Lock()  # Agg is not re-entrant across threads for fonts/caches


def plot_names(coupled: bool) -> tuple[str, ...]:
    """The plots a model has: the load plots only with a thrust bearing."""
    return PLOT_NAMES if coupled else PLOT_NAMES[:1]


def _figure() -> tuple[Figure, object]:
    fig = Figure(figsize=FIGSIZE_IN, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def placeholder_figure(title: str, text: str) -> Figure:
    fig, ax = _figure()
    ax.set_title(title)
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, wrap=True)
    ax.set_axis_off()
    return fig


def campbell_figure(c, speed_rad_s: float) -> Figure:
    """Damped frequencies vs speed (thrust-free rotor), current speed marked."""
    fig, ax = _figure()
    draw_campbell(ax, c, speed_rad_s)
    ax.set_title("Campbell diagram (thrust-free; -- backward)", fontsize=10)
    return fig


def _mark_failed(ax, sw) -> None:
    """Red × on the load axis at each load whose point failed (``sw.failed_load_n``)."""
    failed = getattr(sw, "failed_load_n", ())
    if len(failed) == 0:
        return
    ax.plot(
        np.asarray(failed) / 1e3, np.zeros(len(failed)), "x", color="tab:red", ms=8, mew=2,
        transform=ax.get_xaxis_transform(), clip_on=False, label=f"failed ({len(failed)})",
    )  # fmt: skip
    ax.legend(fontsize=6)


def sensitivity_figure(sw, load_n: float) -> Figure:
    """Coupled damped frequencies vs static load, tracked by MAC."""
    fig, ax = _figure()
    draw_sensitivity(ax, sw, load_n)
    _mark_failed(ax, sw)
    return fig


def stability_figure(sw, load_n: float) -> Figure:
    """Non-dimensional damping h vs static load."""
    fig, ax = _figure()
    draw_stability(ax, sw, load_n)
    _mark_failed(ax, sw)
    return fig


def s_curve_figure(sw, load_n: float, y_m: float) -> Figure:
    """Equilibrium axial position of the collar vs static load."""
    fig, ax = _figure()
    draw_s_curve(ax, sw, (load_n, y_m))
    _mark_failed(ax, sw)
    return fig


def axial_frequency_figure(sw, load_n: float, f_now: float) -> Figure:
    """Damped frequency of the axial mode (largest axial participation) vs static load."""
    fig, ax = _figure()
    draw_axial_frequency(ax, sw, (load_n, f_now))
    _mark_failed(ax, sw)
    return fig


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


class RenderCache:
    """Rendered plots (RGB arrays) by a key that names what they show; least recent out."""

    def __init__(self, max_entries: int = RENDER_CACHE_ENTRIES) -> None:
        self._lock = threading.Lock()
        self._items: OrderedDict[tuple, np.ndarray] = OrderedDict()
        self.max_entries = max_entries

    def get(self, key: tuple, make) -> np.ndarray:
        with self._lock:
            if key in self._items:
                self._items.move_to_end(key)
                return self._items[key]
        img = to_array(make())
        with self._lock:
            self._items[key] = img
            while len(self._items) > self.max_entries:
                self._items.popitem(last=False)
        return img


def to_array(fig: Figure) -> np.ndarray:
    """RGB uint8 (H, W, 3)."""
    with _LOCK:
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def to_png(fig: Figure) -> bytes:
    with _LOCK:
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        return buf.getvalue()
