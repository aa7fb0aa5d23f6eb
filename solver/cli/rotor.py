"""``ssv model``, ``ssv modes``, ``ssv campbell``, ``ssv unbalance``, ``ssv static``,
``ssv frf``, ``ssv calibration``: the thrust-free rotor analyses (SPEC §1, §2, §5)."""

from __future__ import annotations

import argparse

import numpy as np

from solver.cli.common import (
    add_command,
    add_force_model_arg,
    add_speed_arg,
    emit_json,
    force_model_from_args,
    format_table,
    machine_from_args,
    model_path,
    progress_bar,
    speed_rad_s,
    write_plots,
)
from solver.model.rotor import RPM, load_rotor
from solver.records import equilibrium_record, mode_records, shape_record


def register(sub: argparse._SubParsersAction) -> None:
    add_command(sub, "model", cmd_model, help="model summary and element-length check (SPEC §2)")

    p = add_command(sub, "modes", cmd_modes, help="damped complex modes at a speed")
    add_speed_arg(p)
    p.add_argument("--n-modes", type=int, default=12, help="number of modes (default 12)")
    p.add_argument("--fmax-hz", type=float, default=None, help="only modes below this frequency")
    p.add_argument(
        "--h-max",
        type=float,
        default=None,
        help="only modes with damping ratio h <= H_MAX (default: every oscillating root; "
        "0.707 hides modes without a receptance peak); the table says how many it removed",
    )
    p.add_argument("--shapes", action="store_true", help="include mode shapes in --json output")
    p.add_argument(
        "--normalize",
        choices=["max", "per-direction"],
        default="max",
        help="shape normalisation for --shapes and plots (SPEC §5)",
    )
    _add_coupled_args(p)

    p = add_command(
        sub, "campbell", cmd_campbell, help="Campbell diagram over a speed range (MAC tracking)"
    )
    p.add_argument("--rpm-min", type=float, default=0.0)
    p.add_argument("--rpm-max", type=float, default=4800.0)
    p.add_argument("--n-speeds", type=int, default=50)
    p.add_argument("--n-modes", type=int, default=12)

    p = add_command(
        sub,
        "unbalance",
        cmd_unbalance,
        help="unbalance response versus speed; orbits and shape at a speed",
    )
    p.add_argument("--rpm-min", type=float, default=300.0)
    p.add_argument("--rpm-max", type=float, default=4800.0)
    p.add_argument("--n-speeds", type=int, default=500)
    add_speed_arg(p, help="speed for orbits and deflected shape (default: model's)")
    p.add_argument(
        "--nodes",
        default=None,
        help="comma-separated nodes/stations to report (default: bearings + unbalance nodes)",
    )

    add_command(
        sub,
        "static",
        cmd_static,
        help="gravity deflection with journals as hinges; bearing reactions",
    )

    p = add_command(
        sub, "frf", cmd_frf, help="harmonic frequency-response function between two DOFs"
    )
    p.add_argument(
        "--in",
        dest="in_dof",
        default=None,
        help="input DOF: COMPONENT@NODE (u, w, theta, psi; node index or station) or 'axial' "
        "(default: w at the first journal bearing)",
    )
    p.add_argument("--out", dest="out_dof", default=None, help="output DOF (default: same as --in)")
    add_speed_arg(p)
    p.add_argument("--fmin-hz", type=float, default=1.0)
    p.add_argument("--fmax-hz", type=float, default=120.0)
    p.add_argument("--n-freq", type=int, default=1000)
    _add_coupled_args(p)

    add_command(
        sub, "calibration", cmd_calibration, help="model versus the reference study (SPEC §1 table)"
    )


def _add_coupled_args(p: argparse.ArgumentParser) -> None:
    """Options that switch an analysis to the coupled rotor + thrust-bearing model."""
    p.add_argument(
        "--load-kn",
        type=float,
        default=None,
        help="static axial load in kN (negative toward -y, the direct side): analyse "
        "the coupled model linearized at its equilibrium (default: thrust-free)",
    )
    p.add_argument(
        "--collar-node",
        type=int,
        default=None,
        help="move the thrust collar to another node (reference alternative: 18)",
    )
    add_force_model_arg(p)


def _operating_point(args, model, speed, **kw):
    """The thrust-free or coupled operating point for modes/frf (solver.operating)."""
    from solver.operating import operating_point

    if args.load_kn is None:
        if args.force_model != "reynolds":
            raise ValueError("--force-model needs --load-kn (it only matters with the thrust film)")
        if args.collar_node is not None:
            raise ValueError(
                "--collar-node needs --load-kn (it only matters with the thrust bearing)"
            )
        return operating_point(model, None, None, speed, **kw)
    machine = machine_from_args(args)
    s = machine.rotor.speed_rad_s if speed is None else speed
    fm = force_model_from_args(args, machine.thrust, s, args.load_kn * 1e3)
    return operating_point(machine.rotor, machine, args.load_kn * 1e3, speed, force_model=fm, **kw)


# ---------------------------------------------------------------------------------------


def cmd_model(args) -> int:
    from solver.fe.assembly import assemble_structure
    from solver.fe.checks import element_length_check

    model = load_rotor(model_path(args))
    st = assemble_structure(model)
    chk = element_length_check(model)
    out = {
        "name": model.name,
        "source": model.source,
        "n_elements": len(model.elements),
        "n_nodes": model.n_nodes,
        "n_dof": model.n_dof,
        "length_m": model.length_m,
        "total_mass_kg": st.total_mass_kg,
        "speed_rad_s": model.speed_rad_s,
        "collar_node": model.collar_node,
        "bearings": [{"name": b.name, "node": b.node} for b in model.bearings],
        "stations": model.stations,
        "element_check": [
            {"element": i, "length_m": L, "critical_length_m": Lc, "ratio": L / Lc, "ok": bool(ok)}
            for i, (L, Lc, ok) in enumerate(
                zip(chk.length_m, chk.critical_length_m, chk.ok, strict=True)
            )
        ],
        "element_check_omega_rad_s": chk.omega_rad_s,
        "element_check_max_ratio": chk.max_ratio,
    }
    if args.json:
        emit_json(out)
        return 0
    print(f"{model.name}  ({model.source})")
    print(
        f"  {len(model.elements)} elements, {model.n_nodes} nodes, {model.n_dof} DOF, "
        f"{model.length_m:.3f} m, {st.total_mass_kg:,.0f} kg, {model.speed_rad_s / RPM:.0f} rpm"
    )
    print(
        "  bearings: "
        + ", ".join(f"{b.name}@{b.node}" for b in model.bearings)
        + (f"; thrust collar @{model.collar_node}" if model.collar_node is not None else "")
    )
    rows = [
        [i, model.elements[i].label, L, Lc, L / Lc, "ok" if ok else "TOO LONG"]
        for i, (L, Lc, ok) in enumerate(
            zip(chk.length_m, chk.critical_length_m, chk.ok, strict=True)
        )
    ]
    print(
        f"\nElement length check at ω = {chk.omega_rad_s / RPM:.0f} rpm "
        f"(L ≪ π (EI/(ω² m))^¼ ; flagged above L/Lc = {chk.limit_ratio}):"
    )
    print(format_table(["elem", "label", "L [m]", "Lc [m]", "L/Lc", ""], rows, ".3f"))
    return 0


def cmd_modes(args) -> int:
    from solver.fe.assembly import assemble_structure
    from solver.model.rotor import node_labels

    model = load_rotor(model_path(args))
    speed = speed_rad_s(args, model)
    st = assemble_structure(model)
    op = _operating_point(
        args, model, speed, n_modes=args.n_modes, fmax_hz=args.fmax_hz, h_max=args.h_max
    )
    point = op.state  # coupled load point or None
    modes = op.modes
    rows = mode_records(modes, regions=node_labels(model), M=st.M)
    roots = {
        "n_listed": len(modes),
        "n_modes": args.n_modes,
        "fmax_hz": args.fmax_hz,
        "h_max": args.h_max,
        "n_removed_by_h_max": modes.n_filtered,
        "n_overdamped": modes.n_overdamped,
        "n_rigid": modes.n_rigid,
        "method": modes.method,
        "counters": dict(modes.outcome.counters),
    }
    if args.shapes:
        for k, r in enumerate(rows):
            r["shape"] = shape_record(modes, k, args.normalize)
    write_plots(args, "rotor.plot_mode_shapes", model, modes, normalize=args.normalize)
    if args.json:
        out = {
            "speed_rad_s": speed,
            "thrust_bearing": point is not None,
            "modes": rows,
            "roots": roots,
        }
        if point is not None:
            out["equilibrium"] = equilibrium_record(point.equilibrium)
            out["axial_mode"] = int(np.argmax(modes.axial_participation)) + 1
        emit_json(out)
        return 0
    if point is None:
        print(f"{model.name}: damped modes at {speed / RPM:.0f} rpm (thrust bearing absent)")
    else:
        eq = point.equilibrium
        collar = model.collar_node if args.collar_node is None else args.collar_node
        print(
            f"{model.name}: coupled modes at {speed / RPM:.0f} rpm, static axial load "
            f"{eq.load_n / 1e3:.1f} kN (collar node {collar}: "
            f"y = {eq.y_m * 1e6:.2f} um, theta = {eq.theta_rad:.3e} rad, M_x = {eq.mx_nm:.1f} N m)"
        )
    print(
        format_table(
            ["#", "f [Hz]", "h", "direction", "whirl", "axial", "region"],
            [
                [
                    r["number"],
                    r["frequency_hz"],
                    r["h"],
                    r["direction"],
                    r["whirl"],
                    r["axial_participation"],
                    f"{r['region']} ({r['region_share']:.0%})",
                ]
                for r in rows
            ],
            ".4g",
        )
    )
    print(_roots_line(modes, args))
    return 0


def _roots_line(modes, args) -> str:
    """What the filters removed and which eigen-solver path ran (issue 9: nothing silent)."""
    from solver.linear.modal import H_APERIODIC

    limits = [f"first {args.n_modes}"] if args.n_modes else []
    if args.fmax_hz is not None:
        limits.append(f"f <= {args.fmax_hz:g} Hz")
    if args.h_max is not None:
        limits.append(f"h <= {args.h_max:g}")
    text = f"{len(modes)} modes listed ({', '.join(limits) or 'all'})"
    if args.h_max is not None:
        text += f"; --h-max removed {modes.n_filtered} oscillating root(s)"
    text += (
        f"; not listed: {modes.n_overdamped} overdamped/aperiodic root(s) "
        f"(real, or h >= {H_APERIODIC}), "
        f"{modes.n_rigid} rigid-body root(s); solver: {modes.method}"
    )
    return text


def cmd_campbell(args) -> int:
    from solver.linear.campbell import campbell

    model = load_rotor(model_path(args))
    speeds = np.linspace(args.rpm_min, args.rpm_max, args.n_speeds) * RPM
    with progress_bar(args, speeds.size, "campbell", "speed") as bar:
        res = campbell(model, speeds, args.n_modes, progress=lambda i, n: bar.update(1))
    write_plots(args, "rotor.plot_campbell", res)
    if args.json:
        emit_json(
            {
                "speed_rad_s": res.speed_rad_s,
                "modes": [
                    {
                        "track": j + 1,
                        "frequency_hz": res.frequency_hz[:, j],
                        "h": res.h[:, j],
                        "whirl": [row[j] or None for row in res.whirl_class],
                        "mac": res.mac[:, j],
                        "critical_speeds_rad_s": res.critical_speeds_rad_s[j],
                    }
                    for j in range(res.n_tracks)
                ],
            }
        )
        return 0
    print(
        f"{model.name}: Campbell diagram, {speeds.size} speeds, {res.n_tracks} mode tracks "
        f"(a track opens where its mode starts to oscillate or enters the lowest {args.n_modes}, "
        "and closes where it leaves them)"
    )
    pick = np.unique(np.linspace(0, speeds.size - 1, min(6, speeds.size)).round().astype(int))
    hdr = ["track", "whirl@last"] + [f"{res.speed_rpm[i]:.0f} rpm" for i in pick]
    hdr += ["1X crit [rpm]"]
    rows = []
    for j in range(res.n_tracks):
        crit = ", ".join(f"{c / RPM:.0f}" for c in res.critical_speeds_rad_s[j]) or "-"
        present = np.flatnonzero(np.isfinite(res.frequency_hz[:, j]))
        last = res.whirl_class[present[-1]][j] if present.size else "-"
        cells = [
            f"{res.frequency_hz[i, j]:.2f}" if np.isfinite(res.frequency_hz[i, j]) else "-"
            for i in pick
        ]
        rows.append([j + 1, last, *cells, crit])
    print("damped frequency [Hz] per track ('-': track absent at that speed):")
    print(format_table(hdr, rows))
    print(f"lowest MAC between consecutive speeds: {np.nanmin(res.mac[1:], initial=1.0):.3f}")
    return 0


def _report_nodes(args, model) -> list[int]:
    if args.nodes:
        return [model.node_of(s.strip()) for s in args.nodes.split(",")]
    nodes = [b.node for b in model.bearings] + [u.node for u in model.unbalances]
    return sorted(set(nodes))


def cmd_unbalance(args) -> int:
    from solver.linear.harmonic import unbalance_response

    model = load_rotor(model_path(args))
    if not model.unbalances:
        raise SystemExit(f"ssv: {model.source} defines no unbalances")
    speeds = np.linspace(args.rpm_min, args.rpm_max, args.n_speeds) * RPM
    op = speed_rad_s(args, model)
    if not np.any(np.isclose(speeds, op)):
        speeds = np.sort(np.append(speeds, op))
    k_op = int(np.argmin(np.abs(speeds - op)))
    with progress_bar(args, speeds.size, "unbalance", "speed") as bar:
        res = unbalance_response(model, speeds, progress=lambda i, n: bar.update(i - bar.n))
    nodes = _report_nodes(args, model)
    names = {v: k for k, v in model.stations.items()}
    orbit_rows = []
    for nd in nodes:
        o = res.orbit(k_op, nd)
        orbit_rows.append(
            {
                "node": nd,
                "station": names.get(nd, ""),
                "u_amplitude_m": abs(o.U),
                "u_phase_rad": float(np.angle(o.U)),
                "w_amplitude_m": abs(o.W),
                "w_phase_rad": float(np.angle(o.W)),
                "major_m": o.major_m,
                "minor_m": o.minor_m,
                "whirl": "forward" if o.forward else "backward",
                "major_axis_angle_rad": o.angle_rad,
            }
        )
    write_plots(args, "rotor.plot_unbalance", model, res, nodes, k_op)
    if args.json:
        X = res.X
        emit_json(
            {
                "speed_rad_s": res.speed_rad_s,
                "unbalances": [
                    {"node": u.node, "me_kg_m": u.me_kg_m, "phase_rad": u.phase_rad}
                    for u in model.unbalances
                ],
                "response": [
                    {
                        "node": nd,
                        "station": names.get(nd, ""),
                        "u_amplitude_m": np.abs(X[:, 4 * nd]),
                        "u_phase_rad": np.angle(X[:, 4 * nd]),
                        "w_amplitude_m": np.abs(X[:, 4 * nd + 1]),
                        "w_phase_rad": np.angle(X[:, 4 * nd + 1]),
                    }
                    for nd in nodes
                ],
                "operating_speed_rad_s": float(speeds[k_op]),
                "orbits": orbit_rows,
                "deflected_shape": {
                    "y_m": model.node_y_m,
                    "u": {"re": X[k_op, 0:-1:4].real, "im": X[k_op, 0:-1:4].imag},
                    "w": {"re": X[k_op, 1:-1:4].real, "im": X[k_op, 1:-1:4].imag},
                },
            }
        )
        return 0
    print(
        f"{model.name}: unbalance response, {speeds.size} speeds "
        f"{speeds[0] / RPM:.0f}..{speeds[-1] / RPM:.0f} rpm; orbits at {speeds[k_op] / RPM:.0f} rpm"
    )
    print(
        format_table(
            ["node", "station", "|u| [um]", "|w| [um]", "major [um]", "minor [um]", "whirl"],
            [
                [
                    r["node"],
                    r["station"],
                    r["u_amplitude_m"] * 1e6,
                    r["w_amplitude_m"] * 1e6,
                    r["major_m"] * 1e6,
                    r["minor_m"] * 1e6,
                    r["whirl"],
                ]
                for r in orbit_rows
            ],
            ".3g",
        )
    )
    print("\npeak response over the sweep:")
    rows = []
    for nd in nodes:
        for c, j in (("u", 0), ("w", 1)):
            a = res.amplitude(4 * nd + j)
            i = int(np.argmax(a))
            rows.append([nd, names.get(nd, ""), c, a[i] * 1e6, res.speed_rpm[i]])
    print(format_table(["node", "station", "dir", "peak [um]", "at [rpm]"], rows, ".4g"))
    return 0


def cmd_static(args) -> int:
    from solver.fe.static import static_deflection

    model = load_rotor(model_path(args))
    r = static_deflection(model)
    write_plots(args, "rotor.plot_static", model, r)
    if args.json:
        emit_json(
            {
                "weight_n": r.weight_n,
                "nodes": [
                    {
                        "index": i,
                        "axial_position_m": r.y_m[i],
                        "u_m": r.u_m[i],
                        "w_m": r.w_m[i],
                        "theta_rad": r.theta_rad[i],
                        "psi_rad": r.psi_rad[i],
                    }
                    for i in range(model.n_nodes)
                ],
                "reactions": [
                    {"bearing": n, "node": nd, "fx_n": f[0], "fz_n": f[1]}
                    for n, nd, f in zip(
                        r.bearing_names, r.bearing_nodes, r.reactions_n, strict=True
                    )
                ],
            }
        )
        return 0
    print(f"{model.name}: static deflection under gravity, journals as hinges")
    print(
        format_table(
            ["bearing", "node", "Fx [kN]", "Fz [kN]"],
            [
                [n, nd, f[0] / 1e3, f[1] / 1e3]
                for n, nd, f in zip(r.bearing_names, r.bearing_nodes, r.reactions_n, strict=True)
            ],
            ".2f",
        )
    )
    print(
        f"sum of reactions {r.reactions_n[:, 1].sum() / 1e3:.2f} kN = "
        f"weight {r.weight_n / 1e3:.2f} kN"
    )
    i = int(np.argmax(np.abs(r.w_m)))
    print(f"max deflection {r.w_m[i] * 1e6:.1f} um at node {i}")
    if model.collar_node is not None:
        c = model.collar_node
        print(f"collar node {c}: theta = {r.theta_rad[c]:.3e} rad, w = {r.w_m[c] * 1e6:.1f} um")
    return 0


def cmd_frf(args) -> int:
    from solver.fe.assembly import parse_dof
    from solver.linear.harmonic import frf

    model = load_rotor(model_path(args))
    speed = speed_rad_s(args, model)
    if args.in_dof is None:
        args.in_dof = f"w@{model.bearings[0].name}" if model.bearings else "w@0"
    i_in = parse_dof(model, args.in_dof)
    out_txt = args.out_dof or args.in_dof
    i_out = parse_dof(model, out_txt)
    f = np.linspace(args.fmin_hz, args.fmax_hz, args.n_freq)
    op = _operating_point(args, model, speed, with_modes=False)
    sys_, point = op.system, op.state
    res = frf(sys_, i_in, i_out, f)
    amp = res.amplitude(0)
    from scipy.signal import find_peaks

    pk, _ = find_peaks(amp)
    write_plots(args, "rotor.plot_frf", res, f"{out_txt} / {args.in_dof}")
    if args.json:
        out = {
            "input": args.in_dof,
            "output": out_txt,
            "speed_rad_s": speed,
            "frequency_hz": f,
            "amplitude": amp,
            "phase_rad": res.phase_unwrapped_rad(0),
            "peaks_hz": f[pk],
            "thrust_bearing": point is not None,
        }
        if point is not None:
            out["equilibrium"] = equilibrium_record(point.equilibrium)
        emit_json(out)
        return 0
    where = "thrust-free" if point is None else f"coupled, static load {args.load_kn:.1f} kN"
    print(
        f"{model.name}: FRF {out_txt} / {args.in_dof} at {speed / RPM:.0f} rpm ({where}), "
        f"{f[0]:.1f}..{f[-1]:.1f} Hz (receptance, SI)"
    )
    print(
        format_table(
            ["peak", "f [Hz]", "|H|"], [[i + 1, f[k], amp[k]] for i, k in enumerate(pk)], ".4g"
        )
    )
    return 0


def cmd_calibration(args) -> int:
    from solver.calibration import calibration_table

    model = load_rotor(model_path(args))
    res = calibration_table(model)
    if args.json:
        emit_json(
            {
                "ok": res.ok,
                "modes": [
                    {
                        "number": r.ref.number,
                        "shape": r.ref.shape,
                        "reference_hz": r.ref.frequency_hz,
                        "reference_h": r.ref.h,
                        "model_mode": r.model_number,
                        "frequency_hz": r.frequency_hz,
                        "h": r.h,
                        "error": r.error,
                        "tolerance": r.ref.tolerance,
                        "direction": r.direction,
                        "region": r.region,
                        "ok": r.ok,
                    }
                    for r in res.rows
                ],
                "collar_rotation": [
                    {
                        "node": c.node,
                        "name": c.name,
                        "model_rad": c.model_rad,
                        "reference_rad": c.reference_rad,
                        "tolerance": c.tolerance,
                    }
                    for c in res.rotations
                ],
            }
        )
        return 0 if res.ok else 1
    print(f"{model.name}: calibration against SPEC §1 (3600 rpm, thrust bearing absent)")
    rows = [
        [
            r.ref.number,
            r.ref.shape,
            r.ref.frequency_hz,
            r.frequency_hz,
            f"{r.error * 100:+.1f}%",
            f"±{r.ref.tolerance:.0%}",
            r.ref.h,
            r.h,
            f"{r.direction}/{r.region}",
            r.model_number,
            "ok" if r.ok else "MISS",
        ]
        for r in res.rows
    ]
    print(
        format_table(
            [
                "ref",
                "shape",
                "ref Hz",
                "model Hz",
                "error",
                "tol",
                "ref h",
                "model h",
                "model dir/region",
                "model #",
                "",
            ],
            rows,
            ".3g",
        )
    )
    for c in res.rotations:
        target = "" if c.tolerance is None else f", target ±{c.tolerance:.0%}"
        print(
            f"gravity rotation at node {c.node} ({c.name}): model {c.model_rad:.3e} rad, "
            f"reference {c.reference_rad:.3e} rad ({c.error * 100:+.1f}%{target})"
        )
    print("calibration: " + ("PASS" if res.ok else "FAIL"))
    return 0 if res.ok else 1
