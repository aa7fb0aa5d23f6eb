"""Coupled axial–lateral model: rotor FE + thrust-bearing film (SPEC §4).

- :func:`load_machine` -> :class:`Machine` (rotor + thrust bearing)
- :func:`coupled_equilibrium` -> :class:`CoupledEquilibrium`
- :func:`coupled_system` (linearized, non-symmetric K and C)
- :func:`analyze_load` -> :class:`LoadPoint`; :func:`load_sweep` -> :class:`LoadSweep`
"""

from solver.coupled.equilibrium import (
    CoupledEquilibrium,
    EquilibriumError,
    HingedContext,
    coupled_equilibrium,
    hinged_context,
)
from solver.coupled.machine import Machine, load_machine
from solver.coupled.sweep import LoadPoint, LoadSweep, analyze_load, continuation_order, load_sweep
from solver.coupled.system import bearing_linearization, coupled_system, thrust_matrices

__all__ = [
    "CoupledEquilibrium",
    "EquilibriumError",
    "HingedContext",
    "LoadPoint",
    "LoadSweep",
    "Machine",
    "analyze_load",
    "bearing_linearization",
    "continuation_order",
    "coupled_equilibrium",
    "coupled_system",
    "hinged_context",
    "load_machine",
    "load_sweep",
    "thrust_matrices",
]
