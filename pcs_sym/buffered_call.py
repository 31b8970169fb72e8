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
    """Evaluate a Function through ``Function.buffer`` into preallocated arrays.

    ``call(*args)`` takes one float array per input, of the input's number of nonzeros (a
    dense input: its column-major order), and returns the outputs as dense arrays of the
    outputs' shapes: views of buffers reused by the next call for a dense output, a new
    array scattered from the nonzeros for a structurally sparse one. A wrong number of
    arguments or a wrong size raises ValueError (the buffer would read stale or short data).
    """

    def __init__(self, f: ca.Function) -> None:
        self.f = f
        self._buf, self._eval = f.buffer()
        self._nnz_in = [f.nnz_in(i) for i in range(f.n_in())]
        self._out: list[tuple[np.ndarray, int, int, tuple[np.ndarray, np.ndarray] | None]] = []
        for i in range(f.n_out()):
            sp = f.sparsity_out(i)
            r, c = sp.shape
            flat = np.zeros(sp.nnz())
            self._buf.set_res(i, memoryview(flat))  # type: ignore[call-arg, arg-type]
            where = None if sp.is_dense() else (np.array(sp.row()), np.array(sp.get_col()))
            self._out.append((flat, r, c, where))
        self._args: list[np.ndarray] = []

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        name = self.f.name()
        if len(args) != len(self._nnz_in):
            raise ValueError(f"{name}: expected {len(self._nnz_in)} inputs, got {len(args)}")
        self._args = [np.ascontiguousarray(a, dtype=float).ravel() for a in args]
        for i, (a, nnz) in enumerate(zip(self._args, self._nnz_in, strict=True)):
            if a.size != nnz:
                raise ValueError(
                    f"{name}: input {self.f.name_in(i)} expected {nnz} values, got {a.size}"
                )
            self._buf.set_arg(i, memoryview(a))  # type: ignore[call-arg, arg-type]
        self._eval()
        return [self._dense(*out) for out in self._out]

    @staticmethod
    def _dense(
        flat: np.ndarray, r: int, c: int, where: tuple[np.ndarray, np.ndarray] | None
    ) -> np.ndarray:
        if where is None:
            return flat.reshape((r, c), order="F")
        out = np.zeros((r, c))
        out[where] = flat
        return out

    def stats(self) -> dict[str, Any]:
        """The Function's statistics of the last call (e.g. a QP solver's status)."""
        return dict(self._buf.stats())  # type: ignore[attr-defined]
