"""Monomials s^k (d^j s^k / ds^j = k!/(k − j)! s^{k−j})."""

from __future__ import annotations

from typing import Any, ClassVar

from .base import StrainBasis, falling_factorial

__all__ = ["Monomial"]


class Monomial(StrainBasis):
    """φ_k(s) = s^k, k = 0…p."""

    kind: ClassVar[str] = "monomial"

    def functions(self, s: Any, derivative: int = 0) -> list[Any]:
        if derivative < 0:
            raise ValueError(f"derivative: expected >= 0, got {derivative}")
        zero = 0 * s
        one = zero + 1
        out = []
        for k in range(self.degree + 1):
            if k < derivative:
                out.append(zero)
                continue
            term = one * falling_factorial(k, derivative)
            for _ in range(k - derivative):
                term = term * s
            out.append(term)
        return out
