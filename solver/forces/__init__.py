"""Collar-force models behind one protocol (issue 10; SPEC §7).

``make_force_model(name, spec, ...)`` builds any of :data:`FORCE_MODELS` by name — the
same names in the CLI (``--force-model``), Python and the explorer:

- ``reynolds``: the Reynolds solver (ground truth);
- ``linear``: K and C at the equilibrium of a chosen static load;
- ``interpolator``, ``ann``, ``similarity``: surrogates trained offline (assets beside the
  bearing file), each with its domain.
"""

from __future__ import annotations

from solver.forces.base import (
    STATUS_CODES,
    BarrelDomain,
    ForceBatch,
    ForceModel,
    fd_jacobian,
    fd_steps,
    status_code,
)
from solver.forces.linear import LinearForceModel, linear_force_model
from solver.forces.reynolds import ReynoldsForceModel

FORCE_MODELS = ("reynolds", "linear", "interpolator", "ann", "similarity")


def make_force_model(name: str, spec, *, speed_rad_s: float | None = None,
                     load_n: float | None = None, **options) -> ForceModel:  # fmt: skip
    """A force model by name for the bearing ``spec``.

    ``linear`` needs ``speed_rad_s`` and ``load_n`` (the static load it is linearized at);
    surrogates load their shipped files (``options``: ``path=`` another file)."""
    if name == "reynolds":
        return ReynoldsForceModel(spec, **options)
    if name == "linear":
        if speed_rad_s is None or load_n is None:
            raise ValueError("the linear force model needs speed_rad_s and load_n")
        return linear_force_model(spec, load_n, speed_rad_s, **options)
    if name in FORCE_MODELS:
        import importlib

        module = importlib.import_module(f"solver.forces.{name}")
        return module.load(spec, **options)
    raise ValueError(f"unknown force model {name!r}; expected one of {', '.join(FORCE_MODELS)}")


__all__ = [
    "FORCE_MODELS",
    "STATUS_CODES",
    "BarrelDomain",
    "ForceBatch",
    "ForceModel",
    "LinearForceModel",
    "ReynoldsForceModel",
    "fd_jacobian",
    "fd_steps",
    "linear_force_model",
    "make_force_model",
    "status_code",
]
