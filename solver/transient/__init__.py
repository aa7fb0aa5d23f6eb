"""Nonlinear time integration of the rotor on the thrust film (SPEC §8; issue 11).

- :func:`simulate` -> :class:`SimulationResult` (record in the ``ssv-time-history`` format,
  status, message, work counters): the one entry point; :func:`machine_problem` and
  :func:`integrate` are its two halves (problem of the machine; any problem, any start);
  ``cancel=`` (a ``threading.Event`` or a callable) stops a run from another thread, as
  Ctrl-C does (:func:`cancel_check`)
- :func:`analyse_record` (:mod:`.analysis`): a record's labelled spectra, spectrogram and
  noise H1 — what ``ssv simulate --plot`` draws (:mod:`solver.plots.transient`)
- excitations: :class:`Unbalance`, :class:`AxialSine`, :class:`Noise`, :class:`LoadRamp`
- :func:`transient_problem` -> :class:`TransientProblem` (state space of any operator)
- integrators as data: :data:`DOPRI5` (:class:`ButcherTableau`), :data:`ETD1`,
  :data:`ETD2`, :data:`ETD4` (explicit), :data:`ETD2I`, :data:`ETD4I` (linearly
  implicit; :class:`ExponentialAdams`), :data:`METHODS`; kernels
  :func:`solve_rk`, :func:`solve_exponential`

The flow: RotorOperator → [Craig–Bampton] → TransientProblem → integrator → TimeHistory.
Method notes and measured costs: ``docs/simulation.md``.
"""

from solver.transient.analysis import RecordAnalysis, analyse_record
from solver.transient.excitations import AxialSine, Load, LoadRamp, Noise, Unbalance
from solver.transient.integrators import (
    DOPRI5,
    ETD1,
    ETD2,
    ETD2I,
    ETD4,
    ETD4I,
    METHODS,
    ButcherTableau,
    ExponentialAdams,
    Solution,
    StopIntegration,
    cancel_check,
    exponential_setup,
    solve_exponential,
    solve_rk,
)
from solver.transient.problem import FilmForces, TransientProblem, rhs_function, transient_problem
from solver.transient.simulate import (
    Run,
    SimulationResult,
    force_model_options,
    integrate,
    machine_problem,
    reduced_operator,
    simulate,
    static_loads,
)

__all__ = [
    "DOPRI5",
    "ETD1",
    "ETD2",
    "ETD2I",
    "ETD4",
    "ETD4I",
    "METHODS",
    "AxialSine",
    "ButcherTableau",
    "Run",
    "ExponentialAdams",
    "FilmForces",
    "Load",
    "LoadRamp",
    "Noise",
    "RecordAnalysis",
    "SimulationResult",
    "Solution",
    "StopIntegration",
    "TransientProblem",
    "Unbalance",
    "analyse_record",
    "cancel_check",
    "exponential_setup",
    "force_model_options",
    "integrate",
    "machine_problem",
    "reduced_operator",
    "rhs_function",
    "simulate",
    "solve_exponential",
    "solve_rk",
    "static_loads",
    "transient_problem",
]
