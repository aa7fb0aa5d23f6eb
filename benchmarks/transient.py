"""Nonlinear time integration (issue 11): wall time per simulated run, and where it goes.

    python benchmarks/transient.py [--repeat N] [--quick] [--models similarity,interpolator,ann]
                                   [--no-full] [--reynolds-s 0.2] [--rk45]

Issue 11's performance table, all on reference case (a) (14 kN at 16 Hz axial from 0.5 s,
0 kN static, with unbalance), ``etd4i``:

- CB-40, interpolator / ANN / similarity, 5.5 s: target ≤ 10 s each; 1 s: ≤ 2 s;
- full model (169 DOF), similarity, 5.5 s: target ≤ 2 min;
- CB-40 with the Reynolds solver in the loop: a ``--reynolds-s`` segment (0.2 s) timed and
  extrapolated to 5.5 s: target ≤ 30 min;
- ``--rk45``: the adaptive Dormand–Prince on CB-40, and its stability-limited step on the
  full model (a few ms, extrapolated).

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
    """Median over ``repeat`` runs: (integration wall, the median run, total wall incl.
    setup, integration CPU)."""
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


def _line(label, wall, r, target=None, total=None, scale=1.0):
    """One table row; ``scale`` extrapolates a shorter run to the full duration."""
    c = r.counters
    per_step = c["other_wall_s"] / max(c["steps"], 1) * 1e6
    per_force = c["force_wall_s"] / max(c["force_evaluations"], 1) * 1e6
    w, cpu = wall * scale, c["cpu_s"] * scale
    verdict = "" if target is None else (
        f"  target {target:g} s: wall {'ok' if w <= target else 'SLOW'}, "
        f"CPU {'ok' if cpu <= target else 'SLOW'}")  # fmt: skip
    stop = "" if r.ok else f"  [{r.status} at {c['simulated_s']:.3f} s]"
    tot = "" if total is None else f"  (with setup {total * scale:.2f} s)"
    print(f"{label:38s} {w:8.2f} {cpu:7.2f} {c['setup_wall_s']:6.2f} {c['steps']:7d} "
          f"{c['force_evaluations']:7d} {c['force_wall_s'] / max(wall, 1e-12):6.0%} "
          f"{per_force:7.1f} {per_step:7.1f}{verdict}{stop}{tot}", flush=True)  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="1 s runs only, one repeat")
    ap.add_argument("--models", default="similarity,interpolator,ann")
    ap.add_argument("--full", action=argparse.BooleanOptionalAction, default=True,
                    help="the full-model (169 DOF) similarity run")  # fmt: skip
    ap.add_argument(
        "--reynolds-s",
        type=float,
        default=0.2,
        help="simulated seconds of the Reynolds-in-the-loop segment (0: skip)",
    )
    ap.add_argument("--rk45", action="store_true", help="also rk45 on CB-40 and the full model")
    args = ap.parse_args()
    rep = 1 if args.quick else args.repeat
    machine = load_machine(default_model_path())
    W = machine.rotor.speed_rad_s
    print(f"uptime: {os.popen('uptime').read().strip()}")
    case_a = (Unbalance(), AxialSine(14e3, 16.0, 0.5))
    hdr = (f"{'case (a): 14 kN @ 16 Hz + unbalance':38s} {'wall[s]':>8s} {'cpu[s]':>7s} "
           f"{'setup':>6s} {'steps':>7s} {'calls':>7s} {'force%':>6s} {'us/call':>7s} "
           f"{'us/step':>7s}  (rest per step)")  # fmt: skip
    eq_s = np.array([7.4e-5, 1.0e-4, 0, 0, 0, 0])
    fastest = None
    for name in args.models.split(","):
        fm = _model(name.strip(), machine)
        if fm is None:
            continue
        print(f"\nforce model {fm.name}: bare evaluate() of one state "
              f"{_bare_call_us(fm, eq_s, W):.1f} us (mean of 2000)")  # fmt: skip
        print(hdr)
        wall, r, total = _run(machine, fm, 1.0, "cb:40", "etd4i", case_a, rep)
        _line("CB-40 etd4i 1 s", wall, r, 2.0, total)
        if fastest is None or r.counters["cpu_s"] < fastest[1]:
            fastest = (name, r.counters["cpu_s"])
        if args.quick:
            continue
        wall, r, total = _run(machine, fm, 5.5, "cb:40", "etd4i", case_a, rep)
        _line("CB-40 etd4i 5.5 s", wall, r, 10.0, total)
        if args.rk45:
            wall, r, total = _run(machine, fm, 5.5, "cb:40", "rk45", case_a, 1)
            _line("CB-40 rk45 5.5 s", wall, r, None, total)
        if name.strip() == "similarity" and args.full:
            wall, r, total = _run(machine, fm, 5.5, "full", "etd4i", case_a, 1)
            _line("full 169 DOF etd4i 5.5 s", wall, r, 120.0, total)
            if args.rk45:
                wall, r, _ = _run(machine, fm, 0.005, "full", "rk45", case_a, 1)
                c = r.counters
                h = c["simulated_s"] / max(c["steps"], 1)
                print(f"full rk45: mean step {h:.2e} s (stability-limited); 5.5 s would take "
                      f"~{wall / c['simulated_s'] * 5.5 / 60:.0f} min")  # fmt: skip
    if fastest is not None:
        print(f"\nfastest surrogate (CPU, 1 s): {fastest[0]}")
    if args.reynolds_s > 0 and not args.quick:
        fm = _model("reynolds", machine)
        print(f"\nforce model reynolds: bare evaluate() of one state "
              f"{_bare_call_us(fm, eq_s, W, k=20):.0f} us (mean of 20)")  # fmt: skip
        print(hdr)
        T = float(args.reynolds_s)
        wall, r, total = _run(machine, fm, T, "cb:40", "etd4i", case_a, 1)
        _line(f"CB-40 reynolds {T:g} s -> x{5.5 / T:.1f}", wall, r, 1800.0, total, 5.5 / T)
        print(
            f"(the {T:g} s segment extrapolated linearly to 5.5 s: the cost per step of the "
            "Reynolds model does not depend on the excitation's phase)"
        )


if __name__ == "__main__":
    main()
