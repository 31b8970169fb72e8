"""The one march of g(X) along a variable-strain (GVS) section, by the Magnus expansion.

On a section of length ℓ with ξ(s) = ξ* + B Φ(s) q_i (s = X/ℓ ∈ [0, 1], :mod:`pcs_sym.bases`),
g, the own-section Jacobian S = ∂η/∂q̇_i and its rate Ṡ are marched from the section start
(g = I, S = 0, Ṡ = 0) with the 4th-order Magnus step of :mod:`pcs_sym.magnus` ([M1]–[M5],
docs/rods.md: Renda et al. 2020's GVS) over a fixed grid of K equal steps, the nodes
f_j = j/K, K = ``basis.magnus_steps`` (the basis's accuracy target). A point at arc fraction
f ∈ [f_j, f_{j+1}) is reached from node j by one more step of length (f − f_j) ℓ; the end
f = 1 is node K. So g(ℓ) and every g(X) are the same numbers for the dynamics kernels, the
point loads, ``tip_pose``, ``rod_poses`` (backbone, contact, inverse statics, renderer):
one march, whatever points a user asks for. The per-point data (R, t, S, S q̇, Ṡ q̇, Ṡ)
are those of the closed-form PCS kinematics of :mod:`pcs_sym.algorithms.kinematics`, so
every point kernel of :mod:`pcs_sym.algorithms.kernels` works unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from ..bases import StrainBasis
from ..magnus import GAUSS_NODES, omega, omega_jacobian, step, step_rates

__all__ = ["march", "march_symbolic", "strain_at"]


def strain_at(
    basis: StrainBasis, modes: Sequence[int], xi0: Any, q_i: Any, f: Any
) -> tuple[Any, Any]:
    """(ξ, B Φ) at the arc fraction f (a number: numeric Φ; else symbolic)."""
    if isinstance(f, (int, float, np.floating)):
        BPhi: Any = ca.DM(basis.strain_matrix(float(f), list(modes)))
    else:
        BPhi = basis.strain_matrix_symbolic(f, list(modes))
    return ca.DM(np.asarray(xi0, dtype=float)) + ca.mtimes(BPhi, q_i), BPhi


class _Stepper:
    """One Magnus step of a section from fraction a over the fraction length df."""

    def __init__(
        self, basis: StrainBasis, modes: Sequence[int], xi0: Any, q_i: Any, dq_i: Any, ell: Any
    ) -> None:
        self.basis, self.modes, self.xi0 = basis, modes, xi0
        self.q_i, self.dq_i, self.ell = q_i, dq_i, ell

    def __call__(
        self, state: tuple[Any, Any, Any], a: Any, df: Any, rates: bool
    ) -> tuple[Any, Any, Any]:
        g, S, Sd = state
        xi1, P1 = strain_at(self.basis, self.modes, self.xi0, self.q_i, a + GAUSS_NODES[0] * df)
        xi2, P2 = strain_at(self.basis, self.modes, self.xi0, self.q_i, a + GAUSS_NODES[1] * df)
        h = self.ell * df
        if rates:
            return step_rates(g, S, Sd, xi1, xi2, P1, P2, h, self.dq_i)
        g, S = step(g, S, omega(xi1, xi2, h), omega_jacobian(xi1, xi2, P1, P2, h))
        return g, S, None


def _start(m: int, rates: bool) -> tuple[Any, Any, Any]:
    return ca.DM.eye(4), ca.DM.zeros(6, m), ca.DM.zeros(6, m) if rates else None


def march(
    basis: StrainBasis,
    modes: Sequence[int],
    xi0: Any,
    q_i: Any,
    dq_i: Any,
    ell: Any,
    fractions: Sequence[float],
    *,
    rates: bool = True,
    steps: int | None = None,
) -> list[tuple[Any, Any, Any]]:
    """(g, S, Ṡ) at the numeric arc fractions ``fractions`` ∈ [0, 1] (Ṡ None without
    ``rates``), on the grid of ``steps`` (default ``basis.magnus_steps``) equal steps."""
    K = basis.magnus_steps if steps is None else int(steps)
    if K < 1:
        raise ValueError(f"steps: expected >= 1, got {K}")
    fs = [float(f) for f in fractions]
    if any(not 0.0 <= f <= 1.0 + 1e-12 for f in fs):
        raise ValueError(f"fractions: expected values in [0, 1], got {fs}")
    advance = _Stepper(basis, modes, xi0, q_i, dq_i, ell)
    nodes = [_start(int(q_i.shape[0]), rates)]
    out = []
    for f in fs:
        j = min(math.floor(f * K), K)
        while len(nodes) <= j:
            i = len(nodes) - 1
            nodes.append(advance(nodes[i], i / K, 1.0 / K, rates))
        rest = f - j / K
        out.append(nodes[j] if rest <= 0.0 else advance(nodes[j], j / K, rest, rates))
    return out


def march_symbolic(
    basis: StrainBasis,
    modes: Sequence[int],
    xi0: Any,
    q_i: Any,
    ell: Any,
    f: Any,
    *,
    steps: int | None = None,
) -> tuple[Any, Any]:
    """(g, S) at a symbolic arc fraction f ∈ [0, 1]: the grid of :func:`march`, the node
    j = min(⌊f K⌋, K) selected, then the step of length (f − j/K) ℓ (zero at the end)."""
    K = basis.magnus_steps if steps is None else int(steps)
    advance = _Stepper(basis, modes, xi0, q_i, ca.DM.zeros(q_i.shape[0]), ell)
    nodes = [_start(int(q_i.shape[0]), False)]
    for i in range(K):
        nodes.append(advance(nodes[i], i / K, 1.0 / K, False))
    j = ca.fmin(ca.floor(f * K), K)
    g: Any = 0
    S: Any = 0
    for i, (g_i, S_i, _) in enumerate(nodes):
        hit = j == i
        g = g + hit * g_i
        S = S + hit * S_i
    a = j / K
    g, S, _ = advance((g, S, None), a, f - a, False)
    return g, S
