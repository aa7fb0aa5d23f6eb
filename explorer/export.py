"""Exports of the current operating point: modes (JSON, CSV) and equilibrium (JSON).

The records come from :mod:`solver.records` (the same contract as ``ssv modes --json``:
``number``, ``frequency_hz``, ``h``, ``direction``, ``whirl``, ``axial_participation``, …;
mode shapes per node ``[u, w, theta, psi]`` and the axial DOF as real and imaginary parts,
largest translational component 1). SI units.
"""

from __future__ import annotations

import csv
import io
import json

from solver.operating import OperatingPoint
from solver.records import modes_document, operating_point_record, to_jsonable

CSV_KEYS = ["number", "frequency_hz", "h", "direction", "whirl", "axial_participation"]


def modes_dict(p: OperatingPoint, shapes: bool = True) -> dict:
    return to_jsonable(modes_document(p, shapes=shapes))


def equilibrium_dict(p: OperatingPoint) -> dict:
    return to_jsonable(operating_point_record(p))


def modes_json(p: OperatingPoint) -> bytes:
    return json.dumps(modes_dict(p), indent=1).encode()


def equilibrium_json(p: OperatingPoint) -> bytes:
    return json.dumps(equilibrium_dict(p), indent=1).encode()


def modes_csv(p: OperatingPoint) -> bytes:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(CSV_KEYS + ["load_n", "speed_rad_s"])
    for d in modes_dict(p, shapes=False)["modes"]:
        w.writerow([d[k] for k in CSV_KEYS] + [p.load_n, p.speed_rad_s])
    return buf.getvalue().encode()
