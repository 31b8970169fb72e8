"""The constant basis φ_0 = 1 (PCS, p = 0): the strain is constant on each section."""

from __future__ import annotations

from typing import Any, ClassVar

from pcs_sym.errors import ConfigError

from .base import StrainBasis

__all__ = ["Constant"]


class Constant(StrainBasis):
    """φ_0(s) = 1; Φ = I_m, the closed-form PCS kinematics (Renda et al. 2018)."""

    kind: ClassVar[str] = "constant"

    def __init__(self, degree: int = 0) -> None:
        super().__init__(degree)
        if degree != 0:
            raise ConfigError(f"strain_basis.degree: the constant basis has degree 0, got {degree}")

    def functions(self, s: Any, derivative: int = 0) -> list[Any]:
        if derivative < 0:
            raise ValueError(f"derivative: expected >= 0, got {derivative}")
        zero = 0 * s
        return [zero + 1 if derivative == 0 else zero]
