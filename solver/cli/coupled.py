"""``ssv equilibrium`` and ``ssv load-sweep``: the coupled rotor + thrust bearing (SPEC §4).

(``ssv modes --load-kn`` and ``ssv frf --load-kn`` live with the other rotor analyses.)
"""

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
    progress_bar,
    speed_rad_s,
    write_plots,
)
from solver.model.rotor import RPM
from solver.records import equilibrium_record, mode_records, pad_records


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "equilibrium",
        cmd_equilibrium,
        help="coupled static equilibrium at a static axial load",
    )
    p.add_argument(
        "--load-kn",
        type=float,
        required=True,
        help="static axial load, kN (negative toward -y: the direct side carries it)",
    )
    _add_machine_args(p)

    p = add_command(
        sub,
        "load-sweep",
        cmd_load_sweep,
        help="equilibrium, K/C, coupled modes versus static axial load",
    )
    p.add_argument("--load-min-kn", type=float, default=-200.0)
    p.add_argument("--load-max-kn", type=float, default=50.0)
    p.add_argument("--n-loads", type=int, default=31, help="number of loads (default 31)")
    p.add_argument("--n-modes", type=int, default=12, help="tracked modes (default 12)")
    _add_machine_args(p)


def _add_machine_args(p) -> None:
    """Collar node, speed and thrust-film force model of the rotor + thrust-bearing machine."""
    p.add_argument(
        "--collar-node", type=int, default=None, help="thrust collar node (default: model's)"
    )
    add_speed_arg(p)
    add_force_model_arg(p)


def cmd_equilibrium(args) -> int:
    from solver.coupled import coupled_equilibrium, hinged_context

    m = machine_from_args(args)
    ctx = hinged_context(m)
    speed = speed_rad_s(args, m.rotor)
    fm = force_model_from_args(args, m.thrust, speed, args.load_kn * 1e3)
    eq = coupled_equilibrium(m, args.load_kn * 1e3, speed_rad_s=speed, context=ctx, force_model=fm)
    a, b = ctx.collar_dofs
    free_rot = ctx.q0[[a, b]]
    write_plots(args, "coupled.plot_equilibrium_line", m, eq, ctx.q0)
    if args.json:
        out = equilibrium_record(eq)
        out.update(
            {
                "collar_node": m.collar_node,
                "thrust_free_theta_rad": free_rot[0],
                "thrust_free_psi_rad": free_rot[1],
                "pads": [] if eq.bearing is None else pad_records(eq.bearing),
                "iterations": eq.iterations,
                "evaluations": eq.evaluations,
                "nodes": [
                    {"index": i, "w_m": eq.q[4 * i + 1], "theta_rad": eq.q[4 * i + 2]}
                    for i in range(m.rotor.n_nodes)
                ],
            }
        )
        emit_json(out)
        return 0
    print(
        f"{m.rotor.name}: coupled equilibrium at {eq.load_n / 1e3:.1f} kN, "
        f"collar node {m.collar_node}, "
        f"{speed / RPM:.0f} rpm"
    )
    rows = [
        ["y (axial position)", f"{eq.y_m * 1e6:.3f} um", "-"],
        ["theta (collar)", f"{eq.theta_rad:.4e} rad", f"{free_rot[0]:.4e} rad"],
        ["psi (collar)", f"{eq.psi_rad:.4e} rad", f"{free_rot[1]:.4e} rad"],
        ["M_x (film on collar)", f"{eq.mx_nm:.1f} N m", "-"],
        ["M_z (film on collar)", f"{eq.mz_nm:.3g} N m", "-"],
        ["F_y (film on collar)", f"{eq.fy_n / 1e3:.3f} kN", "-"],
        ["min film", f"{eq.min_film_m * 1e6:.2f} µm", "-"],
    ]
    print(format_table(["quantity", "coupled", "thrust-free"], rows))
    print(
        format_table(
            ["bearing", "Fx [kN]", "Fz [kN]"],
            [
                [n, f[0] / 1e3, f[1] / 1e3]
                for n, f in zip(eq.bearing_names, eq.reactions_n, strict=True)
            ],
            ".3f",
        )
    )
    print(f"Newton: {eq.iterations} iterations, {eq.evaluations} bearing evaluations")
    return 0


def cmd_load_sweep(args) -> int:
    from solver.coupled import load_sweep
    from solver.model.rotor import node_labels

    m = machine_from_args(args)
    speed = speed_rad_s(args, m.rotor)
    loads = np.linspace(args.load_min_kn, args.load_max_kn, args.n_loads) * 1e3
    if not np.any(np.isclose(loads, 0.0)) and args.load_min_kn < 0 < args.load_max_kn:
        loads = np.sort(np.append(loads, 0.0))
    with progress_bar(args, loads.size, "load sweep", "load") as bar:
        sw = load_sweep(
            m,
            loads,
            speed_rad_s=speed,
            n_modes=args.n_modes,
            progress=lambda i, n: bar.update(1),
            force_model=force_model_from_args(args, m.thrust, speed),
        )
    write_plots(args, "coupled.plot_load_sweep", sw)
    if args.json:
        regions = node_labels(m.rotor)
        M = sw.points[0].system.M
        emit_json(
            {
                "collar_node": m.collar_node,
                "speed_rad_s": speed,
                "timings_s": sw.timings_s,
                "points": [
                    {
                        "load_n": p.load_n,
                        "y_m": p.equilibrium.y_m,
                        "theta_rad": p.equilibrium.theta_rad,
                        "psi_rad": p.equilibrium.psi_rad,
                        "mx_nm": p.equilibrium.mx_nm,
                        "mz_nm": p.equilibrium.mz_nm,
                        "axial_frequency_hz": sw.axial_frequency_hz[k],
                        "axial_h": sw.axial_h[k],
                        "K": p.linearization.K,
                        "C": p.linearization.C,
                        "reactions": [
                            {"bearing": n, "fx_n": f[0], "fz_n": f[1]}
                            for n, f in zip(
                                p.equilibrium.bearing_names, p.equilibrium.reactions_n, strict=True
                            )
                        ],
                        "unbalance_axial_m": sw.unbalance_axial_m[k],
                        "unbalance_theta_rad": sw.unbalance_theta_rad[k],
                        "unbalance_psi_rad": sw.unbalance_psi_rad[k],
                        "modes": mode_records(p.modes, regions=regions, M=M)[: args.n_modes],
                    }
                    for k, p in enumerate(sw.points)
                ],
                "tracked": {"frequency_hz": sw.frequency_hz, "h": sw.h, "mac": sw.mac},
            }
        )
        return 0
    print(
        f"{m.rotor.name}: load sweep {loads[0] / 1e3:.0f}..{loads[-1] / 1e3:.0f} kN "
        f"({loads.size} loads), "
        f"collar node {m.collar_node}, {speed / RPM:.0f} rpm"
    )
    rows = [
        [f"{F / 1e3:.1f}", y * 1e6, th * 1e6, mx, fa, ha, ua * 1e6]
        for F, y, th, mx, fa, ha, ua in zip(
            sw.load_n,
            sw.y_m,
            sw.theta_rad,
            sw.mx_nm,
            sw.axial_frequency_hz,
            sw.axial_h,
            sw.unbalance_axial_m,
            strict=True,
        )
    ]
    print(
        format_table(
            [
                "load [kN]",
                "y [um]",
                "theta [urad]",
                "M_x [N m]",
                "axial f [Hz]",
                "axial h",
                "1X axial [um]",
            ],
            rows,
            ".4g",
        )
    )
    pick = np.unique(np.linspace(0, loads.size - 1, 5).round().astype(int))
    print("\nsensitivity map (tracked damped frequencies, Hz) / stability map (h):")
    hdr = ["mode"] + [f"{sw.load_n[i] / 1e3:.0f} kN" for i in pick]
    print(
        format_table(
            hdr,
            [
                [j + 1] + [f"{sw.frequency_hz[i, j]:.2f} / {sw.h[i, j]:.3f}" for i in pick]
                for j in range(sw.frequency_hz.shape[1])
            ],
        )
    )
    t = sw.timings_s
    print(
        f"\ntime: equilibrium {t['equilibrium']:.2f} s, linearization {t['linearization']:.2f} s, "
        f"modes {t['modes']:.2f} s, unbalance {t['unbalance']:.2f} s"
    )
    return 0
