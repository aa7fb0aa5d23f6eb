"""Accuracy and cost of the force models against the Reynolds solver (issue 10).

- **accuracy** on an independent uniform-random test set in the barrel (SPEC §7): the error
  of each output ``(F_y, M_x, M_z)`` relative to that output's range over the set; median,
  95th percentile and maximum, for the whole barrel and for ``|y| > 130 µm`` (where the
  reference's ANN degraded); states a model flags are counted, not scored;
- **cost** per state: one state at a time (median of single calls) and in batches;
- **statics**: the S-curve y(F_s) from ``−200`` to ``+50 kN`` at zero tilt and at a tilt of
  1e-4 rad, and the axial natural frequency from each model's ``K_yy``, ``C_yy`` with the
  rotor's mass, against the same quantities computed with Reynolds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from solver.forces.base import ForceModel, fd_jacobian, fd_steps
from solver.forces.statics import axial_equilibrium

Y_ENDS_M = 130e-6  # the reference's ANN degraded beyond |y| = 130 µm
OUTPUTS = ("F_y", "M_x", "M_z")


@dataclass(frozen=True)
class TestSet:
    """States (N, 6) at one speed with their Reynolds forces (N, 3) and ok flags."""

    states: np.ndarray
    speed_rad_s: float
    forces: np.ndarray
    ok: np.ndarray
    seed: int | None = None
    seconds: float = 0.0


def reynolds_test_set(spec, speed_rad_s: float, n: int, seed: int, *, workers: int = 1) -> TestSet:
    """An independent uniform-random design in the barrel (``solver.doe``) and its Reynolds
    forces (``evaluate_many``)."""
    from solver.doe.designs import DesignSpace, build_design
    from solver.thrust import evaluate_many

    pts = build_design(f"random:{int(n)}", DesignSpace.of(spec, speed_rad_s), seed)
    t0 = time.perf_counter()
    b = evaluate_many(spec, pts.states, speed_rad_s, workers=workers)
    return TestSet(pts.states, float(speed_rad_s), b.forces, ~b.failed, seed,
                   time.perf_counter() - t0)  # fmt: skip


@dataclass(frozen=True)
class Accuracy:
    """Relative errors of one model on a test set; arrays (3,) over (F_y, M_x, M_z)."""

    model: str
    n_scored: int
    n_flagged: int
    median: np.ndarray
    p95: np.ndarray
    max: np.ndarray
    median_ends: np.ndarray
    p95_ends: np.ndarray
    n_ends: int
    errors: np.ndarray = field(repr=False)  # (n_scored, 3) relative errors
    states: np.ndarray = field(repr=False)  # (n_scored, 6)


def accuracy(model: ForceModel, ts: TestSet) -> Accuracy:
    fb = model.evaluate(ts.states, ts.speed_rad_s)
    use = ts.ok & fb.ok & np.all(np.isfinite(fb.forces), axis=1)
    ref = ts.forces[ts.ok]
    span = ref.max(axis=0) - ref.min(axis=0)
    err = np.abs(fb.forces[use] - ts.forces[use]) / np.where(span > 0, span, 1.0)
    ends = np.abs(ts.states[use, 0]) > Y_ENDS_M
    pct = lambda a, q: np.percentile(a, q, axis=0) if len(a) else np.full(3, np.nan)  # noqa: E731
    return Accuracy(
        model.name, int(use.sum()), int((ts.ok & ~fb.ok).sum()),
        pct(err, 50), pct(err, 95), err.max(axis=0) if len(err) else np.full(3, np.nan),
        pct(err[ends], 50), pct(err[ends], 95), int(ends.sum()), err, ts.states[use],
    )  # fmt: skip


def cost_per_state(
    model: ForceModel,
    states: np.ndarray,
    speed_rad_s: float,
    *,
    n_single: int = 200,
    batch: int = 10_000,
    repeat: int = 3,
) -> tuple[float, float]:
    """Median seconds per state: one state per call, and in batches of ``batch``."""
    singles = []
    for q in states[: min(n_single, len(states))]:
        t0 = time.perf_counter()
        model.evaluate(q, speed_rad_s)
        singles.append(time.perf_counter() - t0)
    big = np.resize(states, (batch, 6))
    per = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        model.evaluate(big, speed_rad_s)
        per.append((time.perf_counter() - t0) / batch)
    return float(np.median(singles)), float(np.median(per))


@dataclass(frozen=True)
class StaticCurve:
    """Equilibria y (m) and axial frequencies (Hz) versus static load (N) at a tilt."""

    model: str
    loads_n: np.ndarray
    theta_rad: float
    y_m: np.ndarray
    axial_frequency_hz: np.ndarray


def static_curve(
    model: ForceModel, spec, speed_rad_s: float, loads_n, mass_kg: float, theta_rad: float = 0.0
) -> StaticCurve:
    from solver.thrust.equilibrium import axial_frequency

    ys, fs = [], []
    steps = fd_steps(spec.collar_outer_radius_m)
    for load in np.asarray(loads_n, float):
        e = axial_equilibrium(model, spec, load, speed_rad_s, theta_rad, 0.0)
        ys.append(e.y_m)
        q = np.array([e.y_m, theta_rad, 0.0, 0.0, 0.0, 0.0])
        if not np.isfinite(e.y_m):
            fs.append(np.nan)
            continue
        if getattr(model, "analytic_jacobian", False):
            J = model.evaluate(q, speed_rad_s, jacobian=True).jacobian[0]
        else:
            J = fd_jacobian(model, q, speed_rad_s, steps)[0][0]
        fs.append(axial_frequency(-J[0, 0], -J[0, 3], mass_kg)[0])
    return StaticCurve(model.name, np.asarray(loads_n, float), theta_rad, np.array(ys),
                       np.array(fs))  # fmt: skip
