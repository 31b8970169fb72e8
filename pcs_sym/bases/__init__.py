"""Strain bases on one section: ξ(s) = ξ*(s) + B Φ(s) q_i, local coordinate s ∈ [0, 1].

A basis is one class (:class:`StrainBasis`, :mod:`pcs_sym.bases.base`) in one file, listed
in :data:`REGISTRY`; the config, the model and every user of q's layout read it from here:

- ``"constant"`` (:mod:`.constant`): φ_0 = 1 (PCS; p = 0),
- ``"legendre"`` (:mod:`.legendre`): shifted Legendre P_k(2s − 1),
- ``"chebyshev"`` (:mod:`.chebyshev`): T_k(2s − 1),
- ``"monomial"`` (:mod:`.monomial`): s^k.

>>> b = strain_basis("legendre", 2)
>>> b.values([0.0, 0.5, 1.0]).round(12).tolist()
[[1.0, -1.0, 1.0], [1.0, 0.0, -0.5], [1.0, 1.0, 1.0]]
>>> b.Phi(0.5, 2).shape
(2, 6)
>>> b.quadrature_points
4
"""

from __future__ import annotations

from pcs_sym.errors import ConfigError

from .base import MAGNUS_TOLERANCE, StrainBasis, mode_selection, selected_modes
from .chebyshev import Chebyshev
from .constant import Constant
from .legendre import Legendre
from .monomial import Monomial

__all__ = [
    "KINDS",
    "MAGNUS_TOLERANCE",
    "REGISTRY",
    "StrainBasis",
    "strain_basis",
    "mode_selection",
    "selected_modes",
]

#: kind → class; adding a basis is one class and one line here (docs/extending.md).
REGISTRY: dict[str, type[StrainBasis]] = {
    "constant": Constant,
    "legendre": Legendre,
    "chebyshev": Chebyshev,
    "monomial": Monomial,
}
KINDS: tuple[str, ...] = tuple(REGISTRY)


def strain_basis(kind: str = "constant", degree: int = 0) -> StrainBasis:
    """The registered basis ``kind`` of degree p (a one-line ConfigError otherwise)."""
    if kind not in REGISTRY:
        raise ConfigError(f"strain_basis.kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    return REGISTRY[kind](degree)
