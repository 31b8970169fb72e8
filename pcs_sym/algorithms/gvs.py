"""Section-local kinematics of a variable-strain (GVS) section by the Magnus expansion.

On a section of length ℓ with ξ(s) = ξ* + B Φ(s) q_i (s = X/ℓ ∈ [0, 1], :mod:`pcs_sym.bases`),
g, the own-section Jacobian S = ∂η/∂q̇_i and its rate Ṡ are marched from the section start
(g = I, S = 0, Ṡ = 0) with the 4th-order Magnus step of :mod:`pcs_sym.magnus` ([M1]–[M5],
docs/rods.md: Renda et al. 2020's GVS), through the sorted local abscissae where they are
wanted, ``sub`` steps between consecutive abscissae. These give the same per-point data as
the closed-form PCS kinematics of :mod:`pcs_sym.algorithms.kinematics` (R, t, S, S q̇,
Ṡ q̇, Ṡ), so every point kernel of :mod:`pcs_sym.algorithms.kernels` works unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from ..bases import PolynomialBasis
from ..magnus import GAUSS_NODES, omega, omega_jacobian, step, step_rates

__all__ = ["subintervals", "march", "strain_at"]


def subintervals(degree: int, gaps: int) -> int:
    """Magnus steps per gap so that a section gets at least 4(p + 1) steps in all."""
    return max(1, math.ceil(4 * (degree + 1) / max(gaps, 1)))


def strain_at(
    basis: PolynomialBasis, modes: Sequence[int], xi0: Any, q_i: Any, f: Any
) -> tuple[Any, Any]:
    """(ξ, B Φ) at the arc fraction f (a number: numeric Φ; else symbolic)."""
    if isinstance(f, (int, float, np.floating)):
        BPhi: Any = ca.DM(basis.strain_matrix(float(f), list(modes)))
    else:
        BPhi = basis.strain_matrix_symbolic(f, list(modes))
    return ca.DM(np.asarray(xi0, dtype=float)) + ca.mtimes(BPhi, q_i), BPhi


def march(
    basis: PolynomialBasis,
    modes: Sequence[int],
    xi0: Any,
    q_i: Any,
    dq_i: Any,
    ell: Any,
    fractions: Sequence[Any],
    sub: int,
    *,
    rates: bool = True,
) -> list[tuple[Any, Any, Any]]:
    """(g, S, Ṡ) at the ascending arc fractions ``fractions`` (Ṡ None without ``rates``)."""
    m = int(q_i.shape[0])
    g: Any = ca.DM.eye(4)
    S: Any = ca.DM.zeros(6, m)
    Sd: Any = ca.DM.zeros(6, m) if rates else None
    out = []
    f_prev: Any = 0.0
    for f in fractions:
        if not (isinstance(f, (int, float)) and f == f_prev):
            df = (f - f_prev) / sub
            for k in range(sub):
                fa = f_prev + k * df
                xi1, P1 = strain_at(basis, modes, xi0, q_i, fa + GAUSS_NODES[0] * df)
                xi2, P2 = strain_at(basis, modes, xi0, q_i, fa + GAUSS_NODES[1] * df)
                h = ell * df
                if rates:
                    g, S, Sd = step_rates(g, S, Sd, xi1, xi2, P1, P2, h, dq_i)
                else:
                    g, S = step(g, S, omega(xi1, xi2, h), omega_jacobian(xi1, xi2, P1, P2, h))
        out.append((g, S, Sd))
        f_prev = f
    return out
