"""Stability of a static equilibrium: the smallest eigenvalue of the tangent stiffness.

An equilibrium q* of r(q, u) = F + G + B u + Q_c − K q = 0 is stable (a strict minimum of
the potential for conservative loads) when the tangent stiffness K_t = −∂r/∂q at q*
(:func:`pcs_sym.modal.tangent_stiffness`) is positive definite. For non-conservative
loads (followers) K_t is not symmetric; the criterion is then the smallest real part of
its eigenvalues (divergence stability; flutter needs the dynamics). On a closed chain it is
the reduced Hessian Zᵀ (K_t + ∂²(λᵀΦ)/∂q²) Z on the constraint manifold, Z a basis of the
null space of A (:func:`pcs_sym.constraint_analysis.reduce_to_manifold`, as the modes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from .functions import PCSModel
from .modal import tangent_stiffness

__all__ = ["Stability", "equilibrium_stability", "tangent_eigenvalues"]

#: Relative margin: λ_min above it × max |λ| is positive (a neutral equilibrium is not stable).
STABLE_MARGIN = 1e-9


@dataclass(frozen=True)
class Stability:
    """``min_eigenvalue`` of K_t (its units mix N·m and N: those of q's rows); ``stable``."""

    min_eigenvalue: float
    stable: bool


def tangent_eigenvalues(Kt: np.ndarray) -> np.ndarray:
    """Eigenvalues of K_t by real part, ascending (a symmetric K_t, to 1e-8 relative: eigh)."""
    asym = float(np.linalg.norm(Kt - Kt.T)) / max(float(np.linalg.norm(Kt)), 1e-300)
    if asym < 1e-8:  # LAPACK's MRRR driver: the quickest for these sizes
        return np.asarray(scipy.linalg.eigh(0.5 * (Kt + Kt.T), eigvals_only=True, driver="evr"))
    return np.asarray(np.sort(np.real(np.linalg.eigvals(Kt))))


def equilibrium_stability(model: PCSModel, q: Any, u: Any = None) -> Stability:
    """λ_min(K_t(q, u)) and whether it is positive (> 1e-9 max |λ|).

    Examples
    --------
    >>> import pcs_sym
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 2}, environment={"gravity": [0, 0, 0]})
    >>> model = pcs_sym.build_model(cfg)
    >>> equilibrium_stability(model, model.zeros()).stable
    True
    """
    if model.n == 0:
        return Stability(min_eigenvalue=float("inf"), stable=True)
    Kt = tangent_stiffness(model, q, u)
    if model.n_lambda:  # a closed chain: the reduced Hessian Zᵀ (K_t + ∂²(λᵀΦ)/∂q²) Z
        from .constraint_analysis import reduce_to_manifold

        Kt = reduce_to_manifold(model, q, u, Kt, np.eye(model.n))[0]
        if Kt.size == 0:  # the constraints leave no motion: nothing can buckle
            return Stability(min_eigenvalue=float("inf"), stable=True)
    lam = tangent_eigenvalues(Kt)
    smallest = float(lam[0])
    return Stability(
        min_eigenvalue=smallest,
        stable=bool(smallest > STABLE_MARGIN * float(np.max(np.abs(lam)))),
    )
