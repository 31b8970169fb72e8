"""The three factorizations of the Coriolis/centrifugal forces C(q, q̇) q̇.

- C̄ (skew form, Ṁ − 2C̄ skew-symmetric) and the paper's C₁ + C₂ (paper eq. 11–12) by the
  composite assembly of Σ_p J_pᵀ (X_p J_p + Y_p J̇_p), with
  C̄: X = w (ad*_η 𝕄_a + 𝕄_a ad_η), Y = w 𝕄_a;  C₁+C₂: X = w ad*_η 𝕄_a, Y = w 𝕄_a;
  composites X^c_{l−1} = Σ_b P_bᵀ (X_b − Y_b ad_{Δη_b}) P_b, Y^c_{l−1} = Σ_b P_bᵀ Y_b P_b;
  the blocks left of the diagonal from the row matrices V_l = Σ_b S_bᵀ (X_b − Y_b
  ad_{Δη_b}) P_b, U_l = Σ_b S_bᵀ Y_b P_b moved towards the base (V ← (V − U ad_{Δη_E}) P_E,
  U ← U P_E; block (l, a) = V S_{E_a} + U Ṡ_{E_a}).
- Christoffel: C_Γ = ½ (Ṁ + Z − Zᵀ), Z = ∂(M q̇)/∂q (Spong et al., eq. 7.48), by AD of M.

All give the same C q̇ = Σ w Jᵀ (𝕄_a J̇ q̇ + ad*_η 𝕄_a η).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca

from .linkage import linked
from .sweeps import Sweep

if TYPE_CHECKING:
    from ..model import Model, Parameters

__all__ = ["coriolis_matrix", "christoffel", "mass_matrix_rate"]


def coriolis_matrix(
    model: Model,
    q: Any,
    dq: Any,
    *,
    skew: bool = True,
    params: Parameters | None = None,
    granularity: str = "point",
) -> Any:
    """C̄ (``skew``) or the paper's C₁+C₂ by the composite assembly."""
    sw = Sweep(model, params, granularity)
    base = {"eta": sw.zeros(q, 6)}
    local: list[dict[str, Any]] = []
    for i in range(sw.N):
        eta0 = sw.start(i, local, base)["eta"]
        o = linked(sw.kernels_of(i).coriolis).call(
            {
                "q": sw.part(q, i),
                "dq": sw.part(dq, i),
                "eta0": eta0,
                "ell": sw.lengths[i],
                "inertia": sw.inertia(i),
                "skew": 1.0 if skew else 0.0,
            }
        )
        for _, bk, pi in sw.bodies_of(i):  # a rigid body: one more point of the section
            extra = bk.coriolis(sw.part(q, i), sw.part(dq, i), eta0, pi, 1.0 if skew else 0.0)
            for key, value in zip(("diag", "W", "V", "U", "Xc", "Yc"), extra, strict=True):
                o[key] = o[key] + value
        local.append(o)
    names = ("diag", "W", "V", "U", "Xc", "Yc")
    blocks: dict[tuple[int, int], Any] = {}
    arriving: dict[int, tuple[Any, Any]] = {}  # the children's composites at each end
    for i in range(sw.N - 1, -1, -1):
        o = local[i]
        acc = [o[k2] for k2 in names]
        edata = [o["R_E"], o["t_E"], o["S_E"], o["Sdot_E"], o["deta_E"]]
        comp = arriving.get(i)
        if comp is not None:
            extra = linked(sw.end_kernels(i).coriolis_end)(*edata, *comp)
            acc = [a + b for a, b in zip(acc, extra, strict=True)]
        diag, W, V, U, Xc, Yc = acc
        blocks[(i, i)] = diag
        p = sw.parent[i]
        if p >= 0:  # a tree: the children's composites add at the parent's end
            moved = (sw.composite_to_parent(i, Xc), sw.composite_to_parent(i, Yc))
            old = arriving.get(p)
            arriving[p] = moved if old is None else (old[0] + moved[0], old[1] + moved[1])
        c = i
        for a in sw.ancestors(i):  # blocks with the ancestors only (zero across branches)
            e = local[a]
            ed = [e["R_E"], e["t_E"], e["S_E"], e["Sdot_E"], e["deta_E"]]
            SW, W = sw.back(a, sw.m_of(i))(e["R_E"], e["t_E"], e["S_E"], sw.to_parent(c, W))
            blocks[(a, i)] = SW
            rows_back = linked(sw.end_kernels(a).rows_back_of(sw.m_of(i)))
            low, V, U = rows_back(*ed, sw.rows_to_parent(c, V), sw.rows_to_parent(c, U))
            blocks[(i, a)] = low
            c = a
    return sw.blocks(q, blocks)


def mass_matrix_rate(M: Any, q: Any, dq: Any) -> Any:
    """Ṁ(q, q̇) = d/dt M along q̇ (``jtimes`` of the expression M of the symbol q; exact)."""
    return ca.reshape(ca.jtimes(ca.vec(M), q, dq), M.shape)


def christoffel(M: Any, q: Any, dq: Any) -> Any:
    """C_Γ = ½(Ṁ + Z − Zᵀ), Z = ∂(M q̇)/∂q (AD of the expression M of the symbol q)."""
    Z = ca.jacobian(ca.mtimes(M, dq), q)
    return 0.5 * (mass_matrix_rate(M, q, dq) + Z - Z.T)
