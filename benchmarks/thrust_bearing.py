"""Benchmark of the thrust-bearing solver (issue 3): ``python benchmarks/thrust_bearing.py``.

Prints medians on one core (BLAS pinned to one thread inside the kernels): one pad solve
(factor + solve), one LCP, one bearing evaluation (29 pads in tilt equilibrium; static and
with velocities), one 3x3 linearization (exact sensitivities and the 13-evaluation central
differences), one static equilibrium, the -200..+50 kN curve (26 points with K and C), a
smooth trajectory evaluated state by state (cold, and warm-started from the previous
state), and the cold batched throughput (states/s) of random states of the feasible barrel
on 1 and 2 processes (issue 10 targets: >= 300 states/s on 2 processes, <= 3 ms per warm
trajectory state). The load average is printed with the figures: the machines are shared.
"""

from __future__ import annotations

import math
import os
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
TRAJECTORY_DT = 1e-4  # s, time step of the benchmark trajectory (~170 steps per revolution)


def barrel_states(n: int, seed: int = 0) -> np.ndarray:
    """Random states of the feasible barrel (SPEC §3) with the full velocity ranges."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        y = rng.uniform(-160e-6, 160e-6)
        th, ps = rng.uniform(-2e-4, 2e-4, 2)
        if 175e-6 - abs(y) - 0.2 * math.hypot(th, ps) <= 5e-6:
            continue
        out.append([y, th, ps, *(rng.uniform(-1, 1, 3) * [0.4, 0.15, 0.15])])
    return np.array(out)


def trajectory(n: int, dt: float = TRAJECTORY_DT) -> np.ndarray:
    """Axial oscillation (10 um at 15 Hz about -50 um) plus a forward tilt whirl (5e-5 rad
    at the running speed), rates consistent with the positions."""
    t = np.arange(n) * dt
    wa = 2 * math.pi * 15.0
    c, s = np.cos(OMEGA * t), np.sin(OMEGA * t)
    a, tilt = 10e-6, 5e-5
    return np.column_stack(
        [-50e-6 + a * np.sin(wa * t), tilt * c, tilt * s,
         a * wa * np.cos(wa * t), -tilt * OMEGA * s, tilt * OMEGA * c]
    )  # fmt: skip


def per_state(spec, states, warm: bool) -> float:
    """Median seconds per state of one evaluate() per state along ``states``."""
    ts, r = [], None
    for s in states:
        t0 = time.perf_counter()
        r = evaluate(spec, s, OMEGA, warm=r.warm if (warm and r is not None) else None)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts[2:])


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

    n = 200
    states = barrel_states(n)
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
    add("linearization 3x3 K and C (exact sensitivities)",
        lambda: linearize(spec, eq.y_m, OMEGA), 10)  # fmt: skip
    add("linearization 3x3 K and C (13 evaluations, fd)",
        lambda: linearize(spec, eq.y_m, OMEGA, method="fd"), 10)  # fmt: skip
    add("curve -200..+50 kN, 26 points with K, C",
        lambda: load_curve(spec, OMEGA), 3, 1)  # fmt: skip
    traj = trajectory(60)
    rows.append(("trajectory state, cold evaluate", statistics.median(
        [per_state(spec, traj, warm=False) for _ in range(3)])))  # fmt: skip
    rows.append(("trajectory state, warm-started evaluate", statistics.median(
        [per_state(spec, traj, warm=True) for _ in range(3)])))  # fmt: skip
    t1 = median_time(lambda: evaluate_many(spec, states, OMEGA), 3, 1)
    t2 = median_time(lambda: evaluate_many(spec, states, OMEGA, workers=2), 3, 1)

    width = max(len(r[0]) for r in rows)
    print(f"thrust-bearing benchmark ({spec.n_pads} pads, grid "
          f"{spec.grid.n_radial}x{spec.grid.n_circumferential} per pad), medians")  # fmt: skip
    for name, t in rows:
        print(f"  {name:<{width}}  {t * 1e3:10.3f} ms")
    print(f"  {'batched barrel states, 1 process':<{width}}  {n / t1:10.1f} states/s")
    print(f"  {'batched barrel states, 2 processes':<{width}}  {n / t2:10.1f} states/s")
    print(f"  load average (1, 5, 15 min): {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
