"""D(q, q̇) = Σ w Jᵀ 𝒟(η) J by the composite assembly (paper eq. loads_full_form).

The composite assembly of :mod:`pcs_sym.algorithms.crba` with X_p = w 𝒟(η_p), Y_p = 0;
𝒟 is :func:`pcs_sym.algorithms.drag.drag_diagonal`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .linkage import linked
from .sweeps import Sweep

if TYPE_CHECKING:
    from ..model import Model, Parameters

__all__ = ["drag_matrix"]


def drag_matrix(
    model: Model, q: Any, dq: Any, *, params: Parameters | None = None, granularity: str = "point"
) -> Any:
    """D(q, q̇) = Σ w Jᵀ 𝒟(η) J by the composite assembly (X_p = w 𝒟(η_p), Y_p = 0)."""
    sw = Sweep(model, params, granularity)
    if not model.drag_on:
        return sw.zeros(q, sw.n, sw.n)
    base = {"eta": sw.zeros(q, 6)}
    local: list[dict[str, Any]] = []
    for i in range(sw.N):
        eta0 = sw.start(i, local, base)["eta"]
        o = linked(sw.kernels_of(i).drag).call(
            {
                "q": sw.part(q, i),
                "dq": sw.part(dq, i),
                "eta0": eta0,
                "ell": sw.lengths[i],
                "drag": sw.drag(i),
            }
        )
        local.append(o)
    return sw.symmetric(q, local)[0]
