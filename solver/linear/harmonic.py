"""Harmonic responses: unbalance response versus speed and frequency-response functions.

Steady state of ``M q̈ + C q̇ + K q = Re(F e^{iωt})``: ``q = Re(X e^{iωt})`` with
``(K − ω² M + i ω C) X = F`` (Lalanne & Ferraris §3.4). Solved directly (dense LU,
batched over frequencies) — exact, no modal truncation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from solver._blas import single_threaded
from solver.fe.assembly import LinearSystem, assemble_structure, linear_system
from solver.model.rotor import RotorModel, Unbalance

BATCH = 32  # frequencies per batched LAPACK solve (memory ~ BATCH n² complex)


def unbalance_force(
    n_dof: int, unbalances: tuple[Unbalance, ...], speed_rad_s: float
) -> np.ndarray:
    """Complex force amplitudes (n_dof,) of unbalances rotating with the shaft.

    ``F_u = me Ω² sin(Ωt + φ) = Re(−i me Ω² e^{iφ} e^{iΩt})``,
    ``F_w = me Ω² cos(Ωt + φ) = Re(me Ω² e^{iφ} e^{iΩt})`` — spin about +y turns +z toward +x
    (Lalanne & Ferraris eq. 2.60). SPEC §8 writes (cos, sin) in (x, z), which would rotate
    against the spin of the gyroscopic matrix; we keep the spin-consistent form.
    """
    F = np.zeros(n_dof, dtype=complex)
    for u in unbalances:
        a = u.me_kg_m * speed_rad_s**2 * np.exp(1j * u.phase_rad)
        F[4 * u.node] += -1j * a
        F[4 * u.node + 1] += a
    return F


@dataclass(frozen=True)
class UnbalanceResult:
    """Complex response amplitudes ``X`` (n_speeds, n_dof) to the model's unbalances, m/rad."""

    speed_rad_s: np.ndarray
    X: np.ndarray
    n_nodes: int

    @property
    def speed_rpm(self) -> np.ndarray:
        return self.speed_rad_s * 60.0 / (2 * np.pi)

    def amplitude(self, dof: int) -> np.ndarray:
        return np.abs(self.X[:, dof])

    def phase_rad(self, dof: int) -> np.ndarray:
        return np.angle(self.X[:, dof])

    def orbit(self, k: int, node: int) -> Orbit:
        return orbit_of(self.X[k, 4 * node], self.X[k, 4 * node + 1])


@dataclass(frozen=True)
class Orbit:
    """Elliptical orbit of ``u = Re(U e^{iωt})``, ``w = Re(W e^{iωt})``."""

    U: complex
    W: complex
    major_m: float
    minor_m: float
    forward: bool
    angle_rad: float  #: major-axis angle measured from +x toward +z

    def points(self, n: int = 73) -> np.ndarray:
        """(n, 2) points (u, w) around the orbit."""
        t = np.linspace(0, 2 * np.pi, n)
        return np.stack([np.real(self.U * np.exp(1j * t)), np.real(self.W * np.exp(1j * t))], -1)


def orbit_of(U: complex, W: complex) -> Orbit:
    P = np.array([[U.real, -U.imag], [W.real, -W.imag]])
    Us, s, _ = np.linalg.svd(P)
    ang = float(np.arctan2(Us[1, 0], Us[0, 0]))
    return Orbit(
        complex(U), complex(W), float(s[0]), float(s[1]), bool(-np.imag(U * np.conj(W)) > 0), ang
    )


def dynamic_stiffness(sys: LinearSystem, omega_rad_s) -> np.ndarray:
    """``Z(ω) = K − ω² M + iω C`` of a linear system: (n, n), or (n_ω, n, n) for an array of ω.

    The one place the dynamic stiffness is assembled (harmonic responses, FRF, coupled
    unbalance response)."""
    w = np.asarray(omega_rad_s, float)
    if w.ndim == 0:
        return sys.K - w * w * sys.M + 1j * w * sys.C
    return sys.K[None] - (w**2)[:, None, None] * sys.M[None] + 1j * w[:, None, None] * sys.C[None]


def steady_response(Z: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Complex amplitudes ``X = Z⁻¹ F`` for one (n, n) or a batch (b, n, n) of dynamic
    stiffnesses; a decoupled axial DOF (thrust-free rotor at ω = 0) responds with zero."""
    Z = np.array(Z, dtype=complex, copy=True)
    F = np.array(F, dtype=complex, copy=True)
    single = Z.ndim == 2
    if single:
        Z, F = Z[None], F[None]
    _free_axial(Z, F, Z.shape[-1] - 1)
    X = np.linalg.solve(Z, F[..., None])[..., 0]
    return X[0] if single else X


@single_threaded
def unbalance_response(
    model: RotorModel,
    speeds_rad_s: np.ndarray,
    unbalances: tuple[Unbalance, ...] | None = None,
    extra: Callable[[float], tuple[np.ndarray, np.ndarray]] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> UnbalanceResult:
    """Synchronous response to unbalance at each speed (bearings and gyroscopics per speed).

    ``extra(Ω) -> (K_add, C_add)`` adds speed-dependent terms (e.g. a thrust bearing).
    """
    speeds = np.asarray(speeds_rad_s, float)
    st = assemble_structure(model)
    ub = model.unbalances if unbalances is None else unbalances
    n = st.n_dof
    X = np.empty((speeds.size, n), dtype=complex)
    for start in range(0, speeds.size, BATCH):
        chunk = speeds[start : start + BATCH]
        Z = np.empty((chunk.size, n, n), dtype=complex)
        F = np.empty((chunk.size, n), dtype=complex)
        for i, w in enumerate(chunk):
            sys_w = linear_system(model, w, st)
            if extra is not None:
                sys_w = sys_w.add(*extra(w))
            Z[i] = dynamic_stiffness(sys_w, w)
            F[i] = unbalance_force(n, ub, w)
        X[start : start + chunk.size] = steady_response(Z, F)
        if progress is not None:
            progress(min(start + BATCH, speeds.size), speeds.size)
    return UnbalanceResult(speeds, X, st.n_nodes)


def _free_axial(Z: np.ndarray, F: np.ndarray, ax: int) -> None:
    """A decoupled axial DOF at ω = 0 makes Z singular; pin it (its response is zero)."""
    for i in range(Z.shape[0]):
        if np.all(Z[i, ax, :ax] == 0) and np.all(Z[i, :ax, ax] == 0) and Z[i, ax, ax] == 0:
            Z[i, ax, ax] = 1.0
            F[i, ax] = 0.0


@dataclass(frozen=True)
class FRFResult:
    """``H[k, j] = X_out_j / F_in`` at ``frequency_hz[k]`` (m/N, rad/N, ...)."""

    frequency_hz: np.ndarray
    H: np.ndarray  # (n_freq, n_out) complex
    input_dof: int
    output_dofs: tuple[int, ...]
    speed_rad_s: float

    def amplitude(self, j: int = 0) -> np.ndarray:
        return np.abs(self.H[:, j])

    def phase_unwrapped_rad(self, j: int = 0) -> np.ndarray:
        return np.unwrap(np.angle(self.H[:, j]))


@single_threaded
def frf(
    sys: LinearSystem, input_dof: int, output_dofs: list[int] | int, frequency_hz: np.ndarray
) -> FRFResult:
    """Receptance FRF of a rotor operator at fixed speed: unit harmonic force at the physical
    DOF ``input_dof``, responses at physical ``output_dofs`` (reduced operators project the
    force with Hᵀ and expand the response with H)."""
    outs = (output_dofs,) if isinstance(output_dofs, (int, np.integer)) else tuple(output_dofs)
    f = np.asarray(frequency_hz, float)
    n = sys.n_dof
    H = np.empty((f.size, len(outs)), dtype=complex)
    e = np.zeros(sys.n_physical if sys.reduced else n, dtype=complex)
    e[input_dof] = 1.0
    e = sys.project(e)
    rows = sys.rows(list(outs))
    for start in range(0, f.size, BATCH):
        w = 2 * np.pi * f[start : start + BATCH]
        X = steady_response(dynamic_stiffness(sys, w), np.broadcast_to(e, (w.size, n)))
        H[start : start + w.size] = X @ rows.T
    return FRFResult(f, H, int(input_dof), outs, sys.speed_rad_s)
