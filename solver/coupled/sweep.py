"""Analyses versus static axial load: equilibrium, linearization, coupled modes (SPEC §4).

:func:`analyze_load` gives one load point; :func:`load_sweep` runs the continuation from
the load nearest zero outward (toward −200 kN and toward +50 kN, each step starting from
the last), tracks the first modes by MAC along the load axis (the sensitivity map:
frequency vs load; the stability map: h vs load), identifies the axial mode (largest axial
participation) and computes the axial and tilt response of the collar to the residual
unbalance at the operating speed.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from solver.coupled.equilibrium import (
    CoupledEquilibrium,
    HingedContext,
    coupled_equilibrium,
    hinged_context,
)
from solver.coupled.machine import Machine
from solver.coupled.system import bearing_linearization, coupled_system
from solver.fe.assembly import LinearSystem
from solver.forces.base import ForceModel
from solver.forces.reynolds import ReynoldsForceModel
from solver.linear.harmonic import dynamic_stiffness, steady_response, unbalance_force
from solver.linear.mac import take_tracked, track
from solver.linear.modal import ModalResult, classify_direction, modal_analysis
from solver.thrust import Linearization

EXTRA_CANDIDATES = 6  # modes computed beyond n_modes so MAC tracks can cross
# Along the load axis the axial mode sweeps through the lateral ones (13 -> 56 Hz) and its
# shape changes more between load steps than a mode's between Campbell speeds: e.g. MAC 0.40
# from +25 to +50 kN on the shipped model. A track continues down to this MAC.
SWEEP_MAC_MIN = 0.3


@dataclass(frozen=True)
class LoadPoint:
    """Equilibrium, bearing linearization, coupled system and modes at one static load."""

    equilibrium: CoupledEquilibrium
    linearization: Linearization
    system: LinearSystem
    modes: ModalResult | None  # None when analyze_load(..., with_modes=False)

    @property
    def load_n(self) -> float:
        return self.equilibrium.load_n

    @property
    def axial_mode(self) -> int:
        """Index of the mode with the largest axial participation."""
        return int(np.argmax(self.modes.axial_participation))

    @property
    def axial_frequency_hz(self) -> float:
        return float(self.modes.frequency_hz[self.axial_mode])

    @property
    def axial_h(self) -> float:
        return float(self.modes.h[self.axial_mode])


def analyze_load(
    machine: Machine,
    load_n: float,
    *,
    speed_rad_s: float | None = None,
    start: LoadPoint | CoupledEquilibrium | None = None,
    n_modes: int = 12,
    context: HingedContext | None = None,
    fields: bool = False,
    fmax_hz: float | None = None,
    h_max: float | None = None,
    with_modes: bool = True,
    force_model: ForceModel | None = None,
) -> LoadPoint:
    """Coupled equilibrium + linearization + modes at one static axial load (N), on any
    collar-force model (default the Reynolds solver)."""
    ctx = context if context is not None else hinged_context(machine)
    fm = force_model if force_model is not None else ReynoldsForceModel(machine.thrust)
    tangent = None
    if isinstance(start, LoadPoint):
        tangent = start.linearization.K
        start = start.equilibrium
    eq = coupled_equilibrium(
        machine,
        load_n,
        speed_rad_s=speed_rad_s,
        start=start,
        tangent=tangent,
        context=ctx,
        fields=fields,
        force_model=fm,
    )
    lin = bearing_linearization(machine, eq, speed_rad_s, fm)
    sys = coupled_system(machine, lin, speed_rad_s, ctx.structure)
    modes = (
        modal_analysis(sys, n_modes=n_modes, fmax_hz=fmax_hz, h_max=h_max) if with_modes else None
    )
    return LoadPoint(eq, lin, sys, modes)


@dataclass(frozen=True)
class LoadSweep:
    """Results over static loads (ascending). Per-mode arrays are (n_loads, n_modes),
    tracked by MAC so column j is one physical mode; K, C are (n_loads, 3, 3)."""

    load_n: np.ndarray
    y_m: np.ndarray
    theta_rad: np.ndarray
    psi_rad: np.ndarray
    mx_nm: np.ndarray
    mz_nm: np.ndarray
    reactions_n: np.ndarray  # (n_loads, n_bearings, 2)
    K: np.ndarray
    C: np.ndarray
    frequency_hz: np.ndarray
    h: np.ndarray
    axial_participation: np.ndarray
    direction: list[list[str]]
    mac: np.ndarray
    axial_frequency_hz: np.ndarray  # mode with the largest axial participation
    axial_h: np.ndarray
    unbalance_axial_m: np.ndarray  # |y| of the synchronous unbalance response
    unbalance_theta_rad: np.ndarray  # |θ| at the collar
    unbalance_psi_rad: np.ndarray  # |ψ| at the collar
    points: tuple[LoadPoint, ...] = field(repr=False)
    timings_s: dict[str, float] = field(default_factory=dict)


def continuation_order(loads_n: np.ndarray) -> list[list[int]]:
    """Index paths of a two-branch continuation from the load nearest zero outward."""
    order = np.argsort(loads_n)
    k0 = int(np.argmin(np.abs(loads_n[order])))
    down = [int(i) for i in order[k0::-1]]  # toward negative loads
    up = [int(i) for i in order[k0:]]  # toward positive loads
    return [down, up[1:]]


def load_sweep(
    machine: Machine,
    loads_n: np.ndarray,
    *,
    speed_rad_s: float | None = None,
    n_modes: int = 12,
    progress: Callable[[int, int], None] | None = None,
    force_model: ForceModel | None = None,
) -> LoadSweep:
    """Continuation in the static load with linearization and coupled modes at each point,
    on any collar-force model (default the Reynolds solver)."""
    loads = np.sort(np.asarray(loads_n, float))
    ctx = hinged_context(machine)
    fm = force_model if force_model is not None else ReynoldsForceModel(machine.thrust)
    timings = {"equilibrium": 0.0, "linearization": 0.0, "modes": 0.0, "unbalance": 0.0}
    pts: list[LoadPoint | None] = [None] * loads.size
    done = 0
    down, up = continuation_order(loads)
    n_cand = n_modes + EXTRA_CANDIDATES
    for branch, first_start in ((down, None), (up, "zero")):
        prev: LoadPoint | None = pts[down[0]] if first_start == "zero" else None
        before: LoadPoint | None = None
        for i in branch:
            t0 = time.perf_counter()
            tangent = prev.linearization.K if prev is not None else None
            guess = None
            if prev is not None and before is not None:  # secant predictor along the path
                e1, e0 = prev.equilibrium, before.equilibrium
                t = (loads[i] - e1.load_n) / (e1.load_n - e0.load_n)
                guess = e1.collar_state + t * (e1.collar_state - e0.collar_state)
            eq = coupled_equilibrium(
                machine,
                float(loads[i]),
                speed_rad_s=speed_rad_s,
                start=prev.equilibrium if prev is not None else None,
                tangent=tangent,
                guess=guess,
                context=ctx,
                force_model=fm,
            )
            t1 = time.perf_counter()
            lin = bearing_linearization(machine, eq, speed_rad_s, fm)
            sys = coupled_system(machine, lin, speed_rad_s, ctx.structure)
            t2 = time.perf_counter()
            modes = modal_analysis(sys, n_modes=n_cand)
            t3 = time.perf_counter()
            timings["equilibrium"] += t1 - t0
            timings["linearization"] += t2 - t1
            timings["modes"] += t3 - t2
            before = prev
            pts[i] = prev = LoadPoint(eq, lin, sys, modes)
            done += 1
            if progress is not None:
                progress(done, loads.size)
    points = tuple(p for p in pts if p is not None)
    t0 = time.perf_counter()
    idx, macs = track([p.modes.shapes for p in points], n_modes, mac_min=SWEEP_MAC_MIN)
    take = lambda f: take_tracked([f(p) for p in points], idx)  # noqa: E731
    ub = [_unbalance_collar(machine, p.system) for p in points]
    timings["unbalance"] = time.perf_counter() - t0
    arr = lambda f: np.array([f(p) for p in points])
    return LoadSweep(
        load_n=loads,
        y_m=arr(lambda p: p.equilibrium.y_m),
        theta_rad=arr(lambda p: p.equilibrium.theta_rad),
        psi_rad=arr(lambda p: p.equilibrium.psi_rad),
        mx_nm=arr(lambda p: p.equilibrium.mx_nm),
        mz_nm=arr(lambda p: p.equilibrium.mz_nm),
        reactions_n=arr(lambda p: p.equilibrium.reactions_n),
        K=arr(lambda p: p.linearization.K),
        C=arr(lambda p: p.linearization.C),
        frequency_hz=take(lambda m: m.modes.frequency_hz),
        h=take(lambda m: m.modes.h),
        axial_participation=take(lambda m: m.modes.axial_participation),
        direction=[
            [classify_direction(p.modes.energy_share[j]) if j >= 0 else "" for j in idx[k]]
            for k, p in enumerate(points)
        ],
        mac=macs,
        axial_frequency_hz=arr(lambda p: p.axial_frequency_hz),
        axial_h=arr(lambda p: p.axial_h),
        unbalance_axial_m=np.array([u[0] for u in ub]),
        unbalance_theta_rad=np.array([u[1] for u in ub]),
        unbalance_psi_rad=np.array([u[2] for u in ub]),
        points=points,
        timings_s=timings,
    )


def _unbalance_collar(machine: Machine, sys: LinearSystem) -> np.ndarray:
    """|y|, |θ|, |ψ| of the collar in the synchronous response to the model's unbalance."""
    w = sys.speed_rad_s
    X = steady_response(
        dynamic_stiffness(sys, w), unbalance_force(sys.n_dof, machine.rotor.unbalances, w)
    )
    return np.abs(X[list(machine.thrust_dofs)])
