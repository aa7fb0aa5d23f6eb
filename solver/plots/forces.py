"""Error maps of the force models (the reference's figures 7.8–7.12): the relative error of
each output against the axial position y and the tilt magnitude φ."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DPI = 150


def plot_error_maps(accuracies: dict, outdir: Path) -> list[Path]:
    """One figure per model: error (% of range) of F_y, M_x, M_z over (y, φ)."""
    files = []
    for name, a in accuracies.items():
        fig, axs = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
        y = a.states[:, 0] * 1e6
        phi = np.hypot(a.states[:, 1], a.states[:, 2]) * 1e6
        for j, (ax, out) in enumerate(zip(axs, ("F_y", "M_x", "M_z"), strict=True)):
            sc = ax.scatter(
                y,
                phi,
                c=100 * a.errors[:, j],
                s=6,
                cmap="viridis",
                vmin=0,
                vmax=max(2.0, 100 * float(np.percentile(a.errors[:, j], 99))),
            )
            ax.set_title(f"{name}: {out} error, median {100 * a.median[j]:.3f} %", fontsize=9)
            ax.set_xlabel("y [µm]")
            fig.colorbar(sc, ax=ax, label="% of range")
        axs[0].set_ylabel("tilt φ [µrad]")
        fig.tight_layout()
        f = Path(outdir) / f"errors_{name}.png"
        fig.savefig(f, dpi=DPI)
        plt.close(fig)
        files.append(f)
    return files
