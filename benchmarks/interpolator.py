"""Benchmark of the ``interpolator`` force model (issue 10): ``python benchmarks/interpolator.py``.

Prints the median cost per state (single states, batches of 10 000; forces only and with
the Jacobian) for each damping mode (``state``, ``load-path``, ``off``), wall and process CPU
time, with the load average before and after. Options:

- ``--numpy``: also the numpy path (``use_compiled(False)``: the fallback while the compiled
  kernel is not loaded yet; slow single states, about a minute more);

- ``--accuracy N``: errors against Reynolds (relative to each output's range over the set;
  median / 95th percentile, all states and ``|y| > 130 µm``) on independent uniform-random
  sets of N states: the whole barrel (y uniform, the tilt uniform over the barrel's disc at
  that y) and the design space of the other surrogates (``solver.doe``: |θ|, |ψ| ≤ 2e-4 rad
  cut by the barrel); each static (zero rates) and with uniform-random rates in their
  ranges (the full model with the tabulated squeeze response, ``state``, and with the
  reference's C(y), ``load-path``);
- ``--statics``: the S-curve y(F_s) at −200 … +50 kN, tilt 0 and 1e-4 rad, and the axial
  frequency from K_yy, C_yy with the rotor mass, against Reynolds (both damping modes).

Reynolds states go through ``evaluate_many(..., workers=--workers)``.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

from solver.forces import ReynoldsForceModel
from solver.forces import interpolator as interp
from solver.forces.interpolator import load
from solver.forces.report import TestSet, accuracy, static_curve
from solver.paths import default_model_path
from solver.thrust import evaluate_many, load_thrust_bearing

OMEGA = 3600 * 2 * math.pi / 60


def median_time(fn, repeat: int, warmup: int = 3) -> tuple[float, float]:
    """Median wall-clock and process-CPU seconds of ``fn()`` (on shared cores the CPU time
    is the work; the wall time adds the waiting for a core)."""
    for _ in range(warmup):
        fn()
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - t0)
    return statistics.median(wall), statistics.median(cpu)


def cost(model, q: np.ndarray, jacobian: bool) -> tuple[float, float, float, float]:
    """Median seconds per state (wall, CPU): single states (200 of them, 20 calls each:
    the process clock ticks too coarsely for one call), and the batch ``q`` (7 calls)."""
    singles = []
    for s in q[:200]:

        def twenty(s=s):
            for _ in range(20):
                model.evaluate(s, OMEGA, jacobian=jacobian)

        singles.append(median_time(twenty, 3, 1))
    one_wall = statistics.median(w for w, _ in singles) / 20
    one_cpu = statistics.median(c for _, c in singles) / 20
    bw, bc = median_time(lambda: model.evaluate(q, OMEGA, jacobian=jacobian), 7)
    return one_wall, one_cpu, bw / len(q), bc / len(q)


def barrel_states(spec, model, n: int, rng, *, rates: bool) -> np.ndarray:
    """Uniform random states in the barrel (inside the model's grid: a volume-uniform tilt
    over the disc φ ≤ ρ(y)), rates uniform in their ranges (or zero)."""
    g = model.grid
    y = rng.uniform(-g.y_max_m, g.y_max_m, n)
    phi = g.tilt_radius_rad(y) * np.sqrt(rng.uniform(0, 1, n))
    al = rng.uniform(0, 2 * np.pi, n)
    q = np.zeros((n, 6))
    q[:, 0], q[:, 1], q[:, 2] = y, phi * np.cos(al), phi * np.sin(al)
    if rates:
        d = model.domain
        q[:, 3] = rng.uniform(-d.ydot_max_m_s, d.ydot_max_m_s, n)
        q[:, 4:] = rng.uniform(-d.tilt_rate_max_rad_s, d.tilt_rate_max_rad_s, (n, 2))
    return q


def design_states(spec, n: int, seed: int, *, rates: bool) -> np.ndarray:
    from solver.doe.designs import DesignSpace, build_design

    q = build_design(f"random:{int(n)}", DesignSpace.of(spec, OMEGA), seed).states.copy()
    if not rates:
        q[:, 3:] = 0.0
    return q


def test_set(spec, q, workers: int) -> TestSet:
    t0 = time.perf_counter()
    b = evaluate_many(spec, q, OMEGA, workers=workers)
    return TestSet(q, OMEGA, b.forces, ~b.failed, None, time.perf_counter() - t0)


def print_accuracy(spec, model, n: int, seed: int, workers: int) -> None:
    rng = np.random.default_rng(seed)
    sets = {
        "barrel, static": barrel_states(spec, model, n, rng, rates=False),
        "barrel, with rates": barrel_states(spec, model, n, rng, rates=True),
        "design space, static": design_states(spec, n, seed + 1, rates=False),
        "design space, with rates": design_states(spec, n, seed + 1, rates=True),
    }
    print(f"\naccuracy: error / range of the output over the set, % (N = {n} per set, "
          f"seed {seed}); Reynolds-failed states not scored")  # fmt: skip
    print(f"{'set, damping':36s} {'scored':>6s} {'flag':>4s} | {'median F_y  M_x  M_z':>22s} | "
          f"{'p95 F_y  M_x  M_z':>22s} | {'|y|>130µm med':>20s} | {'p95':>20s}")  # fmt: skip
    for label, q in sets.items():
        ts = test_set(spec, q, workers)
        modes = ("state", "load-path", "off") if "rates" in label else ("state",)
        for mode in modes:
            a = accuracy(model.with_damping(mode), ts)
            f = lambda v: " ".join(f"{100 * x:6.3f}" for x in v)  # noqa: E731
            name = f"{label}{', ' + mode if len(modes) > 1 else ''}"
            print(f"{name:36s} {a.n_scored:6d} {a.n_flagged:4d} | {f(a.median)} | "
                  f"{f(a.p95)} | {f(a.median_ends)} | {f(a.p95_ends)}   (Reynolds "
                  f"{ts.seconds:.0f} s, {a.n_ends} at the ends)")  # fmt: skip


def print_statics(spec, model, mass: float) -> None:
    loads = np.linspace(-200e3, 50e3, 11)
    print(
        "\nS-curve and axial frequency (interpolator, damping state, vs Reynolds; last "
        "column: the frequency with the load-path C(y))"
    )
    lp = model.with_damping("load-path")
    print(f"{'tilt rad':>8s} {'F_s kN':>7s} | {'y_R µm':>8s} {'y_I µm':>8s} {'Δy µm':>7s} | "
          f"{'f_R Hz':>7s} {'f_I Hz':>7s} {'Δf %':>6s} | {'load-path Δf %':>14s}")  # fmt: skip
    for tilt in (0.0, 1e-4):
        r = static_curve(ReynoldsForceModel(spec), spec, OMEGA, loads, mass, tilt)
        i = static_curve(model, spec, OMEGA, loads, mass, tilt)
        c = static_curve(lp, spec, OMEGA, loads, mass, tilt)
        for k, f in enumerate(loads):
            fr = r.axial_frequency_hz[k]
            print(
                f"{tilt:8.0e} {f / 1e3:7.0f} | {r.y_m[k] * 1e6:8.2f} {i.y_m[k] * 1e6:8.2f} "
                f"{(i.y_m[k] - r.y_m[k]) * 1e6:7.3f} | {fr:7.2f} "
                f"{i.axial_frequency_hz[k]:7.2f} {100 * (i.axial_frequency_hz[k] / fr - 1):6.2f}"
                f" | {100 * (c.axial_frequency_hz[k] / fr - 1):14.2f}"
            )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--path", default=None, help="interpolator npz (default: the shipped one)")
    p.add_argument("--accuracy", type=int, default=0, metavar="N")
    p.add_argument("--statics", action="store_true")
    p.add_argument("--numpy", action="store_true", help="also time the numpy path")
    p.add_argument("--seed", type=int, default=20261216)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args()
    spec = load_thrust_bearing(default_model_path())
    model = load(spec, args.path)
    rng = np.random.default_rng(0)
    q = barrel_states(spec, model, 10_000, rng, rates=True)
    print(
        f"interpolator: grid {model.grid.as_dict()['grid']} (NY NR NA), "
        f"{model.cells.nbytes / 1e6:.0f} MB of cell coefficients; rate tables "
        f"{model.rates.grid.as_dict()['grid']} x {model.rates.axis.n_levels} levels "
        f"({model.rates.data.nbytes / 1e6:.0f} MB); "
        f"load average {os.getloadavg()[0]:.2f} (cores: {os.cpu_count()})"
    )
    print(f"compiled kernel loaded (or compiled) in {interp.precompile():.2f} s")
    print(f"{'cost per state, µs (median)':48s} {'single wall/CPU':>16s} "
          f"{'batch 10k wall/CPU':>19s}")  # fmt: skip
    paths = (("compiled", True), ("numpy", False)) if args.numpy else (("compiled", True),)
    try:
        for label, m in (("forces, damping state", model),
                         ("forces, damping load-path", model.with_damping("load-path")),
                         ("forces, damping off", model.with_damping(False))):  # fmt: skip
            for jac in (False, True):
                for path, flag in paths:
                    interp.use_compiled(flag)
                    ow, oc, bw, bc = cost(m, q, jac)
                    name = f"{label}{' + Jacobian' if jac else ''}, {path}"
                    print(f"{name:48s} {ow * 1e6:7.1f} / {oc * 1e6:6.1f} "
                          f"{bw * 1e6:9.2f} / {bc * 1e6:6.2f}", flush=True)  # fmt: skip
    finally:
        interp.use_compiled(None)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    from solver.fe.assembly import assemble_structure
    from solver.model.rotor import load_rotor

    mass = assemble_structure(load_rotor(default_model_path())).total_mass_kg
    if args.accuracy:
        print_accuracy(spec, model, args.accuracy, args.seed, args.workers)
    if args.statics:
        print(f"\nrotor mass {mass:.0f} kg")
        print_statics(spec, model, mass)


if __name__ == "__main__":
    main()
