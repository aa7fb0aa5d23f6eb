"""JSON records of solver results: the one home of the output contracts (issue 9).

The CLI's ``--json``, the explorer's exports and the tests build their records here, so a
key is written in one place. Keys are never renamed (SI units; NaN/inf become null when the
record is serialized by :func:`to_jsonable`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np


def to_jsonable(x: Any) -> Any:
    """Plain JSON types: arrays to lists, non-finite floats to None, complex to {re, im}."""
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return to_jsonable(x.tolist())
    if isinstance(x, str):  # str subclasses (Status) first: plain strings
        return str(x)
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, (complex, np.complexfloating)):
        return {"re": float(x.real), "im": float(x.imag)}
    if isinstance(x, Path):
        return str(x)
    return x


def mode_records(modes, *, regions: list[str] | None = None, M=None) -> list[dict]:
    """One record per mode: ``number`` (1-based), ``frequency_hz``, ``h``, ``direction``,
    ``whirl``, ``whirl_ratio``, ``axial_participation``, ``energy_share``, ``eigenvalue``;
    ``region``/``region_share`` (where the mode lives) when ``regions`` and ``M`` are given."""
    from solver.linear.modal import region_shares

    out = []
    for k in range(len(modes)):
        rec = {
            "number": k + 1,
            "frequency_hz": float(modes.frequency_hz[k]),
            "h": float(modes.h[k]),
            "direction": modes.direction[k],
            "whirl": modes.whirl[k],
            "whirl_ratio": float(modes.whirl_ratio[k]),
            "axial_participation": float(modes.axial_participation[k]),
            "energy_share": {
                "horizontal": float(modes.energy_share[k, 0]),
                "vertical": float(modes.energy_share[k, 1]),
                "axial": float(modes.energy_share[k, 2]),
            },
            "eigenvalue": complex(modes.eigenvalues[k]),
        }
        if regions is not None and M is not None:
            rs = region_shares(modes.shapes[k], M, regions)
            rec["region"], rec["region_share"] = max(rs.items(), key=lambda kv: kv[1])
        out.append(rec)
    return out


def shape_record(modes, k: int, normalize: str = "max") -> dict:
    """Complex shape of mode k per node (u, w, theta, psi lists; axial scalar) as {re, im};
    ``normalize``: "max" (largest translation 1) or "per-direction" (SPEC §5)."""
    from solver.linear.modal import normalize_per_direction

    if normalize == "per-direction":
        d = normalize_per_direction(modes.shapes[k], modes.n_nodes)
    else:
        d = modes.node_shapes(k)
    return {key: {"re": np.real(v), "im": np.imag(v)} for key, v in d.items()}


def pad_records(bearing) -> list[dict]:
    """Per pad of a :class:`solver.thrust.BearingResult`: side, index, tilt, load, min film."""
    return [
        {
            "side": bearing.pad_side[i],
            "index": int(bearing.pad_index[i]),
            "tilt_rad": float(bearing.tilt_rad[i]),
            "load_n": float(bearing.load_n[i]),
            "min_film_m": float(bearing.pad_min_film_m[i]),
        }
        for i in range(len(bearing.pad_side))
    ]


def equilibrium_record(eq) -> dict:
    """A :class:`solver.coupled.CoupledEquilibrium`: collar coordinates, film loads, journal
    reactions, status."""
    return {
        "load_n": eq.load_n,
        "y_m": eq.y_m,
        "theta_rad": eq.theta_rad,
        "psi_rad": eq.psi_rad,
        "mx_nm": eq.mx_nm,
        "mz_nm": eq.mz_nm,
        "fy_n": eq.fy_n,
        "min_film_m": eq.min_film_m,
        "force_model": eq.force_model,
        "status": eq.status,
        "message": eq.message,
        "reactions": [
            {"bearing": n, "fx_n": f[0], "fz_n": f[1]}
            for n, f in zip(eq.bearing_names, eq.reactions_n, strict=True)
        ],
    }


def operating_point_record(op) -> dict:
    """A :class:`solver.operating.OperatingPoint`: load, speed, coupled or not, status, collar
    state and film loads (null for a thrust-free point), pads when the film was solved."""
    out = {
        "load_n": op.load_n,
        "speed_rad_s": op.speed_rad_s,
        "coupled": op.coupled,
        "status": op.status,
        "message": op.message,
        "y_m": op.y_m,
        "theta_rad": op.theta_rad,
        "psi_rad": op.psi_rad,
        "mx_nm": op.mx_nm,
        "mz_nm": op.mz_nm,
    }
    if op.bearing is not None:
        out["min_film_m"] = op.bearing.min_film_m
        out["pads"] = pad_records(op.bearing)
    return out


def modes_document(op, *, shapes: bool = True, regions: list[str] | None = None) -> dict:
    """The modes of an operating point with its load and speed (the explorer's export)."""
    M = None if op.system is None else op.system.M
    rows = mode_records(op.modes, regions=regions, M=M)
    if shapes:
        for k, r in enumerate(rows):
            r["shape"] = shape_record(op.modes, k)
    return {
        "load_n": op.load_n,
        "speed_rad_s": op.speed_rad_s,
        "coupled": op.coupled,
        "modes": rows,
    }
