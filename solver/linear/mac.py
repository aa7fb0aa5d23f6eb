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


def track(shapes_seq: list[np.ndarray], n_track: int) -> tuple[np.ndarray, np.ndarray]:
    """Track ``n_track`` modes through a sequence of shape sets (each (m_k, n), m_k ≥ n_track).

    Returns ``(index, mac_values)``, both (n_steps, n_track): ``index[s, j]`` is the row of
    step ``s`` that continues track ``j`` (step 0 is the identity). Matching compares with
    the previous step's shapes of each track, so tracks follow shapes that evolve slowly
    along the sweep, across frequency crossings.
    """
    n_steps = len(shapes_seq)
    index = np.zeros((n_steps, n_track), dtype=int)
    vals = np.ones((n_steps, n_track))
    index[0] = np.arange(n_track)
    ref = shapes_seq[0][:n_track]
    for s in range(1, n_steps):
        cand = shapes_seq[s]
        order, v = match_modes(ref, cand)
        index[s] = order
        vals[s] = v
        ref = cand[order]
    return index, vals
