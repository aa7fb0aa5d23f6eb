"""The reference study's nonlinear cases (issue 11, item 10; SPEC §8), reproduced.

    python benchmarks/reference_cases.py [--duration-s 5.5] [--surrogate similarity]
                                         [--cases a,b,c,d,e] [--no-convergence] [--rk45]
                                         [--figures docs/figures] [--doc docs/reference_cases.md]

Each case runs 5.5 s simulated on CB-40 with ``etd4i`` (the default integrator) and a fast
surrogate of the Reynolds film (``similarity``, which covers every speed and load; case (c)
with the ``interpolator``, the model with the thrust-damping switch; case (b) also with the
``interpolator`` and the ``ann``), writes its figures into ``docs/figures/`` with the same
plotting functions as ``ssv simulate --plot`` (:func:`solver.plots.transient.plot_simulation`)
and compares its spectral peaks with what the linear model of the same force model predicts
at the same static load (the coupled system of :func:`solver.coupled.sweep.analyze_load`:
``ssv frf --load-kn`` and ``ssv unbalance --load-kn`` on that model):

- (a) 14 kN at 16 Hz axial, 0 kN static, unbalance;
- (b) 50 kN at 50 Hz axial, −200 kN static, unbalance: interpolator against ANN;
- (c) 7 kN at 30 Hz axial, 0 kN, unbalance, with and without thrust damping;
- (d) axial noise (5 kN RMS, 5–120 Hz, from 1 s) at +50, 0 and −200 kN, unbalance: H1 of
  the radial response at BRG3 (and of the collar's y) against the axial force;
- (e) radial noise (5 kN RMS on u and w) at node 10, 0 kN, unbalance: H1 at the journals.

Convergence (issue 11, item 3): every case again at half the step (``etd4i``: 5e-5 s), and
(``--rk45``) case (a) with ``rk45`` at rtol/atol and at half of both; the relative change of every
significant spectral peak (amplitude ≥ 1 % of the channel's largest; for noise runs the H1
magnitude at its two largest resonances) is tabulated. Each case's results are stored in
``--figures``/reference_cases.json (a rerun of some cases replaces theirs); the Markdown of
all stored cases goes between the ``<!-- tables -->`` markers of ``--doc``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from solver.collar import as_states
from solver.coupled import load_machine
from solver.coupled.sweep import analyze_load
from solver.coupled.system import coupled_system
from solver.fe.assembly import linear_system
from solver.forces import make_force_model
from solver.linear.harmonic import dynamic_stiffness, frf, steady_response, unbalance_force
from solver.paths import default_model_path
from solver.plots.transient import plot_frf_overlay, plot_simulation
from solver.reduction import craig_bampton, default_masters
from solver.transient import AxialSine, Noise, Unbalance, force_model_options, simulate
from solver.transient.analysis import analyse_record

ROOT = Path(__file__).resolve().parents[1]
NOISE_RMS_N = 5e3
NOISE_START_S = 1.0
PEAK_SHARE = 0.01  # peaks ≥ 1 % of the channel's largest enter the convergence table
SPECTRUM_CHANNELS = ("y_collar", "theta_collar", "u_brg3")
# the figures kept in docs/ (ssv simulate --plot writes the whole set)
DOC_FIGURES = {"collar", "orbits", "spectrum_y_collar", "spectrum_u_brg3", "spectrogram"}
DOC_FIGURES_NOISE = {"collar", "spectrum_u_brg3", "spectrogram"}


@dataclass(frozen=True)
class Case:
    key: str
    title: str
    load_n: float
    excitations: tuple
    model: str = "interpolator"
    damping: bool = True
    reduction: str = "cb:40"
    noise: str | None = None  # "axial" or a node: an H1 case
    sine_hz: float | None = None
    sine_n: float = 0.0


def cases(surrogate: str, c_surrogate: str = "interpolator") -> list[Case]:
    sine = lambda a, f: AxialSine(a, f, 0.5)  # noqa: E731 - SPEC §8: the sine starts at 0.5 s
    out = [
        Case("a", "(a) 14 kN at 16 Hz axial, 0 kN static, unbalance", 0.0,
             (Unbalance(), sine(14e3, 16.0)), surrogate, sine_hz=16.0, sine_n=14e3),
        Case("b", "(b) 50 kN at 50 Hz axial, -200 kN static, unbalance", -200e3,
             (Unbalance(), sine(50e3, 50.0)), surrogate, sine_hz=50.0, sine_n=50e3),
        Case("b_interpolator", "(b) idem, interpolator", -200e3,
             (Unbalance(), sine(50e3, 50.0)), "interpolator", sine_hz=50.0, sine_n=50e3),
        Case("b_ann", "(b) idem, ANN", -200e3, (Unbalance(), sine(50e3, 50.0)), "ann",
             sine_hz=50.0, sine_n=50e3),
        Case("c", "(c) 7 kN at 30 Hz axial, 0 kN, unbalance, thrust damping", 0.0,
             (Unbalance(), sine(7e3, 30.0)), c_surrogate, sine_hz=30.0, sine_n=7e3),
        Case("c_undamped", "(c) idem, no thrust damping", 0.0,
             (Unbalance(), sine(7e3, 30.0)), c_surrogate, damping=False, sine_hz=30.0,
             sine_n=7e3),
    ]  # fmt: skip
    for kn in (50, 0, -200):
        out.append(Case(f"d{kn:+d}".replace("+", "p").replace("-", "m"),
                        f"(d) axial noise {NOISE_RMS_N / 1e3:g} kN RMS at {kn:+d} kN, unbalance",
                        kn * 1e3, (Unbalance(), Noise(NOISE_RMS_N, NOISE_START_S)), surrogate,
                        noise="axial"))  # fmt: skip
    out.append(Case("e", f"(e) radial noise {NOISE_RMS_N / 1e3:g} kN RMS at node 10, 0 kN, "
                    "unbalance", 0.0,
                    (Unbalance(), Noise(NOISE_RMS_N, NOISE_START_S, station="10", seed=1)),
                    surrogate, reduction="cb:40+10", noise="10"))  # fmt: skip
    return out


def _operator(machine, reduction: str):
    """CB-40 (SPEC masters), or ``cb:40+NODE``: with that node's u, w as extra masters (a
    force on a non-master DOF is carried only by the fixed-interface modes)."""
    if "+" not in reduction:
        return reduction
    base, extra = reduction.split("+")
    op = linear_system(machine.rotor, machine.rotor.speed_rad_s)
    red = craig_bampton(op, default_masters(machine, extra=(extra,)), int(base[3:]))
    return red


class Linear:
    """The linear model at the case's static load with the run's force model: the coupled
    full model (equilibrium, film K and C by the model's Jacobian), its axial mode, the
    axial and radial FRFs, the unbalance response."""

    def __init__(self, machine, fm, load_n: float, damping: bool):
        lp = analyze_load(machine, load_n, force_model=fm, n_modes=16)
        self.point = lp
        lin = lp.linearization
        if not damping:
            lin = replace(lin, C=np.zeros_like(lin.C))
        self.sys = coupled_system(machine, lin)
        rotor = machine.rotor
        self.dofs = self.sys.dofs
        self.axial = machine.axial_dof
        W = rotor.speed_rad_s
        self.W = W
        F_unb = unbalance_force(self.sys.n_dof, rotor.unbalances, W)
        self.X_unb = steady_response(dynamic_stiffness(self.sys, W), F_unb)
        self.modes = lp.modes
        self.axial_hz = lp.axial_frequency_hz
        self.axial_h = lp.axial_h
        self.machine = machine

    def dof(self, channel: str) -> int:
        if channel == "y_collar":
            return self.axial
        if channel == "theta_collar":
            return self.machine.thrust_dofs[1]
        if channel == "psi_collar":
            return self.machine.thrust_dofs[2]
        comp, st = channel.split("_", 1)
        node = next(b.node for b in self.machine.rotor.bearings if b.name.lower() == st)
        return self.dofs.index(comp, node)

    def axial_frf(self, channels, f_hz) -> np.ndarray:
        return frf(self.sys, self.axial, [self.dof(c) for c in channels],
                   np.atleast_1d(f_hz)).H  # fmt: skip

    def frf_from(self, input_dof: int, channels, f_hz) -> np.ndarray:
        return frf(self.sys, input_dof, [self.dof(c) for c in channels], np.atleast_1d(f_hz)).H


@dataclass(frozen=True)
class StaticFilm:
    """Any model's film with its rate (damping) part switched off: ``F(y, θ, ψ, 0, 0, 0)``
    — what the interpolator's ``damping=False`` is (F = F_static), for a model without
    that option (``--c-surrogate similarity``). The Jacobian loses its rate columns."""

    base: object

    @property
    def name(self) -> str:
        return f"{self.base.name} (static part)"

    @property
    def analytic_jacobian(self) -> bool:
        return bool(getattr(self.base, "analytic_jacobian", False))

    def __getattr__(self, item):  # spec, domain, … of the base model
        return getattr(self.base, item)

    def evaluate(self, states, speed_rad_s, *, jacobian=False):
        q = as_states(states).copy()
        q[:, 3:] = 0.0
        fb = self.base.evaluate(q, speed_rad_s, jacobian=jacobian)
        if fb.jacobian is not None:
            J = fb.jacobian.copy()
            J[:, :, 3:] = 0.0
            fb = replace(fb, jacobian=J)
        return fb


def _model(name: str, machine, load_n: float, damping: bool = True):
    W = machine.rotor.speed_rad_s
    if not damping and name == "similarity":
        return StaticFilm(make_force_model(name, machine.thrust, speed_rad_s=W))
    opts = force_model_options(name, damping=damping)
    return make_force_model(name, machine.thrust, speed_rad_s=W, load_n=load_n, **opts)


def run_case(machine, case: Case, *, duration_s: float, max_step_s: float = 1e-4,
             method: str = "auto", rtol: float = 1e-6, atol_m: float = 1e-10):  # fmt: skip
    fm = _model(case.model, machine, case.load_n, case.damping)
    red = _operator(machine, case.reduction)
    clock, cpu = time.perf_counter(), time.process_time()
    res = simulate(machine, case.load_n, duration_s, force_model=fm, reduction=red,
                   excitations=case.excitations, method=method, max_step_s=max_step_s,
                   rtol=rtol, atol_m=atol_m,
                   metadata={"thrust_damping": case.damping, "case": case.key})  # fmt: skip
    res_time = (time.perf_counter() - clock, time.process_time() - cpu)
    return fm, res, res_time


def _peaks(an, channels=SPECTRUM_CHANNELS) -> dict[str, list[dict]]:
    out = {}
    for ch in channels:
        if ch not in an.spectra:
            continue
        rows = an.spectra[ch].rows()
        top = max((r["amplitude"] for r in rows), default=0.0)
        out[ch] = [r for r in rows if r["amplitude"] >= PEAK_SHARE * top and r["freq_hz"] > 0.5]
    return out


def _frf_at(an, channel: str, f_hz: float) -> tuple[float, float]:
    """|H1| of ``channel`` at the estimate's largest value within ±3 Hz of ``f_hz``."""
    F = an.frf
    k = an.frf_outputs.index(channel)
    sel = np.flatnonzero(np.abs(F.freq_hz - f_hz) <= 3.0)
    j = sel[np.argmax(np.abs(F.h[k, sel]))]
    return float(F.freq_hz[j]), float(np.abs(F.h[k, j]))


def _frf_peak(an, channel: str, lo: float, hi: float) -> tuple[float, float]:
    F = an.frf
    k = an.frf_outputs.index(channel)
    sel = np.flatnonzero((F.freq_hz >= lo) & (F.freq_hz <= hi))
    j = sel[np.argmax(np.abs(F.h[k, sel]))]
    return float(F.freq_hz[j]), float(np.abs(F.h[k, j]))


def compare(an_ref, an_half, case: Case, lin: Linear) -> list[dict]:
    """Relative change of each significant peak (or FRF resonance) under halving."""
    rows = []
    if case.noise is None:
        half = _peaks(an_half)
        for ch, peaks in _peaks(an_ref).items():
            for p in peaks:
                q = min(half.get(ch, []), key=lambda r: abs(r["freq_hz"] - p["freq_hz"]),
                        default=None)  # fmt: skip
                if q is None or abs(q["freq_hz"] - p["freq_hz"]) > 0.5:
                    rows.append({"channel": ch, "label": p["label"], "freq_hz": p["freq_hz"],
                                 "amplitude": p["amplitude"], "d_amp": math.inf,
                                 "d_freq": math.inf})  # fmt: skip
                    continue
                rows.append({"channel": ch, "label": p["label"], "freq_hz": p["freq_hz"],
                             "amplitude": p["amplitude"],
                             "d_amp": abs(q["amplitude"] / p["amplitude"] - 1),
                             "d_freq": abs(q["freq_hz"] / p["freq_hz"] - 1)})  # fmt: skip
    else:
        chans = _noise_channels(case)
        for ch in chans:
            for lo, hi in _bands(an_ref, ch):
                f0, a0 = _frf_peak(an_ref, ch, lo, hi)
                f1, a1 = _frf_peak(an_half, ch, lo, hi)
                rows.append({"channel": ch, "label": f"H1 peak {lo:g}-{hi:g} Hz",
                             "freq_hz": f0, "amplitude": a0, "d_amp": abs(a1 / a0 - 1),
                             "d_freq": abs(f1 / f0 - 1)})  # fmt: skip
    return rows


def _noise_channels(case: Case) -> tuple[str, ...]:
    # radial noise: u against fu (the independent w noise on fw is another input)
    return ("u_brg3", "w_brg3", "y_collar") if case.noise == "axial" else (
        "u_brg1", "u_brg2", "u_brg3")  # fmt: skip


UNBALANCE_GAP_HZ = 4.0  # H1 bins this close to the running speed carry its line (leakage)


def _bands(an, ch, speed_hz: float = 60.0) -> list[tuple[float, float]]:
    """±3 Hz bands around the two largest local H1 maxima in 6–118 Hz, at least 8 Hz
    apart, away from the unbalance line (whose leakage biases H1 on a few averages)."""
    F = an.frf
    k = an.frf_outputs.index(ch)
    h = np.abs(F.h[k])
    f = F.freq_hz
    sel = np.flatnonzero((f >= 6) & (f <= 118) & (np.abs(f - speed_hz) > UNBALANCE_GAP_HZ))
    loc = [j for j in sel if 0 < j < f.size - 1 and h[j] >= h[j - 1] and h[j] >= h[j + 1]]
    picked: list[int] = []
    for j in sorted(loc, key=lambda j: -h[j]):
        if all(abs(f[j] - f[i]) >= 8.0 for i in picked):
            picked.append(j)
        if len(picked) == 2:
            break
    return [(float(f[j] - 3), float(f[j] + 3)) for j in sorted(picked)]


# ------------------------------------------------------------------ tables
def _fmt(v, unit):
    k = {"m": 1e6, "rad": 1e6}.get(unit, 1.0)
    return f"{v * k:.4g}"


def tonal_table(case: Case, an, lin: Linear) -> tuple[list[str], dict]:
    """Peaks of y, θ and u_brg3 against the linear predictions at the same frequencies."""
    lines = ["| channel | peak | f [Hz] | amplitude (run) | linear prediction | run / linear |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    f_w = case.sine_hz
    H = lin.axial_frf(SPECTRUM_CHANNELS, [f_w])[0]
    summary = {}
    for i, ch in enumerate(SPECTRUM_CHANNELS):
        unit = "µm" if ch[0] in "uwy" else "µrad"
        base = "m" if unit == "µm" else "rad"
        for p in _peaks(an).get(ch, [])[:12]:
            lab = p["label"]
            pred = None
            if lab == "axial":
                pred = case.sine_n * abs(H[i])
            elif lab == "unbalance":
                pred = abs(lin.X_unb[lin.dof(ch)])
            pr = "—" if pred is None else f"{_fmt(pred, base)} {unit}"
            ratio = "—" if pred is None else f"{p['amplitude'] / pred:.3f}"
            if pred is None and lab not in ("axial", "unbalance"):
                ratio = "linear: 0"
            lines.append(f"| {ch} | {lab} | {p['freq_hz']:.2f} | {_fmt(p['amplitude'], base)} "
                         f"{unit} | {pr} | {ratio} |")  # fmt: skip
            summary.setdefault(ch, []).append({**p, "linear": pred})
    return lines, summary


def noise_table(case: Case, an, lin: Linear) -> tuple[list[str], dict]:
    """H1 resonances of the run against the linear FRF's (frequency, |H|)."""
    lines = ["| response / input | H1 peak f [Hz] | \\|H1\\| [m/N] | coherence | linear peak f "
             "[Hz] | \\|H\\| linear at the peak | H1 / linear at the H1 bin |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    f = np.linspace(5, 120, 2301)
    inp = lin.axial if case.noise == "axial" else lin.dofs.index("u", int(case.noise))
    out = {}
    for ch in _noise_channels(case):
        Hl = np.abs(lin.frf_from(inp, [ch], f)[:, 0])
        for lo, hi in _bands(an, ch):
            f0, a0 = _frf_peak(an, ch, lo, hi)
            k = an.frf_outputs.index(ch)
            j = int(np.argmin(np.abs(an.frf.freq_hz - f0)))
            coh = float(an.frf.coherence[k, j])
            sel = (f >= lo - 2) & (f <= hi + 2)
            jl = np.flatnonzero(sel)[np.argmax(Hl[sel])]
            at_bin = float(np.abs(lin.frf_from(inp, [ch], [f0])[0, 0]))
            lines.append(f"| {ch} / {an.frf_input} | {f0:.1f} | {a0:.3e} | {coh:.2f} | "
                         f"{f[jl]:.2f} | {Hl[jl]:.3e} | {a0 / at_bin:.3f} |")  # fmt: skip
            out.setdefault(ch, []).append({"f_hz": f0, "h": a0, "coherence": coh,
                                           "f_linear_hz": float(f[jl]),
                                           "h_linear": float(Hl[jl])})  # fmt: skip
    return lines, out


def frf_figure(case: Case, an, lin: Linear, path: Path) -> None:
    ch = _noise_channels(case)[0]
    k = an.frf_outputs.index(ch)
    f = np.linspace(2, 130, 1281)
    inp = lin.axial if case.noise == "axial" else lin.dofs.index("u", int(case.noise))
    Hl = lin.frf_from(inp, [ch], f)[:, 0]
    plot_frf_overlay(an.frf.freq_hz, an.frf.h[k], an.frf.coherence[k],
                     [(f"linear ({case.model}, {case.load_n / 1e3:+g} kN)", f, Hl)], path,
                     title=f"{case.title}: {ch} / {an.frf_input}")  # fmt: skip


# ------------------------------------------------------------------ main
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--duration-s", type=float, default=5.5)
    ap.add_argument("--surrogate", default="similarity", choices=("similarity", "interpolator"))
    ap.add_argument("--c-surrogate", default="interpolator",
                    choices=("interpolator", "similarity"),
                    help="model of case (c); similarity's undamped twin is its static part "
                    "F(y, θ, ψ, 0, 0, 0)")  # fmt: skip
    ap.add_argument(
        "--cases",
        default="a,b,c,d,e",
        help="letters (a..e) or case keys (b_ann, c_undamped, dm200, ...)",
    )
    ap.add_argument("--no-convergence", action="store_true")
    ap.add_argument(
        "--rk45",
        action="store_true",
        help="case (a) also with rk45 at rtol/atol and at half of both",
    )
    ap.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "reference_cases.md")
    args = ap.parse_args()
    wanted = set(args.cases.split(","))
    machine = load_machine(default_model_path())
    args.figures.mkdir(parents=True, exist_ok=True)
    load = os.popen("uptime").read().strip()
    print(f"uptime: {load}")
    store = args.figures / "reference_cases.json"
    raw: dict = json.loads(store.read_text()) if store.exists() else {"cases": {}}
    all_cases = cases(args.surrogate, args.c_surrogate)
    for case in all_cases:
        if case.key not in wanted and case.key[0] not in wanted:
            continue
        print(f"\n== {case.title} [{case.model}]", flush=True)
        try:
            entry = run_entry(machine, case, args, load)
        except (OSError, ValueError) as exc:  # e.g. a surrogate file of another version
            print(f"   skipped: {exc}")
            continue
        raw["cases"][case.key] = entry
        store.write_text(json.dumps(raw, indent=1, default=float))
    text = render(raw, [c.key for c in all_cases])
    print("\n" + text)
    if args.doc.exists():
        doc = args.doc.read_text()
        new, n = re.subn(
            r"<!-- tables -->.*<!-- /tables -->",
            lambda m: f"<!-- tables -->\n{text}<!-- /tables -->",
            doc,
            flags=re.S,
        )
        if n:
            args.doc.write_text(new)
            print(f"updated {args.doc}")


CONV_HEAD = ["| case | method | halved | channel | peaks | largest relative Δ amplitude (peak) "
             "| largest relative Δ f |", "|---|---|---|---|---|---|---|"]  # fmt: skip
PERF_HEAD = ["| case | force model | status | wall s | CPU s | steps | force calls | uptime load "
             "(1 min) |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip


def render(raw: dict, order: list[str]) -> str:
    """The Markdown of every stored case, in the case order."""
    sections, conv, perf = [], list(CONV_HEAD), list(PERF_HEAD)
    for key in order:
        e = raw["cases"].get(key)
        if e is None:
            continue
        sections += e["section"]
        conv += e.get("conv", [])
        perf += e.get("perf", [])
    head = ["Generated by `python benchmarks/reference_cases.py` (5.5 s simulated each; raw "
            "numbers in `docs/figures/reference_cases.json`).", ""]  # fmt: skip
    return "\n".join(head + sections + ["#### Convergence", ""] + conv
                     + ["", "#### Cost of the runs", ""] + perf) + "\n"  # fmt: skip


def run_entry(machine, case: Case, args, load: str) -> dict:
    """Run one case (and its halved twins), write its figures, return its stored entry."""
    load1 = load.split("load average:")[-1].split(",")[0].strip()
    fm, res, (wall, cpu) = run_case(machine, case, duration_s=args.duration_s)
    c = res.counters
    print(f"   {res.status}: {res.message}  wall {wall:.1f} s, CPU {cpu:.1f} s", flush=True)
    perf = [f"| {case.key} | {case.model}{'' if case.damping else ' (no damping)'} etd4i | "
            f"{res.status} | {c['wall_s']:.1f} | {c['cpu_s']:.1f} | {c['steps']} | "
            f"{c['force_evaluations']} | {load1} |"]  # fmt: skip
    rec = res.record
    an = analyse_record(rec, t_start_s=1.5 if case.noise is None else None)
    figs = plot_simulation(rec, an, args.figures, prefix=f"case_{case.key}",
                           spectrum_channels=SPECTRUM_CHANNELS,
                           which=DOC_FIGURES_NOISE if case.noise else DOC_FIGURES)  # fmt: skip
    lin = Linear(machine, fm, case.load_n, case.damping)
    eq = res.equilibrium
    head = [f"### {case.title} — `{case.model}`, {case.reduction}", "",
            f"Status `{res.status}` ({res.message}). Linear model at {case.load_n / 1e3:+g} kN "
            f"({case.model}{'' if case.damping else ', film damping off'}): axial mode "
            f"{lin.axial_hz:.2f} Hz, h = {lin.axial_h:.3f}; static y = {eq.y_m * 1e6:.2f} µm, "
            f"θ = {eq.theta_rad * 1e6:.2f} µrad.", ""]  # fmt: skip
    y = rec.channel("y_collar")
    sel = rec.time_s >= an.t_start_s
    mf = rec.channel("min_film")[sel].min() if "min_film" in rec.channel_names else math.nan
    head += [f"Steady window from {an.t_start_s:g} s: y mean {y[sel].mean() * 1e6:.2f} µm "
             f"(shift from static {(y[sel].mean() - eq.y_m) * 1e6:+.2f} µm), peak-to-peak "
             f"{np.ptp(y[sel]) * 1e6:.2f} µm, minimum film {mf * 1e6:.2f} µm.", ""]  # fmt: skip
    if case.noise is None:
        body, summ = tonal_table(case, an, lin)
    else:
        body, summ = noise_table(case, an, lin)
        fp = args.figures / f"case_{case.key}_frf_vs_linear.png"
        frf_figure(case, an, lin, fp)
        figs.append(fp)
    section = head + body + ["", "Figures: " + ", ".join(
        f"[{p.stem.removeprefix('case_')}](figures/{p.name})" for p in figs), ""]  # fmt: skip
    entry = {"title": case.title, "model": case.model, "status": str(res.status),
             "message": res.message, "counters": dict(c), "axial_hz": lin.axial_hz,
             "axial_h": lin.axial_h, "peaks": summ, "figures": [p.name for p in figs],
             "uptime": load, "section": section, "perf": perf, "conv": []}  # fmt: skip
    if args.no_convergence:
        return entry
    conv: list[str] = []
    _, half, _ = run_case(machine, case, duration_s=args.duration_s, max_step_s=5e-5)
    an_h = analyse_record(half.record, t_start_s=an.t_start_s)
    rows = compare(an, an_h, case, lin)
    _conv_rows(conv, case, "etd4i", "h 1e-4 → 5e-5 s", rows)
    entry["convergence_etd4i"] = rows
    if case.key == "a" and args.rk45:
        _, r1, _ = run_case(machine, case, duration_s=args.duration_s, method="rk45")
        _, r2, _ = run_case(machine, case, duration_s=args.duration_s, method="rk45",
                            rtol=5e-7, atol_m=5e-11)  # fmt: skip
        a1 = analyse_record(r1.record, t_start_s=an.t_start_s)
        a2 = analyse_record(r2.record, t_start_s=an.t_start_s)
        rows = compare(a1, a2, case, lin)
        _conv_rows(conv, case, "rk45", "rtol 1e-6 → 5e-7, atol 1e-10 → 5e-11 m", rows)
        entry["convergence_rk45"] = rows
        rows = compare(an, a2, case, lin)
        _conv_rows(conv, case, "etd4i vs rk45", "etd4i 1e-4 s vs rk45 5e-7", rows)
        c1 = r1.counters
        perf.append(f"| a | {case.model} rk45 | {r1.status} | {c1['wall_s']:.1f} | "
                    f"{c1['cpu_s']:.1f} | {c1['steps']} | {c1['force_evaluations']} | "
                    f"{load1} |")  # fmt: skip
    entry["conv"] = conv
    return entry


def _conv_rows(conv, case, method, what, rows):
    """One row per channel: the number of compared peaks and the largest changes."""
    worst = max((max(r["d_amp"], r["d_freq"]) for r in rows), default=0.0)
    print(f"   convergence {method} ({what}): worst peak change {worst:.2e}", flush=True)
    for ch in dict.fromkeys(r["channel"] for r in rows):
        rs = [r for r in rows if r["channel"] == ch]
        ra = max(rs, key=lambda r: r["d_amp"])
        rf = max(rs, key=lambda r: r["d_freq"])
        conv.append(f"| {case.key} | {method} | {what} | {ch} | {len(rs)} | "
                    f"{ra['d_amp']:.1e} ({ra['label']}, {ra['freq_hz']:.1f} Hz) | "
                    f"{rf['d_freq']:.1e} |")  # fmt: skip


if __name__ == "__main__":
    main()
