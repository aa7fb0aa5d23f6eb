"""Exports of the current operating point: modes (JSON, CSV) and equilibrium (JSON).

SI units; keys follow ``ssv modes --json`` (``frequency_hz``, ``h``, ``direction``,
``whirl``, ``axial_participation``). Mode shapes are per node ``[u, w, theta, psi]`` and
the axial DOF, as real and imaginary parts, normalised as the solver returns them (largest
translational component 1).
"""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np

from explorer.compute import OperatingPoint


def _num(x) -> float | None:
    v = float(x)
    return v if math.isfinite(v) else None


def modes_dict(p: OperatingPoint, shapes: bool = True) -> dict:
    m = p.modes
    modes = []
    for k in range(len(m)):
        d = {
            "index": k,
            "frequency_hz": _num(m.frequency_hz[k]),
            "h": _num(m.h[k]),
            "direction": m.direction[k],
            "whirl": m.whirl[k],
            "axial_participation": _num(m.axial_participation[k]),
        }
        if shapes:
            ns = m.node_shapes(k)
            d["shape"] = {
                key: {"re": np.real(v).tolist(), "im": np.imag(v).tolist()}
                for key, v in ns.items()
                if key != "axial"
            }
            d["shape"]["axial"] = {
                "re": float(np.real(ns["axial"])),
                "im": float(np.imag(ns["axial"])),
            }
        modes.append(d)
    return {
        "load_n": p.load_n,
        "speed_rad_s": p.speed_rad_s,
        "coupled": p.coupled,
        "modes": modes,
    }


def equilibrium_dict(p: OperatingPoint) -> dict:
    out = {
        "load_n": p.load_n,
        "speed_rad_s": p.speed_rad_s,
        "coupled": p.coupled,
        "status": p.status,
        "message": p.message,
        "y_m": _num(p.y_m),
        "theta_rad": _num(p.theta_rad),
        "psi_rad": _num(p.psi_rad),
        "mx_nm": _num(p.mx_nm),
        "mz_nm": _num(p.mz_nm),
    }
    b = p.bearing
    if b is not None:
        out["min_film_m"] = _num(b.min_film_m)
        out["pads"] = [
            {
                "side": b.pad_side[i],
                "index": int(b.pad_index[i]),
                "tilt_rad": _num(b.tilt_rad[i]),
                "load_n": _num(b.load_n[i]),
                "min_film_m": _num(b.pad_min_film_m[i]),
            }
            for i in range(len(b.pad_side))
        ]
    return out


def modes_json(p: OperatingPoint) -> bytes:
    return json.dumps(modes_dict(p), indent=1).encode()


def equilibrium_json(p: OperatingPoint) -> bytes:
    return json.dumps(equilibrium_dict(p), indent=1).encode()


def modes_csv(p: OperatingPoint) -> bytes:
    keys = ["index", "frequency_hz", "h", "direction", "whirl", "axial_participation"]
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(keys + ["load_n", "speed_rad_s"])
    for d in modes_dict(p, shapes=False)["modes"]:
        w.writerow([d[k] for k in keys] + [p.load_n, p.speed_rad_s])
    return buf.getvalue().encode()
