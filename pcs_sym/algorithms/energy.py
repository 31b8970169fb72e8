"""Energies: kinetic ½ q̇ᵀ M q̇ = ½ Σ w ηᵀ 𝕄_a η, elastic ½ qᵀ K q, gravity and load potentials.

The kinetic energy and the potentials U_g = −Σ w w_g a · p, U_F = −Σ f · p(X̄) come from the
forward pass of the RNEA (:mod:`pcs_sym.algorithms.rnea`); G = −∂U_g/∂q and, for dead
loads, F = −∂U_F/∂q (paper, Property 1 and the energy balance dE/dt = q̇ᵀ (B u − V q̇ − D q̇)).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca

from .rnea import rnea

if TYPE_CHECKING:
    from ..model import Model, Parameters

__all__ = ["energy"]


def energy(
    model: Model, q: Any, dq: Any, K: Any, *, params: Parameters | None = None
) -> dict[str, Any]:
    """``total``, ``kinetic``, ``elastic``, ``gravity``, ``load`` as expressions of (q, q̇)."""
    out = rnea(model, q, dq, params=params)
    elastic = 0.5 * ca.dot(q, ca.mtimes(K, q))
    total = out["kinetic"] + elastic + out["U_gravity"] + out["U_load"]
    return {
        "total": total,
        "kinetic": out["kinetic"],
        "elastic": elastic,
        "gravity": out["U_gravity"],
        "load": out["U_load"],
    }
