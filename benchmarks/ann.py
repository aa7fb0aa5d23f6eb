"""Cost and accuracy of the ``ann`` collar-force model (SPEC §7.3, issue 10).

    python benchmarks/ann.py [--path NET.npz] [--repeats 7] [--accuracy TEST.npz] [--statics]

Cost: medians over ``--repeats`` timings of ``AnnForceModel.evaluate`` (the whole protocol
call: domain checks, learnt film, ForceBatch) for one state and for batches of 10 000
states, with and without the analytic Jacobian, and of the bare fused numpy forward pass of
one state; wall time and CPU time (``time.process_time``; the machines are shared).
Targets (issue 10): <= 50 µs per single state, <= 2 µs per state in batches of 10 000;
one state with the Jacobian (the implicit integrators' call, every other step) <= 60 µs
(the compiled kernel, :func:`solver.forces._ann_kernel.evaluate_states`, once numba's
cache is warm; ``--numpy`` times the numpy paths, the fallback). ``--baseline OLD.py``
times a copy of an earlier ``solver/forces/ann.py`` (its ``evaluate``) in the same run,
interleaved, for a before/after ratio on a shared machine.

Accuracy (``--accuracy``, an ``ssv dataset`` file of Reynolds states, e.g. the uniform
``random:N`` test set of docs/ann.md): per output, the error relative to that output's
range over the set's ok rows (the issue's metric; targets median <= 0.5 %, p95 <= 2 %),
and relative to the 5–95 percentile range (a scale set by typical states rather than by the
few wall-squeeze extremes), over the whole barrel and for |y| > 130 µm; and the absolute
errors at moderate states (|y| <= 100 µm, slow rates), the net's error floor; and the
film-failure flags against the dataset's statuses (Reynolds ``film_failure`` rows flagged,
missed, and ``ok`` rows flagged).

Statics (``--statics``): the S-curve y(F_s) and the axial frequency from −200 to +50 kN at
tilts 0 and 1e-4 rad (``solver.forces.report.static_curve``) against Reynolds, and the
damping at rest C_yy there against the Reynolds linearization (the axial frequency's
error is mostly C_yy's; ``ssv train --damping-at-rest``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from solver.cli.common import format_table  # noqa: E402
from solver.forces import ann  # noqa: E402
from solver.forces.ann import load  # noqa: E402
from solver.paths import default_model_path  # noqa: E402
from solver.thrust import load_thrust_bearing  # noqa: E402

BATCH = 10_000
SMALL = 8  # a small batch with the Jacobian (per-net reverse sweeps)
Y_ENDS_M = 130e-6  # the reference's weak zone: |y| beyond this


def _median_time(fn, number: int, repeats: int) -> tuple[float, float]:
    """Median wall and CPU seconds per call."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(number):
            fn()
        wall.append((time.perf_counter() - t0) / number)
        cpu.append((time.process_time() - c0) / number)
    return statistics.median(wall), statistics.median(cpu)


def states_in_domain(model, n: int, seed: int = 0) -> np.ndarray:
    """n uniform states inside the model's domain (rejection from its training box)."""
    rng = np.random.default_rng(seed)
    speed = model.x_lo[6] if model.speed_input else model.domain.speed_min_rad_s
    out = []
    while sum(len(o) for o in out) < n:
        q = rng.uniform(model.x_lo[:6], model.x_hi[:6], (4 * n, 6))
        out.append(q[model.check(q, speed)[0] == 0])
    return np.concatenate(out)[:n]


def ok_states(model, n: int, speed: float, seed: int = 0) -> np.ndarray:
    """n states inside the domain whose learnt film does not fail (the common case: a
    film failure costs a second, per-row pass)."""
    q = states_in_domain(model, 4 * n + 8, seed)
    return q[model.evaluate(q, speed).ok][:n]


def cost_rows(model, speed: float, repeats: int, baseline=None) -> list[list]:
    one = ok_states(model, 1, speed)
    small = ok_states(model, SMALL, speed, seed=2)
    batch = states_in_domain(model, BATCH, seed=1)
    f1 = model.coords.features(model._inputs(one, speed))[0]
    rows = []
    for label, fn, number, per in (
        ("fused numpy forward, 1 state", lambda: model.fused.forward(f1), 2000, 1),
        ("evaluate, 1 state", lambda: model.evaluate(one, speed), 2000, 1),
        (
            "evaluate + Jacobian, 1 state",
            lambda: model.evaluate(one, speed, jacobian=True),
            1000,
            1,
        ),
        (
            f"evaluate + Jacobian, batch of {SMALL}",
            lambda: model.evaluate(small, speed, jacobian=True),
            200,
            SMALL,
        ),
        (f"evaluate, batch of {BATCH}", lambda: model.evaluate(batch, speed), 3, BATCH),
        (
            f"evaluate + Jacobian, batch of {BATCH}",
            lambda: model.evaluate(batch, speed, jacobian=True),
            2,
            BATCH,
        ),
    ):
        t, c = _median_time(fn, number, repeats)
        rows.append([label, t * 1e6 / per, c * 1e6 / per, t * 1e3])
    if baseline is not None:  # the earlier implementation's evaluate, interleaved
        new, old = type(model).evaluate, baseline.AnnForceModel.evaluate
        times = {"new": ([], []), "baseline": ([], [])}
        for _ in range(repeats):
            for key, ev in (("new", new), ("baseline", old)):
                for k, jac in enumerate((False, True)):
                    c0 = time.process_time()
                    for _ in range(1000):
                        ev(model, one, speed, jacobian=jac)
                    times[key][k].append((time.process_time() - c0) * 1e3)
        for key, (f_only, with_j) in times.items():
            for label, ts in (("", f_only), (" + Jacobian", with_j)):
                c = statistics.median(ts)
                rows.append([f"{key} evaluate{label}, 1 state (interleaved)", float("nan"),
                             c, float("nan")])  # fmt: skip
    return rows


def load_baseline(path: Path):
    """An earlier copy of ``solver/forces/ann.py`` as a module (its ``evaluate`` runs on
    this model's nets: the methods it calls by name are the current ones)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("ann_baseline", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["ann_baseline"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def accuracy(model, test_path: Path, spec) -> tuple[list[list], dict]:
    """Error table rows and a JSON-able summary against a Reynolds test dataset."""
    from solver.doe.dataset import read_dataset

    ds = read_dataset(test_path, spec).training()
    speeds = np.unique(ds.speed_rad_s)
    F_ann = np.full_like(ds.forces, np.nan)
    flagged = 0
    for w in speeds:
        rows = ds.speed_rad_s == w
        fb = model.evaluate(ds.states[rows], float(w))
        F_ann[rows] = fb.forces
        flagged += int(np.count_nonzero(~fb.ok))
    ok = np.isfinite(F_ann).all(axis=1)
    F, A, q = ds.forces[ok], F_ann[ok], ds.states[ok]
    err = np.abs(A - F)
    scales = {
        "range": np.ptp(F, axis=0),
        "p5-p95": np.diff(np.percentile(F, [5, 95], axis=0), axis=0)[0],
    }
    ends = np.abs(q[:, 0]) > Y_ENDS_M
    table, summary = (
        [],
        {"rows": int(ok.sum()), "flagged_outside": flagged, "rows_ends": int(ends.sum())},
    )
    for sname, scale in scales.items():
        e = err / scale
        for subset, m in (("barrel", np.ones(len(e), bool)), ("|y|>130um", ends)):
            med = 100 * np.median(e[m], axis=0)
            p95 = 100 * np.percentile(e[m], 95, axis=0)
            mx = 100 * e[m].max(axis=0)
            for j, name in enumerate(("F_y", "M_x", "M_z")):
                table.append([sname, subset, name, int(m.sum()), med[j], p95[j], mx[j]])
            summary[f"{sname}/{subset}"] = {
                "median_pct": med.tolist(),
                "p95_pct": p95.tolist(),
                "max_pct": mx.tolist(),
            }
    # absolute errors at moderate states (|y| <= 100 µm, slow rates): the error floor
    central = (
        (np.abs(q[:, 0]) <= 100e-6)
        & (np.abs(q[:, 3]) <= 0.1)
        & (np.abs(q[:, 4:6]).max(axis=1) <= 0.075)
    )
    absolute = []
    for j, name in enumerate(("F_y (N)", "M_x (N m)", "M_z (N m)")):
        e = err[central, j]
        absolute.append([name, int(central.sum()), np.median(np.abs(F[central, j])),
                         np.median(e), np.percentile(e, 95), e.max()])  # fmt: skip
    summary["absolute_central"] = absolute
    # film failures: the learnt film against the solver's statuses
    from solver.forces.base import FILM, OK

    full = read_dataset(test_path, spec)
    fails, oks, flagged_fail, flagged_ok = 0, 0, 0, 0
    for w in np.unique(full.speed_rad_s):
        rows = full.speed_rad_s == w
        fb = model.evaluate(full.states[rows], float(w))
        ref = full.codes[rows]
        fails += int((ref == FILM).sum())
        oks += int((ref == OK).sum())
        flagged_fail += int(((ref == FILM) & (fb.codes == FILM)).sum())
        flagged_ok += int(((ref == OK) & (fb.codes == FILM)).sum())
    summary["film"] = {"reynolds_failures": fails, "flagged": flagged_fail,
                       "missed": fails - flagged_fail, "ok_rows": oks,
                       "ok_rows_flagged": flagged_ok}  # fmt: skip
    return table, summary


def statics(model, spec, model_dir: Path) -> list[list]:
    """S-curve and axial frequency rows (load, tilt, y Reynolds, Δy µm, f Reynolds, Δf %,
    C_yy Reynolds, ΔC_yy %): the damping at rest ``C_yy = −∂F_y/∂ẏ`` of the model at its
    equilibrium against ``solver.thrust.linearize`` at the Reynolds equilibrium."""
    from solver.coupled import load_machine
    from solver.fe.assembly import assemble_structure
    from solver.forces import ReynoldsForceModel
    from solver.forces.report import static_curve
    from solver.thrust import linearize

    machine = load_machine(model_dir)
    speed = machine.rotor.speed_rad_s
    mass = assemble_structure(machine.rotor).total_mass_kg
    loads = np.linspace(-200e3, 50e3, 11)
    out = []
    for tilt in (0.0, 1e-4):
        ref = static_curve(ReynoldsForceModel(spec), spec, speed, loads, mass, tilt)
        got = static_curve(model, spec, speed, loads, mass, tilt)
        for k, load_n in enumerate(loads):
            df = 100 * (got.axial_frequency_hz[k] / ref.axial_frequency_hz[k] - 1)
            dy = (got.y_m[k] - ref.y_m[k]) * 1e6
            c_ref = linearize(spec, ref.y_m[k], speed, tilt).C[0, 0]
            q = np.array([got.y_m[k], tilt, 0.0, 0.0, 0.0, 0.0])
            c_got = -model.evaluate(q, speed, jacobian=True).jacobian[0, 0, 3]
            out.append([load_n / 1e3, tilt, ref.y_m[k] * 1e6, dy, ref.axial_frequency_hz[k], df,
                        c_ref / 1e6, 100 * (c_got / c_ref - 1)])  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--path", type=Path, default=None, help="weights file (default: shipped)")
    p.add_argument("--model", type=Path, default=default_model_path())
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument(
        "--accuracy",
        type=Path,
        default=None,
        metavar="TEST.npz",
        help="an ssv dataset of Reynolds states to compare against",
    )
    p.add_argument("--no-cost", action="store_true", help="skip the timings")
    p.add_argument(
        "--baseline",
        type=Path,
        default=None,
        metavar="OLD.py",
        help="an earlier solver/forces/ann.py to time in the same run",
    )
    p.add_argument(
        "--statics", action="store_true", help="S-curve and axial frequency against Reynolds"
    )
    p.add_argument(
        "--numpy", action="store_true", help="time the numpy paths (the kernels' fallback)"
    )
    args = p.parse_args(argv)
    if args.numpy:
        ann.use_compiled(False)
    else:
        ann.precompile()  # compiled or loaded from numba's cache before the timings
    spec = load_thrust_bearing(args.model / "thrust_bearing.toml")
    model = load(spec, path=args.path)
    speed = model.domain.speed_min_rad_s
    arch = "; ".join(
        f"{name} {','.join(map(str, st.network.hidden))}"
        for name, st in zip(("line", "static", "rate"), model.stages, strict=True)
    )
    n_par = sum(st.network.n_parameters for st in model.stages)
    print(
        f"ann {arch} ({n_par} parameters), {model.output_transform} outputs; "
        f"load {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; "
        f"{'numpy paths' if args.numpy else 'compiled kernels'}"
    )
    if not args.no_cost:
        print(
            format_table(
                ["call", "µs per state (wall)", "µs per state (CPU)", "ms per call"],
                cost_rows(
                    model,
                    speed,
                    args.repeats,
                    None if args.baseline is None else load_baseline(args.baseline),
                ),
                floatfmt=".3g",
            )
        )
    if args.accuracy is not None:
        table, summary = accuracy(model, args.accuracy, spec)
        print(
            f"\naccuracy against {args.accuracy}: {summary['rows']} ok rows "
            f"({summary['rows_ends']} with |y| > 130 µm), {summary['flagged_outside']} "
            "flagged by the ann (outside its domain or a learnt film failure)"
        )
        print(
            format_table(
                ["error / scale", "subset", "output", "rows", "median %", "p95 %", "max %"],
                table,
                floatfmt=".3g",
            )
        )
        print("\nabsolute errors at moderate states (|y| <= 100 µm, |ydot| <= 0.1 m/s, tilt "
              "rates <= 0.075 rad/s)")  # fmt: skip
        print(format_table(["output", "rows", "median |F|", "median error", "p95 error",
                            "max error"], summary["absolute_central"], floatfmt=".3g"))  # fmt: skip
        fm = summary["film"]
        print(f"\nfilm failures: {fm['flagged']} of {fm['reynolds_failures']} Reynolds "
              f"film_failure rows flagged ({fm['missed']} missed); {fm['ok_rows_flagged']} of "
              f"{fm['ok_rows']} ok rows flagged")  # fmt: skip
    if args.statics:
        rows = statics(model, spec, args.model)
        print("\nS-curve and axial frequency against Reynolds")
        print(format_table(["load kN", "tilt rad", "y µm (Reynolds)", "Δy µm", "f Hz (Reynolds)",
                            "Δf %", "C_yy MN s/m (Reynolds)", "ΔC_yy %"], rows,
                           floatfmt=".3g"))  # fmt: skip
        dy = max(abs(r[3]) for r in rows)
        df = max(abs(r[5]) for r in rows)
        print(f"max |Δy| {dy:.2f} µm (target 2), max |Δf| {df:.2f} % (target 2)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
