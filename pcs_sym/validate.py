"""Checks of numeric API arguments: shape and finiteness, one-line :class:`ShapeError` messages.

>>> from pcs_sym.validate import vector
>>> vector([1, 2, 3], 3, "tip_force")
array([1., 2., 3.])
>>> vector([1, 2], 3, "tip_force")
Traceback (most recent call last):
...
pcs_sym.errors.ShapeError: tip_force: expected shape (3,), got (2,)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import ShapeError, UsageError

__all__ = ["vector", "finite_scalar", "finite_array"]


def finite_array(value: Any, name: str) -> np.ndarray:
    """``value`` as a float array whose entries are all finite (else :class:`ShapeError`)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"{name}: expected numbers, got {type(value).__name__}") from None
    if not np.all(np.isfinite(arr)):
        bad = arr.reshape(-1)[~np.isfinite(arr.reshape(-1))][0]
        raise ShapeError(f"{name}: expected finite values, got {bad}")
    return arr


def vector(value: Any, n: int, name: str) -> np.ndarray:
    """``value`` as a finite float vector of shape ``(n,)`` (a column ``(n, 1)`` is accepted)."""
    arr = finite_array(value, name)
    if arr.size != n or (arr.ndim > 1 and max(arr.shape) != n):
        raise ShapeError(f"{name}: expected shape ({n},), got {arr.shape}")
    return arr.reshape(n)


def finite_scalar(value: Any, name: str) -> float:
    """``value`` as a finite Python float (else :class:`UsageError`)."""
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise UsageError(f"{name}: expected a finite number, got {value!r}") from None
    if not math.isfinite(x):
        raise UsageError(f"{name}: expected a finite number, got {value!r}")
    return x
