"""Benchmark of the ``similarity`` force model (issue 10): ``python benchmarks/similarity.py``.

Prints medians (wall clock and this thread's CPU time) on one core: one state per call,
batches of 10 000 states (forces, and forces with the analytic Jacobian), the time to load
the shipped tables, and the machine's load (``os.getloadavg``: on a shared machine the wall
times scale with it; the CPU times much less). With
``--accuracy N`` also the accuracy against the Reynolds solver on N independent random
barrel states (``solver.forces.report``: errors relative to each output's range over the
set; ``|y| > 130 µm`` separately) at 3600 and 3000 rpm.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

from solver.forces.similarity import load
from solver.paths import default_model_path
from solver.thrust import load_thrust_bearing

OMEGA = 3600 * 2 * math.pi / 60


def median_time(fn, repeat: int, warmup: int = 1) -> tuple[float, float]:
    """Median wall and CPU seconds of ``fn`` (CPU: this thread's, which on a shared machine
    leaves out the time other processes held the core)."""
    for _ in range(warmup):
        fn()
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.thread_time()
        fn()
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - t0)
    return statistics.median(wall), statistics.median(cpu)


def barrel_states(spec, n: int, seed: int = 0) -> np.ndarray:
    """Uniform states in the barrel with the SPEC's velocity ranges (rejection sampling)."""
    rng = np.random.default_rng(seed)
    R, e, h_min = spec.collar_outer_radius_m, 0.5 * spec.clearance_m, spec.failure_film_m
    tilt = (e - h_min) / R
    out = np.empty((0, 6))
    while len(out) < n:
        q = np.column_stack([
            rng.uniform(-160e-6, 160e-6, 4 * n), rng.uniform(-tilt, tilt, (4 * n, 2)),
            rng.uniform(-0.4, 0.4, 4 * n), rng.uniform(-0.15, 0.15, (4 * n, 2)),
        ])  # fmt: skip
        keep = e - np.abs(q[:, 0]) - R * np.hypot(q[:, 1], q[:, 2]) > h_min
        out = np.vstack([out, q[keep]])
    return out[:n]


def cost(model, states) -> list[tuple[str, float, float]]:
    """(what, wall s, CPU s) per state, medians."""

    def per_state(calls):
        wall, cpu = zip(*calls, strict=True)
        return statistics.median(wall), statistics.median(cpu)

    big = np.resize(states, (10_000, 6))
    rows = [
        ("one state per call", *per_state(
            median_time(lambda q=q: model.evaluate(q, OMEGA), 3) for q in states[:300])),
        ("one state per call, with Jacobian", *per_state(
            median_time(lambda q=q: model.evaluate(q, OMEGA, jacobian=True), 3)
            for q in states[:100])),
    ]  # fmt: skip
    for name, jac, rep in (("batch of 10 000, per state", False, 7),
                           ("batch of 10 000 with Jacobian, per state", True, 3)):  # fmt: skip
        w, c = median_time(lambda jac=jac: model.evaluate(big, OMEGA, jacobian=jac), rep)
        rows.append((name, w / len(big), c / len(big)))
    return rows


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--accuracy", type=int, default=0, metavar="N",
                   help="also the accuracy on N random Reynolds states per speed")  # fmt: skip
    p.add_argument("--workers", type=int, default=2, help="processes for the Reynolds states")
    args = p.parse_args(argv)
    spec = load_thrust_bearing(default_model_path())
    t0 = time.perf_counter()
    model = load(spec)
    model.evaluate(np.zeros(6), OMEGA)  # builds the interpolant's arrays
    t_load = time.perf_counter() - t0
    states = barrel_states(spec, 2000)
    print(f"load average (1 min) {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    a, b = np.ones((4, 29, 1)), np.ones((4, 29, 1))
    ref = median_time(lambda: [a + b for _ in range(1000)], 5)[1] / 1000
    print(f"reference: one numpy add of two (4, 29, 1) arrays: {ref * 1e6:.2f} µs CPU "
          "(how fast this machine runs numpy calls right now)")  # fmt: skip
    print(f"{'similarity force model, 3600 rpm':44s} {'wall':>10s} {'CPU':>10s}")
    print(f"{'load the shipped tables (first evaluation)':44s} {t_load * 1e3:7.1f} ms")
    for name, wall, cpu in cost(model, states):
        print(f"{name:44s} {wall * 1e6:7.2f} µs {cpu * 1e6:7.2f} µs")
    print(f"load average (1 min) {os.getloadavg()[0]:.2f}")
    if args.accuracy:
        from solver.forces.report import accuracy, reynolds_test_set

        for rpm in (3600, 3000):
            ts = reynolds_test_set(spec, rpm * math.pi / 30, args.accuracy, 20261216 + rpm,
                                   workers=args.workers)  # fmt: skip
            a = accuracy(model, ts)
            pct = lambda v: " ".join(f"{x * 100:9.2e}" for x in v)  # noqa: E731
            print(f"\naccuracy at {rpm} rpm: {a.n_scored} states scored, {a.n_flagged} flagged "
                  f"by the model where Reynolds is ok; % of each output's range "
                  f"(F_y M_x M_z)")  # fmt: skip
            print(f"  median          {pct(a.median)}\n  95th pct        {pct(a.p95)}")
            print(f"  max             {pct(a.max)}")
            print(f"  |y| > 130 µm ({a.n_ends}): median {pct(a.median_ends)}, "
                  f"95th {pct(a.p95_ends)}")  # fmt: skip


if __name__ == "__main__":
    main()
