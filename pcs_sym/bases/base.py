"""The strain-basis interface: φ_0 … φ_p on s ∈ [0, 1] and what follows from them.

For m selected strain modes the section's coordinates are ordered mode-major,
q_i = (q_{mode 1, k=0..p}, q_{mode 2, k=0..p}, …), so

    Φ(s) = I_m ⊗ φ(s)ᵀ  (m × m(p+1)),   and the strain matrix  B Φ(s)  (6 × m(p+1)).

A subclass gives :meth:`StrainBasis.functions` (the values and derivatives of φ_k, written
with ``+ − *`` so that NumPy arrays and CasADi SX/MX both evaluate) and inherits the rest:
Φ numeric and symbolic, coordinate names, :meth:`~StrainBasis.index`, the Gauss points
that integrate M and K exactly (:attr:`~StrainBasis.quadrature_points`) and the Magnus
steps that meet :data:`MAGNUS_TOLERANCE` (:attr:`~StrainBasis.magnus_steps`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from functools import cached_property
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from pcs_sym.errors import ConfigError

__all__ = ["MAGNUS_TOLERANCE", "DESIGN_ANGLE", "StrainBasis", "mode_selection", "selected_modes"]

#: Accuracy target of the Magnus march (docs/rods.md): on the design strain field of a
#: basis, the section-end position is within this fraction of the section length ℓ and
#: the rotation within this many radians.
MAGNUS_TOLERANCE = 1e-5
#: The design strain field: every coefficient of the torsion and both curvatures equal
#: to ± this angle over the section length (rad), the reference stretch, no shear.
DESIGN_ANGLE = 1.0
#: Most Magnus steps per section a basis may ask for.
MAX_MAGNUS_STEPS = 256


def mode_selection(mode_indices: Sequence[int]) -> np.ndarray:
    """B: the 6 × m columns of I₆ of the selected strain modes (0 = kx … 5 = ez)."""
    idx = list(mode_indices)
    if any(not 0 <= i < 6 for i in idx) or len(set(idx)) != len(idx):
        raise ConfigError(f"strain_modes: expected distinct indices in 0..5, got {idx}")
    return np.eye(6)[:, idx]


def selected_modes(B: np.ndarray) -> list[int]:
    """The strain modes (indices into ξ) of a selection B of columns of I₆: the inverse of
    :func:`mode_selection`."""
    B = np.asarray(B)
    return [int(np.flatnonzero(B[:, j])[0]) for j in range(B.shape[1])]


class StrainBasis(ABC):
    """A strain basis of degree p on s ∈ [0, 1] (one subclass per kind, :data:`REGISTRY`)."""

    #: the registry key (``strain_basis.kind`` in TOML)
    kind: ClassVar[str] = ""

    def __init__(self, degree: int = 0) -> None:
        if isinstance(degree, bool) or not isinstance(degree, int) or degree < 0:
            raise ConfigError(f"strain_basis.degree: expected an integer >= 0, got {degree!r}")
        self.degree = degree

    @abstractmethod
    def functions(self, s: Any, derivative: int = 0) -> list[Any]:
        """d^j φ_k(s) / ds^j for k = 0…p, j = ``derivative``; s a number, array or SX/MX."""

    # ------------------------------------------------------------------ identity

    def __eq__(self, other: object) -> bool:
        return isinstance(other, StrainBasis) and (self.kind, self.degree) == (
            other.kind,
            other.degree,
        )

    def __hash__(self) -> int:
        return hash((self.kind, self.degree))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(degree={self.degree})"

    @property
    def key(self) -> tuple[str, int]:
        """(kind, degree): what the config stores and the kernel caches are keyed by."""
        return (self.kind, self.degree)

    @property
    def variable(self) -> bool:
        """The strain varies along a section (Magnus kinematics; PCS closed forms if not)."""
        return self.degree > 0 or self.kind != "constant"

    # ------------------------------------------------------------------ layout

    @property
    def size(self) -> int:
        """Functions per strain mode, p + 1."""
        return self.degree + 1

    def dof(self, modes: int) -> int:
        """DoF of one section with ``modes`` selected strain modes: (p + 1) m."""
        return self.size * modes

    def index(self, mode: int, k: int = 0) -> int:
        """Position in q_i of coefficient k of the ``mode``-th selected mode (mode-major)."""
        if not 0 <= k <= self.degree:
            raise ValueError(f"k: expected 0..{self.degree}, got {k}")
        return mode * self.size + k

    def names(self, mode_names: Sequence[str]) -> list[str]:
        """Coordinate names in q_i order: ``"kz"`` (PCS) or ``"kz.0", "kz.1", …``."""
        if not self.variable:
            return list(mode_names)
        return [f"{m}.{k}" for m in mode_names for k in range(self.size)]

    def constant(self, value: float = 1.0) -> np.ndarray:
        """The p + 1 coefficients c with φ(s)ᵀ c = ``value`` for every s (least squares on
        p + 1 Chebyshev points, exact when the basis holds the constants; (value, 0, …)
        when φ_0 = 1)."""
        s = 0.5 - 0.5 * np.cos(np.pi * (np.arange(self.size) + 0.5) / self.size)
        if np.all(self.values(s)[:, 0] == 1.0):
            c = np.zeros(self.size)
            c[0] = float(value)
            return c
        c = np.linalg.lstsq(self.values(s), np.full(self.size, float(value)), rcond=None)[0]
        return np.asarray(c)

    @cached_property
    def means(self) -> np.ndarray:
        """∫₀¹ φ_k ds, k = 0…p (Gauss with p + 1 points, exact): a coefficient vector's
        section-mean strain is ``means @ c``."""
        x, w = np.polynomial.legendre.leggauss(self.size)
        return np.asarray(0.5 * w @ self.values(0.5 * (x + 1.0)))

    # ------------------------------------------------------------------ Φ(s)

    def values(self, s: Any, derivative: int = 0) -> np.ndarray:
        """φ_k^{(j)}(s) for each point: array (len(s), p + 1) (NumPy)."""
        s_arr = np.atleast_1d(np.asarray(s, dtype=float))
        cols = self.functions(s_arr, derivative)
        return np.column_stack([np.broadcast_to(c, s_arr.shape) for c in cols])

    def symbolic(self, s: Any, derivative: int = 0) -> Any:
        """φ^{(j)}(s) as a (p + 1) × 1 CasADi column; s a scalar SX/MX (or a number)."""
        if not isinstance(s, (ca.SX, ca.MX)):
            s = ca.DM(s)
        return ca.vertcat(*self.functions(s, derivative))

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

    # ------------------------------------------------------------------ numerics it needs

    @property
    def quadrature_points(self) -> int:
        """Gauss points per section that integrate M and K exactly at q = 0: p + 2.

        At q = 0 the own-section Jacobian S(s) holds ∫₀ˢ φ_k (degree p + 1), so Sᵀ 𝕄 S has
        degree 2p + 2 and Φᵀ Σ Φ degree 2p; p + 2 Gauss points are exact to 2p + 3. Fewer
        make M rank-deficient once p + 1 exceeds the points (a singular M at p = 7 on 5).
        """
        return self.degree + 2

    @cached_property
    def magnus_steps(self) -> int:
        """Equal Magnus steps per section that meet :data:`MAGNUS_TOLERANCE` (1 for PCS).

        The fewest K whose section-end pose on the design field (:data:`DESIGN_ANGLE`) is
        within the tolerance of a march with 4K steps (the 4th-order error is then
        (1 + 1/256) times that difference), searched upwards from the K⁻⁴ law (each miss
        predicts the next K, at least one more): found once per basis, numerically; at
        most :data:`MAX_MAGNUS_STEPS`.
        """
        if not self.variable:
            return 1
        K = 4  # the 4th-order error ∝ K⁻⁴ predicts K from one march, then check upwards
        K = max(1, math.ceil(K * (_design_error(self, K) / MAGNUS_TOLERANCE) ** 0.25) - 1)
        while K < MAX_MAGNUS_STEPS:
            err = _design_error(self, K)
            if err <= MAGNUS_TOLERANCE:
                break
            K = max(K + 1, math.ceil(K * (err / MAGNUS_TOLERANCE) ** 0.25) - 1)
        return min(K, MAX_MAGNUS_STEPS)


def _design_field(basis: StrainBasis) -> tuple[list[int], np.ndarray]:
    """Modes (kx, ky, kz) and q_i of the design field of a unit-length section."""
    modes = [0, 1, 2]
    q = np.zeros(basis.dof(3))
    for j in range(3):
        for k in range(basis.size):
            q[basis.index(j, k)] = DESIGN_ANGLE * (1.0 if (j + k) % 2 == 0 else -1.0)
    return modes, q


def _hat(xi: np.ndarray) -> np.ndarray:
    k, e = xi[:3], xi[3:]
    return np.array(
        [[0, -k[2], k[1], e[0]], [k[2], 0, -k[0], e[1]], [-k[1], k[0], 0, e[2]], [0, 0, 0, 0]]
    )


def _ad(xi: np.ndarray) -> np.ndarray:
    K = _hat(np.concatenate([xi[:3], np.zeros(3)]))[:3, :3]
    E = _hat(np.concatenate([xi[3:], np.zeros(3)]))[:3, :3]
    return np.block([[K, np.zeros((3, 3))], [E, K]])


def _exp(xi: np.ndarray) -> np.ndarray:
    """exp(ξ̂) in closed form (Rodrigues; series below 1e-4 rad)."""
    K = _hat(np.concatenate([xi[:3], np.zeros(3)]))[:3, :3]
    th = float(np.linalg.norm(xi[:3]))
    if th < 1e-4:
        a, b, c = 1 - th**2 / 6, 0.5 - th**2 / 24, 1 / 6 - th**2 / 120
    else:
        a, b, c = math.sin(th) / th, (1 - math.cos(th)) / th**2, (th - math.sin(th)) / th**3
    g = np.eye(4)
    g[:3, :3] += a * K + b * K @ K
    g[:3, 3] = (np.eye(3) + b * K + c * K @ K) @ xi[3:]
    return g


def _march_end(basis: StrainBasis, modes: list[int], q: np.ndarray, K: int) -> np.ndarray:
    """g(1) by K steps of the 4th-order Magnus method [M1] (NumPy twin of pcs_sym.magnus)."""
    xi0 = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    nodes = (0.5 - math.sqrt(3.0) / 6.0, 0.5 + math.sqrt(3.0) / 6.0)
    g = np.eye(4)
    h = 1.0 / K
    for i in range(K):
        x1, x2 = (xi0 + basis.strain_matrix(i * h + c * h, modes) @ q for c in nodes)
        Omega = 0.5 * h * (x1 + x2) + (math.sqrt(3.0) * h * h / 12.0) * _ad(x1) @ x2
        g = g @ _exp(Omega)
    return g


def _design_error(basis: StrainBasis, K: int) -> float:
    """max(position error / ℓ, rotation error) of K steps against 4K on the design field."""
    modes, q = _design_field(basis)
    a, b = _march_end(basis, modes, q, K), _march_end(basis, modes, q, 4 * K)
    rot = float(np.linalg.norm(a[:3, :3] - b[:3, :3], 2))
    return max(float(np.linalg.norm(a[:3, 3] - b[:3, 3])), rot)


def recurrence_rows(s: Any, degree: int, derivative: int, first: Any, step: Any) -> list[Any]:
    """d^j/ds^j of a three-term family in x = 2s − 1, j = ``derivative``, by Leibniz' rule.

    ``first(x)`` is φ_1 as a function of x (degree 1, so d/dx is its slope ``first(1) −
    first(0)``); ``step(k, x, row_k, row_km1, j, prev)`` gives d^jφ_{k+1}/dx^j from
    d^jφ_k (``row_k``), d^jφ_{k−1} and d^{j−1}φ_k (``prev``). Returns d^jφ_k/ds^j, k = 0…p.
    """
    if derivative < 0:
        raise ValueError(f"derivative: expected >= 0, got {derivative}")
    zero = 0 * s
    one = zero + 1
    x = 2 * s - 1
    slope = float(first(1.0) - first(0.0))
    rows: list[list[Any]] = []
    for j in range(derivative + 1):
        row: list[Any] = [one if j == 0 else zero]
        if degree >= 1:
            row.append(first(x) if j == 0 else (one * slope if j == 1 else zero))
        for k in range(1, degree):
            prev = rows[j - 1][k] if j > 0 else zero
            row.append(step(k, x, row[k], row[k - 1], j, prev))
        rows.append(row)
    scale = 2.0**derivative
    return [scale * v for v in rows[derivative][: degree + 1]]


def falling_factorial(k: int, j: int) -> int:
    """k!/(k − j)!: the coefficient of d^j s^k / ds^j."""
    return math.factorial(k) // math.factorial(k - j)
