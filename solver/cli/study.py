"""``ssv study``: a parameter study of ``ssv simulate`` cases from a TOML file.

    ssv study FILE.toml [--out DIR] [--scheduler ADDR|serial] [--workers N]
              [--max-cases K] [--no-progress] [--json] [--plot DIR]

The file format, the output files and the JSON keys are in ``docs/studies.md``. Exit
status: 0 every case finished (whatever each case's own status), 130 interrupted (the same
command resumes), 2 refused (a bad study file, an output directory of another study).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from solver.cli.common import add_output_args, emit_json, plot_dir


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "study",
        help="parameter study: the ssv simulate cases of a TOML file on Dask, with a "
        "summary of the labelled peaks",
        description="Run the cases of a study file (a list or a grid of ssv simulate "
        "options, docs/studies.md) on a local Dask cluster (default), an existing one "
        "(--scheduler tcp://host:8786) or in this process (--scheduler serial): one "
        "ssv-time-history record per case in DIR, then summary.csv, peaks.csv and "
        "summary.json: the amplitude of every labelled spectral peak of the [analysis] "
        "channels versus the swept parameters. Interrupted studies resume where they "
        "stopped.",
    )
    p.add_argument("file", type=Path, help="study file (.toml)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output directory (default: ./<study file name>/)")  # fmt: skip
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="Dask scheduler of an existing cluster, or 'serial' (default: a new "
                   "local cluster)")  # fmt: skip
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local cluster processes (default: one per core)")  # fmt: skip
    p.add_argument("--max-cases", type=int, default=None, metavar="K",
                   help="compute at most K cases in this call (a rerun does the rest)")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar (stderr)")
    add_output_args(p)
    p.set_defaults(func=cmd_study)


def cmd_study(args: argparse.Namespace) -> int:
    from solver.study import read_study, run_study, summary_dict, write_summary

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    if args.max_cases is not None and args.max_cases < 0:
        raise ValueError(f"--max-cases must be >= 0, got {args.max_cases}")
    study = read_study(args.file)
    out = args.out if args.out is not None else Path(args.file.stem)
    run = run_study(study, out, scheduler=args.scheduler, workers=args.workers,
                    progress=not args.no_progress, max_cases=args.max_cases)  # fmt: skip
    summary = summary_dict(run)
    files = write_summary(summary, run.out)
    summary["files"] = {k: str(v) for k, v in files.items()}
    target = plot_dir(args)
    if target is not None:
        from solver.plots.study import plot_study  # matplotlib only when plotting

        summary["plots"] = [str(p) for p in plot_study(summary, target)]
    if args.json:
        emit_json(summary)
    else:
        _print(summary, study.analysis.table_labels)
    if run.status.failed:
        print(f"ssv: study: {run.status}: {run.run.message}", file=sys.stderr)
        return 130
    return 0


def _print(s: dict, max_labels: int) -> None:
    from solver.study import summary_table

    where = "this process" if s["scheduler"] == "serial" else f"{s['scheduler']} cluster"
    counts = ", ".join(f"{v} {k}" for k, v in s["statuses"].items())
    print(f"study {s['study']} ({s['file']}): {s['cases']} cases: {counts}")
    print(f"  computed {len(s['computed'])}, reused {len(s['reused'])} in {s['wall_s']:.1f} s "
          f"on {where} ({s['workers']} workers); records in {s['out']}")  # fmt: skip
    print(summary_table(s, max_labels))
    for k, v in s.get("files", {}).items():
        print(f"{k}: {v}")
    for p in s.get("plots", []):
        print(f"plot: {p}")
