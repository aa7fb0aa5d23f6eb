"""Figures of a parameter study: the amplitude of each labelled peak versus the swept
parameter, one figure per analysed channel (reads the summary of
:func:`solver.study.summary_dict`; no computation here). Drawn on a
:class:`matplotlib.figure.Figure` with the Agg canvas, as :mod:`solver.plots.signals`."""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from solver.study.summary import DISPLAY, numeric_parameter

#: peaks plotted per channel (the lowest orders, as in the printed table)
MAX_LINES = 8


def plot_study(summary: dict, out_dir: str | Path) -> list[Path]:
    """``study_<channel>.png`` in ``out_dir`` for each channel with labelled peaks: peak
    amplitude (display units, log scale) versus the first numeric swept parameter (else
    versus the case), one line per label; cases that did not finish are marked on the x axis
    with their status."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = summary["case_results"]
    xname = numeric_parameter(summary)
    if xname is not None:
        x = [float(r["parameters"][xname]) for r in rows]
        xlabel = xname
    else:
        x = [float(r["index"]) for r in rows]
        xlabel = "case"
    paths = []
    channels: dict[str, list[dict]] = {}
    for c in summary["columns"]:
        channels.setdefault(c["channel"], []).append(c)
    for ch, cols in channels.items():
        scale, unit = DISPLAY.get(cols[0]["unit"], (1.0, cols[0]["unit"]))
        fig = Figure(figsize=(8, 4.8))
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        for c in cols[:MAX_LINES]:
            pts = [(xi, r["amplitudes"][ch][c["label"]] * scale)
                   for xi, r in zip(x, rows, strict=True)
                   if c["label"] in r.get("amplitudes", {}).get(ch, {})]  # fmt: skip
            if not pts:
                continue
            pts.sort()
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", ms=4, lw=1.2,
                    label=c["label"])  # fmt: skip
        for xi, r in zip(x, rows, strict=True):
            if r["status"] != "ok":
                ax.axvline(xi, color="0.6", ls="--", lw=0.8)
                ax.annotate(r["status"], (xi, 0.02), xycoords=("data", "axes fraction"),
                            rotation=90, fontsize=7, color="0.35", ha="right")  # fmt: skip
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"peak amplitude of {ch} [{unit}]")
        if xname is None:
            ax.set_xticks(x, [r["name"] for r in rows], rotation=30, ha="right", fontsize=7)
        ax.set_title(f"{summary['study']}: labelled peaks of {ch}", fontsize=10)
        ax.grid(alpha=0.3, which="both")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, title="peak", title_fontsize=8)
        fig.tight_layout()
        path = out_dir / f"study_{ch}.png"
        fig.savefig(path, dpi=110)
        paths.append(path)
    return paths
