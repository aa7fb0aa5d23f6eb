"""Static deflection under gravity with the journal bearings as hinges (SPEC §2).

The shaft stiffness K (no bearing springs) is solved with u = w = 0 at every journal
bearing node (a hyperstatic continuous beam); rotations stay free. The reactions are
``R = K q − W`` on the constrained rows: the force each bearing exerts on the shaft.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from solver.fe.assembly import Structure, assemble_structure, gravity_vector
from solver.model.rotor import RotorModel
from solver.status import Status


@dataclass(frozen=True)
class HingedStatics:
    """The hinged static problem factored once: ``K_ff q_f = f_f`` with u = w = 0 at every
    journal node (the one home of the hinged line, used by the gravity line and the coupled
    equilibrium). Arrays over all n_dof; the axial DOF is not part of the lateral problem."""

    structure: Structure
    free: np.ndarray  #: free lateral DOF indices
    fixed: np.ndarray  #: constrained DOFs (u, w at the journals)
    cho: tuple  #: Cholesky factor of K_ff
    bearing_nodes: tuple[int, ...]

    def solve(self, load: np.ndarray) -> np.ndarray:
        """Static displacement(s) for nodal load(s) ``(n_dof,)`` or ``(n_dof, k)``."""
        load = np.asarray(load, float)
        q = np.zeros(load.shape)
        q[self.free] = sla.cho_solve(self.cho, load[self.free], check_finite=False)
        return q

    def reactions(self, q: np.ndarray, load: np.ndarray) -> np.ndarray:
        """Journal forces on the shaft (n_bearings, 2) = (F_x, F_z) from ``R = K q − f``."""
        n_lat = 4 * self.structure.n_nodes
        R = self.structure.K[:n_lat, :n_lat] @ q[:n_lat] - load[:n_lat]
        return np.array([[R[4 * b], R[4 * b + 1]] for b in self.bearing_nodes])


def hinged_statics(model: RotorModel, structure: Structure | None = None) -> HingedStatics:
    """Factor the hinged static problem of a model (journals as hinges, SPEC §2)."""
    st = structure if structure is not None else assemble_structure(model)
    if len(model.bearings) < 2:
        raise ValueError(
            f"{model.source}: static deflection with hinged journals needs at least two journal "
            f"bearings, the model has {len(model.bearings)}"
        )
    n_lat = 4 * st.n_nodes
    fixed = np.array(sorted(4 * b.node + j for b in model.bearings for j in (0, 1)))
    free = np.setdiff1d(np.arange(n_lat), fixed)
    cho = sla.cho_factor(st.K[np.ix_(free, free)], check_finite=False)
    return HingedStatics(st, free, fixed, cho, tuple(b.node for b in model.bearings))


@dataclass(frozen=True)
class StaticResult:
    """Deflected line and bearing reactions.

    ``q`` (n_dof,) is the full displacement vector (axial entry 0); per node arrays are
    (n_nodes,). ``reactions_n`` is (n_bearings, 2): (F_x, F_z) on the shaft, N.
    """

    q: np.ndarray
    y_m: np.ndarray
    u_m: np.ndarray
    w_m: np.ndarray
    theta_rad: np.ndarray
    psi_rad: np.ndarray
    bearing_names: tuple[str, ...]
    bearing_nodes: tuple[int, ...]
    reactions_n: np.ndarray
    weight_n: float
    status: Status = Status.OK
    message: str = ""


def static_deflection(
    model: RotorModel,
    structure: Structure | None = None,
    extra_load: np.ndarray | None = None,
    statics: HingedStatics | None = None,
) -> StaticResult:
    """Gravity (plus an optional extra nodal load vector) with journals as hinges."""
    hs = statics if statics is not None else hinged_statics(model, structure)
    st = hs.structure
    W = gravity_vector(model, st)
    if extra_load is not None:
        W = W + extra_load
    n_lat = 4 * st.n_nodes
    q = hs.solve(W)
    q[n_lat:] = 0.0
    nodes = q[:n_lat].reshape(-1, 4)
    return StaticResult(
        q=q,
        y_m=model.node_y_m,
        u_m=nodes[:, 0].copy(),
        w_m=nodes[:, 1].copy(),
        theta_rad=nodes[:, 2].copy(),
        psi_rad=nodes[:, 3].copy(),
        bearing_names=tuple(b.name for b in model.bearings),
        bearing_nodes=tuple(b.node for b in model.bearings),
        reactions_n=hs.reactions(q, W),
        weight_n=float(-W[1:n_lat:4].sum()),
    )
