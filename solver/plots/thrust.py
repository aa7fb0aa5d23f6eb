"""Plots of thrust-bearing results: pad and whole-side pressure/film maps, S-curve, K and C.

Reads :class:`solver.thrust.bearing.BearingResult` (with ``fields``) and
:class:`solver.thrust.equilibrium.LoadCurve`; writes PNG files (matplotlib, Agg).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

_COORD = ("y", "theta", "psi")  # solver.collar order


def _side_xy(f, k):
    """Global (x, z) of the nodes of pad k of a side (runner moves toward decreasing phi)."""
    lead = f.pivot_angles_rad[k] + f.pivot_fraction * f.arc_rad
    phi = lead - f.theta_rad[:, None]
    r = f.r_m[None, :]
    return r * np.cos(phi), r * np.sin(phi)


def plot_pad(result, out_dir: Path, side: str = "direct", index: int = 0) -> list[Path]:
    """Pressure and film of one pad on its (theta, r) grid. Returns the files written."""
    f = _fields(result, side)
    th = np.degrees(f.theta_rad)
    fig, axs = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for ax, data, label, cmap in (
        (axs[0], f.pressure_pa[index] / 1e6, "pressure (MPa)", "viridis"),
        (axs[1], f.film_m[index] * 1e6, "film (um)", "cividis"),
    ):
        m = ax.pcolormesh(f.r_m * 1e3, th, data, shading="gouraud", cmap=cmap)
        fig.colorbar(m, ax=ax, label=label)
        ax.set_xlabel("radius (mm)")
        ax.set_ylabel("angle from leading edge (deg)")
        ax.axhline(np.degrees(f.pivot_fraction * f.arc_rad), color="w", lw=0.8, ls="--")
    fig.suptitle(f"{side} pad {index}: load {_pad_load(result, side, index) / 1e3:.2f} kN")
    path = Path(out_dir) / f"thrust_pad_{side}_{index}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def plot_side(result, out_dir: Path, side: str = "direct") -> list[Path]:
    """Pressure and film of all pads of one side in the collar plane (x, z)."""
    f = _fields(result, side)
    fig, axs = plt.subplots(1, 2, figsize=(11, 5), constrained_layout=True)
    pmax = f.pressure_pa.max() / 1e6
    hmin, hmax = f.film_m.min() * 1e6, f.film_m.max() * 1e6
    for ax, key in zip(axs, ("p", "h"), strict=True):
        for k in range(f.pressure_pa.shape[0]):
            x, z = _side_xy(f, k)
            if key == "p":
                m = ax.pcolormesh(x * 1e3, z * 1e3, f.pressure_pa[k] / 1e6, shading="gouraud",
                                  vmin=0, vmax=pmax, cmap="viridis")  # fmt: skip
            else:
                m = ax.pcolormesh(x * 1e3, z * 1e3, f.film_m[k] * 1e6, shading="gouraud",
                                  vmin=hmin, vmax=hmax, cmap="cividis")  # fmt: skip
        fig.colorbar(m, ax=ax, label="pressure (MPa)" if key == "p" else "film (um)")
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("z (mm)")
    y, th, ps = result.state[:3]
    fig.suptitle(
        f"{side} side, y = {y * 1e6:.1f} um, theta = {th:.2e}, psi = {ps:.2e} rad; "
        f"F_y = {result.fy_n / 1e3:.2f} kN"
    )
    path = Path(out_dir) / f"thrust_side_{side}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def plot_state(result, out_dir: Path) -> list[Path]:
    """Pad 0 of each side and both whole sides."""
    files = []
    for side in ("direct", "reverse"):
        files += plot_pad(result, out_dir, side, 0)
        files += plot_side(result, out_dir, side)
    return files


def plot_curve(curve, out_dir: Path) -> list[Path]:
    """S-curve (y vs load) and the nine K and C terms versus load."""
    out_dir = Path(out_dir)
    load = curve.array("load_n") / 1e3
    y = curve.array("y_m") * 1e6
    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    ax.plot(load, y, "o-")
    ax.set_xlabel("static axial load F_s (kN)")
    ax.set_ylabel("equilibrium y (um)")
    ax.set_title(f"S-curve, tilt theta = {curve.theta_rad:.1e} rad")
    ax.grid(True)
    p1 = out_dir / "thrust_s_curve.png"
    fig.savefig(p1, dpi=110)
    plt.close(fig)
    files = [p1]
    for name in ("K", "C"):
        arr = np.array([getattr(p, name) for p in curve.points])
        fig, axs = plt.subplots(3, 3, figsize=(11, 8), constrained_layout=True, sharex=True)
        for i in range(3):
            for j in range(3):
                axs[i, j].plot(load, arr[:, i, j], ".-")
                axs[i, j].set_title(f"{name}[{_COORD[i]},{_COORD[j]}]", fontsize=9)
                axs[i, j].grid(True)
        for j in range(3):
            axs[2, j].set_xlabel("load (kN)")
        fig.suptitle(f"thrust bearing {name} (SI) versus static load")
        p = out_dir / f"thrust_{name}_vs_load.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(p)
    return files


def _fields(result, side):
    if result.fields is None:
        raise ValueError("the result has no fields: evaluate(..., fields=True)")
    for f in result.fields:
        if f.side == side:
            return f
    raise ValueError(f"no side {side!r}")


def _pad_load(result, side, index):
    for s, i, w in zip(result.pad_side, result.pad_index, result.load_n, strict=True):
        if s == side and i == index:
            return w
    return np.nan
