"""Full coupled load sweep: 30 static loads −200…+50 kN (equilibrium + linearization + modes).

    python benchmarks/load_sweep.py [--repeat N] [--n-loads 30]

Target (issue 4): ≤ 60 s on one core. Prints the median and where the time goes.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from solver.coupled import load_machine, load_sweep
from solver.paths import default_model_path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--n-loads", type=int, default=30)
    args = ap.parse_args()
    machine = load_machine(default_model_path())
    loads = np.linspace(-200e3, 50e3, args.n_loads)
    totals, parts, evals = [], [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        sw = load_sweep(machine, loads)
        totals.append(time.perf_counter() - t0)
        parts.append(sw.timings_s)
        evals.append(
            sum(p.equilibrium.evaluations + p.linearization.evaluations for p in sw.points)
        )
    med = float(np.median(totals))
    print(f"load sweep, {loads.size} loads, median of {args.repeat} (one BLAS thread)")
    print(f"{'part':24s} {'median [s]':>11s} {'share':>7s}")
    print("-" * 44)
    for key in parts[0]:
        v = float(np.median([p[key] for p in parts]))
        print(f"{key:24s} {v:11.2f} {v / med:7.1%}")
    print(f"{'total':24s} {med:11.2f}   target 60 s  {'ok' if med <= 60 else 'SLOW'}")
    print(
        f"bearing evaluations per sweep: {int(np.median(evals))} "
        f"({np.median(evals) / loads.size:.1f} per load)"
    )


if __name__ == "__main__":
    main()
