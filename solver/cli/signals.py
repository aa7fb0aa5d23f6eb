"""``ssv spectrum``: labelled amplitude spectrum of a saved time history.

    ssv spectrum FILE [--channel NAME ...] [--excitation-hz 16,60 | axial=16,unbalance=60]
                      [--window flattop] [--t-start S] [--t-end S] [--json] [--plot DIR]

FILE is a time history in the layout of ``docs/time_history_format.md`` (``.npz``/``.csv``).
Without ``--excitation-hz`` the excitations come from the file's ``excitation_hz``
metadata; with neither, peaks are listed unlabelled.
"""

from __future__ import annotations

import argparse
import math

from solver.cli.common import add_output_args, emit_json, format_table, plot_dir
from solver.model.tomlread import ModelError
from solver.signals.intermod import label_spectrum
from solver.signals.intermod import parse_excitations as _parse_excitations
from solver.signals.peaks import spectrum_peaks
from solver.signals.records import read_time_history
from solver.signals.spectrum import amplitude_spectrum
from solver.signals.windows import WINDOWS


def parse_excitations(text: str) -> dict[str, float]:
    """``16,60`` -> ``{f1: 16, f2: 60}``; ``axial=16,unbalance=60`` -> named
    (:func:`solver.signals.parse_excitations`, as an argparse type)."""
    try:
        return _parse_excitations(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _dash(v: object) -> object:
    return "-" if v is None else v


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "spectrum",
        help="labelled amplitude spectrum of a saved time history",
        description="Single-sided amplitude spectrum of a steady window of a time history, "
        "with significant peaks labelled as combinations of the excitation frequencies.",
    )
    p.add_argument("file", help="time history (.npz or .csv, docs/time_history_format.md)")
    p.add_argument(
        "--channel", action="append", default=None, metavar="NAME",
        help="channel to analyse (repeatable; default: all)",
    )  # fmt: skip
    p.add_argument(
        "--excitation-hz", type=parse_excitations, default=None, metavar="F1,F2|NAME=F,...",
        help="excitation frequencies in Hz (default: the file's excitation_hz metadata)",
    )  # fmt: skip
    p.add_argument("--window", choices=sorted(WINDOWS), default="flattop")
    p.add_argument("--t-start", type=float, default=None, metavar="S", help="window start, s")
    p.add_argument("--t-end", type=float, default=None, metavar="S", help="window end, s")
    p.add_argument("--pad-factor", type=int, default=1, help="zero padding factor")
    p.add_argument("--max-order", type=int, default=5, help="highest combination order")
    p.add_argument("--max-denominator", type=int, default=2, help="highest sub-harmonic q")
    p.add_argument("--snr-db", type=float, default=15.0, help="peak height over noise floor")
    p.add_argument("--dynamic-range-db", type=float, default=80.0, help="peaks within this of max")
    p.add_argument("--fmax-hz", type=float, default=None, help="highest frequency searched")
    add_output_args(p)
    p.set_defaults(func=run_spectrum)


def run_spectrum(args: argparse.Namespace) -> int:
    rec = read_time_history(args.file)
    names = args.channel if args.channel else list(rec.channel_names)
    for n in names:
        if n not in rec.channel_names:
            raise ModelError(
                args.file,
                f"channel {n!r}",
                f"not in file; channels: {', '.join(rec.channel_names)}",
            )
    exc = args.excitation_hz if args.excitation_hz is not None else rec.excitation_hz
    rows = [rec.index(n) for n in names]
    try:
        spec = amplitude_spectrum(
            rec.data[rows],
            rec.fs_hz,
            window=args.window,
            t_start_s=args.t_start,
            t_end_s=args.t_end,
            t0_s=rec.t0_s,
            pad_factor=args.pad_factor,
            channel_names=tuple(names),
            units=tuple(rec.units[i] for i in rows),
        )
    except ValueError as e:
        raise ModelError(args.file, "time window", str(e)) from None
    fmax = math.inf if args.fmax_hz is None else args.fmax_hz
    out_dir = plot_dir(args)
    channels = []
    for name in names:
        sp = spec.channel(name)
        if exc:
            ls = label_spectrum(
                sp,
                list(exc.values()),
                names=list(exc),
                max_order=args.max_order,
                max_denominator=args.max_denominator,
                snr_db=args.snr_db,
                dynamic_range_db=args.dynamic_range_db,
                fmax_hz=fmax,
            )
            peaks = ls.rows()
        else:
            ls = None
            pk = spectrum_peaks(
                sp, snr_db=args.snr_db, dynamic_range_db=args.dynamic_range_db, fmax_hz=fmax
            )
            peaks = [
                {"freq_hz": f, "amplitude": a, "snr_db": s}
                for f, a, s in zip(pk.freq_hz, pk.amplitude, pk.snr_db, strict=True)
            ]
        channels.append({"name": name, "unit": sp.units[0], "peaks": peaks})
        if out_dir is not None:
            from solver.plots import signals as plots  # matplotlib only when plotting

            target = out_dir / f"spectrum_{name}.png"
            if ls is not None:
                plots.plot_labelled_spectrum(ls, target)
            else:
                plots.plot_spectrum(sp, target)
            channels[-1]["plot"] = str(target)
    result = {
        "file": str(args.file),
        "window": spec.window,
        "t_start_s": spec.t_start_s,
        "t_end_s": spec.t_end_s,
        "fs_hz": spec.fs_hz,
        "n_samples": spec.n_samples,
        "resolution_hz": spec.resolution_hz,
        "excitation_hz": dict(exc),
        "channels": channels,
    }
    if args.json:
        emit_json(result)
        return 0
    print(
        f"{args.file}: {spec.window} window {spec.t_start_s:g}-{spec.t_end_s:g} s, "
        f"fs {spec.fs_hz:g} Hz, resolution {spec.resolution_hz:.4g} Hz"
    )
    if exc:
        print("excitations: " + ", ".join(f"{n} = {f:g} Hz" for n, f in exc.items()))
    for ch in channels:
        print(f"\nchannel {ch['name']} [{ch['unit']}]: {len(ch['peaks'])} peaks")
        if exc:
            table = [
                [r["freq_hz"], r["amplitude"], r["label"], _dash(r["order"]), r["kind"]]
                for r in ch["peaks"]
            ]
            print(
                format_table(
                    ["freq_hz", f"amplitude_{ch['unit']}", "label", "order", "kind"], table
                )
            )
        else:
            table = [[r["freq_hz"], r["amplitude"], r["snr_db"]] for r in ch["peaks"]]
            print(format_table(["freq_hz", f"amplitude_{ch['unit']}", "snr_db"], table))
        if "plot" in ch:
            print(f"plot: {ch['plot']}")
    return 0
