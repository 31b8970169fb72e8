"""The value checks of the configuration: each a one-line :class:`ConfigError` naming the key.

Shared by :mod:`pcs_sym.config` and :mod:`pcs_sym.config_bodies` (``path`` is the key's
place in the TOML, e.g. ``joints[0].at``).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .errors import ConfigError

_ROTATION_TOL = 1e-9
_LENGTH_RTOL = 1e-12


def _show(value: Any) -> str:
    """Short one-line representation of an offending value."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _fail(path: str, expected: str, value: Any) -> ConfigError:
    return ConfigError(f"{path}: expected {expected}, got {_show(value)}")


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _number(value: Any, path: str, expected: str = "a number") -> float:
    """A finite real number (ints accepted, bools rejected) as a Python float."""
    if not _is_number(value):
        raise _fail(path, expected, value)
    try:
        x = float(value)
    except OverflowError:  # an integer literal beyond the float range, e.g. 10**400
        x = math.inf
    if not math.isfinite(x):
        finite = "a finite " + expected[2:] if expected.startswith("a ") else "a finite number"
        raise _fail(path, finite, value)
    return x + 0.0  # normalizes -0.0 to 0.0 so that equal configs hash equally


def _positive(value: Any, path: str, unit: str) -> float:
    expected = f"a positive number ({unit})"
    x = _number(value, path, expected)
    if x <= 0.0:
        raise _fail(path, expected, value)
    return x


def _nonnegative(value: Any, path: str, unit: str) -> float:
    expected = f"a non-negative number ({unit})"
    x = _number(value, path, expected)
    if x < 0.0:
        raise _fail(path, expected, value)
    return x


def _integer(
    value: Any, path: str, minimum: int, what: str = "", maximum: int | None = None
) -> int:
    if maximum is None:
        expected = f"an integer >= {minimum}{what}"
    else:
        expected = f"an integer in [{minimum}, {maximum}]{what}"
    if not isinstance(value, numbers.Integral) or isinstance(value, (bool, np.bool_)):
        raise _fail(path, expected, value)
    n = int(value)
    if n < minimum or (maximum is not None and n > maximum):
        raise _fail(path, expected, value)
    return n


def _choice(value: Any, path: str, options: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in options:
        listed = ", ".join(repr(o) for o in options)
        raise _fail(path, f"one of {listed}", value)
    return value


def _as_list(value: Any) -> list[Any] | None:
    """A list/tuple/ndarray as a list; anything else (including strings) as None."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return list(value)
    return None


def _vector3(value: Any, path: str, unit: str = "") -> tuple[float, float, float]:
    suffix = f" ({unit})" if unit else ""
    items = _as_list(value)
    if items is None:
        raise _fail(path, f"3 numbers{suffix}", value)
    if len(items) != 3:
        raise ConfigError(f"{path}: expected 3 numbers{suffix}, got {len(items)}")
    x, y, z = (_number(v, f"{path}[{i}]") for i, v in enumerate(items))
    return (x, y, z)


def _number_rows(rows: list[Any], path: str, width: int, row: str) -> list[tuple[float, ...]]:
    """Each entry of ``rows`` as ``width`` finite numbers (``row`` names the expected row)."""
    out = []
    for i, entry in enumerate(rows):
        items = _as_list(entry)
        if items is None or len(items) != width:
            raise _fail(f"{path}[{i}]", row, entry)
        out.append(tuple(_number(v, f"{path}[{i}][{j}]") for j, v in enumerate(items)))
    return out


def _rotation(value: Any, path: str) -> tuple[tuple[float, float, float], ...]:
    expected = "a 3x3 proper rotation matrix"
    rows = _as_list(value)
    if rows is None or len(rows) != 3:
        raise _fail(path, f"{expected} (3 rows of 3 numbers)", value)
    matrix = _number_rows(rows, path, 3, "a row of 3 numbers")
    r = np.array(matrix)
    orthogonal = np.max(np.abs(r.T @ r - np.eye(3))) <= _ROTATION_TOL
    if not orthogonal or abs(np.linalg.det(r) - 1.0) > _ROTATION_TOL:
        raise ConfigError(
            f"{path}: expected {expected} (R^T R = I within 1e-9, det = +1), "
            f"got {_show(r.tolist())}"
        )
    return tuple(matrix)  # type: ignore[return-value, arg-type]


def _name(value: Any, path: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise _fail(path, "a non-empty string", value)
    return value


def _table(value: Any, path: str, allowed: Sequence[str]) -> Mapping[str, Any]:
    """A mapping with only the allowed keys."""
    if not isinstance(value, Mapping):
        raise _fail(path, "a table", value)
    for key in value:
        if key not in allowed:
            full = f"{path}.{key}" if path else str(key)
            raise ConfigError(
                f"{full}: unknown key (expected one of: {', '.join(sorted(allowed))})"
            )
    return value


def _set(obj: Any, **values: Any) -> None:
    for key, val in values.items():
        object.__setattr__(obj, key, val)


def _within_length(value: float, length: float, path: str, what: str) -> float:
    """Check 0 < value <= length (with a relative round-off tolerance); clamp to length."""
    if not 0.0 < value <= length * (1.0 + _LENGTH_RTOL):
        raise _fail(path, f"{what} in (0, {length!r}] (m, the rod length)", value)
    return min(value, length)


def _array_of_tables(value: Any, path: str) -> list[Mapping[str, Any]]:
    items = _as_list(value)
    if items is None:
        raise _fail(path, "an array of tables", value)
    for i, item in enumerate(items):
        if not isinstance(item, Mapping):
            raise _fail(f"{path}[{i}]", "a table", item)
    return items


def _kind(entry: Mapping[str, Any], path: str, kinds: Sequence[str]) -> str:
    if "kind" not in entry:
        raise ConfigError(f"{path}.kind: missing (expected one of {', '.join(kinds)})")
    return _choice(entry["kind"], f"{path}.kind", kinds)


def _pose(rotation: Any, position: Any) -> np.ndarray:
    """The 4 × 4 pose (``rotation``, ``position``) of a frame offset."""
    g = np.eye(4)
    g[:3, :3], g[:3, 3] = np.array(rotation), np.array(position)
    return g


def _placement(at: float | None, position: Any, rotation: Any) -> dict[str, Any]:
    """The TOML entries of a frame offset: ``at`` (when set), ``position``, ``rotation``."""
    out: dict[str, Any] = {} if at is None else {"at": at}
    out["position"] = list(position)
    out["rotation"] = [list(r) for r in rotation]
    return out
