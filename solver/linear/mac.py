"""Modal Assurance Criterion and mode tracking (Allemang & Brown 1982; SPEC §5)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment


def mac(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """MAC matrix between complex shapes ``A`` (m, n) and ``B`` (k, n): (m, k) in [0, 1].

    ``MAC_ij = |a_iᴴ b_j|² / ((a_iᴴ a_i)(b_jᴴ b_j))``.
    """
    A = np.atleast_2d(A)
    B = np.atleast_2d(B)
    num = np.abs(A.conj() @ B.T) ** 2
    den = np.outer(np.sum(np.abs(A) ** 2, axis=1), np.sum(np.abs(B) ** 2, axis=1))
    return num / np.where(den == 0, 1.0, den)


def match_modes(prev: np.ndarray, new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Optimal one-to-one assignment of ``new`` shapes to ``prev`` shapes by MAC.

    Returns ``(order, mac_values)``: ``new[order[i]]`` continues ``prev[i]`` (−1 where
    ``new`` has fewer modes), with the MAC of each pairing.
    """
    M = mac(prev, new)
    rows, cols = linear_sum_assignment(-M)
    order = np.full(prev.shape[0], -1, dtype=int)
    vals = np.zeros(prev.shape[0])
    order[rows] = cols
    vals[rows] = M[rows, cols]
    return order, vals


MAC_MIN = 0.5  # a track continues only through a shape this similar; otherwise it closes
#: tracks whose previous shapes share at least this MAC with a new shape form its group
GROUP_MAC = 0.25


def _group_mac(prev: np.ndarray, mac_col: np.ndarray, r: int, shape: np.ndarray) -> float:
    """Subspace MAC of ``shape`` against the span of the previous shapes of its group: the
    tracks (row ``r`` among them) whose MAC with ``shape`` is ≥ :data:`GROUP_MAC`.

    A degenerate pair has no preferred basis: at 0 rpm an isotropic rotor's pair is two
    planar modes (u, w), any rotation of them as valid; spinning splits it into backward
    and forward whirl ``(u ∓ i w)/√2``, whose MAC with either planar mode is exactly 1/2 —
    on the threshold, so an eigen-solver's rounding would open and close tracks at random.
    Each circular mode lies entirely in the pair's span (subspace MAC 1): the track
    continues. ``‖Qᴴ s‖² / ‖s‖²`` with ``Q`` an orthonormal basis of the group's shapes."""
    group = np.flatnonzero(mac_col >= GROUP_MAC)
    if group.size < 2 or r not in group:
        return 0.0
    Q, _ = np.linalg.qr(prev[group].T)
    den = float(np.vdot(shape, shape).real)
    return float(np.sum(np.abs(Q.conj().T @ shape) ** 2) / den) if den > 0 else 0.0


def track(
    shapes_seq: list[np.ndarray], n_open: int, mac_min: float = MAC_MIN
) -> tuple[np.ndarray, np.ndarray]:
    """Track modes through a sequence of shape sets (each (m_k, n), sorted by frequency).

    At every step the open tracks are matched one-to-one to the new shapes by MAC (optimal
    assignment against each track's previous shape, so tracks follow shapes that evolve
    slowly across frequency crossings). A track whose best partner has MAC < ``mac_min``
    closes (its mode left the computed set, e.g. became overdamped) — unless the new shape
    lies in the span of its group of previous shapes (:func:`_group_mac`: a degenerate pair
    changing basis, planar at 0 rpm to circular whirl); a shape among the
    first ``n_open`` of its step that continues no track opens a new one (a mode that
    appears along the sweep). Step 0 opens its first ``n_open`` shapes in order.

    Returns ``(index, mac_values)``, both (n_steps, n_tracks): ``index[s, j]`` is the row
    of step ``s`` that continues track ``j`` or −1 where the track is absent; MAC is NaN
    there (1 where a track opens).
    """
    n_steps = len(shapes_seq)
    cols: list[list[int]] = []  # per track: row index per step (−1 absent)
    vals: list[list[float]] = []
    open_tracks: dict[int, np.ndarray] = {}  # track id -> last shape
    for s in range(n_steps):
        cand = np.atleast_2d(shapes_seq[s])
        taken = np.zeros(cand.shape[0], bool)
        matched: dict[int, tuple[int, float]] = {}
        if open_tracks and cand.shape[0]:
            ids = list(open_tracks)
            M = mac(np.array([open_tracks[t] for t in ids]), cand)
            rows, cs = linear_sum_assignment(-M)
            prev = np.array([open_tracks[t] for t in ids])
            for r, c in zip(rows, cs, strict=True):
                v = float(M[r, c])
                if v < mac_min and v >= GROUP_MAC:
                    v = max(v, _group_mac(prev, M[:, c], r, cand[c]))
                if v >= mac_min:
                    matched[ids[r]] = (int(c), v)
                    taken[c] = True
        for t in list(open_tracks):
            if t in matched:
                c, v = matched[t]
                cols[t].append(c)
                vals[t].append(v)
                open_tracks[t] = cand[c]
            else:
                cols[t].append(-1)
                vals[t].append(np.nan)
                del open_tracks[t]
        for c in range(min(n_open, cand.shape[0])):
            if not taken[c]:
                t = len(cols)
                cols.append([-1] * s + [c])
                vals.append([np.nan] * s + [1.0])
                open_tracks[t] = cand[c]
        for t in range(len(cols)):  # closed tracks stay absent
            if len(cols[t]) < s + 1:
                cols[t].append(-1)
                vals[t].append(np.nan)
    if not cols:
        return np.zeros((n_steps, 0), int), np.zeros((n_steps, 0))
    return np.array(cols, dtype=int).T, np.array(vals, dtype=float).T


def take_tracked(values_seq: list[np.ndarray], index: np.ndarray) -> np.ndarray:
    """Gather per-step values (each (m_k,)) along tracks: (n_steps, n_tracks), NaN where absent."""
    out = np.full(index.shape, np.nan)
    for s, v in enumerate(values_seq):
        ok = index[s] >= 0
        out[s, ok] = np.asarray(v, float)[index[s, ok]]
    return out
