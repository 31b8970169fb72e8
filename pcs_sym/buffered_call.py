"""Calls of a CasADi Function through ``Function.buffer``: no DM conversion per call.

A plain Python call of a compiled Function converts every argument and result between
NumPy and CasADi matrices (about 0.1 ms a call on this project's machines, where a small
compiled right-hand side takes a few µs); the buffered call hands NumPy memory to the
Function's own buffers instead.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = ["BufferedCall"]


class BufferedCall:
    """Evaluate a Function through ``Function.buffer`` into preallocated dense arrays.

    ``call(*args)`` takes C-contiguous float arrays whose flat order is the input's
    column-major order and returns the outputs as arrays of the output's shape (views of
    buffers reused by the next call).
    """

    def __init__(self, f: ca.Function) -> None:
        self.f = f
        self._buf, self._eval = f.buffer()
        self._out = []
        for i in range(f.n_out()):
            r, c = f.size_out(i)
            flat = np.zeros(r * c)
            self._buf.set_res(i, memoryview(flat))  # type: ignore[call-arg, arg-type]
            self._out.append((flat, r, c))
        self._args: list[np.ndarray] = []

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        self._args = [np.ascontiguousarray(a, dtype=float).ravel() for a in args]
        for i, a in enumerate(self._args):
            self._buf.set_arg(i, memoryview(a))  # type: ignore[call-arg, arg-type]
        self._eval()
        return [flat.reshape((r, c), order="F") for flat, r, c in self._out]

    def stats(self) -> dict[str, Any]:
        """The Function's statistics of the last call (e.g. a QP solver's status)."""
        return dict(self._buf.stats())  # type: ignore[attr-defined]
