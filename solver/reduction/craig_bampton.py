"""Craig–Bampton reduction of a rotor operator (SPEC §6; Craig & Bampton, AIAA J. 6 (1968)).

The physical DOFs x split into masters m (kept) and slaves s (condensed). The slaves are
represented by the static constraint modes and n fixed-interface modes:

    x = H q,   q = [x_m; η],   H = [[I, 0], [B, Φ]]   (rows permuted back to the DOF order)

- constraint modes ``B = −K_ss⁻¹ K_sm`` (n_s, n_m): the slaves' static answer to unit
  master displacements, built with the operator's own K (non-symmetric allowed), so the
  reduction is statically exact: ``(HᵀKH)_mm = K_mm − K_ms K_ss⁻¹ K_sm`` (Guyan);
- fixed-interface modes Φ (n_s, n): the n lowest modes of the slave partition with the
  masters clamped, ``K̄_ss φ = ω² M_ss φ``, mass-normalized ``Φᵀ M_ss Φ = I``, with
  ``K̄_ss = (K_ss + K_ssᵀ)/2`` the symmetric part of the slaves' stiffness.

Why the symmetric part for Φ: a real symmetric-definite pencil gives real, M-orthonormal
modes and real cut-off frequencies (the reference's undamped fixed-interface problem). The
skew part of K (journal cross-coupling terms, circulatory) stores no strain energy
(``xᵀKx = xᵀK̄x``); it is small, and it still enters the reduced model exactly through
``HᵀKH``. Which K spans Φ only decides how fast the Ritz subspace converges, never the
consistency of the model: with every slave mode kept H is square and the reduced model is
the full one in other coordinates. The constraint modes keep the true K because static
exactness should hold for the true stiffness. On the shipped W501D
the journal cross terms are symmetric (k_xz = k_zx) at 3600 rpm, so K̄ = K.

Reduced matrices ``m = HᵀMH``, ``c = HᵀCH``, ``k = HᵀKH``, ``g = HᵀGH`` (the damping and
gyroscopic terms are projected, not re-derived); symmetric M, K stay symmetric and a
skew G stays skew.

**Masters are reduced coordinates.** The first n_m coordinates of q are the master DOFs
themselves, in the order given (H's master rows are unit vectors ``[e_j, 0]``). Forces on
masters (unbalance, the thrust film's (F_y, M_x, M_z)) map by Hᵀ to the same coordinates
unchanged, and an integrator reads the collar state (y, θ, ψ) straight from q. The thrust
film acts on masters only, so adding it after the reduction (``coupled_system(...,
operator=red)``) leaves K_ss, K_sm and hence B unchanged: the coupled reduced model is
statically exact too.

SPEC §6 masters (:func:`default_masters`): the collar's y, θ, ψ and (u, w) at each
unbalance node — 7 on the W501D. The axial DOF has no stiffness without the thrust film,
so it must be a master; the slave partition must be non-singular (the journals carry the
shaft laterally), else :class:`ReductionError` names the DOFs of the zero-stiffness mode.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla

from solver._blas import single_threaded
from solver.fe.assembly import RotorOperator
from solver.fe.dofs import DofMap

DEFAULT_MODES = 40  # SPEC §6: the reference found 20 too few, 40 adequate (cut-off ~1 kHz)
# Slave-partition eigenvalues ω² at or below this fraction of the largest are taken as zero:
# a free (rigid-body) slave mode comes out at ~1e-16 of the largest in double precision,
# while the W501D's lowest clamped-master mode lies at ~1e-8 of its highest element mode.
SINGULAR_RTOL = 1e-12
N_NAMED = 3  # DOFs named in the error message for a zero-stiffness slave mode


class ReductionError(ValueError):
    """The reduction cannot be built (singular slave partition, bad masters)."""


@dataclass(frozen=True)
class CraigBamptonBasis:
    """A Craig–Bampton basis: data, reusable for every operator on the same structure.

    ``H`` (n_phys, n_m + n) maps reduced coordinates to physical DOFs; ``masters`` (n_m,)
    and ``slaves`` (n_s,) are physical DOF indices (masters in coordinate order);
    ``frequencies_hz`` (n,) are the kept fixed-interface natural frequencies (the last one
    is the cut-off); ``n_available`` is the number of slave modes (n ≤ n_available).
    """

    H: np.ndarray
    masters: tuple[int, ...]
    slaves: tuple[int, ...]
    frequencies_hz: np.ndarray
    n_available: int
    labels: tuple[str, ...]  #: master DOF names, e.g. ("axial", "theta@22", ...)

    @property
    def n_masters(self) -> int:
        return len(self.masters)

    @property
    def n_modes(self) -> int:
        return self.frequencies_hz.size

    @property
    def cutoff_hz(self) -> float:
        """Highest kept fixed-interface frequency (0 for a Guyan reduction)."""
        return float(self.frequencies_hz[-1]) if self.frequencies_hz.size else 0.0

    @single_threaded
    def reduce(self, op: RotorOperator) -> RotorOperator:
        """The reduced operator ``HᵀMH, HᵀCH, HᵀKH, HᵀGH`` of a physical operator."""
        if op.reduced:
            raise ReductionError(f"operator {op.name!r} is already reduced; reduce the full one")
        H = self.H
        if op.n_dof != H.shape[0]:
            raise ReductionError(
                f"basis for {H.shape[0]} DOFs cannot reduce an operator with {op.n_dof}"
            )
        proj = lambda A: H.T @ A @ H
        return replace(
            op,
            M=proj(op.M),
            C=proj(op.C),
            K=proj(op.K),
            G=None if op.G is None else proj(op.G),
            basis=H,
            M_phys=op.mass_physical,
            name=f"cb:{self.n_modes}",
        )


def resolve_masters(dofs: DofMap, masters: Sequence[str | int]) -> tuple[int, ...]:
    """Physical DOF indices of master specifications, in order.

    Each entry is a DOF name (``axial``, ``theta@22``, ``u@BRG3``, ``w@thrust``), a node or
    station name / digit string meaning both its u and w (``BRG3``, ``"17"``), or an integer
    global DOF index. A DOF given twice is an error.
    """
    out: list[int] = []
    for spec in masters:
        if isinstance(spec, (int, np.integer)):
            if not 0 <= int(spec) < dofs.n_dof:
                raise ReductionError(f"master DOF index {spec} out of range 0..{dofs.n_dof - 1}")
            out.append(int(spec))
            continue
        text = str(spec).strip()
        try:
            if "@" in text or text in ("axial", "y"):
                out.append(dofs.index(text))
            else:
                out.extend(dofs.lateral(text))
        except ValueError as exc:
            raise ReductionError(f"master {spec!r}: {exc}") from None
    if len(set(out)) != len(out):
        labels = dofs.labels()
        dup = sorted({labels[i] for i in out if out.count(i) > 1})
        raise ReductionError(f"master DOFs given more than once: {', '.join(dup)}")
    if not out:
        raise ReductionError("Craig–Bampton needs at least one master DOF")
    return tuple(out)


def default_masters(machine_or_model, extra: Sequence[str | int] = ()) -> tuple[str, ...]:
    """SPEC §6 masters by name: the collar's (y, θ, ψ) — ``axial``, ``theta@c``, ``psi@c``
    with c the ``[thrust_collar]`` node — then (u, w) of each unbalance node, then ``extra``
    (names as in :func:`resolve_masters`, e.g. ``("BRG3",)`` for a journal's u and w).

    Accepts a :class:`solver.coupled.Machine` (its rotor, with a moved collar node) or a
    :class:`solver.model.rotor.RotorModel`.
    """
    model = getattr(machine_or_model, "rotor", machine_or_model)
    if model.collar_node is None:
        raise ReductionError(
            f"model {model.name!r} has no [thrust_collar]: the SPEC §6 masters need the collar"
        )
    c = int(model.collar_node)
    names = ["axial", f"theta@{c}", f"psi@{c}"]
    for u in model.unbalances:
        for comp in ("u", "w"):
            name = f"{comp}@{u.node}"
            if name not in names:
                names.append(name)
    dofs = DofMap.of(model)
    labels = dofs.labels()
    have = set(resolve_masters(dofs, names))
    for spec in extra:
        for i in resolve_masters(dofs, [spec]):
            if i not in have:
                names.append(labels[i])
                have.add(i)
    return tuple(names)


@single_threaded
def craig_bampton_basis(
    op: RotorOperator, masters: Sequence[str | int], n_modes: int = DEFAULT_MODES
) -> CraigBamptonBasis:
    """The Craig–Bampton basis of a physical operator (module docstring): constraint modes
    from the operator's K, n fixed-interface modes from the symmetric part of K_ss with M_ss.

    Raises :class:`ReductionError` for unknown or repeated masters, ``n_modes`` outside
    0..n_slaves, a reduced operator, or a singular / indefinite slave partition.
    """
    if op.reduced:
        raise ReductionError(f"operator {op.name!r} is already reduced; reduce the full one")
    dofs = op.dofs if op.dofs is not None else DofMap(op.n_nodes)
    m = np.array(resolve_masters(dofs, masters))
    n = op.n_dof
    s = np.setdiff1d(np.arange(n), m)
    if not 0 <= n_modes <= s.size:
        raise ReductionError(f"n_modes = {n_modes}: the slave partition has {s.size} modes")
    K, M = op.K, op.M
    K_ss, K_sm = K[np.ix_(s, s)], K[np.ix_(s, m)]
    M_ss = M[np.ix_(s, s)]
    K_sym = 0.5 * (K_ss + K_ss.T)
    # All slave eigenvalues (n_s ≈ 160 here: a few ms): the smallest proves the partition
    # non-singular (xᵀK_ss x = xᵀK̄_ss x > 0 for a positive-definite symmetric part).
    lam, Phi = sla.eigh(K_sym, M_ss, check_finite=False)
    if lam[0] <= SINGULAR_RTOL * lam[-1]:
        raise ReductionError(_singular_message(lam, Phi, M_ss, s, dofs))
    B = -sla.lu_solve(sla.lu_factor(K_ss, check_finite=False), K_sm, check_finite=False)
    H = np.zeros((n, m.size + n_modes))
    H[m, np.arange(m.size)] = 1.0
    H[np.ix_(s, np.arange(m.size))] = B
    H[np.ix_(s, m.size + np.arange(n_modes))] = Phi[:, :n_modes]
    labels = dofs.labels()
    return CraigBamptonBasis(
        H=H,
        masters=tuple(int(i) for i in m),
        slaves=tuple(int(i) for i in s),
        frequencies_hz=np.sqrt(lam[:n_modes]) / (2 * np.pi),
        n_available=s.size,
        labels=tuple(labels[i] for i in m),
    )


def craig_bampton(
    op: RotorOperator, masters: Sequence[str | int], n_modes: int = DEFAULT_MODES
) -> RotorOperator:
    """Craig–Bampton reduced operator (SPEC §6) of a physical :class:`RotorOperator`.

    Returns the same kind of operator: ``M, C, K, G`` (n_m + n, n_m + n) over
    ``q = [x_masters; η]``, ``basis`` = H (n_phys, n_m + n), ``M_phys`` the physical mass
    matrix, ``dofs`` kept, ``name`` ``"cb:<n>"``. The masters are the first coordinates, in
    the order given (their rows of H are unit vectors: ``red.rows(machine.thrust_dofs)`` is
    ``[I₃, 0]`` for the default masters). Every linear analysis runs on the result
    (``modal_analysis``, ``frf``); add the thrust film with
    ``coupled_system(machine, lin, operator=red)``.

    Typical: ``craig_bampton(linear_system(rotor), default_masters(rotor), 40)``.
    """
    return craig_bampton_basis(op, masters, n_modes).reduce(op)


def master_dofs(red: RotorOperator) -> tuple[int, ...]:
    """Physical DOFs of the master coordinates of a reduced operator, in coordinate order:
    ``q[j] = x[master_dofs(red)[j]]``. Read from H: the rows that are unit vectors."""
    if not red.reduced:
        raise ReductionError(f"operator {red.name!r} is not reduced")
    H = red.basis
    unit = (np.count_nonzero(H, axis=1) == 1) & (H.max(axis=1) == 1.0)
    rows = np.flatnonzero(unit)
    cols = np.argmax(H[rows], axis=1)
    order = np.argsort(cols)
    rows, cols = rows[order], cols[order]
    if cols.size == 0 or not np.array_equal(cols, np.arange(cols.size)):
        raise ReductionError(f"operator {red.name!r}: H has no leading master coordinates")
    return tuple(int(r) for r in rows)


def initial_coordinates(red: RotorOperator, x_phys: np.ndarray) -> np.ndarray:
    """Reduced coordinates of a physical state by the pseudo-inverse (SPEC §6, §8):
    ``(..., n_phys) -> (..., n)``.

    The masters are copied (``q_m = x_m``: the collar state and the unbalance nodes start
    exactly where the physical state is, which the nonlinear film forces need), and the
    modal coordinates are the least-squares fit of the slaves' remainder,
    ``η = Φ⁺ (x_s − B x_m)`` (Moore–Penrose pseudo-inverse). A state in the span of H —
    e.g. a static line under forces on the masters, which the constraint modes reproduce
    exactly — is recovered exactly: ``H q = x``. (A plain ``H⁺ x`` would trade master
    accuracy against the slaves' residual.)
    """
    if not red.reduced:
        return np.array(x_phys, copy=True)
    x = np.asarray(x_phys)
    H = red.basis
    m = np.array(master_dofs(red))
    s = np.setdiff1d(np.arange(H.shape[0]), m)
    n_m = m.size
    X = x.reshape(-1, H.shape[0])
    q = np.zeros((X.shape[0], H.shape[1]), dtype=np.result_type(X, H))
    q[:, :n_m] = X[:, m]
    if H.shape[1] > n_m:
        resid = X[:, s] - X[:, m] @ H[np.ix_(s, np.arange(n_m))].T
        Phi = H[s, n_m:]
        q[:, n_m:] = np.linalg.lstsq(Phi, resid.T, rcond=None)[0].T
    return q.reshape(x.shape[:-1] + (H.shape[1],))


def _singular_message(lam, Phi, M_ss, s, dofs: DofMap) -> str:
    """Name the DOFs carrying the slave partition's zero-stiffness mode."""
    phi = Phi[:, 0]
    energy = phi * (M_ss @ phi)
    top = np.argsort(-np.abs(energy))[:N_NAMED]
    labels = dofs.labels()
    names = ", ".join(labels[s[i]] for i in top)
    hint = ""
    if labels[s[top[0]]] == "axial":
        hint = "; the axial DOF has no stiffness without the thrust film, so it must be a master"
    kind = "singular" if lam[0] > -SINGULAR_RTOL * lam[-1] else "not positive definite"
    return (
        f"Craig–Bampton: the slave stiffness partition is {kind} (lowest fixed-interface "
        f"eigenvalue ω² = {lam[0]:.3g} 1/s², largest {lam[-1]:.3g}); its mode lives on {names}"
        f"{hint}; make those DOFs masters or support them"
    )
