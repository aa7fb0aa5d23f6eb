"""``ssv train``: train the ``ann`` collar-force surrogate on ``ssv dataset`` files.

    ssv train --dataset FILE [--dataset FILE ...] [--arch 60,60] [--static-arch 32,32]
              [--line-arch 16,16] [--speed-input] [--seed S] [--max-epochs N]
              [--rate-max-epochs N] [--patience P]
              [--optimizer lbfgs|adam] [--output-transform asinh|linear]
              [--damping-at-rest] [--damping-weight W] [--damping-y-max-um Y]
              [--threads T]
              [--out PATH] [--progress] [--json]

The rows at rest without tilt train the line net, the other rows at rest the static net,
the rows in motion the rate net (:mod:`solver.forces.ann`). Writes the weights (``.npz``)
and the JSON sidecar (``docs/ann.md``) and prints the MSEs. torch is imported only here,
inside the handler (``pip install torch==2.13.0``).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from solver.cli.common import add_model_arg, emit_json, format_table, model_path


def _arch(text: str) -> tuple[int, ...]:
    try:
        units = tuple(int(t) for t in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--arch takes hidden units like 60,60: {text!r}"
        ) from None
    if not units or min(units) < 1:
        raise argparse.ArgumentTypeError(f"--arch needs positive unit counts: {text!r}")
    return units


def register(sub: argparse._SubParsersAction) -> None:
    from solver.forces.ann import OUTPUT_TRANSFORMS
    from solver.forces.ann_train import OPTIMIZERS, TrainConfig

    d = TrainConfig()
    p = sub.add_parser(
        "train",
        help="train the ann collar-force surrogate on a dataset (needs torch)",
        description="Train the tanh feed-forward nets of the 'ann' force model (SPEC 7.3) "
        "on ssv-dataset files: a line net on the rows at rest without tilt, a static net on "
        "the other rows at rest and a rate net on the rows in motion (forces of ok rows, "
        "minimum film of ok and film_failure rows); inputs and outputs scaled to [-1, 1], "
        "0.80/0.15/0.05 split, MSE, early stopping. Writes OUT (.npz weights) and its JSON "
        "sidecar (docs/ann.md). Needs torch (pip install torch==2.13.0); inference does not.",
    )
    p.add_argument(
        "--dataset",
        type=Path,
        required=True,
        action="append",
        help="ssv-dataset file (ssv dataset); repeat to train on several (their ok rows "
        "together, e.g. a Latin hypercube and an ends-dense design)",
    )
    p.add_argument(
        "--arch",
        type=_arch,
        default=d.hidden,
        metavar="H1,H2,...",
        help=f"hidden units per layer of the rate net (default {','.join(map(str, d.hidden))})",
    )
    p.add_argument(
        "--static-arch",
        type=_arch,
        default=d.static_hidden,
        metavar="H1,H2,...",
        help="hidden units per layer of the static net (default "
        f"{','.join(map(str, d.static_hidden))})",
    )
    p.add_argument(
        "--line-arch",
        type=_arch,
        default=d.line_hidden,
        metavar="H1,H2,...",
        help="hidden units per layer of the line net (default "
        f"{','.join(map(str, d.line_hidden))})",
    )
    p.add_argument(
        "--speed-input",
        action="store_true",
        help="the speed is a 7th input (a dataset over a speed range)",
    )
    p.add_argument("--seed", type=int, default=d.seed, help=f"split and init seed ({d.seed})")
    p.add_argument(
        "--max-epochs", type=int, default=d.max_epochs, help=f"epoch limit (default {d.max_epochs})"
    )
    p.add_argument(
        "--rate-max-epochs",
        type=int,
        default=None,
        help="epoch limit of the rate net (default: --max-epochs; the line and static nets "
        "are small and cheap, the rate net is not)",
    )
    p.add_argument(
        "--patience",
        type=int,
        default=d.patience,
        help=f"early stopping: epochs without a better validation MSE (default {d.patience})",
    )
    p.add_argument(
        "--optimizer",
        choices=OPTIMIZERS,
        default=d.optimizer,
        help=f"lbfgs: full-batch, one iteration per epoch; adam: mini-batches "
        f"(default {d.optimizer})",
    )
    p.add_argument(
        "--output-transform",
        choices=OUTPUT_TRANSFORMS,
        default=d.output_transform,
        help="what the net learns per output before the [-1, 1] scaling: asinh(F/c), "
        "c the median |F| (default), or F itself (linear, the reference's)",
    )
    p.add_argument(
        "--damping-at-rest",
        action="store_true",
        help="also fit the rate net's damping at rest (dF/d(ydot, thetadot, psidot) at zero "
        "rates) to the Reynolds linearization at every ok row at rest (~6 ms a state)",
    )
    p.add_argument(
        "--damping-weight",
        type=float,
        default=d.damping_weight,
        help="loss weight of a damping-at-rest row against a force row "
        f"(default {d.damping_weight:g})",
    )
    p.add_argument(
        "--damping-y-max-um",
        type=float,
        default=None,
        help="only the rows at rest with |y| <= this (µm) give damping rows (default: all)",
    )
    p.add_argument(
        "--rate-gate-saturation",
        type=float,
        default=d.rate_gate_saturation,
        help="saturation k of the rate net's gates, z = asinh(k v/a)/k (0: linear gates "
        f"v/a; default {d.rate_gate_saturation:g}; docs/ann.md)",
    )
    p.add_argument(
        "--threads", type=int, default=d.threads, help=f"torch threads (default {d.threads})"
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="weights file to write, .npz (default: surrogates/ann.npz beside the "
        "model's bearing file); the sidecar is the same name with .json",
    )
    p.add_argument(
        "--progress", action="store_true", help="print the MSEs every 50 epochs (stderr)"
    )
    add_model_arg(p)
    p.add_argument("--json", action="store_true", help="print the sidecar as JSON")
    p.set_defaults(func=run)


def _spec(args):
    from solver.cli.thrust import _thrust_file
    from solver.thrust import load_thrust_bearing

    return load_thrust_bearing(_thrust_file(model_path(args)))


def run(args: argparse.Namespace) -> int:
    from solver.forces.ann import default_path, sidecar_path
    from solver.forces.ann_train import TrainConfig, train_from_dataset

    spec = _spec(args)
    out = args.out if args.out is not None else default_path(spec)
    config = TrainConfig(
        hidden=args.arch,
        static_hidden=args.static_arch,
        line_hidden=args.line_arch,
        seed=args.seed,
        max_epochs=args.max_epochs,
        rate_max_epochs=args.rate_max_epochs,
        patience=args.patience,
        optimizer=args.optimizer,
        threads=args.threads,
        output_transform=args.output_transform,
        damping_weight=args.damping_weight,
        rate_gate_saturation=args.rate_gate_saturation,
        damping_y_max_m=None if args.damping_y_max_um is None else args.damping_y_max_um / 1e6,
    )

    def progress(stage: str, e: int, tr: float, va: float) -> None:
        if e % 50 == 0 or e == 1:
            print(f"{stage:6s} epoch {e:6d}  train {tr:.3e}  val {va:.3e}", file=sys.stderr,
                  flush=True)  # fmt: skip

    res, side = train_from_dataset(
        args.dataset,
        spec,
        out,
        config,
        speed_input=args.speed_input,
        damping=args.damping_at_rest,
        command=_command_of(args, out),
        on_epoch=progress if args.progress else None,
    )
    if args.json:
        emit_json({**side, "out": str(out), "sidecar": str(sidecar_path(out))})
        return 0
    from solver.forces.ann import STAGES

    tr = side["training"]
    ds = side["dataset"]
    names = [name for name, _, _ in STAGES]
    nets = ", ".join(
        f"{name} {','.join(map(str, st.network.hidden))} ({st.network.n_parameters} "
        f"parameters, {ds[name + '_rows']} rows)"
        for name, st in zip(names, res.stages, strict=True)
    )
    print(f"ann: {nets}; {ds['training_rows']} force rows of {ds['rows']} "
          f"({', '.join(map(str, args.dataset))})")  # fmt: skip
    rows = [[name, k, tr[name]["sizes"][k], side["mse"][name][k]]
            for name in names for k in ("train", "val", "test")]  # fmt: skip
    print(format_table(["net", "split", "rows", "MSE (scaled)"], rows, floatfmt=".3e"))
    for name in names:
        t = tr[name]
        print(f"{name}: epochs {t['epochs']} (best {t['best_epoch']}, stopped: {t['stopped']}), "
              f"{t['seconds']:.1f} s")  # fmt: skip
    print(f"{args.optimizer}, seed {args.seed}")
    print(f"wrote {out} and {sidecar_path(out)}")
    return 0


def _command_of(args: argparse.Namespace, out: Path) -> str:
    """The command line that reproduces this training, every option explicit."""
    parts = ["ssv", "train"]
    for d in args.dataset:
        parts += ["--dataset", str(d)]
    parts += [
        "--arch",
        ",".join(map(str, args.arch)),
        "--static-arch",
        ",".join(map(str, args.static_arch)),
        "--line-arch",
        ",".join(map(str, args.line_arch)),
        "--seed",
        str(args.seed),
        "--max-epochs",
        str(args.max_epochs),
        *(["--rate-max-epochs", str(args.rate_max_epochs)] if args.rate_max_epochs else []),
        "--patience",
        str(args.patience),
        "--optimizer",
        args.optimizer,
        "--output-transform",
        args.output_transform,
        "--threads",
        str(args.threads),
        "--out",
        str(out),
    ]
    if args.damping_at_rest:
        parts += ["--damping-at-rest", "--damping-weight", f"{args.damping_weight:g}"]
        if args.damping_y_max_um is not None:
            parts += ["--damping-y-max-um", f"{args.damping_y_max_um:g}"]
    if args.rate_gate_saturation:
        parts += ["--rate-gate-saturation", f"{args.rate_gate_saturation:g}"]
    if args.speed_input:
        parts.append("--speed-input")
    if args.model is not None:
        parts += ["--model", str(args.model)]
    return shlex.join(parts)
