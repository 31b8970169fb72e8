"""Elastic and viscous forces: K = blockdiag(ℓ_i B_iᵀ Σ_i B_i), V = blockdiag(ℓ_i B_iᵀ Υ_i B_i).

For a variable-strain basis K_i = ∫ (BΦ)ᵀ Σ(X) (BΦ) dX = Σ_c Θ_Σ,c G_c with the Gram
matrices G_c of :attr:`pcs_sym.model.Model.grams` (likewise V).

Paper eq. loads_full_form (K q, V q̇ with constant strain on each section); the
diagonals Σ_i, Υ_i come from Θ (:meth:`pcs_sym.model.Model.parameters`), numbers or SX.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca

if TYPE_CHECKING:
    from ..model import Model, Parameters

__all__ = ["elastic_matrices"]


def elastic_matrices(model: Model, params: Parameters | None = None) -> tuple[Any, Any]:
    """(K, V) as SX matrices of Θ's stiffness and viscosity slices (numbers give constants)."""
    params = model.parameters() if params is None else params
    n = model.n
    K = ca.SX(n, n)
    V = ca.SX(n, n)
    for i, (B_i, sl) in enumerate(zip(model.basis.B, model.basis.slices, strict=True)):
        if model.basis.variable:  # K_i = Σ_c Θ_c ℓ ∫ (Σ_c/Σ̄_c) Φ_cᵀ Φ_c ds (Model.grams)
            G = model.grams[i]
            st, vi = ca.SX(params.stiffness[i]), ca.SX(params.viscosity[i])
            K[sl, sl] = sum(st[c] * ca.DM(G[0, c]) for c in range(6))
            V[sl, sl] = sum(vi[c] * ca.DM(G[1, c]) for c in range(6))
            continue
        B_dm = ca.DM(B_i)
        ell = float(model.lengths[i])
        stiff = ca.diag(ca.SX(params.stiffness[i]))
        visc = ca.diag(ca.SX(params.viscosity[i]))
        K[sl, sl] = ell * ca.mtimes(B_dm.T, ca.mtimes(stiff, B_dm))
        V[sl, sl] = ell * ca.mtimes(B_dm.T, ca.mtimes(visc, B_dm))
    return K, V
