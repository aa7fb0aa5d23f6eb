"""``ssv simulate``: nonlinear time integration on a thrust-force model (SPEC §8).

    ssv simulate --load-kn F --duration-s T --force-model NAME --reduction cb:40|full
                 [--unbalance/--no-unbalance] [--axial-sine KN@HZ[@START_S]]
                 [--axial-noise KN_RMS[@START_S]] [--radial-noise STATION:KN_RMS[@START_S]]
                 [--load-ramp FROM:TO:T0:T1] [--no-thrust-damping] [--method auto|rk45|etd4i|...]
                 [--max-step-s] [--rtol] [--out FILE] [--json] [--plot DIR]

Writes the record (``docs/time_history_format.md``) to ``--out`` even when the run stops
early (film failure, outside the domain, Ctrl-C); ``ssv spectrum FILE`` labels its peaks
from the metadata. Exit status 0 when the run reached its end, 1 when it stopped early.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from solver.cli.common import (
    add_command,
    add_force_model_arg,
    add_speed_arg,
    emit_json,
    force_model_from_args,
    machine_from_args,
    plot_dir,
    speed_rad_s,
)

# solver.transient.METHODS plus auto (kept literal: building the parser imports no solver)
METHOD_NAMES = ("auto", "rk45", "etd1", "etd2", "etd4", "etd2i", "etd4i")
DEFAULT_FORCE_MODEL = "similarity"  # fast at every speed; reynolds in the loop is ~1000x slower
BAR_FORMAT = "{l_bar}{bar}| {n:.3f}/{total:.3f} s [{elapsed}<{remaining}]"


def _floats(text: str, sep: str, n_min: int, n_max: int, what: str) -> list[float]:
    parts = text.split(sep)
    if not n_min <= len(parts) <= n_max:
        raise argparse.ArgumentTypeError(f"{what}: expected {what.upper()}, got {text!r}")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}: not numbers: {text!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"{what}: values must be finite: {text!r}")
    return vals


def parse_axial_sine(text: str):
    """``KN@HZ[@START_S]`` -> AxialSine."""
    from solver.transient import AxialSine

    v = _floats(text, "@", 2, 3, "kn@hz[@start_s]")
    if v[1] <= 0:
        raise argparse.ArgumentTypeError(f"axial sine frequency must be positive: {text!r}")
    return AxialSine(v[0] * 1e3, v[1], *(v[2:] or [0.5]))


def parse_axial_noise(text: str):
    """``KN_RMS[@START_S]`` -> axial Noise."""
    from solver.transient import Noise

    v = _floats(text, "@", 1, 2, "kn_rms[@start_s]")
    if v[0] < 0:
        raise argparse.ArgumentTypeError(f"noise RMS must be >= 0: {text!r}")
    return Noise(v[0] * 1e3, *(v[1:] or [1.0]))


def parse_radial_noise(text: str):
    """``STATION:KN_RMS[@START_S]`` -> radial Noise at a station (u and w)."""
    from solver.transient import Noise

    station, sep, rest = text.partition(":")
    if not sep or not station.strip():
        raise argparse.ArgumentTypeError(f"expected STATION:KN_RMS[@START_S], got {text!r}")
    v = _floats(rest, "@", 1, 2, "kn_rms[@start_s]")
    if v[0] < 0:
        raise argparse.ArgumentTypeError(f"noise RMS must be >= 0: {text!r}")
    return Noise(v[0] * 1e3, *(v[1:] or [1.0]), station=station.strip(), seed=1)


def parse_load_ramp(text: str):
    """``FROM:TO:T0:T1`` (kN, kN, s, s) -> LoadRamp."""
    from solver.transient import LoadRamp

    v = _floats(text, ":", 4, 4, "from:to:t0:t1")
    try:
        return LoadRamp(v[0] * 1e3, v[1] * 1e3, v[2], v[3])
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "simulate",
        cmd_simulate,
        help="nonlinear time integration (rotor + thrust film) -> time-history file",
        description="Time integration of the rotor on its journals with the nonlinear "
        "thrust-film forces on the collar, from the coupled static equilibrium. The record "
        "is written in the ssv-time-history format (docs/time_history_format.md).",
    )
    p.add_argument("--load-kn", type=float, default=None,
                   help="static axial load, kN (negative toward -y); default: the ramp's "
                   "start, else required")  # fmt: skip
    p.add_argument("--duration-s", type=float, required=True, help="simulated time, s")
    add_force_model_arg(p)
    for action in p._actions:  # the shared option, with this command's default
        if action.dest == "force_model":
            action.default = DEFAULT_FORCE_MODEL
            action.help = ("thrust-film force model (default similarity: a fast surrogate that "
                           "covers every speed and load; reynolds puts the Reynolds solver "
                           "itself in the loop, ~10 ms per step)")  # fmt: skip
    p.add_argument("--reduction", default="cb:40",
                   help="operator: cb:N (Craig-Bampton, N fixed-interface modes) or full "
                   "(default cb:40)")  # fmt: skip
    p.add_argument("--unbalance", action=argparse.BooleanOptionalAction, default=True,
                   help="the model's unbalances at the running speed (default on)")  # fmt: skip
    p.add_argument("--axial-sine", type=parse_axial_sine, default=None, metavar="KN@HZ[@S]",
                   help="axial sinusoid: amplitude kN, frequency Hz, start s (0.5)")  # fmt: skip
    p.add_argument("--axial-noise", type=parse_axial_noise, default=None, metavar="KN[@S]",
                   help="axial noise, 5-120 Hz: RMS kN, start s (default 1)")  # fmt: skip
    p.add_argument("--radial-noise", type=parse_radial_noise, action="append", default=[],
                   metavar="STATION:KN[@S]",
                   help="radial noise (u and w) at a station or node: RMS kN, start s "
                   "(default 1); repeatable")  # fmt: skip
    p.add_argument("--load-ramp", type=parse_load_ramp, default=None, metavar="F0:F1:T0:T1",
                   help="static load ramp F0 -> F1 kN over T0..T1 s")  # fmt: skip
    p.add_argument("--noise-seed", type=int, default=0, help="seed of the noise (default 0)")
    p.add_argument("--no-thrust-damping", action="store_true",
                   help="switch the film damping off (force models with that option)")  # fmt: skip
    p.add_argument("--method", choices=METHOD_NAMES, default="auto",
                   help="integrator (auto = etd4i: exponential Adams)")  # fmt: skip
    p.add_argument("--max-step-s", type=float, default=1e-4, help="largest step, s (1e-4)")
    p.add_argument("--rtol", type=float, default=1e-6, help="relative tolerance (rk45)")
    p.add_argument("--output-hz", type=float, default=2000.0, help="output rate (2000 Hz)")
    add_speed_arg(p)
    p.add_argument("--collar-node", type=int, default=None, help="thrust collar node")
    p.add_argument("--out", type=Path, default=Path("simulation.npz"),
                   help="time-history file, .npz or .csv (default simulation.npz)")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def excitations_of(args) -> list:
    """The excitations of parsed ``ssv simulate`` options, in this order: the model's
    unbalances (``--unbalance``), the axial sine, the axial noise (seed ``--noise-seed``),
    each radial noise (seeds ``--noise-seed`` + 1, + 2, …), the load ramp."""
    from dataclasses import replace

    from solver.transient import Unbalance

    exc: list = []
    if args.unbalance:
        exc.append(Unbalance())
    if args.axial_sine is not None:
        exc.append(args.axial_sine)
    if args.axial_noise is not None:
        exc.append(replace(args.axial_noise, seed=args.noise_seed))
    for k, rn in enumerate(args.radial_noise):
        exc.append(replace(rn, seed=args.noise_seed + 1 + k))
    if args.load_ramp is not None:
        exc.append(args.load_ramp)
    return exc


def simulate_arguments(args: argparse.Namespace, machine) -> dict:
    """The keyword arguments of :func:`solver.transient.simulate` (all but ``progress`` and
    ``cancel``) from parsed ``ssv simulate`` options on a loaded ``machine`` — the one
    translation used by ``ssv simulate`` and by every case of ``ssv study``
    (:mod:`solver.study.run`), so that a study row and its command line give the same run.

    The static load is ``--load-kn`` or else the load ramp's start; the speed the model's or
    ``--speed-rpm``; the force model :func:`solver.cli.common.force_model_from_args`, or,
    with ``--no-thrust-damping``, :func:`solver.forces.make_force_model` with the options of
    :func:`solver.transient.force_model_options` (linearized at ``--linear-load-kn`` or the
    static load); the excitations :func:`excitations_of`; metadata ``thrust_damping``.
    Raises ``ValueError`` naming the option for a non-positive ``--duration-s`` or a missing
    load."""
    from solver.forces import make_force_model
    from solver.transient import force_model_options

    if not args.duration_s > 0:
        raise ValueError(f"--duration-s must be positive, got {args.duration_s!r}")
    if args.load_kn is None:
        if args.load_ramp is None:
            raise ValueError("--load-kn is required (or --load-ramp, which starts at its F0)")
        load_n = args.load_ramp.from_n
    else:
        load_n = args.load_kn * 1e3
    speed = speed_rad_s(args, machine.rotor)
    options = force_model_options(args.force_model, damping=not args.no_thrust_damping)
    if options:
        lin_load = args.linear_load_kn * 1e3 if args.linear_load_kn is not None else load_n
        fm = make_force_model(args.force_model, machine.thrust, speed_rad_s=speed,
                              load_n=lin_load, **options)  # fmt: skip
    else:
        fm = force_model_from_args(args, machine.thrust, speed, load_n)
    return {
        "machine": machine, "load_n": load_n, "duration_s": args.duration_s,
        "force_model": fm, "reduction": args.reduction, "excitations": excitations_of(args),
        "method": args.method, "max_step_s": args.max_step_s, "rtol": args.rtol,
        "output_hz": args.output_hz, "speed_rad_s": speed,
        "metadata": {"thrust_damping": not args.no_thrust_damping},
    }  # fmt: skip


def cmd_simulate(args) -> int:
    from solver.signals.records import write_time_history
    from solver.transient import simulate

    machine = machine_from_args(args)
    kwargs = simulate_arguments(args, machine)
    bar = None
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=round(args.duration_s, 6), unit="s", desc="simulate",
                   bar_format=BAR_FORMAT)  # fmt: skip

        def progress(t_s: float) -> None:
            bar.n = min(round(t_s, 6), bar.total)
            bar.refresh()

    try:
        res = simulate(**kwargs, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    file = None
    if res.record is not None:
        file = write_time_history(args.out, res.record)
    plots = []
    out_dir = plot_dir(args)
    if out_dir is not None and res.record is not None:
        plots = _plot(res.record, out_dir)
    c = res.counters
    summary = {
        "status": str(res.status),
        "message": res.message,
        "file": None if file is None else str(file),
        "simulated_s": c["simulated_s"],
        "wall_s": c["wall_s"],
        "steps": c["steps"],
        "rejected_steps": c["rejected_steps"],
        "force_evaluations": c["force_evaluations"],
        "channels": [] if res.record is None else list(res.record.channel_names),
        "counters": dict(c),
    }
    if plots:
        summary["plots"] = [str(p) for p in plots]
    if args.json:
        emit_json(summary)
    else:
        print(f"{res.status}: {res.message}")
        print(f"simulated {c['simulated_s']:.4g} s in {c['wall_s']:.3g} s "
              f"(force model {c['force_wall_s']:.3g} s, rest {c['other_wall_s']:.3g} s; "
              f"setup {c['setup_wall_s']:.3g} s): {c['steps']} steps, "
              f"{c['rejected_steps']} rejected, {c['force_evaluations']} force calls")  # fmt: skip
        if file is not None:
            print(f"record: {file} ({len(res.record.channel_names)} channels, "
                  f"{res.record.time_s.size} samples at {res.record.fs_hz:g} Hz)")  # fmt: skip
        for p in plots:
            print(f"plot: {p}")
    return 0 if res.ok else 1


def _plot(record, out_dir: Path) -> list[Path]:
    """The run's figure set (:func:`solver.plots.transient.plot_simulation`): collar and film
    traces, journal traces, orbits, labelled spectra over the steady window, a spectrogram,
    and for noise runs the H1 FRF — the figures of docs/reference_cases.md."""
    from solver.plots.transient import plot_simulation
    from solver.transient.analysis import analyse_record

    return plot_simulation(record, analyse_record(record), out_dir)
