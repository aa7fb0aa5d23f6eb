"""Model reduction of rotor operators (SPEC §6).

- :func:`craig_bampton` -> a reduced :class:`solver.fe.assembly.RotorOperator`
- :func:`craig_bampton_basis` -> :class:`CraigBamptonBasis` (the basis as data)
- :func:`default_masters` (SPEC §6: collar y, θ, ψ + unbalance nodes' u, w)
- :func:`initial_coordinates` (pseudo-inverse), :func:`master_dofs`
"""

from solver.reduction.craig_bampton import (
    DEFAULT_MODES,
    CraigBamptonBasis,
    ReductionError,
    craig_bampton,
    craig_bampton_basis,
    default_masters,
    initial_coordinates,
    master_dofs,
    resolve_masters,
)

__all__ = [
    "DEFAULT_MODES",
    "CraigBamptonBasis",
    "ReductionError",
    "craig_bampton",
    "craig_bampton_basis",
    "default_masters",
    "initial_coordinates",
    "master_dofs",
    "resolve_masters",
]
