"""CRBA: M(q) = Σ w Jᵀ 𝕄_a J by composite inertias, and N(q) from the same forces.

Featherstone 2008, eq. 6.4 (composite-rigid-body algorithm) on the quadrature points
(:mod:`pcs_sym.algorithms.sweeps`, X_p = w 𝕄_a). The paper's gravity matrix

    N(q) = (1 − ρ_f/ρ) Σ w Jᵀ 𝕄 Ad⁻¹_g     (n × 6, paper eq. loads_full_form)

has for the rows of section l the force matrix W_l of the CRBA with the plain 𝕄 (no
added mass), W_lᵀ Ad⁻¹_{g(L_{l−1})}. A rigid body on section l is one more point with
its full spatial inertia 𝕄_X (:mod:`pcs_sym.algorithms.bodies`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca

from .. import lie
from .linkage import linked
from .sweeps import Sweep

if TYPE_CHECKING:
    from ..model import Model, Parameters

__all__ = ["mass_matrix", "gravity_matrix"]


def mass_matrix(
    model: Model,
    q: Any,
    *,
    params: Parameters | None = None,
    granularity: str = "point",
    inertia: list[Any] | None = None,
) -> tuple[Any, list[Any]]:
    """M (CRBA) and the force matrices W_l at the section starts (for N).

    ``inertia``: per-section diagonals replacing those of ``params`` (N uses the plain 𝕄).
    """
    sw = Sweep(model, params, granularity)
    local = [
        linked(sw.kernels_of(i).mass).call(
            {
                "q": sw.part(q, i),
                "ell": sw.lengths[i],
                "inertia": sw.inertia(i) if inertia is None else ca.DM(inertia[i]),
            }
        )
        for i in range(sw.N)
    ]
    _add_bodies(sw, q, local)
    return sw.symmetric(q, local)


def _add_bodies(sw: Sweep, q: Any, local: list[dict[str, Any]]) -> None:
    """Each rigid body's (Sᵀ 𝕄_X S, Pᵀ 𝕄_X S, Pᵀ 𝕄_X P) added to its section's composites."""
    for i in range(sw.N):
        for _, bk, pi in sw.bodies_of(i):
            diag, W, Xc = bk.mass(sw.part(q, i), pi)
            o = local[i]
            o["diag"], o["W"], o["Xc"] = o["diag"] + diag, o["W"] + W, o["Xc"] + Xc


def gravity_matrix(
    model: Model, q: Any, *, params: Parameters | None = None, granularity: str = "point"
) -> Any:
    """N(q) = (1 − ρ_f/ρ) Σ w Jᵀ 𝕄 Ad⁻¹_g: rows of section l are W_lᵀ Ad⁻¹_{g(L_{l−1})}."""
    sw = Sweep(model, params, granularity)
    local = [
        linked(sw.kernels_of(i).mass).call(
            {
                "q": sw.part(q, i),
                "ell": sw.lengths[i],
                "inertia": model.section_buoyancy(i) * sw.plain_inertia(i),
            }
        )
        for i in range(sw.N)
    ]
    _add_bodies(sw, q, local)  # a rigid body has no buoyancy: its plain 𝕄_X
    _, forces = sw.symmetric(q, local)
    rows = []
    for i, (R, p) in enumerate(sw.start_poses(local)):
        Rt = R.T
        Ad_inv = ca.vertcat(
            ca.horzcat(Rt, ca.DM.zeros(3, 3)), ca.horzcat(-ca.mtimes(Rt, lie.hat3(p)), Rt)
        )
        rows.append(ca.mtimes(forces[i].T, Ad_inv))
    return ca.vertcat(*rows)
