"""Benchmark of the thrust-bearing solver (issue 3): ``python benchmarks/thrust_bearing.py``.

Prints medians on one core (BLAS pinned to one thread inside the kernels): one pad solve
(factor + solve), one LCP, one bearing evaluation (29 pads in tilt equilibrium; static and
with velocities), one 3x3 linearization, one static equilibrium, the -200..+50 kN curve
(26 points with K and C), and the batched throughput (states/s) on 1 and 2 processes.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from solver.paths import default_model_path
from solver.thrust import (
    evaluate,
    evaluate_many,
    linearize,
    load_curve,
    load_thrust_bearing,
    static_equilibrium,
)
from solver.thrust import pad as padmod
from solver.thrust import reynolds as rey
from solver.thrust.bearing import side_grid

OMEGA = 3600 * 2 * math.pi / 60


def median_time(fn, repeat: int, warmup: int = 2) -> float:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main() -> None:
    spec = load_thrust_bearing(default_model_path())
    g = side_grid(spec, spec.direct)
    mu = spec.oil.viscosity_along_arc
    z = np.zeros(1)
    h = np.array([60e-6])
    planes = (h, np.array([1e-4]), z, z, z, z)

    h_rf = rey.plane(h, np.array([1e-4]), np.array([9e-4]), g.xi_rf, g.eta_rf)
    h_tf = rey.plane(h, np.array([1e-4]), np.array([9e-4]), g.xi_tf, g.eta_tf)
    a_r, a_t = rey.conductances(g, h_rf, h_tf, 0.013, 0.013)
    b = rey.couette_rhs(g, OMEGA, h_tf)
    b_cav = b - 0.01 * g.weight  # separating squeeze: cavitation

    rng = np.random.default_rng(0)
    n = 200
    states = np.column_stack(
        [rng.uniform(-140e-6, 140e-6, n), rng.uniform(-1e-4, 1e-4, n),
         rng.uniform(-1e-4, 1e-4, n), rng.uniform(-0.2, 0.2, n),
         rng.uniform(-0.1, 0.1, n), rng.uniform(-0.1, 0.1, n)]
    )  # fmt: skip
    eq = static_equilibrium(spec, -100e3, OMEGA)

    rows = []

    def add(name, fn, repeat, per=1):
        t = median_time(fn, repeat) / per
        rows.append((name, t))

    add("pad factor + solve (19x29 unknowns)",
        lambda: rey.BandedCholesky(rey.banded_upper(a_r, a_t)).solve(b), 200)  # fmt: skip
    add("pad LCP with cavitation (active set)", lambda: rey.solve_lcp(a_r, a_t, b_cav), 100)
    add("pad tilt equilibrium (Newton)", lambda: padmod.solve_pads(g, planes, OMEGA, mu), 100)
    add("bearing evaluation, aligned static",
        lambda: evaluate(spec, [-50e-6, 0, 0], OMEGA), 50)  # fmt: skip
    add("bearing evaluation, tilted static",
        lambda: evaluate(spec, [-50e-6, 1e-4, 5e-5], OMEGA), 50)  # fmt: skip
    add("bearing evaluation, with velocities",
        lambda: evaluate(spec, states[7], OMEGA), 50)  # fmt: skip
    add("static equilibrium (one load)",
        lambda: static_equilibrium(spec, -100e3, OMEGA), 10)  # fmt: skip
    add("linearization 3x3 K and C (13 evaluations)",
        lambda: linearize(spec, eq.y_m, OMEGA), 10)  # fmt: skip
    add("curve -200..+50 kN, 26 points with K, C",
        lambda: load_curve(spec, OMEGA), 3, 1)  # fmt: skip
    t1 = median_time(lambda: evaluate_many(spec, states, OMEGA), 3, 1)
    t2 = median_time(lambda: evaluate_many(spec, states, OMEGA, workers=2), 3, 1)

    width = max(len(r[0]) for r in rows)
    print(f"thrust-bearing benchmark ({spec.n_pads} pads, grid "
          f"{spec.grid.n_radial}x{spec.grid.n_circumferential} per pad), medians")  # fmt: skip
    for name, t in rows:
        print(f"  {name:<{width}}  {t * 1e3:10.3f} ms")
    print(f"  {'batched, 1 process':<{width}}  {n / t1:10.1f} states/s")
    print(f"  {'batched, 2 processes':<{width}}  {n / t2:10.1f} states/s")


if __name__ == "__main__":
    main()
