"""The explorer's plots: matplotlib figures (Agg, no pyplot state) rendered to arrays/PNG.

The drawing itself is the solver's (``draw_*`` in :mod:`solver.plots.rotor` and
:mod:`solver.plots.coupled`, shared with the CLI's ``--plot``). Each ``*_figure`` takes
solver results and the current operating point and returns a ``Figure``; :func:`to_array`
and :func:`to_png` render it. Results still being computed, or absent for the model (no
thrust bearing: no load sweep), give a placeholder figure that says so.
"""

from __future__ import annotations

import io
import threading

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
_LOCK = threading.Lock()  # Agg is not re-entrant across threads for fonts/caches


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


def sensitivity_figure(sw, load_n: float) -> Figure:
    """Coupled damped frequencies vs static load, tracked by MAC."""
    fig, ax = _figure()
    draw_sensitivity(ax, sw, load_n)
    return fig


def stability_figure(sw, load_n: float) -> Figure:
    """Non-dimensional damping h vs static load."""
    fig, ax = _figure()
    draw_stability(ax, sw, load_n)
    return fig


def s_curve_figure(sw, load_n: float, y_m: float) -> Figure:
    """Equilibrium axial position of the collar vs static load."""
    fig, ax = _figure()
    draw_s_curve(ax, sw, (load_n, y_m))
    return fig


def axial_frequency_figure(sw, load_n: float, f_now: float) -> Figure:
    """Damped frequency of the axial mode (largest axial participation) vs static load."""
    fig, ax = _figure()
    draw_axial_frequency(ax, sw, (load_n, f_now))
    return fig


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
