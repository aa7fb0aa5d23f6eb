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
    status: str = "ok"
    message: str = ""


def static_deflection(
    model: RotorModel, structure: Structure | None = None, extra_load: np.ndarray | None = None
) -> StaticResult:
    """Gravity (plus an optional extra nodal load vector) with journals as hinges."""
    st = structure if structure is not None else assemble_structure(model)
    if len(model.bearings) < 2:
        raise ValueError(
            f"{model.source}: static deflection with hinged journals needs at least two journal "
            f"bearings, the model has {len(model.bearings)}"
        )
    W = gravity_vector(model, st)
    if extra_load is not None:
        W = W + extra_load
    n_lat = 4 * st.n_nodes
    fixed = np.array(sorted(4 * b.node + j for b in model.bearings for j in (0, 1)))
    free = np.setdiff1d(np.arange(n_lat), fixed)
    K = st.K[:n_lat, :n_lat]
    q = np.zeros(st.n_dof)
    q[free] = sla.solve(K[np.ix_(free, free)], W[free], assume_a="sym")
    R = K @ q[:n_lat] - W[:n_lat]
    reactions = np.array([[R[4 * b.node], R[4 * b.node + 1]] for b in model.bearings])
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
        reactions_n=reactions,
        weight_n=float(-W[1:n_lat:4].sum()),
    )
