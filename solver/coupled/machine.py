"""A machine: the rotor model together with its thrust bearing."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from solver.model.rotor import RotorModel, load_rotor, resolve_rotor_file
from solver.model.tomlread import ModelError
from solver.thrust import ThrustBearingSpec, load_thrust_bearing


@dataclass(frozen=True)
class Machine:
    """Rotor + thrust bearing at the rotor's collar node (frozen data)."""

    rotor: RotorModel
    thrust: ThrustBearingSpec

    @property
    def collar_node(self) -> int:
        assert self.rotor.collar_node is not None
        return self.rotor.collar_node

    @property
    def axial_dof(self) -> int:
        return 4 * self.rotor.n_nodes

    @property
    def thrust_dofs(self) -> tuple[int, int, int]:
        """Global DOFs of the collar coordinates (y, θ, ψ) (:mod:`solver.collar`): the axial
        DOF and the collar node's rotations."""
        c = self.collar_node
        return (self.axial_dof, 4 * c + 2, 4 * c + 3)


def load_machine(path: str | Path, collar_node: int | None = None) -> Machine:
    """Load a rotor whose ``[thrust_collar]`` names a bearing file; optionally move the collar
    to another node (the reference also studies node 18)."""
    rotor = load_rotor(path)
    if rotor.collar_node is None or rotor.thrust_bearing_path is None:
        raise ModelError(
            resolve_rotor_file(path), "thrust_collar",
            "the coupled model needs [thrust_collar] with node and bearing_file",
        )  # fmt: skip
    if collar_node is not None:
        from dataclasses import replace

        if not 0 <= collar_node < rotor.n_nodes:
            raise ValueError(f"collar node {collar_node} out of range 0..{rotor.n_nodes - 1}")
        rotor = replace(rotor, collar_node=int(collar_node))
    return Machine(rotor=rotor, thrust=load_thrust_bearing(rotor.thrust_bearing_path))
