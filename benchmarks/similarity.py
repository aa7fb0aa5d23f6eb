"""Benchmark of the ``similarity`` force model (issue 10): ``python benchmarks/similarity.py``.

Prints medians (wall clock and this thread's CPU time) on one core: one state per call,
batches of 10 000 states (forces, and forces with the analytic Jacobian) on both evaluation
paths (the compiled kernel, :mod:`solver.forces._similarity_kernel`, and numpy, the
fallback while the kernel compiles: ``solver.forces.similarity.use_compiled``), the time to
load the shipped tables, the kernel's cold compile and cached load (each in a fresh process
with its own numba cache directory), and the machine's load (``os.getloadavg``: on a shared
machine the wall times scale with it; the CPU times much less). With ``--accuracy N`` also
the accuracy against the Reynolds solver on N independent random barrel states
(``solver.forces.report``: errors relative to each output's range over the set;
``|y| > 130 µm`` separately) at 3600 and 3000 rpm.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from solver.forces import similarity as sim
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
    """(what, wall s, CPU s) per state: medians (single calls: of 3 calls per state, then
    the median and 95th percentile over the states)."""

    big = np.resize(states, (10_000, 6))
    single = np.array([median_time(lambda q=q: model.evaluate(q, OMEGA), 3)
                       for q in states[:300]])  # fmt: skip
    single_jac = np.array([median_time(lambda q=q: model.evaluate(q, OMEGA, jacobian=True), 3)
                           for q in states[:100]])  # fmt: skip
    rows = [
        ("one state per call", *np.median(single, axis=0)),
        ("  95th percentile over the states", *np.percentile(single, 95, axis=0)),
        ("one state per call, with Jacobian", *np.median(single_jac, axis=0)),
        ("  95th percentile over the states", *np.percentile(single_jac, 95, axis=0)),
    ]
    for name, jac, rep in (("batch of 10 000, per state", False, 7),
                           ("batch of 10 000 with Jacobian, per state", True, 3)):  # fmt: skip
        w, c = median_time(lambda jac=jac: model.evaluate(big, OMEGA, jacobian=jac), rep)
        rows.append((name, w / len(big), c / len(big)))
    return rows


_COMPILE = """
import time
t0, c0 = time.perf_counter(), time.process_time()
from solver.forces import similarity
t1, c1 = time.perf_counter(), time.process_time()
similarity.precompile()
print(time.perf_counter() - t1, time.process_time() - c1)
"""


def compile_times() -> list[tuple[str, float, float]]:
    """(what, wall s, CPU s) of the kernel's first compile and of its load from the cache,
    each in a fresh interpreter sharing a new, empty numba cache directory."""
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for what in ("kernel: cold compile (empty cache)", "kernel: load from numba's cache"):
            out = subprocess.run([sys.executable, "-c", _COMPILE], env=env, check=True,
                                 capture_output=True, text=True).stdout.split()  # fmt: skip
            rows.append((what, float(out[0]), float(out[1])))
    return rows


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--accuracy", type=int, default=0, metavar="N",
                   help="also the accuracy on N random Reynolds states per speed")  # fmt: skip
    p.add_argument("--workers", type=int, default=2, help="processes for the Reynolds states")
    args = p.parse_args(argv)
    spec = load_thrust_bearing(default_model_path())
    print(f"load average (1 min) {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    compiled = compile_times()
    sim.use_compiled(False)
    t0 = time.perf_counter()
    model = load(spec)
    model.evaluate(np.zeros(6), OMEGA)  # builds the interpolant's arrays
    t_load = time.perf_counter() - t0
    states = barrel_states(spec, 2000)
    a, b = np.ones((4, 29, 1)), np.ones((4, 29, 1))
    ref = median_time(lambda: [a + b for _ in range(1000)], 5)[1] / 1000
    print(f"reference: one numpy add of two (4, 29, 1) arrays: {ref * 1e6:.2f} µs CPU "
          "(how fast this machine runs numpy calls right now)")  # fmt: skip
    print(f"{'load the shipped tables (first evaluation)':44s} {t_load * 1e3:8.1f} ms")
    for name, wall, cpu in compiled:
        print(f"{name:44s} {wall * 1e3:8.1f} ms {cpu * 1e3:8.1f} ms CPU")
    sim.precompile()
    table = {}
    for path in ("compiled", "numpy"):
        sim.use_compiled(path == "compiled")
        model.evaluate(np.zeros(6), OMEGA)
        for name, wall, cpu in cost(model, states):
            table.setdefault(name, {})[path] = (float(wall), float(cpu))
    sim.use_compiled(None)
    print(f"\n{'similarity force model, 3600 rpm, per state':44s} {'compiled':>21s} "
          f"{'numpy':>21s}")  # fmt: skip
    print(f"{'':44s} {'wall':>10s} {'CPU':>10s} {'wall':>10s} {'CPU':>10s}")
    for name, by in table.items():
        cells = " ".join(f"{by[p][0] * 1e6:7.2f} µs {by[p][1] * 1e6:7.2f} µs"
                         for p in ("compiled", "numpy"))  # fmt: skip
        print(f"{name:44s} {cells}")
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
