"""Complex modal analysis of ``M q̈ + C q̇ + K q = 0`` (SPEC §5).

State space ``z = [q̇; q]``, ``ż = A z`` with ``A = [[−M⁻¹C, −M⁻¹K], [I, 0]]``; eigenvalues
``λ = −h|λ| ± i ω_d``: damped frequency ``Im λ / 2π``, non-dimensional damping
``h = −Re λ / |λ|`` (Lalanne & Ferraris §3.3). One mode per conjugate pair (Im λ > 0):
every oscillating root is listed by default; overdamped roots (real, or aperiodic:
``h ≥ H_APERIODIC = 0.95``, whose amplitude falls by more than e^-19 (5e-9) within one period, so
no oscillation can be observed — e.g. the journal-damper roots λ ≈ −7·10⁴ ± 11i s⁻¹ of the
W501D at speed, h = 1 − 10⁻⁸) are counted, rigid-body roots (|λ| below ``RIGID_TOL``)
counted and dropped. Explicit filters
(``h_max``, ``fmax_hz``, ``n_modes``) report how many oscillating roots they removed.

Note on strongly damped modes: a mode with h ≥ 1/√2 has no resonance peak in its
receptance (the modal FRF magnitude decreases monotonically), so it does not show up as a
peak in an unbalance or FRF plot, yet it still oscillates and is listed; ``h_max=2**-0.5``
hides such modes on request.

Whirl (lateral orbits, spin along +y): per node the orbit ratio
``r = −2 Im(U W*) / (|U|² + |W|²)`` (±1 circular forward/backward, 0 flat). The
amplitude-weighted forward and backward shares F and B classify a mode: ``planar`` when
F + B < ``WHIRL_PLANAR`` (orbits nearly flat, e.g. every mode at 0 rpm on isotropic
supports), ``mixed`` when the smaller share exceeds ``WHIRL_MIXED`` of F + B (parts of the
rotor whirl forward, parts backward), else ``forward``/``backward``; an axial mode
(axial kinetic-energy share ≥ ``AXIAL_SHARE``) is ``axial``. ``whirl_ratio = F − B``.

A DOF that carries no stiffness and no damping coupling at all (the axial DOF before the
thrust bearing is attached) is a decoupled rigid-body DOF: it is removed from the
eigenproblem and its shape entries are zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.sparse.linalg import ArpackError, ArpackNoConvergence, LinearOperator, eigs

from solver._blas import single_threaded
from solver.fe.assembly import LinearSystem
from solver.status import Outcome, SolverError, Status

RIGID_TOL = 1e-2  # rad/s: |λ| below this is a rigid-body root, not a mode
DIRECTION_SHARE = 0.6  # lateral energy share above which a mode is "horizontal"/"vertical"
AXIAL_SHARE = 0.5  # kinetic-energy share of the axial DOF above which a mode is "axial"
WHIRL_PLANAR = 0.1  # F + B below this: orbits flatter than ~1:20 (minor/major), "planar"
WHIRL_MIXED = 0.25  # smaller whirl share above this fraction of F + B: "mixed"
H_APERIODIC = 0.95  # h at and above which a complex pair is aperiodic (decays e^-19 per period)
ARNOLDI_SHIFT = -1.0  # rad/s: shift-invert point (off 0 so free-free rotors factor too)
ARNOLDI_TOL = 1e-13  # relative accuracy of the Arnoldi Ritz values
ARNOLDI_MAX_FRACTION = 0.4  # beyond this share of all roots, a dense eig is cheaper
ARNOLDI_K_PER_MODE = 3  # Ritz values per wanted mode (+16): the radius then covers h < H_APERIODIC


@dataclass(frozen=True)
class ModalResult:
    """Modes sorted by damped frequency.

    Arrays over modes m and DOFs n: ``eigenvalues`` (m,) complex 1/s, ``frequency_hz`` (m,),
    ``h`` (m,), ``shapes`` (m, n) complex displacement shapes normalised so the largest
    translational component (u, w or axial) is 1 (real); ``energy_share`` (m, 3) kinetic
    energy fractions (horizontal, vertical, axial); ``whirl_ratio`` (m,) in [−1, 1]
    (+1 circular forward whirl, −1 circular backward); ``direction`` and ``whirl`` labels.
    """

    eigenvalues: np.ndarray
    frequency_hz: np.ndarray
    h: np.ndarray
    shapes: np.ndarray
    energy_share: np.ndarray
    whirl_ratio: np.ndarray
    direction: tuple[str, ...]
    whirl: tuple[str, ...]
    speed_rad_s: float
    n_nodes: int
    n_overdamped: int
    n_rigid: int
    n_filtered: int = 0  #: oscillating roots inside the frequency window removed by h_max
    method: str = "dense"  #: "arnoldi" (shift-invert subset, proven complete) or "dense"
    outcome: Outcome = Outcome()  #: status, message (why a path ran) and work counters

    def __len__(self) -> int:
        return self.frequency_hz.size

    @property
    def axial_participation(self) -> np.ndarray:
        return self.energy_share[:, 2]

    def node_shapes(self, k: int) -> dict[str, np.ndarray]:
        """Complex per-node components of mode k: u, w, theta, psi (n_nodes,), axial scalar."""
        q = self.shapes[k]
        nodes = q[: 4 * self.n_nodes].reshape(-1, 4)
        return {
            "u": nodes[:, 0],
            "w": nodes[:, 1],
            "theta": nodes[:, 2],
            "psi": nodes[:, 3],
            "axial": q[-1],
        }


def _decoupled_dofs(sys: LinearSystem) -> np.ndarray:
    """DOFs with no stiffness and no damping in their rows/columns (free rigid DOFs)."""
    K, C = sys.K, sys.C
    scale_k = np.abs(K).max() or 1.0
    scale_c = np.abs(C).max() or 1.0
    dead = (np.abs(K).max(axis=0) <= 1e-14 * scale_k) & (np.abs(K).max(axis=1) <= 1e-14 * scale_k)
    dead &= (np.abs(C).max(axis=0) <= 1e-14 * scale_c) & (np.abs(C).max(axis=1) <= 1e-14 * scale_c)
    # only DOFs decoupled in the mass matrix too (the lumped axial DOF)
    offdiag = np.abs(sys.M - np.diag(np.diag(sys.M))).max(axis=1)
    return dead & (offdiag == 0.0)


def state_matrix(M: np.ndarray, C: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``A = [[−M⁻¹C, −M⁻¹K], [I, 0]]`` (2n x 2n)."""
    n = M.shape[0]
    cho = sla.cho_factor(M, check_finite=False)
    MinvCK = sla.cho_solve(cho, np.hstack([C, K]), check_finite=False)
    A = np.zeros((2 * n, 2 * n))
    A[:n, :] = -MinvCK
    A[n:, :n] = np.eye(n)
    return A


@single_threaded
def modal_analysis(
    sys: LinearSystem,
    n_modes: int | None = None,
    fmax_hz: float | None = None,
    h_max: float | None = None,
) -> ModalResult:
    """Damped complex modes of a linear system, sorted by damped frequency.

    ``n_modes`` keeps the first modes, ``fmax_hz`` those below a frequency, ``h_max`` those
    with h ≤ h_max (default: every oscillating root, h < ``H_APERIODIC``); ``n_filtered`` on
    the result counts the oscillating roots the ``h_max`` filter removed from the listed
    window. When a
    subset is asked for, the roots closest to the origin come from shift-invert Arnoldi
    (ARPACK) on the exact state matrix, ``(A − σI)⁻¹`` applied through one LU of
    ``Q(σ) = σ² M + σ C + K`` — exact to 1e-12 and several times faster than a dense ``eig``
    of the 2n x 2n state matrix, which remains the path for all modes and the fallback
    whenever the subset cannot be proven complete; ``method`` and ``outcome`` say which path
    ran, why, and its work (Arnoldi rounds, operator applications).

    Raises :class:`solver.status.SolverError` when the eigenproblem cannot be solved (e.g. a
    singular mass matrix).
    """
    n = sys.n_dof
    keep = ~_decoupled_dofs(sys)
    idx = np.flatnonzero(keep)
    M = sys.M[np.ix_(idx, idx)]
    C = sys.C[np.ix_(idx, idx)]
    K = sys.K[np.ix_(idx, idx)]
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(C)) and np.all(np.isfinite(K))):
        raise SolverError("modal analysis: the system matrices contain NaN or inf")
    found = None
    counters: dict[str, int] = {
        "arnoldi_rounds": 0, "operator_applications": 0, "dense_eigvals": 0, "dense_eig": 0,
    }  # fmt: skip
    why = ""
    if n_modes is not None or fmax_hz is not None:
        found, why = _arnoldi_subset(M, C, K, n_modes, fmax_hz, h_max, counters)
    method = "arnoldi"
    if found is None:
        method = "dense"
        try:
            lam_all, Z = sla.eig(state_matrix(M, C, K), check_finite=False, overwrite_a=True)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise SolverError(
                f"modal analysis failed: the {2 * idx.size}x{2 * idx.size} state matrix could not "
                f"be built or decomposed ({exc}); check masses and inertias in the model"
            ) from None
        counters["dense_eig"] = 1
        sel, n_over, n_rig, n_filt = _select(lam_all, n_modes, fmax_hz, h_max)
        found = (lam_all[sel], Z[idx.size :, sel].T, n_over, n_rig, n_filt)
    lam_sel, vecs, n_over, n_rig, n_filt = found
    X = np.zeros((lam_sel.size, n), dtype=complex)
    X[:, idx] = vecs
    X = sys.expand(X)  # physical DOFs (reduced operators: x = H q)
    shapes = normalize_max(X, sys.n_nodes)
    share = energy_shares(shapes, sys.mass_physical, sys.n_nodes)
    fwd, bwd = whirl_shares(shapes, sys.n_nodes)
    message = "shift-invert Arnoldi subset, proven complete" if method == "arnoldi" else (
        "dense eig of the state matrix" + (f" ({why})" if why else ""))  # fmt: skip
    return ModalResult(
        eigenvalues=lam_sel,
        frequency_hz=lam_sel.imag / (2 * np.pi),
        h=-lam_sel.real / np.abs(lam_sel),
        shapes=shapes,
        energy_share=share,
        whirl_ratio=fwd - bwd,
        direction=tuple(classify_direction(s) for s in share),
        whirl=tuple(classify_whirl(f, b, s) for f, b, s in zip(fwd, bwd, share[:, 2], strict=True)),
        speed_rad_s=sys.speed_rad_s,
        n_nodes=sys.n_nodes,
        n_overdamped=n_over,
        n_rigid=n_rig + 2 * int((~keep).sum()),
        n_filtered=n_filt,
        method=method,
        outcome=Outcome(Status.OK, message, counters),
    )


def _select(lam: np.ndarray, n_modes: int | None, fmax_hz: float | None, h_max: float | None):
    """Indices of the listed modes (Im λ > 0, h ≤ h_max) sorted by Im λ, and the counts of
    overdamped roots, rigid-body roots and oscillating roots removed by ``h_max`` inside the
    listed frequency window."""
    mag = np.abs(lam)
    rigid = mag < RIGID_TOL
    h = -lam.real / np.where(mag == 0, 1.0, mag)
    cplx = lam.imag > 1e-9 * np.maximum(mag, 1.0)
    osc = (~rigid) & cplx & (h < H_APERIODIC)
    n_over = int(np.sum((~rigid) & (np.abs(lam.imag) <= 1e-9 * np.maximum(mag, 1.0))))
    n_over += int(np.sum((~rigid) & cplx & (h >= H_APERIODIC)))
    cand = np.flatnonzero(osc)
    cand = cand[np.argsort(lam.imag[cand], kind="stable")]
    if fmax_hz is not None:
        cand = cand[lam.imag[cand] / (2 * np.pi) <= fmax_hz]
    passed = cand if h_max is None else cand[h[cand] <= h_max]
    sel = passed[:n_modes] if n_modes is not None else passed
    n_filt = 0
    if h_max is not None:
        top = lam.imag[sel[-1]] if (n_modes is not None and sel.size == n_modes) else np.inf
        n_filt = int(np.sum((h[cand] > h_max) & (lam.imag[cand] <= top)))
    return sel, n_over, int(rigid.sum()), n_filt


def _arnoldi_subset(M, C, K, n_modes, fmax_hz, h_max, counters):
    """Lowest modes by shift-invert Arnoldi, or (None, reason) when completeness is not proven.

    Arnoldi returns the k roots nearest σ. Every listed mode (``h < H_APERIODIC``, or
    ``h ≤ h_max`` if smaller) with ``Im λ ≤ ω`` has ``|λ| ≤ ω / sqrt(1 − h²)``, so the subset
    is complete when that radius lies inside the largest |λ − σ| found; otherwise k is
    doubled, and past ``ARNOLDI_MAX_FRACTION`` of the roots the dense path is cheaper.
    """
    n = M.shape[0]
    sigma = ARNOLDI_SHIFT
    try:
        lu = sla.lu_factor(sigma * sigma * M + sigma * C + K, check_finite=False)
    except (ValueError, np.linalg.LinAlgError):
        return None, "Q(σ) could not be factored"
    CsM = C + sigma * M

    def matvec(z):
        counters["operator_applications"] += 1
        z1, z2 = z[:n], z[n:]
        b = sla.lu_solve(lu, -(M @ z1) - CsM @ z2, check_finite=False)
        return np.concatenate([z2 + sigma * b, b])

    op = LinearOperator((2 * n, 2 * n), matvec=matvec, dtype=float)
    want = n_modes if n_modes is not None else 8
    k = min(ARNOLDI_K_PER_MODE * want + 16, 2 * n - 2)
    if k >= ARNOLDI_MAX_FRACTION * 2 * n:
        return None, "the subset is too large a share of the roots for Arnoldi"
    h_bound = H_APERIODIC if h_max is None else min(h_max, H_APERIODIC)
    cos_h = np.sqrt(1.0 - h_bound**2)
    counters["arnoldi_rounds"] += 1
    try:
        mu, V = eigs(op, k=k, tol=ARNOLDI_TOL, ncv=min(2 * n, 2 * k + 20), v0=np.ones(2 * n))
    except ArpackNoConvergence:
        return None, f"ARPACK did not converge with k = {k}"
    except ArpackError as exc:  # e.g. a numerically singular operator: the dense path decides
        return None, f"ARPACK failed ({exc})"
    lam = sigma + 1.0 / mu
    radius = np.abs(lam - sigma).max()
    sel, n_over, n_rig, n_filt = _select(lam, n_modes, fmax_hz, h_max)
    if n_modes is not None and sel.size == n_modes:
        needed = lam.imag[sel[-1]] / cos_h + abs(sigma)
    elif fmax_hz is not None and (n_modes is None or sel.size < n_modes):
        needed = 2 * np.pi * fmax_hz / cos_h + abs(sigma)
    else:
        needed = np.inf
    if needed < radius * (1 - 1e-9):
        return (lam[sel], V[n:, sel].T, n_over, n_rig, n_filt), ""
    # The disc bound is loose for strongly damped roots: check completeness against the
    # dense spectrum (eigenvalues only, about a third of a full eig).
    counters["dense_eigvals"] = counters.get("dense_eigvals", 0) + 1
    lam_all = sla.eigvals(state_matrix(M, C, K), check_finite=False, overwrite_a=True)
    want_sel, n_over, n_rig, n_filt = _select(lam_all, n_modes, fmax_hz, h_max)
    wanted = lam_all[want_sel]
    dist = np.abs(wanted[:, None] - lam[sel][None, :]) if sel.size else np.zeros((wanted.size, 0))
    tol = 1e-8 * np.maximum(np.abs(wanted), 1.0)
    if sel.size == wanted.size and (sel.size == 0 or np.all(dist.min(axis=1) <= tol)):
        return (lam[sel], V[n:, sel].T, n_over, n_rig, n_filt), ""
    return None, "a wanted root lies outside the Arnoldi subset"


def _translational(n_nodes: int) -> np.ndarray:
    t = np.zeros(4 * n_nodes + 1, bool)
    t[0 : 4 * n_nodes : 4] = True
    t[1 : 4 * n_nodes : 4] = True
    t[-1] = True
    return t


def normalize_max(X: np.ndarray, n_nodes: int) -> np.ndarray:
    """Scale each row so its largest translational component (u, w, axial) is exactly 1.

    Rotations are scaled with the same factor (their units are rad per unit translation).
    """
    t = _translational(n_nodes)
    Xt = X[:, t]
    k = np.argmax(np.abs(Xt), axis=1)
    ref = Xt[np.arange(X.shape[0]), k]
    ref = np.where(ref == 0, 1.0, ref)
    return X / ref[:, None]


def normalize_per_direction(shape: np.ndarray, n_nodes: int) -> dict[str, np.ndarray]:
    """SPEC §5 per-direction normalisation of one complex shape (n_dof,).

    The vertical plane (w, θ, axial) is divided by the largest of |w| and |axial|, the
    horizontal plane (u, ψ, axial) by the largest of |u| and |axial|, each reference made
    real positive. Returns dict with ``u, psi, axial_h`` (horizontal) and ``w, theta,
    axial_v`` (vertical).
    """
    nodes = shape[: 4 * n_nodes].reshape(-1, 4)
    ax = shape[-1]
    out = {}
    for plane, (tr, rot) in {"h": (0, 3), "v": (1, 2)}.items():
        cand = np.concatenate([nodes[:, tr], [ax]])
        ref = cand[np.argmax(np.abs(cand))]
        ref = ref if ref != 0 else 1.0
        out["u" if plane == "h" else "w"] = nodes[:, tr] / ref
        out["psi" if plane == "h" else "theta"] = nodes[:, rot] / ref
        out[f"axial_{plane}"] = ax / ref
    return out


def energy_shares(X: np.ndarray, M: np.ndarray, n_nodes: int) -> np.ndarray:
    """Kinetic-energy fractions (horizontal u/ψ, vertical w/θ, axial) of each shape, (m, 3)."""
    n_lat = 4 * n_nodes
    hor = np.zeros(M.shape[0], bool)
    hor[0:n_lat:4] = True
    hor[3:n_lat:4] = True
    ver = np.zeros(M.shape[0], bool)
    ver[1:n_lat:4] = True
    ver[2:n_lat:4] = True
    out = np.empty((X.shape[0], 3))
    for j, mask in enumerate((hor, ver)):
        Xs = X[:, mask]
        out[:, j] = np.sum((Xs @ M[np.ix_(mask, mask)]) * Xs.conj(), axis=1).real
    out[:, 2] = np.abs(X[:, -1]) ** 2 * M[-1, -1]
    tot = out.sum(axis=1, keepdims=True)
    return out / np.where(tot == 0, 1.0, tot)


def classify_direction(share: np.ndarray) -> str:
    """'axial', 'horizontal', 'vertical' or 'both' from the energy shares."""
    h, v, a = share
    if a >= AXIAL_SHARE:
        return "axial"
    lat = h + v
    if lat > 0 and h / lat >= DIRECTION_SHARE:
        return "horizontal"
    if lat > 0 and v / lat >= DIRECTION_SHARE:
        return "vertical"
    return "both"


def whirl_shares(X: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude-weighted forward and backward whirl shares (F, B) of each shape, each (m,).

    For ``u = Re(U e^{iωt})``, ``w = Re(W e^{iωt})``, a forward (spin-wise, +z toward +x)
    circular orbit has ``U = −i W``; per node ``r = −2 Im(U W*) / (|U|² + |W|²)`` and
    ``F = Σ w max(r, 0) / Σ w``, ``B = Σ w max(−r, 0) / Σ w`` with ``w = |U|² + |W|²``.
    """
    U = X[:, 0 : 4 * n_nodes : 4]
    W = X[:, 1 : 4 * n_nodes : 4]
    num = -2.0 * np.imag(U * W.conj())  # = w r per node
    den = (np.abs(U) ** 2 + np.abs(W) ** 2).sum(axis=1)
    den = np.where(den == 0, 1.0, den)
    return np.maximum(num, 0).sum(axis=1) / den, np.maximum(-num, 0).sum(axis=1) / den


def whirl_ratios(X: np.ndarray, n_nodes: int) -> np.ndarray:
    """Amplitude-weighted whirl sense ``F − B`` in [−1, 1] (+1 circular forward)."""
    f, b = whirl_shares(X, n_nodes)
    return f - b


def classify_whirl(forward: float, backward: float, axial_share: float = 0.0) -> str:
    """'forward', 'backward', 'mixed', 'planar' or 'axial' (see the module docstring)."""
    if axial_share >= AXIAL_SHARE:
        return "axial"
    tot = forward + backward
    if tot < WHIRL_PLANAR:
        return "planar"
    if min(forward, backward) > WHIRL_MIXED * tot:
        return "mixed"
    return "forward" if forward > backward else "backward"


def region_shares(shape: np.ndarray, M: np.ndarray, node_regions: list[str]) -> dict[str, float]:
    """Translational kinetic-energy share of a shape per named region of nodes."""
    n_nodes = len(node_regions)
    d = np.diag(M)
    e = np.zeros(n_nodes)
    for j in (0, 1):
        e += np.abs(shape[j : 4 * n_nodes : 4]) ** 2 * d[j : 4 * n_nodes : 4]
    tot = e.sum() or 1.0
    out: dict[str, float] = {}
    for r, v in zip(node_regions, e, strict=True):
        out[r] = out.get(r, 0.0) + float(v / tot)
    return out
