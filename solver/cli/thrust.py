"""``ssv thrust``, ``ssv thrust-curve``, ``ssv thrust-calibration``: the Reynolds thrust bearing.

Options take um, rpm and kN at the edge; JSON output is SI (m, N, N m, rad, Pa).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from solver.cli.common import (
    add_force_model_arg,
    add_model_arg,
    add_output_args,
    add_speed_arg,
    emit_json,
    force_model_from_args,
    format_table,
    model_path,
    plot_dir,
)

DEFAULT_SPEED_RPM = 3600.0  # fallback when no rotor model gives the speed
RPM = 2.0 * math.pi / 60.0
_SPEED_HELP = (
    "runner speed in rpm (default: the rotor model's operating speed, "
    f"load_rotor(model).speed_rad_s; {DEFAULT_SPEED_RPM:.0f} rpm when no rotor model is found)"
)


def _thrust_file(model: Path) -> Path:
    """The thrust-bearing file of a model directory, rotor file or thrust file."""
    if model.is_dir():
        return model / "thrust_bearing.toml"
    if model.name == "thrust_bearing.toml" or model.suffix != ".toml":
        return model
    try:
        from solver.model.rotor import load_rotor
    except ImportError:
        return model.parent / "thrust_bearing.toml"
    rotor = load_rotor(model)
    path = getattr(rotor, "thrust_bearing_path", None)
    return Path(path) if path else model.parent / "thrust_bearing.toml"


def _rotor_file(model: Path) -> Path | None:
    """The rotor file next to a bearing (or the given rotor), None for a bare bearing file."""
    from solver.model.rotor import resolve_rotor_file

    if model.name == "thrust_bearing.toml" or (
        model.suffix == ".toml" and model.is_file() and model.name != "rotor.toml"
    ):
        candidate = model.parent / "rotor.toml"
    else:
        candidate = resolve_rotor_file(model)
    return candidate if Path(candidate).is_file() else None


def _speed_rad_s(args, model: Path) -> float:
    if args.speed_rpm is not None:
        return args.speed_rpm * RPM
    from solver.model.rotor import load_rotor

    rotor_file = _rotor_file(model)
    if rotor_file is None:
        return DEFAULT_SPEED_RPM * RPM
    return float(load_rotor(rotor_file).speed_rad_s)


def _rotor_mass_kg(model: Path) -> float | None:
    """Axial inertia for the axial frequency: the rotor's total mass from its model file."""
    from solver.fe.assembly import assemble_structure
    from solver.model.rotor import load_rotor

    rotor_file = _rotor_file(model)
    return None if rotor_file is None else assemble_structure(load_rotor(rotor_file)).total_mass_kg


def _spec(args):
    from solver.thrust import load_thrust_bearing

    model = model_path(args)
    spec = load_thrust_bearing(_thrust_file(model))
    if getattr(args, "viscosity", None) is not None:
        spec = spec.with_viscosity(args.viscosity)
    if getattr(args, "grid", None) is not None:
        spec = spec.with_grid(*args.grid)
    return spec, _speed_rad_s(args, model)


def _common(p: argparse.ArgumentParser) -> None:
    add_model_arg(p)
    add_speed_arg(p, help=_SPEED_HELP)
    p.add_argument(
        "--viscosity",
        type=float,
        default=None,
        metavar="PA_S",
        help="fixed oil viscosity in Pa s (isothermal; default: the model's oil)",
    )
    p.add_argument(
        "--grid",
        type=int,
        nargs=2,
        metavar=("NR", "NT"),
        default=None,
        help="radial and circumferential intervals per pad (default: model file)",
    )
    add_output_args(p)


def register(sub) -> None:
    p = sub.add_parser(
        "thrust",
        help="thrust-bearing forces, moments and pads at one collar state",
        description="Evaluate the double-acting tilting-pad thrust bearing (Reynolds "
        "equation, pads in tilt equilibrium) at a collar state.",
    )
    p.add_argument("--y-um", type=float, default=0.0, help="axial collar position y, um")
    p.add_argument("--theta", type=float, default=0.0, help="collar tilt theta about x, rad")
    p.add_argument("--psi", type=float, default=0.0, help="collar tilt psi about z, rad")
    p.add_argument("--ydot", type=float, default=0.0, help="axial velocity, m/s")
    p.add_argument("--thetadot", type=float, default=0.0, help="tilt rate about x, rad/s")
    p.add_argument("--psidot", type=float, default=0.0, help="tilt rate about z, rad/s")
    p.add_argument(
        "--states",
        type=Path,
        default=None,
        metavar="FILE",
        help="evaluate many states: .npy (N, 6) or .csv with header "
        "y,theta,psi,ydot,thetadot,psidot (SI); --json gives {states: [{fy_n, mx_nm, mz_nm, "
        "status}], seconds}",
    )
    add_force_model_arg(p)
    _common(p)
    p.set_defaults(func=cmd_thrust)

    c = sub.add_parser(
        "thrust-curve",
        help="static equilibrium y, S-curve, K and C versus static load (-200..+50 kN)",
    )
    c.add_argument("--tilt-rad", type=float, default=0.0, help="collar tilt theta, rad")
    c.add_argument("--psi-rad", type=float, default=0.0, help="collar tilt psi, rad")
    c.add_argument("--loads-kn", type=float, nargs="+", default=None,
                   help="static loads in kN (default: 26 loads from -200 to +50)")  # fmt: skip
    _common(c)
    c.set_defaults(func=cmd_curve)

    k = sub.add_parser(
        "thrust-calibration",
        help="thrust-bearing model versus the reference calibration targets (SPEC §3)",
    )
    _common(k)
    k.set_defaults(func=cmd_calibration)


def cmd_states(args, spec, omega) -> int:
    """``ssv thrust --states FILE``: many states through one force model."""
    import time

    from solver.forces.states import read_states

    q = read_states(args.states)
    fm = force_model_from_args(args, spec, omega)
    t0 = time.perf_counter()
    fb = fm.evaluate(q, omega)
    seconds = time.perf_counter() - t0
    if args.json:
        emit_json(
            {
                "force_model": fm.name,
                "speed_rad_s": omega,
                "states": [
                    {"fy_n": f[0], "mx_nm": f[1], "mz_nm": f[2], "status": st}
                    for f, st in zip(fb.forces, fb.status, strict=True)
                ],
                "seconds": seconds,
            }
        )
    else:
        n_ok = int(fb.ok.sum())
        print(f"{len(fb)} states from {args.states} with the {fm.name} force model at "
              f"{omega / RPM:.0f} rpm: {n_ok} ok, {len(fb) - n_ok} flagged, {seconds:.3f} s "
              f"({seconds / max(len(fb), 1) * 1e6:.1f} µs/state)")  # fmt: skip
        rows = [[i, f[0] / 1e3, f[1], f[2], st] for i, (f, st)
                in enumerate(zip(fb.forces[:20], fb.status[:20], strict=True))]  # fmt: skip
        print(format_table(["#", "F_y kN", "M_x N m", "M_z N m", "status"], rows, ".5g"))
        if len(fb) > 20:
            print(f"  ... {len(fb) - 20} more (use --json)")
    return 0


def cmd_thrust(args) -> int:
    from solver.thrust import evaluate

    spec, omega = _spec(args)
    if args.states is not None:
        return cmd_states(args, spec, omega)
    state = [args.y_um * 1e-6, args.theta, args.psi, args.ydot, args.thetadot, args.psidot]
    if args.force_model != "reynolds":
        return _thrust_surrogate(args, spec, omega, state)
    want_plot = args.plot is not None
    r = evaluate(spec, state, omega, fields=want_plot)
    pads = [
        {
            "side": s,
            "index": int(i),
            "tilt_rad": float(b),
            "load_n": float(w),
            "min_film_m": float(h),
            "pivot_film_m": float(hp),
            "converged": bool(c),
        }
        for s, i, b, w, h, hp, c in zip(
            r.pad_side,
            r.pad_index,
            r.tilt_rad,
            r.load_n,
            r.pad_min_film_m,
            r.pivot_film_m,
            r.pad_converged,
            strict=True,
        )  # fmt: skip
    ]
    files = []
    if want_plot:
        from solver.plots.thrust import plot_state

        files = [str(f) for f in plot_state(r, plot_dir(args))]
    if args.json:
        emit_json(
            {
                "fy_n": r.fy_n,
                "mx_nm": r.mx_nm,
                "mz_nm": r.mz_nm,
                "failed": r.failed,
                "status": r.status,
                "message": r.message,
                "min_film_m": r.min_film_m,
                "state": dict(
                    zip(
                        (
                            "y_m",
                            "theta_rad",
                            "psi_rad",
                            "ydot_m_s",
                            "thetadot_rad_s",
                            "psidot_rad_s",
                        ),
                        r.state.tolist(),
                        strict=True,
                    )
                ),  # fmt: skip
                "speed_rad_s": omega,
                "reynolds_solves": r.reynolds_solves,
                "newton_iterations": r.newton_iterations,
                "pads": pads,
                "plots": files,
            }
        )
        return 1 if not np.isfinite(r.fy_n) else 0
    print(f"thrust bearing at y = {args.y_um:.2f} um, theta = {args.theta:.3e} rad, "
          f"psi = {args.psi:.3e} rad, {omega / RPM:.0f} rpm ({spec.source})")  # fmt: skip
    print(f"  F_y = {r.fy_n / 1e3:.4f} kN   M_x = {r.mx_nm:.3f} N m   M_z = {r.mz_nm:.3f} N m")
    print(f"  min film = {r.min_film_m * 1e6:.2f} um   status: {r.status}"
          + ("  FAILED: " + r.message if r.failed else ""))  # fmt: skip
    rows = [
        [d["side"], d["index"], d["tilt_rad"] * 1e3, d["load_n"] / 1e3,
         d["min_film_m"] * 1e6, d["pivot_film_m"] * 1e6, "yes" if d["converged"] else "NO"]
        for d in pads
    ]  # fmt: skip
    print(format_table(["side", "pad", "tilt mrad", "load kN", "h_min um", "h_pivot um",
                        "conv"], rows))  # fmt: skip
    for f in files:
        print(f"  wrote {f}")
    return 1 if not np.isfinite(r.fy_n) else 0


def _thrust_surrogate(args, spec, omega, state) -> int:
    """One state through a force model other than Reynolds: the same JSON keys (no pads)."""
    fm = force_model_from_args(args, spec, omega)
    fb = fm.evaluate(np.asarray(state, float), omega)
    f, st, msg = fb.forces[0], fb.status[0], fb.messages[0]
    hmin = None if fb.min_film_m is None else fb.min_film_m[0]
    if args.json:
        emit_json(
            {
                "fy_n": f[0], "mx_nm": f[1], "mz_nm": f[2], "failed": not fb.ok[0],
                "status": st, "message": msg, "min_film_m": hmin,
                "state": dict(zip(("y_m", "theta_rad", "psi_rad", "ydot_m_s", "thetadot_rad_s",
                                   "psidot_rad_s"), state, strict=True)),
                "speed_rad_s": omega, "force_model": fm.name, "pads": [], "plots": [],
            }
        )  # fmt: skip
        return 0 if fb.ok[0] else 1
    print(
        f"thrust bearing ({fm.name} force model) at y = {args.y_um:.2f} µm, "
        f"theta = {args.theta:.3e} rad, psi = {args.psi:.3e} rad, {omega / RPM:.0f} rpm"
    )
    print(f"  F_y = {f[0] / 1e3:.4f} kN   M_x = {f[1]:.3f} N m   M_z = {f[2]:.3f} N m")
    print(f"  status: {st}" + (f"  {msg}" if msg else ""))
    return 0 if fb.ok[0] else 1


def cmd_curve(args) -> int:
    from solver.thrust import load_curve

    spec, omega = _spec(args)
    loads = None if args.loads_kn is None else np.asarray(args.loads_kn) * 1e3
    mass = _rotor_mass_kg(model_path(args))  # None for a bare bearing file: no axial frequency
    cur = load_curve(spec, omega, loads, args.tilt_rad, args.psi_rad, mass_kg=mass)
    files = []
    if args.plot is not None:
        from solver.plots.thrust import plot_curve

        files = [str(f) for f in plot_curve(cur, plot_dir(args))]
    if args.json:
        emit_json(
            {
                "theta_rad": cur.theta_rad,
                "psi_rad": cur.psi_rad,
                "speed_rad_s": omega,
                "coordinates": ["y", "theta", "psi"],
                "convention": "F = F0 - K dq - C qdot, rows (F_y, M_x, M_z)",
                "points": [
                    {
                        "load_n": p.load_n,
                        "y_m": p.y_m,
                        "K": p.K,
                        "C": p.C,
                        "forces": p.forces,
                        "min_film_m": p.min_film_m,
                        "axial_frequency_hz": p.axial_frequency_hz,
                        "axial_damping_ratio": p.axial_damping_ratio,
                        "status": p.status,
                    }
                    for p in cur.points
                ],
                "evaluations": cur.evaluations,
                "reynolds_solves": cur.reynolds_solves,
                "plots": files,
            }
        )
        return 0
    rows = [
        [p.load_n / 1e3, p.y_m * 1e6, p.min_film_m * 1e6, p.K[0, 0], p.C[0, 0], p.K[1, 1],
         p.C[1, 1], p.axial_frequency_hz, p.status]
        for p in cur.points
    ]  # fmt: skip
    print(f"thrust-bearing equilibria, tilt {args.tilt_rad:.2e} rad, {omega / RPM:.0f} rpm")
    print(format_table(["load kN", "y um", "h_min um", "K_yy N/m", "C_yy N s/m",
                        "K_thth N m/rad", "C_thth", "f_axial Hz", "status"], rows))  # fmt: skip
    for f in files:
        print(f"  wrote {f}")
    return 0


def cmd_calibration(args) -> int:
    from solver.thrust.calibration import calibration_report, format_report

    spec, omega = _spec(args)
    mass = _rotor_mass_kg(model_path(args))
    if mass is None:
        raise ValueError(
            f"{model_path(args)}: the thrust calibration needs the rotor model (rotor.toml beside "
            "the bearing file) for the axial mass"
        )
    rep = calibration_report(spec, omega, mass_kg=mass)
    if args.json:
        emit_json(
            {
                "speed_rad_s": omega,
                "all_ok": rep.all_ok,
                "rows": [
                    {
                        "quantity": r.quantity,
                        "unit": r.unit,
                        "model": r.model,
                        "reference": r.reference,
                        "low": r.low,
                        "high": r.high,
                        "ok": r.ok,
                    }
                    for r in rep.rows
                ],  # fmt: skip
            }
        )
    else:
        print(f"thrust-bearing calibration ({spec.source}, {omega / RPM:.0f} rpm)")
        print(format_table(["quantity", "unit", "model", "reference", "band", ""],
                           format_report(rep)))  # fmt: skip
    return 0 if rep.all_ok else 1
