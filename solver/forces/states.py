"""Collar-state files for batch evaluation (``ssv thrust --states FILE``).

``.npy``: an (N, 6) float array; ``.csv``: a header ``y,theta,psi,ydot,thetadot,psidot``
(the :mod:`solver.collar` order) and N rows, SI units (m, rad, rad, m/s, rad/s, rad/s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from solver.collar import STATE
from solver.model.tomlread import ModelError


def read_states(path: str | Path) -> np.ndarray:
    """States (N, 6) from an ``.npy`` or ``.csv`` file; errors name the file and the problem."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(path, "", "file not found")
    if path.suffix == ".npy":
        try:
            q = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise ModelError(path, "", f"not a readable .npy array: {exc}") from None
        if q.ndim != 2 or q.shape[1] != 6:
            raise ModelError(path, "", f"expected an (N, 6) array in the order {STATE}, got shape "
                             f"{q.shape}")  # fmt: skip
    elif path.suffix == ".csv":
        lines = path.read_text().strip().splitlines()
        if not lines:
            raise ModelError(path, "", "empty file")
        header = [h.strip() for h in lines[0].split(",")]
        if tuple(header) != STATE:
            raise ModelError(path, "header", f"expected {','.join(STATE)}, got {lines[0]!r}")
        rows = []
        for k, line in enumerate(lines[1:], start=2):
            cells = line.split(",")
            try:
                vals = [float(c) for c in cells]
            except ValueError:
                raise ModelError(path, f"line {k}", f"expected 6 numbers, got {line!r}") from None
            if len(vals) != 6:
                raise ModelError(path, f"line {k}", f"expected 6 numbers, got {len(vals)}")
            rows.append(vals)
        q = np.array(rows, float).reshape(-1, 6)
    else:
        raise ModelError(path, "", f"unknown states file type {path.suffix!r} (use .npy or .csv)")
    if not np.all(np.isfinite(q)):
        bad = int(np.flatnonzero(~np.isfinite(q).all(axis=1))[0])
        raise ModelError(path, f"row {bad}", "states must be finite numbers")
    return np.asarray(q, float)
