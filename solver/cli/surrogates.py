"""``ssv surrogate-report``: accuracy, cost and statics of the force models against Reynolds.

The accuracy table of issue 10 (errors relative to each output's range over an independent
random test set in the barrel), the cost per state, the S-curve and the axial frequency
versus load per model; ``--plot DIR`` writes error maps (error versus y and tilt, like the
reference's figures 7.8–7.12).
"""

from __future__ import annotations

import argparse

import numpy as np

from solver.cli.common import add_command, emit_json, format_table, machine_from_args, write_plots

SURROGATES = ("interpolator", "ann", "similarity")


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "surrogate-report",
        cmd_report,
        help="force-model accuracy, cost, S-curve and axial frequency against Reynolds",
    )
    p.add_argument("--models", default=",".join(SURROGATES),
                   help=f"comma-separated force models (default {','.join(SURROGATES)}; "
                   "also linear)")  # fmt: skip
    p.add_argument("--n-test", type=int, default=1000, help="random test states (default 1000)")
    p.add_argument("--seed", type=int, default=20261216, help="seed of the test set")
    p.add_argument("--workers", type=int, default=2, help="processes for the Reynolds states")
    p.add_argument("--n-loads", type=int, default=11, help="loads of the S-curve comparison")
    p.add_argument("--no-statics", action="store_true", help="skip the S-curve comparison")


def cmd_report(args) -> int:
    from solver.fe.assembly import assemble_structure
    from solver.forces import ReynoldsForceModel, make_force_model
    from solver.forces.report import accuracy, cost_per_state, reynolds_test_set, static_curve

    machine = machine_from_args(args)
    spec, speed = machine.thrust, machine.rotor.speed_rad_s
    mass = assemble_structure(machine.rotor).total_mass_kg
    models, missing = {}, {}
    for name in [m.strip() for m in args.models.split(",") if m.strip()]:
        try:
            models[name] = make_force_model(name, spec, speed_rad_s=speed, load_n=0.0)
        except (ImportError, FileNotFoundError, ValueError) as exc:
            missing[name] = str(exc)
    ts = reynolds_test_set(spec, speed, args.n_test, args.seed, workers=args.workers)
    rows, acc = [], {}
    for name, fm in models.items():
        a = accuracy(fm, ts)
        single, batch = cost_per_state(fm, ts.states, speed)
        acc[name] = (a, single, batch)
    loads = np.linspace(-200e3, 50e3, args.n_loads)
    curves = {}
    if not args.no_statics:
        for tilt in (0.0, 1e-4):
            curves[("reynolds", tilt)] = static_curve(ReynoldsForceModel(spec), spec, speed,
                                                      loads, mass, tilt)  # fmt: skip
            for name, fm in models.items():
                curves[(name, tilt)] = static_curve(fm, spec, speed, loads, mass, tilt)
    write_plots(args, "forces.plot_error_maps", {n: v[0] for n, v in acc.items()})
    if args.json:
        emit_json({
            "speed_rad_s": speed, "n_test": int(len(ts.states)), "n_test_ok": int(ts.ok.sum()),
            "seed": args.seed, "reynolds_seconds": ts.seconds, "unavailable": missing,
            "models": {
                name: {
                    "median": dict(zip(("fy", "mx", "mz"), a.median, strict=True)),
                    "p95": dict(zip(("fy", "mx", "mz"), a.p95, strict=True)),
                    "max": dict(zip(("fy", "mx", "mz"), a.max, strict=True)),
                    "median_y_gt_130um": dict(zip(("fy", "mx", "mz"), a.median_ends, strict=True)),
                    "p95_y_gt_130um": dict(zip(("fy", "mx", "mz"), a.p95_ends, strict=True)),
                    "n_scored": a.n_scored, "n_flagged": a.n_flagged,
                    "seconds_per_state_single": single, "seconds_per_state_batch": batch,
                }
                for name, (a, single, batch) in acc.items()
            },
            "statics": [
                {"model": c.model, "theta_rad": c.theta_rad, "load_n": c.loads_n, "y_m": c.y_m,
                 "axial_frequency_hz": c.axial_frequency_hz}
                for c in curves.values()
            ],
        })  # fmt: skip
        return 0
    print(f"force models against Reynolds: {int(ts.ok.sum())} of {len(ts.states)} random barrel "
          f"states ok (seed {args.seed}, Reynolds {ts.seconds:.1f} s), "
          f"errors relative to each output's range")  # fmt: skip
    for name, (a, single, batch) in acc.items():
        pc = lambda v: " / ".join(f"{100 * x:.3f}" for x in v)  # noqa: E731
        rows.append([name, pc(a.median), pc(a.p95), pc(a.p95_ends), a.n_flagged,
                     f"{single * 1e6:.1f}", f"{batch * 1e6:.2f}"])  # fmt: skip
    print(format_table(["model", "median % (Fy/Mx/Mz)", "p95 %", "p95 % |y|>130µm", "flagged",
                        "µs/state single", "µs/state batch"], rows))  # fmt: skip
    for name, why in missing.items():
        print(f"  {name}: unavailable ({why})")
    for tilt in (0.0, 1e-4) if curves else ():
        ref = curves[("reynolds", tilt)]
        print(f"\nS-curve and axial frequency versus load, tilt {tilt:g} rad "
              "(model − Reynolds: Δy µm, Δf %)")  # fmt: skip
        hdr = ["load kN", "y µm (Reynolds)", "f Hz (Reynolds)"] + [
            f"{n} Δy / Δf" for n in models]  # fmt: skip
        out = []
        for k, load in enumerate(loads):
            row = [
                f"{load / 1e3:.0f}",
                f"{ref.y_m[k] * 1e6:.2f}",
                f"{ref.axial_frequency_hz[k]:.2f}",
            ]
            for n in models:
                c = curves[(n, tilt)]
                dy = (c.y_m[k] - ref.y_m[k]) * 1e6
                df = (c.axial_frequency_hz[k] / ref.axial_frequency_hz[k] - 1) * 100
                row.append(f"{dy:+.2f} / {df:+.2f}")
            out.append(row)
        print(format_table(hdr, out))
    return 0
