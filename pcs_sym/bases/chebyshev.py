"""Chebyshev polynomials T_k(2s − 1), orthogonal with weight 1/√(1 − (2s − 1)²)."""

from __future__ import annotations

from typing import Any, ClassVar

from .base import StrainBasis, recurrence_rows

__all__ = ["Chebyshev"]


class Chebyshev(StrainBasis):
    """T_{k+1}^{(j)} = 2(x T_k^{(j)} + j T_k^{(j−1)}) − T_{k−1}^{(j)}, x = 2s − 1."""

    kind: ClassVar[str] = "chebyshev"

    def functions(self, s: Any, derivative: int = 0) -> list[Any]:
        def step(k: int, x: Any, tk: Any, tkm1: Any, j: int, prev: Any) -> Any:
            return 2 * (x * tk + j * prev) - tkm1

        return recurrence_rows(s, self.degree, derivative, lambda x: x, step)
