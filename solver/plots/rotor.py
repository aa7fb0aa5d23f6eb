"""Figures of rotor results (modes, Campbell, unbalance response, static line). PNG out."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from solver.model.rotor import RPM  # noqa: E402

DPI = 120


def _bearing_marks(ax, model):
    y = model.node_y_m
    for b in model.bearings:
        ax.axvline(y[b.node], color="0.6", lw=0.8, ls="--")
        ax.text(
            y[b.node],
            1.0,
            b.name,
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="bottom",
            fontsize=7,
        )
    if model.collar_node is not None:
        ax.axvline(y[model.collar_node], color="tab:red", lw=0.8, ls=":")


def plot_mode_shapes(
    model, modes, outdir: Path, normalize: str = "max", n_max: int = 12
) -> list[Path]:
    """One PNG per mode: horizontal and vertical planes (real part at the phase of the
    reference component) plus the axial component drawn as a bar (SPEC §4)."""
    from solver.linear.modal import normalize_per_direction

    y = model.node_y_m
    files = []
    for k in range(min(len(modes), n_max)):
        if normalize == "per-direction":
            d = normalize_per_direction(modes.shapes[k], model.n_nodes)
            u, w, ax_h, ax_v = d["u"], d["w"], d["axial_h"], d["axial_v"]
        else:
            s = modes.node_shapes(k)
            u, w, ax_h, ax_v = s["u"], s["w"], s["axial"], s["axial"]
        fig, axs = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
        for ax, comp, axial, name in (
            (axs[0], u, ax_h, "horizontal u"),
            (axs[1], w, ax_v, "vertical w"),
        ):
            ax.plot(y, np.real(comp), "-o", ms=2, label="real")
            ax.plot(y, np.imag(comp), "-", lw=0.8, alpha=0.6, label="imag")
            ax.axhline(0, color="k", lw=0.5)
            if abs(axial) > 0:
                ax.bar(
                    [y[-1] * 1.03], [abs(axial)], width=0.25, color="tab:purple", label="axial |y|"
                )
            _bearing_marks(ax, model)
            ax.set_ylabel(name)
            ax.set_ylim(-1.1, 1.1)
        axs[0].legend(fontsize=7, loc="lower left")
        axs[1].set_xlabel("axial position y [m]")
        fig.suptitle(
            f"mode {k + 1}: {modes.frequency_hz[k]:.2f} Hz, h = {modes.h[k]:.3f}, "
            f"{modes.direction[k]}, "
            f"{modes.whirl[k]} whirl, axial {modes.axial_participation[k]:.1%} "
            f"({modes.speed_rad_s / RPM:.0f} rpm)",
            fontsize=9,
        )
        f = Path(outdir) / f"mode_{k + 1:02d}.png"
        fig.savefig(f, dpi=DPI)
        plt.close(fig)
        files.append(f)
    return files


def draw_campbell(ax, res, current_speed_rad_s: float | None = None) -> None:
    """Campbell diagram on an Axes: forward whirl solid, backward dashed, 1X line and its
    critical speeds (x), optionally the current speed marked."""
    rpm = res.speed_rpm
    for j in range(res.frequency_hz.shape[1]):
        f = res.frequency_hz[:, j]  # NaN where the track is absent: gaps in the lines
        fw = res.whirl[:, j] > 0
        ax.plot(rpm, f, color="0.8", lw=0.6)
        ax.plot(np.where(fw, rpm, np.nan), f, color="tab:blue", lw=1.4)
        ax.plot(np.where(~fw, rpm, np.nan), f, color="tab:orange", lw=1.4, ls="--")
        for c in res.critical_speeds_rad_s[j]:
            ax.plot(c / RPM, c / (2 * np.pi), "kx", ms=6)
    ax.plot(rpm, rpm / 60.0, "k-", lw=1, label="1X")
    ax.plot([], [], color="tab:blue", label="forward whirl")
    ax.plot([], [], color="tab:orange", ls="--", label="backward whirl")
    ax.set_xlabel("speed [rpm]")
    ax.set_ylabel("damped frequency [Hz]")
    ax.set_ylim(0, max(1.0, float(np.nanmax(res.frequency_hz)) * 1.05))
    if current_speed_rad_s is not None:
        ax.axvline(current_speed_rad_s / RPM, color="r", lw=1, label="current speed")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("Campbell diagram (x: 1X critical speeds)", fontsize=10)
    ax.grid(alpha=0.3)


def plot_campbell(res, outdir: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 5.5))
    draw_campbell(ax, res)
    f = Path(outdir) / "campbell.png"
    fig.savefig(f, dpi=DPI)
    plt.close(fig)
    return f


def plot_unbalance(model, res, nodes: list[int], k_op: int, outdir: Path) -> list[Path]:
    names = {v: k for k, v in model.stations.items()}
    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for nd in nodes:
        for j, ls in ((0, "-"), (1, "--")):
            dof = 4 * nd + j
            lab = f"{names.get(nd, nd)} {'u' if j == 0 else 'w'}"
            axs[0].plot(res.speed_rpm, res.amplitude(dof) * 1e6, ls, label=lab)
            axs[1].plot(res.speed_rpm, np.degrees(np.unwrap(res.phase_rad(dof))), ls)
    axs[0].set_ylabel("amplitude [µm]")
    axs[0].legend(fontsize=7, ncol=2)
    axs[1].set_ylabel("phase [deg]")
    axs[1].set_xlabel("speed [rpm]")
    for ax in axs:
        ax.axvline(res.speed_rpm[k_op], color="k", lw=0.6)
        ax.grid(alpha=0.3)
    f1 = Path(outdir) / "unbalance_response.png"
    fig.savefig(f1, dpi=DPI)
    plt.close(fig)

    n = len(nodes)
    fig, axs = plt.subplots(1, n, figsize=(2.6 * n, 2.8))
    axs = np.atleast_1d(axs)
    for ax, nd in zip(axs, nodes, strict=True):
        o = res.orbit(k_op, nd)
        p = o.points() * 1e6
        ax.plot(p[:, 0], p[:, 1])
        ax.plot(p[0, 0], p[0, 1], "o", ms=3)
        ax.set_aspect("equal")
        ax.set_title(
            f"{names.get(nd, nd)}\n{o.major_m * 1e6:.1f}/{o.minor_m * 1e6:.1f} µm", fontsize=8
        )
        ax.tick_params(labelsize=6)
    fig.suptitle(
        f"orbits at {res.speed_rpm[k_op]:.0f} rpm (u horizontal, w vertical, µm)", fontsize=9
    )
    fig.tight_layout()
    f2 = Path(outdir) / "orbits.png"
    fig.savefig(f2, dpi=DPI)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 3.5))
    X = res.X[k_op]
    y = model.node_y_m
    for ph in np.linspace(0, 2 * np.pi, 9)[:-1]:
        ax.plot(y, np.real(X[1:-1:4] * np.exp(1j * ph)) * 1e6, color="tab:blue", lw=0.6, alpha=0.6)
        ax.plot(
            y, np.real(X[0:-1:4] * np.exp(1j * ph)) * 1e6, color="tab:orange", lw=0.6, alpha=0.6
        )
    ax.plot([], [], color="tab:blue", label="w (vertical)")
    ax.plot([], [], color="tab:orange", label="u (horizontal)")
    _bearing_marks(ax, model)
    ax.set_xlabel("y [m]")
    ax.set_ylabel("deflection [µm]")
    ax.legend(fontsize=7)
    ax.set_title(
        f"deflected shape over one revolution at {res.speed_rpm[k_op]:.0f} rpm", fontsize=9
    )
    f3 = Path(outdir) / "deflected_shape.png"
    fig.savefig(f3, dpi=DPI)
    plt.close(fig)
    return [f1, f2, f3]


def plot_static(model, r, outdir: Path) -> Path:
    fig, axs = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    axs[0].plot(r.y_m, r.w_m * 1e6, "-o", ms=2)
    axs[0].set_ylabel("w [µm]")
    axs[1].plot(r.y_m, r.theta_rad * 1e6, "-o", ms=2)
    axs[1].set_ylabel("θ [µrad]")
    axs[1].set_xlabel("y [m]")
    for ax in axs:
        _bearing_marks(ax, model)
        ax.grid(alpha=0.3)
    for nd, f in zip(r.bearing_nodes, r.reactions_n, strict=True):
        axs[0].annotate(
            f"{f[1] / 1e3:.0f} kN", (r.y_m[nd], 0), fontsize=7, ha="center", va="bottom"
        )
    fig.suptitle("static deflection under gravity (journals as hinges)", fontsize=9)
    f = Path(outdir) / "static.png"
    fig.savefig(f, dpi=DPI)
    plt.close(fig)
    return f


def plot_frf(res, label: str, outdir: Path) -> Path:
    fig, axs = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    axs[0].semilogy(res.frequency_hz, res.amplitude(0))
    axs[0].set_ylabel("|H|")
    axs[1].plot(res.frequency_hz, np.degrees(res.phase_unwrapped_rad(0)))
    axs[1].set_ylabel("phase [deg]")
    axs[1].set_xlabel("frequency [Hz]")
    for ax in axs:
        ax.grid(alpha=0.3)
    fig.suptitle(f"FRF {label} at {res.speed_rad_s / RPM:.0f} rpm", fontsize=9)
    f = Path(outdir) / "frf.png"
    fig.savefig(f, dpi=DPI)
    plt.close(fig)
    return f
