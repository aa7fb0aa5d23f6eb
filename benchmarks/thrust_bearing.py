"""Benchmark of the thrust-bearing solver (issue 3): ``python benchmarks/thrust_bearing.py``.

Prints medians on one core (BLAS pinned to one thread inside the kernels): one pad solve
(factor + solve), one LCP, one bearing evaluation (29 pads in tilt equilibrium; static and
with velocities), one 3x3 linearization (exact sensitivities and the 13-evaluation central
differences), one static equilibrium, the -200..+50 kN curve (26 points with K and C), a
smooth trajectory evaluated state by state (cold, and warm-started from the previous
state), and the cold batched throughput (states/s) of random states of the feasible barrel
on 1 and 2 processes (issue 10 targets: >= 300 states/s on 2 processes, <= 3 ms per warm
trajectory state; the 2-process pool is kept between calls, its first call is shown
apart; the warm state's time outside the Newton kernel, the Python around it, is shown
too). The load average is printed with the figures: the machines are shared,
so the per-state rows also give CPU time (``time.process_time``), the figure least disturbed
by other jobs; "2 x 1-core CPU rate" is what 2 dataset workers reach on 2 free cores.
The numpy path (:mod:`solver._jit`, used while the kernels compile) is timed too.

``python benchmarks/thrust_bearing.py --compile`` adds the kernels' compile time into a
fresh numba cache (``python -m solver._jit warm`` in a subprocess) and the load time from
the warm cache in a new process (CPU seconds of the subprocesses).
"""

from __future__ import annotations

import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from solver import _jit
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


def per_state(spec, states, warm: bool) -> tuple[float, float]:
    """(median wall seconds, mean CPU seconds) per state of one evaluate() per state along
    ``states`` (the first two states excluded)."""
    ts, r = [], None
    for k, s in enumerate(states):
        if k == 2:
            c0 = time.process_time()
        t0 = time.perf_counter()
        r = evaluate(spec, s, OMEGA, warm=r.warm if (warm and r is not None) else None)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts[2:]), (time.process_time() - c0) / (len(states) - 2)


def outside_kernel(spec, states) -> float:
    """Mean wall seconds per warm-started state spent outside the Newton kernel (the
    Python around it, issue 10): the kernel is timed through a wrapper for one pass."""
    per_state(spec, states[:3], True)  # the kernels are loaded before the wrapper goes in
    kernel, spent = padmod._newton_kernel, [0.0]

    def timed(*args):
        t0 = time.perf_counter()
        out = kernel(*args)
        spent[0] += time.perf_counter() - t0
        return out

    padmod._newton_kernel = timed
    try:
        r = None
        t0 = time.perf_counter()
        for s in states:
            r = evaluate(spec, s, OMEGA, warm=None if r is None else r.warm)
        total = time.perf_counter() - t0
    finally:
        padmod._newton_kernel = kernel
    return (total - spent[0]) / len(states)


def cpu_rate(fn, n: int, repeat: int = 3) -> float:
    """States per CPU second of ``fn`` (n states), best of ``repeat``."""
    fn()
    best = math.inf
    for _ in range(repeat):
        c0 = time.process_time()
        fn()
        best = min(best, time.process_time() - c0)
    return n / best


def _child_cpu(args, env) -> float:
    """CPU seconds (user + system) of one subprocess run."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(args, env=env, check=True, capture_output=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def compile_times() -> tuple[float, float]:
    """(CPU s to compile every kernel into a fresh cache, CPU s of a new process's first
    evaluation loading them; the interpreter start and imports are measured apart and
    subtracted)."""
    code = ("from solver.paths import default_model_path\n"
            "from solver.thrust import evaluate, load_thrust_bearing\n"
            "spec = load_thrust_bearing(default_model_path())\n")  # fmt: skip
    with tempfile.TemporaryDirectory() as d:
        env = {k: v for k, v in os.environ.items() if k != _jit.ENV} | {"NUMBA_CACHE_DIR": d}
        base = _child_cpu([sys.executable, "-c", code + "import numba"], env)
        cold = _child_cpu([sys.executable, "-m", "solver._jit", "warm", "--quiet"], env)
        first = code + "evaluate(spec, [1e-5, 5e-5, 0, 0.01, 0, 0], 376.99)\n"
        cached = _child_cpu([sys.executable, "-c", first], env) - base
    return cold, cached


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
    for label, warm in (("cold", False), ("warm-started", True)):
        runs = [per_state(spec, traj, warm=warm) for _ in range(3)]
        rows.append((f"trajectory state, {label} evaluate", statistics.median(r[0] for r in runs)))
        rows.append((f"trajectory state, {label} evaluate, CPU", min(r[1] for r in runs)))
    rows.append(("  warm-started: outside the Newton kernel (best of 3)",
                 min(outside_kernel(spec, traj) for _ in range(3))))  # fmt: skip
    _jit.set_mode("numpy")
    rows.append(("numpy path: bearing evaluation, with velocities",
                 median_time(lambda: evaluate(spec, states[7], OMEGA), 10)))  # fmt: skip
    rows.append(("numpy path: trajectory state, warm-started, CPU",
                 per_state(spec, traj[:20], warm=True)[1]))  # fmt: skip
    _jit.set_mode(None)
    t1 = median_time(lambda: evaluate_many(spec, states, OMEGA), 3, 1)
    c1 = cpu_rate(lambda: evaluate_many(spec, states, OMEGA), n)
    t0 = time.perf_counter()
    evaluate_many(spec, states, OMEGA, workers=2)  # starts the pool (kept for later calls)
    t2_first = time.perf_counter() - t0
    t2 = median_time(lambda: evaluate_many(spec, states, OMEGA, workers=2), 3, 0)

    width = max(len(r[0]) for r in rows)
    print(f"thrust-bearing benchmark ({spec.n_pads} pads, grid "
          f"{spec.grid.n_radial}x{spec.grid.n_circumferential} per pad), medians")  # fmt: skip
    for name, t in rows:
        print(f"  {name:<{width}}  {t * 1e3:10.3f} ms")
    print(f"  {'batched barrel states, 1 process':<{width}}  {n / t1:10.1f} states/s")
    print(f"  {'batched barrel states, 1 process, per CPU second':<{width}}  {c1:10.1f} states/s")
    print(
        f"  {'  2 x 1-core CPU rate (2 workers, 2 free cores)':<{width}}  {2 * c1:10.1f} states/s"
    )
    print(f"  {'batched barrel states, 2 processes':<{width}}  {n / t2:10.1f} states/s")
    print(f"  {'  first call, pool start included':<{width}}  {n / t2_first:10.1f} states/s")
    if "--compile" in sys.argv[1:]:
        cold, cached = compile_times()
        print(f"  {'kernels: compile into a fresh cache, CPU':<{width}}  {cold:10.1f} s")
        print(f"  {'kernels: first evaluation from the cache, CPU':<{width}}  {cached:10.2f} s")
    print(f"  load average (1, 5, 15 min): {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
