"""The operating point: the one place that decides thrust-free versus coupled at a static
axial load and a speed, and builds the linear system and its modes (issue 9).

The CLI (``ssv modes``/``ssv frf`` with or without ``--load-kn``) and the explorer both call
:func:`operating_point`; neither builds an operating point of its own.

- thrust-free (no ``machine``, or ``load_n`` None): the rotor on its journal bearings;
- coupled: :func:`solver.coupled.analyze_load` — the equilibrium of rotor and film at the
  static axial load, the film's K and C in the global matrices, coupled modes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solver.fe.assembly import LinearSystem, linear_system
from solver.linear.modal import ModalResult, modal_analysis
from solver.model.rotor import RotorModel
from solver.status import Outcome, Status

N_MODES = 12  # SPEC §4: the first 12 modes


@dataclass(frozen=True)
class OperatingPoint:
    """Linear system, modes and (coupled) equilibrium at one (static axial load, speed).

    Equilibrium fields are NaN and ``bearing`` None for a thrust-free point. ``state`` is the
    solver's own coupled result (a :class:`solver.coupled.LoadPoint`), the start of the next
    continuation step.
    """

    load_n: float
    speed_rad_s: float
    modes: ModalResult | None  # None when not asked for (``with_modes=False``)
    coupled: bool
    system: LinearSystem | None = field(default=None, repr=False)
    y_m: float = math.nan
    theta_rad: float = math.nan
    psi_rad: float = math.nan
    mx_nm: float = math.nan
    mz_nm: float = math.nan
    bearing: Any | None = None  # solver.thrust.BearingResult (with fields when asked)
    status: Status = Status.OK
    message: str = ""
    elapsed_s: float = 0.0
    state: Any | None = field(default=None, repr=False)

    @property
    def axial_mode(self) -> int:
        return int(np.argmax(self.modes.axial_participation))

    @property
    def equilibrium(self):
        """The coupled equilibrium (:class:`solver.coupled.CoupledEquilibrium`) or None."""
        return None if self.state is None else self.state.equilibrium

    @property
    def outcome(self) -> Outcome:
        return Outcome(self.status, self.message, {"elapsed_s": self.elapsed_s})


def operating_point(
    rotor: RotorModel,
    machine=None,
    load_n: float | None = None,
    speed_rad_s: float | None = None,
    *,
    n_modes: int = N_MODES,
    fmax_hz: float | None = None,
    h_max: float | None = None,
    start: OperatingPoint | None = None,
    fields: bool = False,
    with_modes: bool = True,
    force_model=None,
    context=None,
) -> OperatingPoint:
    """The operating point of a rotor (with its thrust ``machine``, or None) at a static
    axial load (N, None: thrust-free) and speed (rad/s, None: the model's).

    ``force_model`` (:mod:`solver.forces`, default Reynolds) gives the film's forces;
    ``context`` a :func:`solver.coupled.equilibrium.hinged_context` of ``machine`` to reuse
    (it depends on the rotor only: built once, it saves a factorization per point).
    Raises :class:`solver.status.SolverError` (e.g. no film equilibrium at that load)."""
    t0 = time.perf_counter()
    speed = rotor.speed_rad_s if speed_rad_s is None else float(speed_rad_s)
    if machine is None or load_n is None:
        sys_ = linear_system(rotor, speed)
        modes = (
            modal_analysis(sys_, n_modes=n_modes, fmax_hz=fmax_hz, h_max=h_max)
            if with_modes else None
        )  # fmt: skip
        return OperatingPoint(
            0.0 if load_n is None else float(load_n), speed, modes, False, system=sys_,
            message="thrust-free rotor", elapsed_s=time.perf_counter() - t0,
        )  # fmt: skip
    from solver.coupled import analyze_load

    prev = start.state if start is not None else None
    pt = analyze_load(
        machine, load_n, speed_rad_s=speed, start=prev, n_modes=n_modes, fields=fields,
        fmax_hz=fmax_hz, h_max=h_max, with_modes=with_modes, force_model=force_model,
        context=context,
    )  # fmt: skip
    eq = pt.equilibrium
    return OperatingPoint(
        load_n=float(load_n),
        speed_rad_s=speed,
        modes=pt.modes,
        coupled=True,
        system=pt.system,
        y_m=eq.y_m,
        theta_rad=eq.theta_rad,
        psi_rad=eq.psi_rad,
        mx_nm=eq.mx_nm,
        mz_nm=eq.mz_nm,
        bearing=eq.bearing,
        status=eq.status,
        message=eq.message,
        elapsed_s=time.perf_counter() - t0,
        state=pt,
    )


def journal_speed_range_rad_s(rotor: RotorModel) -> tuple[float, float]:
    """Speeds (rad/s) inside every journal bearing's coefficient table (a table of one speed
    is constant and does not limit)."""
    lo, hi = 0.0, math.inf
    for b in rotor.bearings:
        if b.table.speed_rad_s.size > 1:
            s0, s1 = b.table.speed_range_rad_s
            lo, hi = max(lo, s0), min(hi, s1)
    return lo, hi
