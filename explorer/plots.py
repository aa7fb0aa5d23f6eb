"""The explorer's plots: matplotlib figures (Agg, no pyplot state) rendered to arrays/PNG.

Each ``*_figure`` takes solver results and the current operating point and returns a
``Figure``; :func:`to_array` and :func:`to_png` render it. Results still being computed,
or absent for the model (no thrust bearing: no load sweep), give a placeholder figure
that says so.
"""

from __future__ import annotations

import io
import threading

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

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
    """Damped frequencies vs speed (thrust-free rotor), forward solid, backward dashed."""
    fig, ax = _figure()
    rpm = c.speed_rpm
    for j in range(c.frequency_hz.shape[1]):
        f = c.frequency_hz[:, j]
        fw = np.where(c.whirl[:, j] > 0, f, np.nan)
        bw = np.where(c.whirl[:, j] <= 0, f, np.nan)
        (ln,) = ax.plot(rpm, fw, lw=1.2)
        ax.plot(rpm, bw, lw=1.2, ls="--", color=ln.get_color())
    ax.plot(rpm, rpm / 60.0, "k-", lw=0.8, label="1X")
    ax.axvline(speed_rad_s * 60 / (2 * np.pi), color="r", lw=1, label="current speed")
    ax.set_xlabel("speed (rpm)")
    ax.set_ylabel("damped frequency (Hz)")
    ax.set_ylim(0, max(1.0, float(np.nanmax(c.frequency_hz)) * 1.05))
    ax.set_title("Campbell diagram (thrust-free; -- backward)", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    return fig


def _load_axis(ax, load_n: float):
    ax.axvline(load_n / 1e3, color="r", lw=1, label="current load")
    ax.set_xlabel("static axial load (kN)")
    ax.grid(alpha=0.3)


def sensitivity_figure(sw, load_n: float) -> Figure:
    """Coupled damped frequencies vs static load, tracked by MAC."""
    fig, ax = _figure()
    kn = sw.load_n / 1e3
    for j in range(sw.frequency_hz.shape[1]):
        ax.plot(kn, sw.frequency_hz[:, j], lw=1.1)
    ax.plot(kn, sw.axial_frequency_hz, "k--", lw=1.4, label="axial mode")
    _load_axis(ax, load_n)
    ax.set_ylabel("damped frequency (Hz)")
    ax.set_title("Sensitivity map (frequency vs load)", fontsize=10)
    ax.legend(fontsize=7)
    return fig


def stability_figure(sw, load_n: float) -> Figure:
    """Non-dimensional damping h vs static load."""
    fig, ax = _figure()
    kn = sw.load_n / 1e3
    for j in range(sw.h.shape[1]):
        ax.plot(kn, sw.h[:, j], lw=1.1)
    ax.plot(kn, sw.axial_h, "k--", lw=1.4, label="axial mode")
    ax.axhline(0.0, color="k", lw=0.6)
    _load_axis(ax, load_n)
    ax.set_ylabel("h = -Re(λ)/|λ|")
    ax.set_title("Stability map (damping vs load)", fontsize=10)
    ax.legend(fontsize=7)
    return fig


def s_curve_figure(sw, load_n: float, y_m: float) -> Figure:
    """Equilibrium axial position of the collar vs static load."""
    fig, ax = _figure()
    ax.plot(sw.load_n / 1e3, sw.y_m * 1e6, "b.-", lw=1.2)
    if np.isfinite(y_m):
        ax.plot([load_n / 1e3], [y_m * 1e6], "ro", label="current equilibrium")
    _load_axis(ax, load_n)
    ax.set_ylabel("collar axial position y (µm)")
    ax.set_title("S-curve (coupled equilibrium)", fontsize=10)
    ax.legend(fontsize=7)
    return fig


def axial_frequency_figure(sw, load_n: float, f_now: float) -> Figure:
    """Damped frequency of the axial mode (largest axial participation) vs static load."""
    fig, ax = _figure()
    ax.plot(sw.load_n / 1e3, sw.axial_frequency_hz, "g.-", lw=1.2)
    if np.isfinite(f_now):
        ax.plot([load_n / 1e3], [f_now], "ro", label="current point")
    _load_axis(ax, load_n)
    ax.set_ylabel("axial mode frequency (Hz)")
    ax.set_title("Axial frequency vs load", fontsize=10)
    ax.legend(fontsize=7)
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
