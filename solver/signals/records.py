"""Time histories saved by the product: the record type, its reader and its writer.

The layout (``.npz`` and ``.csv``) is documented in ``docs/time_history_format.md``; this
module is its reference implementation. Everything is SI: the time vector in s, each
channel in the SI unit named in ``units`` (one of :data:`SI_UNITS`), metadata keys carry
their unit in the name (``static_load_n``, ``speed_hz``).

Every problem found while reading names the file, the entry and the problem
(:class:`solver.model.tomlread.ModelError`); a record built in memory raises ``ValueError``
with the entry and the problem.
"""

from __future__ import annotations

import json
import math
import re
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from solver.model.tomlread import ModelError

FORMAT = "ssv-time-history"
VERSION = 1
#: Units a channel may carry (SI base and derived; ``1`` for dimensionless).
SI_UNITS = frozenset(
    {"1", "s", "m", "rad", "kg", "N", "N*m", "Pa", "m/s", "rad/s", "m/s^2", "rad/s^2",
     "Hz", "K", "W", "J", "kg*m^2"}
)  # fmt: skip
#: Largest relative deviation of a time step from the mean step.
UNIFORM_RTOL = 1e-6
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")
_NPZ_KEYS = ("format", "version", "time_s", "data", "channel_names", "units", "metadata_json")


class _Invalid(Exception):
    def __init__(self, entry: str, problem: str):
        super().__init__(f"{entry}: {problem}")
        self.entry, self.problem = entry, problem


def _check(time_s: np.ndarray, data: np.ndarray, names: tuple, units: tuple, meta: Any) -> None:
    """Raise :class:`_Invalid` for the first problem of a record."""
    if time_s.ndim != 1 or time_s.size < 2:
        raise _Invalid("time_s", f"must be a 1-D array of >= 2 samples, got shape {time_s.shape}")
    if not np.all(np.isfinite(time_s)):
        raise _Invalid(
            "time_s", f"holds {np.count_nonzero(~np.isfinite(time_s))} non-finite values"
        )
    dt = np.diff(time_s)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise _Invalid(
            "time_s", f"not strictly increasing at index {i + 1} (t = {time_s[i + 1]:.9g} s)"
        )
    mean_dt = (time_s[-1] - time_s[0]) / (time_s.size - 1)
    dev = np.abs(dt - mean_dt).max() / mean_dt
    if dev > UNIFORM_RTOL:
        i = int(np.argmax(np.abs(dt - mean_dt)))
        raise _Invalid(
            "time_s",
            f"not uniformly sampled: step {dt[i]:.9g} s at index {i + 1} vs mean {mean_dt:.9g} s "
            f"(relative deviation {dev:.2g} > {UNIFORM_RTOL:g})",
        )
    if data.ndim != 2 or data.shape[1] != time_s.size:
        raise _Invalid("data", f"must have shape (n_channels, {time_s.size}), got {data.shape}")
    if len(names) != data.shape[0] or len(units) != data.shape[0]:
        raise _Invalid(
            "channel_names",
            f"{len(names)} names and {len(units)} units for {data.shape[0]} channels",
        )
    seen: set[str] = set()
    for name, unit, row in zip(names, units, data, strict=True):
        if not isinstance(name, str) or not _NAME.match(name):
            raise _Invalid(f"channel {name!r}", f"name must match {_NAME.pattern}")
        if name == "time_s":
            raise _Invalid(f"channel {name!r}", "the name time_s is reserved for the time vector")
        if name in seen:
            raise _Invalid(f"channel {name!r}", "duplicate channel name")
        seen.add(name)
        if unit not in SI_UNITS:
            raise _Invalid(
                f"channel {name!r}",
                f"unit {unit!r} is not an SI unit; allowed: {', '.join(sorted(SI_UNITS))}",
            )
        bad = ~np.isfinite(row)
        if bad.any():
            i = int(np.argmax(bad))
            raise _Invalid(
                f"channel {name!r}",
                f"{int(bad.sum())} non-finite values, first at index {i} (t = {time_s[i]:.9g} s)",
            )
    if not isinstance(meta, Mapping):
        raise _Invalid("metadata", f"must be a mapping, got {type(meta).__name__}")
    try:
        json.dumps(dict(meta), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise _Invalid(
            "metadata", f"must be JSON-serializable with finite numbers: {exc}"
        ) from None
    exc_hz = meta.get("excitation_hz")
    if exc_hz is not None:
        ok = isinstance(exc_hz, Mapping) and all(
            isinstance(k, str) and isinstance(v, int | float) and math.isfinite(v) and v > 0
            for k, v in exc_hz.items()
        )
        if not ok:
            raise _Invalid(
                "metadata.excitation_hz", f"must map names to positive Hz, got {exc_hz!r}"
            )


@dataclass(frozen=True)
class TimeHistory:
    """A uniformly sampled multi-channel record (SI units).

    Attributes:
        time_s: sample times, shape ``(n,)``, s, uniform (``UNIFORM_RTOL``).
        data: channel samples, shape ``(n_channels, n)``, each in its unit.
        channel_names: ``(n_channels,)`` names (``[A-Za-z_][A-Za-z0-9_.-]*``).
        units: ``(n_channels,)`` SI units (:data:`SI_UNITS`).
        metadata: JSON-serializable mapping; ``excitation_hz`` (name -> Hz), if present, is
            used by ``ssv spectrum`` as the default excitations.
        source: the file it was read from, or ``None``.
    """

    time_s: np.ndarray
    data: np.ndarray
    channel_names: tuple[str, ...]
    units: tuple[str, ...]
    metadata: Mapping[str, Any] = field(default_factory=dict)
    source: str | None = None

    def __post_init__(self) -> None:
        try:
            _check(self.time_s, self.data, self.channel_names, self.units, self.metadata)
        except _Invalid as exc:
            raise ValueError(f"{exc.entry}: {exc.problem}") from None

    @classmethod
    def from_channels(
        cls,
        time_s: np.ndarray,
        channels: Mapping[str, np.ndarray],
        units: Mapping[str, str],
        metadata: Mapping[str, Any] | None = None,
    ) -> TimeHistory:
        """Build from ``{name: samples (n,)}`` and ``{name: unit}`` (same keys)."""
        if set(units) != set(channels):
            raise ValueError(f"units given for {sorted(units)} but channels are {sorted(channels)}")
        names = tuple(channels)
        data = np.array([np.asarray(channels[n], dtype=float) for n in names])
        return cls(
            np.asarray(time_s, dtype=float),
            data.reshape(len(names), -1),
            names,
            tuple(units[n] for n in names),
            dict(metadata or {}),
        )

    @property
    def fs_hz(self) -> float:
        """Sampling rate ``(n - 1) / (t_last - t_0)``, Hz."""
        return (self.time_s.size - 1) / float(self.time_s[-1] - self.time_s[0])

    @property
    def t0_s(self) -> float:
        return float(self.time_s[0])

    @property
    def excitation_hz(self) -> dict[str, float]:
        """``metadata['excitation_hz']`` or ``{}``."""
        return {str(k): float(v) for k, v in dict(self.metadata.get("excitation_hz", {})).items()}

    def index(self, name: str) -> int:
        """Row of channel ``name``; ``KeyError`` naming the channels otherwise."""
        try:
            return self.channel_names.index(name)
        except ValueError:
            raise KeyError(
                f"no channel {name!r}; channels: {', '.join(self.channel_names)}"
            ) from None

    def channel(self, name: str) -> np.ndarray:
        """Samples of channel ``name``, shape ``(n,)``."""
        return self.data[self.index(name)]


def write_time_history(path: str | Path, record: TimeHistory) -> Path:
    """Write ``record`` to ``path``: ``.npz`` (compressed) or ``.csv``, by suffix."""
    path = Path(path)
    suffix = path.suffix.lower()
    meta = json.dumps(dict(record.metadata), allow_nan=False)
    if suffix == ".npz":
        np.savez_compressed(
            path,
            format=np.array(FORMAT),
            version=np.array(VERSION),
            time_s=record.time_s,
            data=record.data,
            channel_names=np.array(record.channel_names, dtype=str),
            units=np.array(record.units, dtype=str),
            metadata_json=np.array(meta),
        )
    elif suffix == ".csv":
        table = np.column_stack([record.time_s, record.data.T])
        header = "\n".join(
            [
                f"{FORMAT} {VERSION}",
                f"metadata: {meta}",
                "units: " + ",".join(("s", *record.units)),
                ",".join(("time_s", *record.channel_names)),
            ]
        )
        np.savetxt(path, table, fmt="%.17g", delimiter=",", header=header, comments="# ")
    else:
        raise ValueError(f"{path}: unknown suffix {path.suffix!r}; use .npz or .csv")
    return path


def _read_npz(path: Path) -> TimeHistory:
    try:
        npz = np.load(path, allow_pickle=False)
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        raise ModelError(path, "", f"not a readable .npz archive: {exc}") from None
    with npz:
        missing = [k for k in _NPZ_KEYS if k not in npz.files]
        if missing:
            raise ModelError(path, missing[0], f"missing array; required: {', '.join(_NPZ_KEYS)}")
        try:
            arrays = {k: npz[k] for k in _NPZ_KEYS}
        except ValueError as exc:  # object arrays need pickle, which is refused
            raise ModelError(path, "", f"unreadable array: {exc}") from None
    fmt = str(arrays["format"])
    if fmt != FORMAT:
        raise ModelError(path, "format", f"expected {FORMAT!r}, got {fmt!r}")
    version = int(arrays["version"])
    if version != VERSION:
        raise ModelError(path, "version", f"unsupported version {version}; this reader: {VERSION}")
    for key in ("time_s", "data"):
        if not np.issubdtype(arrays[key].dtype, np.number):
            raise ModelError(path, key, f"must be numeric, got dtype {arrays[key].dtype}")
    try:
        meta = json.loads(str(arrays["metadata_json"]))
    except json.JSONDecodeError as exc:
        raise ModelError(path, "metadata_json", f"not valid JSON: {exc}") from None
    return _build(
        path,
        arrays["time_s"].astype(float),
        arrays["data"].astype(float),
        tuple(str(s) for s in np.atleast_1d(arrays["channel_names"])),
        tuple(str(s) for s in np.atleast_1d(arrays["units"])),
        meta,
    )


def _read_csv(path: Path) -> TimeHistory:
    header: list[str] = []
    try:
        with path.open(encoding="utf-8") as fh:
            for line in fh:
                if not line.startswith("#"):
                    break
                header.append(line[1:].strip())
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(path, "", f"not a readable text file: {exc}") from None
    if len(header) < 4 or header[0] != f"{FORMAT} {VERSION}":
        got = header[0] if header else "no header"
        raise ModelError(path, "header", f"first line must be '# {FORMAT} {VERSION}', got {got!r}")
    if not header[1].startswith("metadata: "):
        raise ModelError(path, "header line 2", "must be '# metadata: {json}'")
    if not header[2].startswith("units: "):
        raise ModelError(path, "header line 3", "must be '# units: s,unit1,...'")
    try:
        meta = json.loads(header[1][len("metadata: ") :])
    except json.JSONDecodeError as exc:
        raise ModelError(path, "metadata", f"not valid JSON: {exc}") from None
    units = [u.strip() for u in header[2][len("units: ") :].split(",")]
    cols = [c.strip() for c in header[3].split(",")]
    if not cols or cols[0] != "time_s" or (units and units[0] != "s"):
        raise ModelError(path, "header line 4", "first column must be time_s in s")
    if len(units) != len(cols):
        raise ModelError(path, "units", f"{len(units)} units for {len(cols)} columns")
    try:
        table = np.loadtxt(path, delimiter=",", comments="#", ndmin=2)
    except ValueError as exc:
        raise ModelError(path, "data", f"not a numeric table: {exc}") from None
    if table.shape[1] != len(cols):
        raise ModelError(path, "data", f"{table.shape[1]} columns but {len(cols)} named")
    return _build(path, table[:, 0], table[:, 1:].T, tuple(cols[1:]), tuple(units[1:]), meta)


def _build(
    path: Path, t: np.ndarray, data: np.ndarray, names: tuple, units: tuple, meta
) -> TimeHistory:
    try:
        _check(t, data, names, units, meta)
    except _Invalid as exc:
        raise ModelError(path, exc.entry, exc.problem) from None
    return TimeHistory(t, data, names, units, meta, source=str(path))


def read_time_history(path: str | Path) -> TimeHistory:
    """Read and validate a time history (``.npz`` or ``.csv``); errors are ModelError."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(path, "", "file not found")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return _read_npz(path)
    if suffix == ".csv":
        return _read_csv(path)
    raise ModelError(path, "", f"unknown suffix {path.suffix!r}; expected .npz or .csv")
