"""Strain bases on one section: ξ(s) = ξ*(s) + B Φ(s) q, local coordinate s ∈ [0, 1].

Scalar functions φ_k(s), k = 0…p (docs/rods.md):

- ``"constant"``: φ_0 = 1 (PCS; p = 0),
- ``"legendre"``: shifted Legendre P_k(2s − 1), ∫₀¹ φ_j φ_k ds = δ_jk / (2k + 1),
- ``"chebyshev"``: T_k(2s − 1), orthogonal with weight 1/√(1 − (2s − 1)²),
- ``"monomial"``: s^k.

Values and derivatives come from the three-term recurrences (and their derivatives), written
with ``+ − *`` only, so the same code evaluates NumPy arrays and CasADi SX/MX expressions.
For m selected strain modes the section's coordinates are ordered mode-major,
q_i = (q_{mode 1, k=0..p}, q_{mode 2, k=0..p}, …), so

    Φ(s) = I_m ⊗ φ(s)ᵀ  (m × m(p+1)),   and the strain matrix  B Φ(s)  (6 × m(p+1)).

>>> b = PolynomialBasis("legendre", 2)
>>> b.values([0.0, 0.5, 1.0]).round(12).tolist()
[[1.0, -1.0, 1.0], [1.0, 0.0, -0.5], [1.0, 1.0, 1.0]]
>>> b.Phi(0.5, 2).shape
(2, 6)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import casadi as ca
import numpy as np

from pcs_sym.errors import ConfigError

__all__ = ["KINDS", "PolynomialBasis", "basis_functions", "mode_selection"]

Kind = Literal["constant", "legendre", "chebyshev", "monomial"]
KINDS: tuple[str, ...] = ("constant", "legendre", "chebyshev", "monomial")


def basis_functions(kind: str, degree: int, s: Any, derivative: int = 0) -> list[Any]:
    """[d^j φ_k / ds^j](s) for k = 0…degree, j = ``derivative``; s a number, array or SX/MX.

    Recurrences in x = 2s − 1 (d/ds = 2 d/dx), differentiated j times (Leibniz):
    Legendre (k+1) P_{k+1}^{(j)} = (2k+1)(x P_k^{(j)} + j P_k^{(j−1)}) − k P_{k−1}^{(j)};
    Chebyshev T_{k+1}^{(j)} = 2(x T_k^{(j)} + j T_k^{(j−1)}) − T_{k−1}^{(j)};
    monomial d^j s^k = k!/(k−j)! s^{k−j}.
    """
    if derivative < 0:
        raise ValueError(f"derivative: expected >= 0, got {derivative}")
    zero = 0 * s
    one = zero + 1
    if kind == "constant":
        return [one if derivative == 0 else zero]
    if kind == "monomial":
        out = []
        for k in range(degree + 1):
            if k < derivative:
                out.append(zero)
            else:
                c = math.factorial(k) // math.factorial(k - derivative)
                term = one * c
                for _ in range(k - derivative):
                    term = term * s
                out.append(term)
        return out
    if kind not in ("legendre", "chebyshev"):
        raise ConfigError(f"strain_basis.kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    x = 2 * s - 1
    # rows[j][k] = d^j φ_k / dx^j
    rows: list[list[Any]] = []
    for j in range(derivative + 1):
        row: list[Any] = [one if j == 0 else zero]
        if degree >= 1:
            row.append(x if j == 0 else (one if j == 1 else zero))
        for k in range(1, degree):
            prev = rows[j - 1][k] if j > 0 else zero
            if kind == "legendre":
                nxt = ((2 * k + 1) * (x * row[k] + j * prev) - k * row[k - 1]) / (k + 1)
            else:
                nxt = 2 * (x * row[k] + j * prev) - row[k - 1]
            row.append(nxt)
        rows.append(row)
    scale = 2.0**derivative
    return [scale * v for v in rows[derivative][: degree + 1]]


def mode_selection(mode_indices: Sequence[int]) -> np.ndarray:
    """B: the 6 × m columns of I₆ of the selected strain modes (0 = kx … 5 = ez)."""
    idx = list(mode_indices)
    if any(not 0 <= i < 6 for i in idx) or len(set(idx)) != len(idx):
        raise ConfigError(f"strain_modes: expected distinct indices in 0..5, got {idx}")
    return np.eye(6)[:, idx]


@dataclass(frozen=True)
class PolynomialBasis:
    """A polynomial strain basis of one kind and degree p on s ∈ [0, 1]."""

    kind: str = "constant"
    degree: int = 0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(
                f"strain_basis.kind: expected one of {', '.join(KINDS)}, got {self.kind!r}"
            )
        if isinstance(self.degree, bool) or not isinstance(self.degree, int) or self.degree < 0:
            raise ConfigError(f"strain_basis.degree: expected an integer >= 0, got {self.degree!r}")
        if self.kind == "constant" and self.degree != 0:
            raise ConfigError(
                f"strain_basis.degree: the constant basis has degree 0, got {self.degree}"
            )

    @property
    def size(self) -> int:
        """Functions per strain mode, p + 1."""
        return self.degree + 1

    def dof(self, modes: int) -> int:
        """DoF of one section with ``modes`` selected strain modes: (p + 1) m."""
        return self.size * modes

    def values(self, s: Any, derivative: int = 0) -> np.ndarray:
        """φ_k^{(j)}(s) for each point: array (len(s), p + 1) (NumPy)."""
        s_arr = np.atleast_1d(np.asarray(s, dtype=float))
        cols = basis_functions(self.kind, self.degree, s_arr, derivative)
        return np.column_stack([np.broadcast_to(c, s_arr.shape) for c in cols])

    def symbolic(self, s: Any, derivative: int = 0) -> Any:
        """φ^{(j)}(s) as a (p + 1) × 1 CasADi column; s a scalar SX/MX (or a number)."""
        if not isinstance(s, (ca.SX, ca.MX)):
            s = ca.DM(s)
        return ca.vertcat(*basis_functions(self.kind, self.degree, s, derivative))

    def Phi(self, s: float, modes: int, derivative: int = 0) -> np.ndarray:
        """Φ^{(j)}(s) = I_m ⊗ φ^{(j)}(s)ᵀ (m × m(p+1)) at one point (NumPy)."""
        row = self.values(float(s), derivative)[0]
        return np.kron(np.eye(modes), row[None, :])

    def Phi_symbolic(self, s: Any, modes: int, derivative: int = 0) -> Any:
        """Φ^{(j)}(s) as a CasADi matrix (m × m(p+1))."""
        row = self.symbolic(s, derivative).T
        blocks = [[row if i == j else ca.DM.zeros(1, self.size) for j in range(modes)]
                  for i in range(modes)]  # fmt: skip
        return ca.vertcat(*[ca.horzcat(*b) for b in blocks])

    def strain_matrix(self, s: float, mode_indices: Sequence[int], derivative: int = 0) -> Any:
        """B Φ^{(j)}(s) (6 × m(p+1)): ∂ξ/∂q_i at s, or its s-derivative (NumPy)."""
        B = mode_selection(mode_indices)
        return B @ self.Phi(s, len(B[0]), derivative)

    def strain_matrix_symbolic(
        self, s: Any, mode_indices: Sequence[int], derivative: int = 0
    ) -> Any:
        """B Φ^{(j)}(s) as a CasADi matrix (6 × m(p+1))."""
        B = mode_selection(mode_indices)
        return ca.mtimes(ca.DM(B), self.Phi_symbolic(s, B.shape[1], derivative))

    def names(self, mode_names: Sequence[str]) -> list[str]:
        """Coordinate names in q order: ``"kz"`` (PCS) or ``"kz.0", "kz.1", …``."""
        if self.kind == "constant":
            return list(mode_names)
        return [f"{m}.{k}" for m in mode_names for k in range(self.size)]
