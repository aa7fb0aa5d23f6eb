"""The DOF map of the rotor: named DOFs ↔ global indices (SPEC §2; issue 11).

Node i owns ``4 i + [0, 1, 2, 3] = [u, w, θ, ψ]``; the rigid axial DOF ``y`` is last
(index ``4 n_nodes``). Every module asks this map instead of computing ``4 * node + k``.
Names: ``COMPONENT@NODE`` with component u, w, theta, psi and a node index or a station /
bearing name (``w@BRG1``, ``theta@thrust``), or ``axial``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from solver.model.rotor import resolve_node

COMPONENTS = ("u", "w", "theta", "psi")


@dataclass(frozen=True)
class DofMap:
    """Global DOF indices of a rotor with ``n_nodes`` nodes and named stations."""

    n_nodes: int
    stations: Mapping[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "stations", MappingProxyType(dict(self.stations)))

    @classmethod
    def of(cls, model) -> DofMap:
        """The map of a :class:`solver.model.rotor.RotorModel` (its stations and bearings)."""
        st = dict(model.stations)
        st.update({b.name: b.node for b in model.bearings})
        return cls(model.n_nodes, st)

    @property
    def n_dof(self) -> int:
        return 4 * self.n_nodes + 1

    @property
    def axial(self) -> int:
        return 4 * self.n_nodes

    def node(self, ref: str | int) -> int:
        """A node index from an integer, a digit string or a station / bearing name."""
        return resolve_node(ref, self.n_nodes, self.stations)

    def index(self, comp: str, node: str | int | None = None) -> int:
        """Index of ``comp`` at ``node``, or of a name ``COMPONENT@NODE`` / ``axial``."""
        if node is None:
            text = comp.strip()
            if text in ("axial", "y"):
                return self.axial
            if "@" not in text:
                raise ValueError(
                    f"DOF {text!r}: expected COMPONENT@NODE (e.g. w@22, u@BRG1) or 'axial'"
                )
            comp, node = (s.strip() for s in text.split("@", 1))
        if comp in ("axial", "y"):
            return self.axial
        if comp not in COMPONENTS:
            raise ValueError(
                f"unknown DOF component {comp!r}; expected one of u, w, theta, psi, axial"
            )
        return 4 * self.node(node) + COMPONENTS.index(comp)

    def lateral(self, node: str | int) -> tuple[int, int]:
        """(u, w) of a node."""
        n = self.node(node)
        return 4 * n, 4 * n + 1

    def collar(self, node: str | int) -> tuple[int, int, int]:
        """The collar coordinates (y, θ, ψ) of a collar at ``node`` (:mod:`solver.collar`)."""
        n = self.node(node)
        return self.axial, 4 * n + 2, 4 * n + 3

    def component(self, comp: str) -> np.ndarray:
        """Indices of one component at every node (n_nodes,)."""
        return 4 * np.arange(self.n_nodes) + COMPONENTS.index(comp)

    def labels(self) -> list[str]:
        return [f"{c}@{i}" for i in range(self.n_nodes) for c in COMPONENTS] + ["axial"]
