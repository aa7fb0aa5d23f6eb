"""Timing of the thrust-free rotor analyses on the shipped W501D model (issue 2 targets).

    python benchmarks/rotor_linear.py [--repeat N]

Prints median wall times (BLAS pinned to one thread by importing solver).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from solver.fe.assembly import assemble_structure, linear_system
from solver.fe.static import static_deflection
from solver.linear.campbell import campbell
from solver.linear.harmonic import unbalance_response
from solver.linear.modal import modal_analysis
from solver.model.rotor import RPM, load_rotor
from solver.paths import default_model_path


def median_time(fn, repeat: int) -> float:
    fn()  # warm-up
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    model = load_rotor(default_model_path())
    st = assemble_structure(model)
    sys_ = linear_system(model, structure=st)
    speeds50 = np.linspace(0, 4800, 50) * RPM
    speeds500 = np.linspace(300, 4800, 500) * RPM
    rows = [
        ("load model file", lambda: load_rotor(default_model_path()), None),
        ("assembly M, K, G, D (169 DOF)", lambda: assemble_structure(model), None),
        ("linear system at a speed", lambda: linear_system(model, structure=st), None),
        ("static deflection + reactions", lambda: static_deflection(model, st), None),
        ("modal analysis, 12 modes", lambda: modal_analysis(sys_, n_modes=12), 0.050),
        ("modal analysis, all 168 modes", lambda: modal_analysis(sys_), None),
        ("Campbell, 50 speeds x 12 modes", lambda: campbell(model, speeds50, 12), 2.0),
        ("unbalance sweep, 500 speeds", lambda: unbalance_response(model, speeds500), 1.0),
    ]
    print(f"{model.name}: {model.n_dof} DOF, median of {args.repeat} runs (one BLAS thread)")
    print(f"{'task':34s} {'median':>10s} {'target':>9s}  ")
    print("-" * 60)
    for name, fn, target in rows:
        t = median_time(
            fn, args.repeat if target is None or target < 1.5 else max(3, args.repeat // 2)
        )
        tgt = f"{target * 1e3:.0f} ms" if target is not None else "-"
        flag = "" if target is None else ("ok" if t <= target else "SLOW")
        print(f"{name:34s} {t * 1e3:8.2f} ms {tgt:>9s}  {flag}")


if __name__ == "__main__":
    main()
