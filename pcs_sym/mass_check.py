"""The mass matrix must be symmetric positive definite before anything factors it.

M(q) = ∫ Jᵀ 𝕄_a J dX (docs/math.md) is positive definite when the quadrature resolves the
strain basis (the config raises ``quadrature_points`` to the basis's p + 2, so Gauss–Legendre
integrates M exactly at q = 0) and the basis functions stay numerically independent: a
monomial basis of degree 8 on one 0.2 m section already has λmin/λmax at rounding level (its
Gram matrix is Hilbert-like). A singular M makes every factorization (Cholesky, LDLᵀ) and
every integrator of M q̈ = … fail or run forever, so it is refused here, with the reason,
before a solver sees it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import ConfigError

__all__ = ["RELATIVE_EIGENVALUE_MIN", "require_positive_mass"]

#: M counts as singular when λmin(M) ≤ this × λmax(M). Resolved bases stay far above it:
#: one planar section with a Legendre basis of degree 8 on 9 Gauss points has
#: λmin / λmax = 4·10⁻⁸; on 5 points (too few) the ratio is −5·10⁻¹⁷ (rounding).
RELATIVE_EIGENVALUE_MIN = 1e-12


def require_positive_mass(model: Any, q: Any, where: str = "q") -> np.ndarray:
    """M(q) as an array, or :class:`ConfigError` naming the quadrature if it is not positive
    definite (relative smallest eigenvalue at most :data:`RELATIVE_EIGENVALUE_MIN`)."""
    M = np.asarray(model.M(q), dtype=float)
    if not M.size:
        return M
    lam = np.linalg.eigvalsh(0.5 * (M + M.T)) if np.all(np.isfinite(M)) else np.array([np.nan])
    top = float(np.max(np.abs(lam))) if np.all(np.isfinite(lam)) else float("nan")
    if np.all(np.isfinite(lam)) and lam[0] > RELATIVE_EIGENVALUE_MIN * top:
        return M
    kind, degree = model.config.rod.strain_basis
    need, points = int(degree) + 1, len(model.model.nodes)
    if points < need:
        hint = (
            f"{points} quadrature points per section are fewer than the {need} a {kind} strain "
            f"basis of degree {degree} needs; set rod.quadrature_points >= {need}"
        )
    elif int(degree) > 0:
        hint = (
            f"the {kind} strain basis of degree {degree} is numerically dependent; use a lower "
            f"rod.strain_basis.degree or an orthogonal basis (legendre, chebyshev)"
        )
    else:
        hint = "check the cross-section and density values"
    raise ConfigError(
        f"M({where}) is not positive definite (smallest eigenvalue {lam[0]:.3g}, "
        f"largest {top:.3g}): {hint}"
    )
