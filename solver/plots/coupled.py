"""Figures of the coupled rotor + thrust bearing: load sweep maps and equilibrium line."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DPI = 120
COEFF_NAMES = ("y", "θ", "ψ")  # solver.collar order


def _save(fig, outdir: Path, name: str) -> Path:
    f = Path(outdir) / name
    fig.savefig(f, dpi=DPI)
    plt.close(fig)
    return f


def _load_axis(ax, current_load_n: float | None) -> None:
    if current_load_n is not None:
        ax.axvline(current_load_n / 1e3, color="r", lw=1, label="current load")
    ax.set_xlabel("static axial load [kN]")
    ax.grid(alpha=0.3)


def draw_sensitivity(ax, sw, current_load_n: float | None = None) -> None:
    """Sensitivity map: MAC-tracked damped frequencies vs static load, axial mode dashed."""
    F = sw.load_n / 1e3
    for j in range(sw.frequency_hz.shape[1]):
        ax.plot(F, sw.frequency_hz[:, j], "-", lw=1.2, label=f"{j + 1}")
    ax.plot(F, sw.axial_frequency_hz, "k--", lw=1.5, label="axial")
    ax.set_ylabel("damped frequency [Hz]")
    ax.set_title("sensitivity map", fontsize=10)
    _load_axis(ax, current_load_n)
    ax.legend(fontsize=6, ncol=2)


def draw_stability(ax, sw, current_load_n: float | None = None) -> None:
    """Stability map: non-dimensional damping h = −Re λ/|λ| vs static load."""
    F = sw.load_n / 1e3
    for j in range(sw.h.shape[1]):
        ax.plot(F, sw.h[:, j], "-", lw=1.2)
    ax.plot(F, sw.axial_h, "k--", lw=1.5, label="axial")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_ylabel("non-dimensional damping h")
    ax.set_title("stability map", fontsize=10)
    _load_axis(ax, current_load_n)
    ax.legend(fontsize=7)


def draw_s_curve(ax, sw, current: tuple[float, float] | None = None) -> None:
    """Equilibrium axial position vs static load; ``current`` = (load_n, y_m) marked."""
    ax.plot(sw.load_n / 1e3, sw.y_m * 1e6, "-o", ms=3)
    ax.set_ylabel("equilibrium y [µm]")
    ax.set_title("S-curve", fontsize=10)
    _load_axis(ax, None if current is None else current[0])
    if current is not None and np.isfinite(current[1]):
        ax.plot([current[0] / 1e3], [current[1] * 1e6], "ro", label="current equilibrium")
        ax.legend(fontsize=7)


def draw_axial_frequency(ax, sw, current: tuple[float, float] | None = None) -> None:
    """Damped frequency of the axial mode vs static load; ``current`` = (load_n, f_hz)."""
    ax.plot(sw.load_n / 1e3, sw.axial_frequency_hz, "-o", ms=3)
    ax.set_ylabel("axial mode damped frequency [Hz]")
    ax.set_title("axial frequency vs load", fontsize=10)
    _load_axis(ax, None if current is None else current[0])
    if current is not None and np.isfinite(current[1]):
        ax.plot([current[0] / 1e3], [current[1]], "ro", label="current point")
        ax.legend(fontsize=7)


def plot_load_sweep(sw, outdir: Path, current_load_n: float | None = None) -> list[Path]:
    """S-curve, collar tilt, M_x, reactions, K/C terms, sensitivity and stability maps,
    axial frequency and unbalance response versus static load."""
    F = sw.load_n / 1e3
    files = []

    def mark(ax):
        if current_load_n is not None:
            ax.axvline(current_load_n / 1e3, color="k", lw=0.8, ls=":")

    fig, axs = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    draw_s_curve(axs[0, 0], sw)
    axs[0, 1].plot(F, sw.theta_rad * 1e6, "-o", ms=3, label="θ")
    axs[0, 1].plot(F, sw.psi_rad * 1e6, "-s", ms=3, label="ψ")
    axs[0, 1].set_ylabel("collar rotation [µrad]")
    axs[0, 1].legend(fontsize=8)
    axs[1, 0].plot(F, sw.mx_nm, "-o", ms=3, label="M_x")
    axs[1, 0].plot(F, sw.mz_nm, "-s", ms=3, label="M_z")
    axs[1, 0].set_ylabel("film moment on collar [N m]")
    axs[1, 0].legend(fontsize=8)
    for b in range(sw.reactions_n.shape[1]):
        axs[1, 1].plot(
            F,
            sw.reactions_n[:, b, 1] / 1e3,
            "-o",
            ms=3,
            label=sw.points[0].equilibrium.bearing_names[b],
        )
    axs[1, 1].set_ylabel("journal reaction F_z [kN]")
    axs[1, 1].legend(fontsize=8)
    for ax in axs.flat:
        ax.grid(alpha=0.3)
        mark(ax)
    for ax in axs[1]:
        ax.set_xlabel("static axial load [kN]")
    fig.tight_layout()
    files.append(_save(fig, outdir, "equilibrium_vs_load.png"))

    fig, axs = plt.subplots(3, 3, figsize=(11, 8), sharex=True)
    for i in range(3):
        for j in range(3):
            ax = axs[i, j]
            ax.plot(F, sw.K[:, i, j], "-", color="tab:blue", label="K")
            ax2 = ax.twinx()
            ax2.plot(F, sw.C[:, i, j], "--", color="tab:red", label="C")
            ax.set_title(f"{COEFF_NAMES[i]}{COEFF_NAMES[j]}", fontsize=9)
            ax.tick_params(labelsize=7)
            ax2.tick_params(labelsize=7, colors="tab:red")
            mark(ax)
    axs[2, 1].set_xlabel("static axial load [kN]")
    fig.suptitle(
        "thrust film stiffness K (blue) and damping C (red, right axis) over (y, θ, ψ), SI",
        fontsize=9,
    )
    fig.tight_layout()
    files.append(_save(fig, outdir, "thrust_coefficients_vs_load.png"))

    fig, axs = plt.subplots(1, 2, figsize=(11, 4.5), sharex=True)
    draw_sensitivity(axs[0], sw, current_load_n)
    draw_stability(axs[1], sw, current_load_n)
    fig.tight_layout()
    files.append(_save(fig, outdir, "sensitivity_stability_maps.png"))

    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    draw_axial_frequency(axs[0], sw)
    mark(axs[0])
    axs[1].semilogy(F, sw.unbalance_axial_m * 1e6, "-o", ms=3, label="|y| [µm]")
    axs[1].semilogy(F, sw.unbalance_theta_rad * 1e6, "-s", ms=3, label="|θ| [µrad]")
    axs[1].semilogy(F, sw.unbalance_psi_rad * 1e6, "-^", ms=3, label="|ψ| [µrad]")
    axs[1].set_xlabel("static axial load [kN]")
    axs[1].set_title("1X response of the collar to the residual unbalance", fontsize=9)
    axs[1].legend(fontsize=8)
    axs[1].grid(alpha=0.3)
    fig.tight_layout()
    files.append(_save(fig, outdir, "axial_frequency_and_unbalance_vs_load.png"))
    return files


def plot_equilibrium_line(machine, eq, q_free, outdir: Path) -> Path:
    y = machine.rotor.node_y_m
    fig, axs = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    axs[0].plot(y, q_free[1:-1:4] * 1e6, "--", label="thrust-free")
    axs[0].plot(y, eq.q[1:-1:4] * 1e6, "-", label=f"with thrust bearing, {eq.load_n / 1e3:.0f} kN")
    axs[0].set_ylabel("w [µm]")
    axs[1].plot(y, q_free[2:-1:4] * 1e6, "--")
    axs[1].plot(y, eq.q[2:-1:4] * 1e6, "-")
    axs[1].set_ylabel("θ [µrad]")
    axs[1].set_xlabel("y [m]")
    c = machine.collar_node
    for ax in axs:
        ax.axvline(y[c], color="tab:red", lw=0.8, ls=":")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=8)
    fig.suptitle(
        f"static line; collar node {c}: y = {eq.y_m * 1e6:.1f} µm, M_x = {eq.mx_nm:.0f} N m",
        fontsize=9,
    )
    return _save(fig, outdir, "equilibrium_line.png")
