"""Timoshenko rotating-shaft beam element and rigid disk (pure functions).

Frame (Lalanne & Ferraris, *Rotordynamics Prediction in Engineering*, 2nd ed., ch. 2):
y is the shaft axis, x horizontal, z vertical, right-handed; spin Ω about +y.
Per node ``[u, w, θ, ψ]``: u along x, w along z, θ rotation about x, ψ rotation about z,
with θ = ∂w/∂y and ψ = −∂u/∂y for a slender beam.

Each bending plane is the standard planar Timoshenko element (transverse displacement v
and rotation ϑ with ϑ = dv/dy in the slender limit), with the shear parameter
``Φ = 12 E I / (κ G A L²)`` (Przemieniecki 1968; Friswell et al., *Dynamics of Rotating
Machines*, 2010, §5.4.3). Plane (w, θ) is standard directly; plane (u, ψ) is standard in
(u, −ψ). Mapping both planes with the selection matrices ``S_A``, ``S_B`` onto the 8 element
DOFs ``[u1, w1, θ1, ψ1, u2, w2, θ2, ψ2]`` gives

* ``M = Σ_p S_pᵀ (M_t + M_r) S_p``, ``K = Σ_p S_pᵀ K_b S_p``
* the gyroscopic matrix from the kinetic-energy term ``Ω ρ I_p ∫ ψ̇ θ dy`` (Lalanne eq. 2.36):
  ``G = (I_p/I) (S_Aᵀ M_r S_B − S_Bᵀ M_r S_A)``, skew-symmetric; the equations of motion are
  ``M q̈ + Ω G q̇ + K q = f``.

Mass terms use the element's *mass* section, stiffness and Φ its *stiffness* section.
All functions are vectorized over elements: inputs of shape (n,), outputs (n, 8, 8).
"""

from __future__ import annotations

import numpy as np

# standard-plane DOFs [v1, ϑ1, v2, ϑ2] from element DOFs [u1, w1, θ1, ψ1, u2, w2, θ2, ψ2]
S_A = np.zeros((4, 8))
S_A[[0, 1, 2, 3], [1, 2, 5, 6]] = 1.0  # (w, θ)
S_B = np.zeros((4, 8))
S_B[[0, 1, 2, 3], [0, 3, 4, 7]] = [1.0, -1.0, 1.0, -1.0]  # (u, -ψ)


def circle_area_inertia(od: np.ndarray, id_: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Area A (m²) and diametral second moment I (m⁴) of an annulus."""
    od = np.asarray(od, float)
    id_ = np.asarray(id_, float)
    A = np.pi / 4.0 * (od**2 - id_**2)
    I = np.pi / 64.0 * (od**4 - id_**4)
    return A, I


def shear_coefficient(od: np.ndarray, id_: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Cowper's (1966) shear coefficient κ of a hollow circular section."""
    m = np.asarray(id_, float) / np.asarray(od, float)
    m2 = m * m
    return 6.0 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)


def plane_stiffness(L: np.ndarray, EI: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Planar Timoshenko bending+shear stiffness over [v1, ϑ1, v2, ϑ2], shape (n, 4, 4)."""
    L = np.asarray(L, float)
    k = (EI / ((1.0 + phi) * L**3))[:, None, None]
    L2 = L * L
    K = np.empty((L.size, 4, 4))
    K[:, 0] = np.stack([12 + 0 * L, 6 * L, -12 + 0 * L, 6 * L], axis=-1)
    K[:, 1] = np.stack([6 * L, (4 + phi) * L2, -6 * L, (2 - phi) * L2], axis=-1)
    K[:, 2] = np.stack([-12 + 0 * L, -6 * L, 12 + 0 * L, -6 * L], axis=-1)
    K[:, 3] = np.stack([6 * L, (2 - phi) * L2, -6 * L, (4 + phi) * L2], axis=-1)
    return k * K


def plane_translational_mass(L: np.ndarray, rhoA: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Consistent translational mass of the Timoshenko element, (n, 4, 4)."""
    p, p2 = phi, phi * phi
    m1 = 13 / 35 + 7 * p / 10 + p2 / 3
    m2 = (11 / 210 + 11 * p / 120 + p2 / 24) * L
    m3 = 9 / 70 + 3 * p / 10 + p2 / 6
    m4 = -(13 / 420 + 3 * p / 40 + p2 / 24) * L
    m5 = (1 / 105 + p / 60 + p2 / 120) * L * L
    m6 = -(1 / 140 + p / 60 + p2 / 120) * L * L
    M = np.stack(
        [
            np.stack([m1, m2, m3, m4], -1),
            np.stack([m2, m5, -m4, m6], -1),
            np.stack([m3, -m4, m1, -m2], -1),
            np.stack([m4, m6, -m2, m5], -1),
        ],
        axis=1,
    )
    return (rhoA * L / (1 + p) ** 2)[:, None, None] * M


def plane_rotary_mass(L: np.ndarray, rhoI: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Consistent rotary-inertia mass of the Timoshenko element, (n, 4, 4)."""
    p, p2 = phi, phi * phi
    r1 = 6 / 5 + 0 * L
    r2 = (1 / 10 - p / 2) * L
    r3 = (2 / 15 + p / 6 + p2 / 3) * L * L
    r4 = (-1 / 30 - p / 6 + p2 / 6) * L * L
    R = np.stack(
        [
            np.stack([r1, r2, -r1, r2], -1),
            np.stack([r2, r3, -r2, r4], -1),
            np.stack([-r1, -r2, r1, -r2], -1),
            np.stack([r2, r4, -r2, r3], -1),
        ],
        axis=1,
    )
    return (rhoI / ((1 + p) ** 2 * L))[:, None, None] * R


def _to_3d(Mp: np.ndarray) -> np.ndarray:
    """Σ over both planes of S_pᵀ Mp S_p, (n, 8, 8)."""
    return np.einsum("ia,nij,jb->nab", S_A, Mp, S_A) + np.einsum("ia,nij,jb->nab", S_B, Mp, S_B)


def shaft_element_matrices(
    L: np.ndarray,
    od: np.ndarray,
    id_: np.ndarray,
    od_stiff: np.ndarray,
    id_stiff: np.ndarray,
    E: np.ndarray,
    G_shear: np.ndarray,
    rho: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, stiffness and gyroscopic matrices of n shaft elements, each (n, 8, 8), SI.

    All arguments have shape (n,). Returns ``(M, K, G)``; the gyroscopic force is
    ``Ω G q̇`` on the left-hand side.
    """
    L = np.asarray(L, float)
    A_m, I_m = circle_area_inertia(od, id_)
    A_s, I_s = circle_area_inertia(od_stiff, id_stiff)
    nu = E / (2.0 * G_shear) - 1.0
    kappa = shear_coefficient(od_stiff, id_stiff, nu)
    phi = 12.0 * E * I_s / (kappa * G_shear * A_s * L**2)
    Mt = plane_translational_mass(L, rho * A_m, phi)
    Mr = plane_rotary_mass(L, rho * I_m, phi)
    Kb = plane_stiffness(L, E * I_s, phi)
    M = _to_3d(Mt + Mr)
    K = _to_3d(Kb)
    # polar inertia Ip = 2 I for an annulus: G = 2 (S_Aᵀ Mr S_B − S_Bᵀ Mr S_A)
    G = 2.0 * (
        np.einsum("ia,nij,jb->nab", S_A, Mr, S_B) - np.einsum("ia,nij,jb->nab", S_B, Mr, S_A)
    )
    return M, K, G


def disk_matrices(mass: float, Id: float, Ip: float) -> tuple[np.ndarray, np.ndarray]:
    """Rigid disk on the node DOFs [u, w, θ, ψ]: (M 4x4, G 4x4) (Lalanne eq. 2.9)."""
    M = np.diag([mass, mass, Id, Id])
    G = np.zeros((4, 4))
    G[2, 3] = -Ip
    G[3, 2] = Ip
    return M, G


def critical_length(E: np.ndarray, I: np.ndarray, rhoA: np.ndarray, omega: float) -> np.ndarray:
    """SPEC §2 element length scale ``π (E I / (ω² m))^¼`` (m); elements should be ≪ this."""
    return np.pi * (E * I / (omega**2 * rhoA)) ** 0.25
