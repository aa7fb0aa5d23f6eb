"""Nonlinear time integration (issue 11): wall time per simulated run, and where it goes.

    python benchmarks/transient.py [--repeat N] [--quick] [--models linear,similarity,...]

Cases (SPEC §8 reference case (a): 14 kN at 16 Hz axial from 0.5 s, 0 kN static, with
unbalance, 5.5 s; SPEC §6 reference-cost case: 2.5 kN at 20 Hz + unbalance, 5.5 s):

- CB-40, fastest surrogate, 5.5 s: target ≤ 10 s; 1 s simulated: target ≤ 2 s;
- full model (169 DOF), surrogate, 5.5 s: target ≤ 2 min;
- rk45 on the full model for a few ms: its stability-limited step, extrapolated.

Prints medians (wall of the integration; setup — equilibrium, reduction, matrix
exponentials — separately), steps, force calls and the split force model / rest, the cost
of one bare force call and the per-step overhead of each integrator.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from solver.coupled import load_machine
from solver.forces import make_force_model
from solver.paths import default_model_path
from solver.transient import AxialSine, Unbalance, simulate


def _model(name, machine):
    W = machine.rotor.speed_rad_s
    try:
        return make_force_model(name, machine.thrust, speed_rad_s=W, load_n=0.0)
    except (ValueError, OSError) as exc:  # surrogate files not built yet
        print(f"  (force model {name!r} unavailable: {str(exc)[:90]})")
        return None


def _bare_call_us(fm, s, W, k=2000) -> float:
    fm.evaluate(s, W)
    t0 = time.perf_counter()
    for _ in range(k):
        fm.evaluate(s, W)
    return (time.perf_counter() - t0) / k * 1e6


def _run(machine, fm, T, reduction, method, exc, repeat):
    rows = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = simulate(machine, 0.0, T, force_model=fm, reduction=reduction, method=method,
                     excitations=exc)  # fmt: skip
        total = time.perf_counter() - t0
        rows.append((total, r))
    walls = [r.counters["wall_s"] for _, r in rows]
    i = int(np.argsort(walls)[len(walls) // 2])
    return float(np.median(walls)), rows[i][1], float(np.median([t for t, _ in rows]))


def _line(label, wall, r, target=None):
    c = r.counters
    per_step = c["other_wall_s"] / max(c["steps"], 1) * 1e6
    per_force = c["force_wall_s"] / max(c["force_evaluations"], 1) * 1e6
    verdict = (
        "" if target is None else f"  target {target:g} s {'ok' if wall <= target else 'SLOW'}"
    )
    stop = "" if r.ok else f"  [{r.status} at {c['simulated_s']:.3f} s]"
    print(f"{label:34s} {wall:8.2f} {c['cpu_s']:7.2f} {c['setup_wall_s']:6.2f} {c['steps']:7d} "
          f"{c['force_evaluations']:7d} {c['force_wall_s'] / max(wall, 1e-12):6.0%} "
          f"{per_force:7.1f} {per_step:7.1f}{verdict}{stop}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="1 s runs only, one repeat")
    ap.add_argument("--models", default="linear,similarity,interpolator,ann")
    args = ap.parse_args()
    rep = 1 if args.quick else args.repeat
    machine = load_machine(default_model_path())
    W = machine.rotor.speed_rad_s
    print(f"uptime: {os.popen('uptime').read().strip()}")
    case_a = (Unbalance(), AxialSine(14e3, 16.0, 0.5))
    case_ref = (Unbalance(), AxialSine(2.5e3, 20.0, 0.5))
    hdr = (f"{'case':34s} {'wall[s]':>8s} {'cpu[s]':>7s} {'setup':>6s} {'steps':>7s} {'calls':>7s} "
           f"{'force%':>6s} {'us/call':>7s} {'us/step':>7s}  (rest per step)")  # fmt: skip
    for name in args.models.split(","):
        fm = _model(name.strip(), machine)
        if fm is None:
            continue
        eq_s = np.array([7.5e-5, 1.0e-4, 0, 0, 0, 0])
        print(f"\nforce model {fm.name}: bare evaluate() of one state "
              f"{_bare_call_us(fm, eq_s, W):.1f} us (mean of 2000)")  # fmt: skip
        print(hdr)
        wall, r, _ = _run(machine, fm, 1.0, "cb:40", "etd4i", case_ref, rep)
        _line("CB-40 etd4i 1 s (2.5 kN@20 Hz+unb)", wall, r, 2.0)
        if args.quick:
            continue
        wall, r, _ = _run(machine, fm, 5.5, "cb:40", "etd4i", case_a, rep)
        _line("CB-40 etd4i 5.5 s case (a)", wall, r, 10.0)
        wall, r, _ = _run(machine, fm, 5.5, "cb:40", "etd4i", case_ref, rep)
        _line("CB-40 etd4i 5.5 s (2.5 kN@20 Hz)", wall, r, 10.0)
        wall, r, _ = _run(machine, fm, 5.5, "cb:40", "rk45", case_ref, 1)
        _line("CB-40 rk45 5.5 s (2.5 kN@20 Hz)", wall, r, 10.0)
        wall, r, _ = _run(machine, fm, 5.5, "full", "etd4i", case_ref, 1)
        _line("full etd4i 5.5 s (2.5 kN@20 Hz)", wall, r, 120.0)
        wall, r, _ = _run(machine, fm, 0.005, "full", "rk45", case_ref, 1)
        c = r.counters
        h = c["simulated_s"] / max(c["steps"], 1)
        print(f"full rk45: mean step {h:.2e} s (stability-limited); 5.5 s would take "
              f"~{wall / c['simulated_s'] * 5.5 / 60:.0f} min")  # fmt: skip


if __name__ == "__main__":
    main()
