"""Shifted Legendre polynomials P_k(2s − 1): ∫₀¹ φ_j φ_k ds = δ_jk / (2k + 1)."""

from __future__ import annotations

from typing import Any, ClassVar

from .base import StrainBasis, recurrence_rows

__all__ = ["Legendre"]


class Legendre(StrainBasis):
    """(k+1) P_{k+1}^{(j)} = (2k+1)(x P_k^{(j)} + j P_k^{(j−1)}) − k P_{k−1}^{(j)}, x = 2s − 1."""

    kind: ClassVar[str] = "legendre"

    def functions(self, s: Any, derivative: int = 0) -> list[Any]:
        def step(k: int, x: Any, pk: Any, pkm1: Any, j: int, prev: Any) -> Any:
            return ((2 * k + 1) * (x * pk + j * prev) - k * pkm1) / (k + 1)

        return recurrence_rows(s, self.degree, derivative, lambda x: x, step)
