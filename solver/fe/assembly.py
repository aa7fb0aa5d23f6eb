"""Global assembly of the rotor: M, K, G, Rayleigh damping, journal bearings, gravity.

DOF layout (SPEC §2): node i owns ``4 i + [0, 1, 2, 3] = [u, w, θ, ψ]``; one rigid-body
axial DOF ``y`` is appended last (index ``4 n_nodes``) with the total rotor mass as its
inertia. Without a thrust bearing the axial DOF has no stiffness and is decoupled.

Equations of motion (Lalanne & Ferraris eq. 3.1 with Rayleigh damping):
``M q̈ + (C_d + C_b + Ω G) q̇ + (K + K_b) q = f``, ``C_d = α M + β K`` over the lateral DOFs.
Matrices are dense: at 169 DOFs a dense LU/eig beats sparse bookkeeping.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from solver.fe.dofs import COMPONENTS, DofMap
from solver.fe.elements import disk_matrices, shaft_element_matrices
from solver.model.rotor import RotorModel

DOF_NAMES = COMPONENTS  # node DOF order (solver.fe.dofs)


def dof_index(n_nodes: int, node: int, comp: str) -> int:
    """Global index of a DOF: ``comp`` in u, w, theta, psi (or 'axial'/'y')."""
    return DofMap(n_nodes).index(comp, node)


def parse_dof(model: RotorModel, text: str) -> int:
    """A DOF from text: ``axial``, ``w@22``, ``u@BRG1``, ``theta@thrust``."""
    return DofMap.of(model).index(text)


def dof_labels(n_nodes: int) -> list[str]:
    return DofMap(n_nodes).labels()


@dataclass(frozen=True)
class Structure:
    """Speed-independent rotor matrices (n_dof x n_dof), SI."""

    M: np.ndarray
    K: np.ndarray  #: shaft stiffness (no bearings)
    G: np.ndarray  #: gyroscopic matrix (force Ω G q̇)
    D: np.ndarray  #: Rayleigh damping α M + β K on the lateral DOFs
    n_nodes: int
    total_mass_kg: float

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def axial(self) -> int:
        return 4 * self.n_nodes


@dataclass(frozen=True)
class RotorOperator:
    """The machine at one speed, built once: ``M q̈ + C q̇ + K q = f`` (issue 11, item 1).

    ``M``, ``C``, ``K`` (n x n) act on the operator's coordinates: the physical DOFs
    (``basis`` None) or reduced coordinates q with physical DOFs ``x = basis @ q`` (a
    Craig–Bampton model is the same kind of object, so every linear analysis also runs on
    it). ``G`` is the gyroscopic matrix per unit speed (``C`` already holds ``Ω G``),
    ``dofs`` the physical DOF map, ``M_phys`` the physical mass matrix used to post-process
    expanded shapes (kinetic-energy shares). Later components (the thrust film) add terms
    with :meth:`add`, which returns a new operator (the original is never modified).
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    speed_rad_s: float
    n_nodes: int
    G: np.ndarray | None = field(default=None, repr=False)
    basis: np.ndarray | None = field(default=None, repr=False)
    M_phys: np.ndarray | None = field(default=None, repr=False)
    dofs: DofMap | None = field(default=None, repr=False)
    name: str = "full"

    @property
    def n_dof(self) -> int:
        """Number of the operator's coordinates (physical DOFs for a full model)."""
        return self.M.shape[0]

    @property
    def n_physical(self) -> int:
        return 4 * self.n_nodes + 1

    @property
    def reduced(self) -> bool:
        return self.basis is not None

    @property
    def mass_physical(self) -> np.ndarray:
        return self.M if self.M_phys is None else self.M_phys

    def add(self, K: np.ndarray | None = None, C: np.ndarray | None = None) -> RotorOperator:
        return replace(
            self,
            K=self.K if K is None else self.K + K,
            C=self.C if C is None else self.C + C,
        )

    def expand(self, q: np.ndarray) -> np.ndarray:
        """Physical DOFs from the operator's coordinates: ``(..., n) -> (..., n_physical)``."""
        q = np.asarray(q)
        return q if self.basis is None else q @ self.basis.T

    def project(self, f: np.ndarray) -> np.ndarray:
        """Generalized forces ``Hᵀ f`` of nodal forces: ``(..., n_physical) -> (..., n)``."""
        f = np.asarray(f)
        return f if self.basis is None else f @ self.basis

    def rows(self, indices) -> np.ndarray:
        """The map ``(k, n)`` from coordinates to the physical DOFs ``indices`` (e.g. the
        collar's (y, θ, ψ) or a journal's (u, w))."""
        idx = np.asarray(indices, int)
        if self.basis is None:
            out = np.zeros((idx.size, self.n_dof))
            out[np.arange(idx.size), idx] = 1.0
            return out
        return self.basis[idx]


LinearSystem = RotorOperator  # the name used by the linear analyses (same object)


def _scatter_indices(n_el: int) -> np.ndarray:
    """Global DOF indices (n_el, 8) of each element's [u1..ψ1, u2..ψ2]."""
    return 4 * np.arange(n_el)[:, None] + np.arange(8)[None, :]


def assemble_structure(model: RotorModel) -> Structure:
    """Assemble M, K, G and the Rayleigh damping of shaft + disks."""
    els = model.elements
    n_nodes = model.n_nodes
    n = 4 * n_nodes + 1
    arr = lambda f: np.array([f(e) for e in els], dtype=float)
    Me, Ke, Ge = shaft_element_matrices(
        arr(lambda e: e.length_m),
        arr(lambda e: e.od_m),
        arr(lambda e: e.id_m),
        arr(lambda e: e.od_stiff_m),
        arr(lambda e: e.id_stiff_m),
        arr(lambda e: e.material.E_pa),
        arr(lambda e: e.material.G_pa),
        arr(lambda e: e.material.rho_kg_m3),
    )
    idx = _scatter_indices(len(els))
    rows = np.broadcast_to(idx[:, :, None], Me.shape).ravel()
    cols = np.broadcast_to(idx[:, None, :], Me.shape).ravel()
    flat = rows * n + cols
    M = np.bincount(flat, Me.ravel(), minlength=n * n).reshape(n, n)
    K = np.bincount(flat, Ke.ravel(), minlength=n * n).reshape(n, n)
    G = np.bincount(flat, Ge.ravel(), minlength=n * n).reshape(n, n)
    shaft_mass = float(
        sum(e.material.rho_kg_m3 * np.pi / 4 * (e.od_m**2 - e.id_m**2) * e.length_m for e in els)
    )
    disk_mass = 0.0
    for d in model.disks:
        Md, Gd = disk_matrices(d.mass_kg, d.Id_kg_m2, d.Ip_kg_m2)
        s = slice(4 * d.node, 4 * d.node + 4)
        M[s, s] += Md
        G[s, s] += Gd
        disk_mass += d.mass_kg
    total = shaft_mass + disk_mass
    D = model.rayleigh_alpha_1_s * M + model.rayleigh_beta_s * K
    M[n - 1, n - 1] = total  # rigid axial DOF: the whole rotor translates
    return Structure(M=M, K=K, G=G, D=D, n_nodes=n_nodes, total_mass_kg=total)


def bearing_matrices(model: RotorModel, speed_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Journal-bearing stiffness and damping (n_dof x n_dof) at a speed."""
    n = model.n_dof
    Kb = np.zeros((n, n))
    Cb = np.zeros((n, n))
    for b in model.bearings:
        k, c = b.coefficients(speed_rad_s)
        s = slice(4 * b.node, 4 * b.node + 2)
        Kb[s, s] += k
        Cb[s, s] += c
    return Kb, Cb


def linear_system(
    model: RotorModel, speed_rad_s: float | None = None, structure: Structure | None = None
) -> LinearSystem:
    """The thrust-free rotor operator at a speed (default: the model's operating speed)."""
    st = structure if structure is not None else assemble_structure(model)
    speed = model.speed_rad_s if speed_rad_s is None else float(speed_rad_s)
    Kb, Cb = bearing_matrices(model, speed)
    return RotorOperator(
        M=st.M, C=st.D + Cb + speed * st.G, K=st.K + Kb, speed_rad_s=speed, n_nodes=st.n_nodes,
        G=st.G, dofs=DofMap.of(model),
    )  # fmt: skip


def gravity_vector(model: RotorModel, structure: Structure | None = None) -> np.ndarray:
    """Consistent gravity load ``W = M g_vec`` with g toward −z on every w DOF (SPEC §2), N."""
    st = structure if structure is not None else assemble_structure(model)
    g = np.zeros(st.n_dof)
    g[1 : 4 * st.n_nodes : 4] = -model.gravity_m_s2
    W = st.M @ g
    W[st.axial] = 0.0
    return W
