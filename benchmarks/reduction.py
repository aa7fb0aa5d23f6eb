"""Craig–Bampton accuracy against the full coupled model (SPEC §6; reference Tables 5.2, 6.2).

    python benchmarks/reduction.py [--modes 20 30 40] [--loads-kn 0 -200] [--repeat 5]

The thrust-free operator at 3600 rpm is reduced once per mode count; the thrust film's K and
C at each static load (Reynolds linearization at the coupled equilibrium) are added on the
collar masters of the full and of the reduced operator alike (``coupled_system(...,
operator=red)``). Compared on the same forcing:

- coupled modes below 120 Hz (full model): damped frequency and h, paired by MAC of the
  expanded shapes;
- unbalance response at the running speed (the model's residual unbalances): |error| / |full|
  of the complex amplitude at every journal (u, w) and at the collar (y, θ, ψ);
- axial receptance at the collar y/F_y over 1–120 Hz: max over frequency of |error| / |full|.

Two master sets: SPEC §6's 7 (collar y, θ, ψ + (u, w) at the unbalance nodes) and the same
plus the four journals' (u, w) (15). Prints markdown tables (docs/reduction.md) and the
build timings (basis + projection, one BLAS thread, median of ``--repeat``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from solver.coupled import analyze_load, coupled_system, hinged_context, load_machine
from solver.fe.assembly import linear_system
from solver.linear.harmonic import dynamic_stiffness, frf, steady_response, unbalance_force
from solver.linear.mac import match_modes
from solver.linear.modal import modal_analysis
from solver.paths import default_model_path
from solver.reduction import craig_bampton_basis, default_masters

FMAX_HZ = 120.0  # SPEC §5: modes below 120 Hz matter
FMAX_REDUCED_HZ = 200.0  # reduced modes searched a little higher so a shifted mode still pairs
FRF_HZ = np.linspace(1.0, 120.0, 477)  # 0.25 Hz steps


def unbalance_amplitudes(sys, machine) -> np.ndarray:
    """Complex synchronous response at the physical DOFs (n_phys,) of any operator."""
    rotor = machine.rotor
    F = unbalance_force(rotor.n_dof, rotor.unbalances, sys.speed_rad_s)
    Z = dynamic_stiffness(sys, sys.speed_rad_s)
    return sys.expand(steady_response(Z, sys.project(F)))


def response_outputs(machine) -> list[tuple[str, int]]:
    """(label, DOF) of the compared responses: journals (u, w), collar (y, θ, ψ)."""
    rotor = machine.rotor
    out = []
    for b in rotor.bearings:
        out += [(f"u@{b.name}", 4 * b.node), (f"w@{b.name}", 4 * b.node + 1)]
    y, th, ps = machine.thrust_dofs
    return out + [("y collar", y), ("θ collar", th), ("ψ collar", ps)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--modes", type=int, nargs="+", default=[20, 30, 40])
    ap.add_argument("--loads-kn", type=float, nargs="+", default=[0.0, -200.0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    machine = load_machine(default_model_path())
    op = linear_system(machine.rotor)
    ctx = hinged_context(machine)
    master_sets = {
        "SPEC §6 (7)": default_masters(machine),
        "+ journals (15)": default_masters(machine, ("BRG1", "BRG2", "BRG3", "BRG4")),
    }

    # Build timings
    print(f"## Build timings (basis + projection, median of {args.repeat}, one BLAS thread)\n")
    print("| masters | modes | cut-off [Hz] | basis [ms] | projection [ms] | size |")
    print("|---|---|---|---|---|---|")
    bases = {}
    for key, masters in master_sets.items():
        for n in args.modes:
            tb, tp = [], []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                basis = craig_bampton_basis(op, masters, n)
                t1 = time.perf_counter()
                red = basis.reduce(op)
                tp.append(time.perf_counter() - t1)
                tb.append(t1 - t0)
            bases[key, n] = red
            print(
                f"| {key} | {n} | {basis.cutoff_hz:.0f} | {1e3 * np.median(tb):.1f} | "
                f"{1e3 * np.median(tp):.2f} | {red.n_dof} (full {op.n_dof}) |"
            )

    t0 = time.perf_counter()
    points = {
        L: analyze_load(machine, 1e3 * L, context=ctx, with_modes=False) for L in args.loads_kn
    }
    print(f"\n(film linearizations at {args.loads_kn} kN: {time.perf_counter() - t0:.1f} s)")
    outputs = response_outputs(machine)
    ax = machine.axial_dof
    for L, pt in points.items():
        full = pt.system
        t0 = time.perf_counter()
        mf = modal_analysis(full, fmax_hz=FMAX_HZ)
        t_full = time.perf_counter() - t0
        Xf = unbalance_amplitudes(full, machine)
        Hf = frf(full, ax, [ax], FRF_HZ).H[:, 0]
        for key in master_sets:
            print(f"\n## Coupled modes below {FMAX_HZ:.0f} Hz at {L:g} kN, masters {key}\n")
            head = "| mode | full f [Hz] | full h |" + "".join(
                f" CB-{n} f | Δf % | h | Δh |" for n in args.modes
            )
            print(head)
            print("|---" * (3 + 4 * len(args.modes)) + "|")
            cols, forced, t_red = [], [], {}
            for n in args.modes:
                red = coupled_system(machine, pt.linearization, operator=bases[key, n])
                t1 = time.perf_counter()
                mr = modal_analysis(red, fmax_hz=FMAX_REDUCED_HZ)
                t_red[n] = time.perf_counter() - t1
                order, mac_v = match_modes(mf.shapes, mr.shapes)
                cols.append((mr, order, mac_v))
                Xr = unbalance_amplitudes(red, machine)
                Hr = frf(red, ax, [ax], FRF_HZ).H[:, 0]
                ub = [abs(Xr[d] - Xf[d]) / abs(Xf[d]) for _, d in outputs]
                forced.append((ub, float(np.max(np.abs(Hr - Hf) / np.abs(Hf)))))
            for k in range(len(mf)):
                row = f"| {k + 1} | {mf.frequency_hz[k]:.2f} | {mf.h[k]:.3f} |"
                for mr, order, _ in cols:
                    j = order[k]
                    if j < 0:
                        row += " – | – | – | – |"
                        continue
                    f, h = mr.frequency_hz[j], mr.h[j]
                    df = 100 * (f - mf.frequency_hz[k]) / mf.frequency_hz[k]
                    row += f" {f:.2f} | {df:+.3f} | {h:.3f} | {h - mf.h[k]:+.4f} |"
                print(row)
            errs = []
            for mr, order, mac_v in cols:
                ok = order >= 0
                df = np.abs(mr.frequency_hz[order[ok]] / mf.frequency_hz[ok] - 1)
                dh = np.abs(mr.h[order[ok]] - mf.h[ok])
                errs.append((100 * df.max(), dh.max(), mac_v.min()))
            print("| max | | |" + "".join(f" | {e:.3f} | | {h:.4f} |" for e, h, _ in errs))
            print(
                "\nmin MAC of the pairs: "
                + ", ".join(f"CB-{n} {c[2]:.4f}" for n, c in zip(args.modes, errs, strict=True))
                + f"; modal analysis full {1e3 * t_full:.0f} ms, "
                + ", ".join(f"CB-{n} {1e3 * t:.0f} ms" for n, t in t_red.items())
            )
            print(f"\n### Forced response at {L:g} kN, masters {key}: relative error\n")
            print("| response | full |" + "".join(f" CB-{n} |" for n in args.modes))
            print("|---" * (2 + len(args.modes)) + "|")
            for i, (label, d) in enumerate(outputs):
                unit = "µm" if label[0] in "uwy" else "µrad"
                row = f"| unbalance {label} | {1e6 * abs(Xf[d]):.3f} {unit} |"
                print(row + "".join(f" {fc[0][i]:.2e} |" for fc in forced))
            print(
                "| axial FRF y/F_y 1–120 Hz, max | "
                f"{np.abs(Hf).max():.3e} m/N (peak) |" + "".join(f" {fc[1]:.2e} |" for fc in forced)
            )


if __name__ == "__main__":
    main()
