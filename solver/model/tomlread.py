"""Validated reading of TOML model files.

Every model file (rotor, thrust bearing, ...) is read through :class:`Table`, which knows
the file it came from and its own dotted path inside that file, so every error names
*file*, *entry* and *problem*::

    assets/w501d/rotor.toml: journal_bearings[2] (BRG3).speed_rpm: must be strictly
    increasing, got [0.0, 3600.0, 1800.0]

Unknown keys are errors (a typo must not silently fall back to a default), listing the keys
that are allowed.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np


class ModelError(ValueError):
    """A model file is missing, malformed or physically invalid.

    Attributes: ``file`` (path), ``entry`` (dotted path inside the file), ``problem``.
    """

    def __init__(self, file: str | Path, entry: str, problem: str):
        self.file = str(file)
        self.entry = entry
        self.problem = problem
        where = f"{self.file}: {entry}" if entry else self.file
        super().__init__(f"{where}: {problem}")


def read_toml(path: str | Path) -> Table:
    """Parse a TOML file and return its root :class:`Table`; errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(path, "", "file not found")
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(path, "", f"not valid TOML: {exc}") from exc
    return Table(data, path, "")


def _fmt(v: Any) -> str:
    s = repr(v)
    return s if len(s) < 80 else s[:77] + "..."


class Table:
    """A TOML table with its origin; typed, checked accessors.

    Accessors take ``key`` and return the converted value; a missing required key, a wrong
    type or a value out of range raises :class:`ModelError` naming ``file: path.key``.
    Call :meth:`finish` after reading to reject keys that were never asked for.
    """

    def __init__(self, data: dict, file: Path, path: str):
        if not isinstance(data, dict):
            raise ModelError(file, path, f"expected a table, got {_fmt(data)}")
        self.data = data
        self.file = file
        self.path = path
        self._seen: set[str] = set()

    # -- location helpers -------------------------------------------------------------
    def where(self, key: str | None = None) -> str:
        if key is None:
            return self.path
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str | None, problem: str) -> ModelError:
        return ModelError(self.file, self.where(key), problem)

    def has(self, key: str) -> bool:
        return key in self.data

    def _get(self, key: str, default: Any, required: bool) -> Any:
        self._seen.add(key)
        if key in self.data:
            return self.data[key]
        if required:
            raise self.error(key, "missing required field")
        return default

    # -- scalars ----------------------------------------------------------------------
    def float(
        self,
        key: str,
        default: float | None = None,
        *,
        required: bool | None = None,
        min: float | None = None,
        max: float | None = None,
        positive: bool = False,
        nonneg: bool = False,
        unit: str = "",
    ) -> float:
        req = default is None if required is None else required
        v = self._get(key, default, req)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(key, f"expected a number{_unit(unit)}, got {_fmt(v)}")
        v = float(v)
        self._check_range(key, v, min, max, positive, nonneg, unit)
        return v

    def int(
        self,
        key: str,
        default: int | None = None,
        *,
        required: bool | None = None,
        min: int | None = None,
        max: int | None = None,
    ) -> int:
        req = default is None if required is None else required
        v = self._get(key, default, req)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(key, f"expected an integer, got {_fmt(v)}")
        if min is not None and v < min:
            raise self.error(key, f"must be >= {min}, got {v}")
        if max is not None and v > max:
            raise self.error(key, f"must be <= {max}, got {v}")
        return v

    def str(
        self,
        key: str,
        default: str | None = None,
        *,
        required: bool | None = None,
        choices: Iterable[str] | None = None,
    ) -> str:
        req = default is None if required is None else required
        v = self._get(key, default, req)
        if not isinstance(v, str):
            raise self.error(key, f"expected a string, got {_fmt(v)}")
        if choices is not None:
            choices = list(choices)
            if v not in choices:
                raise self.error(key, f"must be one of {choices}, got {v!r}")
        return v

    def bool(self, key: str, default: bool | None = None) -> bool:
        v = self._get(key, default, default is None)
        if not isinstance(v, bool):
            raise self.error(key, f"expected true or false, got {_fmt(v)}")
        return v

    # -- arrays -----------------------------------------------------------------------
    def floats(
        self,
        key: str,
        default: Sequence[float] | None = None,
        *,
        length: int | None = None,
        min_length: int = 1,
        min: float | None = None,
        max: float | None = None,
        positive: bool = False,
        nonneg: bool = False,
        increasing: bool = False,
        unit: str = "",
        scalar_ok: bool = False,
    ) -> np.ndarray:
        """A list of numbers (or a scalar when ``scalar_ok``, broadcast to ``length``)."""
        v = self._get(key, default, default is None)
        if scalar_ok and isinstance(v, (int, float)) and not isinstance(v, bool):
            if length is None:
                raise self.error(key, "a scalar needs a known length here")
            v = [float(v)] * length
        if not isinstance(v, (list, tuple)):
            raise self.error(key, f"expected a list of numbers{_unit(unit)}, got {_fmt(v)}")
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise self.error(f"{key}[{i}]", f"expected a number{_unit(unit)}, got {_fmt(x)}")
        arr = np.asarray(v, dtype=float)
        if length is not None and arr.size != length:
            raise self.error(key, f"expected {length} values, got {arr.size}")
        if arr.size < min_length:
            raise self.error(key, f"expected at least {min_length} values, got {arr.size}")
        for i, x in enumerate(arr):
            self._check_range(f"{key}[{i}]", float(x), min, max, positive, nonneg, unit)
        if increasing and arr.size > 1 and not np.all(np.diff(arr) > 0):
            raise self.error(key, f"must be strictly increasing, got {arr.tolist()}")
        return arr

    # -- sub-tables -------------------------------------------------------------------
    def table(self, key: str, *, required: bool = True) -> Table | None:
        v = self._get(key, None, required)
        if v is None:
            return None
        if not isinstance(v, dict):
            raise self.error(key, f"expected a table, got {_fmt(v)}")
        return Table(v, self.file, self.where(key))

    def tables(self, key: str, *, required: bool = True, min_length: int = 0) -> list[Table]:
        """An array of tables (``[[key]]`` or ``key = [{...}, ...]``)."""
        v = self._get(key, [] if not required else None, required)
        if not isinstance(v, list):
            raise self.error(key, f"expected an array of tables, got {_fmt(v)}")
        if len(v) < min_length:
            raise self.error(key, f"expected at least {min_length} entries, got {len(v)}")
        out = []
        for i, item in enumerate(v):
            if not isinstance(item, dict):
                raise self.error(f"{key}[{i}]", f"expected a table, got {_fmt(item)}")
            out.append(Table(item, self.file, f"{self.where(key)}[{i}]"))
        return out

    def finish(self) -> None:
        """Raise on any key that was never read (typos must not vanish)."""
        unknown = sorted(set(self.data) - self._seen)
        if unknown:
            allowed = ", ".join(sorted(self._seen))
            raise self.error(unknown[0], f"unknown key (allowed here: {allowed})")

    # -- internal ---------------------------------------------------------------------
    def _check_range(self, key, v, lo, hi, positive, nonneg, unit):
        if not math.isfinite(v):
            raise self.error(key, f"must be finite, got {v}")
        if positive and v <= 0:
            raise self.error(key, f"must be > 0{_unit(unit)}, got {v}")
        if nonneg and v < 0:
            raise self.error(key, f"must be >= 0{_unit(unit)}, got {v}")
        if lo is not None and v < lo:
            raise self.error(key, f"must be >= {lo:g}{_unit(unit)}, got {v:g}")
        if hi is not None and v > hi:
            raise self.error(key, f"must be <= {hi:g}{_unit(unit)}, got {v:g}")


def _unit(unit: str) -> str:
    return f" (in {unit})" if unit else ""
