"""``ssv dataset``: a design-of-experiment dataset of the Reynolds thrust-bearing forces.

    ssv dataset --design lhs:80000,factorial:9x9x9x4x4x4 --seed 1 --out forces.npz
                [--scheduler ADDR|serial] [--workers K] [--chunk M] [--speed-rpm R|LO:HI]
                [--model DIR] [--grid NR NT] [--overwrite] [--no-progress] [--json]

The file layout, the design syntax and the JSON keys are in ``docs/dataset_format.md``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from types import SimpleNamespace

from solver.cli.common import add_model_arg, emit_json, format_table, model_path

RPM = 2.0 * 3.141592653589793 / 60.0

_DESIGN_HELP = """\
design: comma-separated parts KIND:ARG, drawn in barrel-normalized coordinates and
concatenated in order (each part its own random stream of --seed):
  lhs:N               Latin hypercube of N states (one per stratum of every input)
  ends:N              Latin hypercube with y denser near the clearance ends (y = 160 um
                      sin(pi u / 2))
  walls:N             Latin hypercube with 120 um <= |y| <= 160 um (uniform in the two
                      bands next to the walls)
  factorial:L         full factorial, L levels per input (L^6 states; L^7 with a speed
                      range)
  factorial:L1xL2x..  full factorial, Li levels of input i in the order y, theta, psi,
                      ydot, thetadot, psidot[, speed]
  factorial-ends:...  full factorial with the y levels denser near the ends
  random:N            N independent uniform states (the test set)
example: --design lhs:80000,factorial:9x9x9x4x4x4,random:5000 (131 656 states)

The domain is the barrel of SPEC 3/7: |y| <= 160 um; tilts |theta|, |psi| <= 2e-4 rad cut
so that the collar edge keeps the failure film (cl/2 - |y| - R phi > h_min + 0.5 um);
|ydot| <= 0.4 m/s; |thetadot|, |psidot| <= 0.15 rad/s.

Work runs on Dask: a local cluster of --workers processes (default: one per core) or an
existing cluster (--scheduler tcp://host:8786), or in this process (--scheduler serial).
Finished chunks are kept in OUT.parts/; after an interruption (Ctrl-C) the same command
resumes there. Exit status: 0 written, 130 interrupted, 2 refused (bad option, OUT exists,
a parts directory of another run)."""


def parse_speed_rpm(text: str) -> tuple[float, float]:
    """``3600`` -> (3600, 3600); ``3000:3900`` -> a range (speed becomes the 7th input)."""
    lo, sep, hi = text.partition(":")
    try:
        a = float(lo)
        b = float(hi) if sep else a
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a speed in rpm or a range LO:HI: {text!r}") from None
    if not 0 < a <= b:
        raise argparse.ArgumentTypeError(f"speeds must satisfy 0 < LO <= HI rpm: {text!r}")
    return a, b


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "dataset",
        help="design-of-experiment dataset of the thrust-bearing forces (Dask, resumable)",
        description="Evaluate the Reynolds thrust bearing at the states of a design of "
        "experiments and write an ssv-dataset file (docs/dataset_format.md).",
        epilog=_DESIGN_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--design", required=True, metavar="KIND:ARG[,...]", help="see below")
    p.add_argument("--seed", type=int, required=True, help="seed of the random parts")
    p.add_argument("--out", required=True, metavar="FILE", help="dataset file to write (.npz)")
    p.add_argument(
        "--scheduler", default=None, metavar="ADDR",
        help="Dask scheduler address of an existing cluster, or 'serial' (default: a new "
        "local cluster)",
    )  # fmt: skip
    p.add_argument("--workers", type=int, default=None, metavar="K",
                   help="local cluster processes (default: one per core)")  # fmt: skip
    p.add_argument("--chunk", type=int, default=None, metavar="M",
                   help="states per chunk (default 256)")  # fmt: skip
    p.add_argument(
        "--speed-rpm", type=parse_speed_rpm, default=None, metavar="R|LO:HI",
        help="runner speed in rpm, or a range LO:HI (speed as a 7th input; default: the "
        "rotor model's operating speed)",
    )  # fmt: skip
    add_model_arg(p)
    p.add_argument(
        "--grid", type=int, nargs=2, metavar=("NR", "NT"), default=None,
        help="radial and circumferential intervals per pad (default: model file)",
    )  # fmt: skip
    p.add_argument("--overwrite", action="store_true", help="replace an existing OUT")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (stderr)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON (SI units)")
    p.set_defaults(func=cmd_dataset)


def cmd_dataset(args: argparse.Namespace) -> int:
    from solver.cli.thrust import _speed_rad_s, _thrust_file
    from solver.doe import DEFAULT_CHUNK, DesignSpace, build_design, generate_dataset
    from solver.thrust import load_thrust_bearing

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    model = model_path(args)
    spec = load_thrust_bearing(_thrust_file(model))
    if args.grid is not None:
        spec = spec.with_grid(*args.grid)
    if args.speed_rpm is None:
        w = _speed_rad_s(SimpleNamespace(speed_rpm=None), model)
        speed = (w, w)
    else:
        speed = (args.speed_rpm[0] * RPM, args.speed_rpm[1] * RPM)
    space = DesignSpace.of(spec, speed)
    design = build_design(args.design, space, args.seed)
    gen = generate_dataset(
        spec, design, args.out, space=space,
        chunk=args.chunk if args.chunk is not None else DEFAULT_CHUNK,
        scheduler=args.scheduler, workers=args.workers, progress=not args.no_progress,
        command=_command(args),
        overwrite=args.overwrite,
    )  # fmt: skip
    s = gen.summary()
    if args.json:
        emit_json(s)
    else:
        _print_summary(s, speed)
    if gen.status.failed:
        print(f"ssv: dataset: {gen.status}: {gen.message}", file=sys.stderr)
        return 130
    return 0


def _command(args: argparse.Namespace) -> str:
    """The command line that makes this dataset (options in canonical form; progress,
    JSON and overwrite left out: they do not change the file)."""
    words = ["ssv", "dataset", "--design", args.design, "--seed", str(args.seed),
             "--out", str(args.out)]  # fmt: skip
    for flag, value in (("--scheduler", args.scheduler), ("--workers", args.workers),
                        ("--chunk", args.chunk), ("--model", args.model)):  # fmt: skip
        if value is not None:
            words += [flag, str(value)]
    if args.speed_rpm is not None:
        lo, hi = args.speed_rpm
        words += ["--speed-rpm", f"{lo:g}" if lo == hi else f"{lo:g}:{hi:g}"]
    if args.grid is not None:
        words += ["--grid", *map(str, args.grid)]
    return shlex.join(words)


def _print_summary(s: dict, speed: tuple[float, float]) -> None:
    rpm = (
        f"{speed[0] / RPM:.0f} rpm"
        if speed[0] == speed[1]
        else f"{speed[0] / RPM:.0f}..{speed[1] / RPM:.0f} rpm"
    )
    where = "this process" if s["scheduler"] == "serial" else f"{s['scheduler']} cluster"
    if s["status"] != "ok":
        print(f"dataset {s['parts_dir']}: {s['status']}; computed {s['computed_states']} states "
              f"in {s['wall_s']:.1f} s on {where} ({s['workers']} workers)")  # fmt: skip
        return
    print(f"dataset {s['out']}: {s['states']} states ({s['design']}), seed {s['seed']}, {rpm}")
    print(f"  bearing {s['bearing']['path']} (sha256 {s['bearing']['sha256'][:16]}...)")
    rows = [["ok", s["ok"]]] + [[k, v] for k, v in s["failed"].items() if v]
    print(format_table(["status", "states"], rows))
    print(
        f"  wall {s['wall_s']:.1f} s, {s['states_per_s']:.1f} states/s "
        f"(computed {s['computed_states']}, reused {s['reused_states']}) on {where}, "
        f"{s['workers']} workers"
    )
