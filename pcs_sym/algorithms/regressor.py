"""Regressors: Y(q, q̇, q̈) with Y Θ = τ, and the Slotine–Li Y_r (paper, Property 4).

    Y Θ   = M q̈ + C q̇ + D q̇ + K q + V q̇ − G            (Θ of :class:`~pcs_sym.model.ThetaLayout`)
    Y_r Θ = M q̈_r + C̄(q, q̇) q̇_r + D(q, q̇) q̇_r + K q + V q̇_r − G   (Slotine & Li 1987)

With Rayleigh damping α M(q) + β K the acceleration arguments are q̈ + α q̇ (q̈_r + α q̇_r):
M is linear in the inertia entries of Θ; β K and the generalized damping are in Υ's entries.

Y by the recursion: the RNEA's wrench f_p is linear in Θ, so its columns ∂f_p/∂Θ (inertia:
w (e_c η̇_c + η_c ad*_η e_c); weight: −w (0, Rᵀ a); drag: w 𝒟(η) η per unit coefficient)
go through the same backward pass as f_p (the inertia and weight columns of section l:
the section's wrench columns moved towards the base; stiffness and viscosity:
ℓ_l B_lᵀ diag(B_l q_l) and diag(B_l q̇_l); drag: one backward pass over all sections).
Y_r the same with the reference wrench f_r = w (𝕄 (α_r + ad_η η_r) + ad*_η 𝕄 η_r +
𝒟(η) η_r − w_g (0, Rᵀ a)), α_r = J q̈_r + J̇ q̇_r, η_r = J q̇_r carried by the forward pass
(so that its backward pass is M q̈_r + C̄ q̇_r + D q̇_r − G with the skew-form C̄).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca

from .linkage import linked
from .sweeps import Sweep

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["regressor", "slotine_li_regressor", "jacobian_in_theta"]


def jacobian_in_theta(tau: Any, theta: Any, what: str) -> Any:
    """∂τ/∂Θ, refusing a result that still depends on Θ (the dynamics would not be linear)."""
    Y = ca.jacobian(tau, theta)
    if ca.depends_on(Y, theta):
        raise RuntimeError(f"{what}: the dynamics are not linear in Θ (Y depends on Θ)")
    return Y


def _place(like: Any, block: Any, cols: Any, width: int) -> Any:
    """``block`` in the columns ``cols`` of a zero matrix with ``width`` columns."""
    cols = list(cols)
    pieces = []
    j = 0
    for c in range(width):
        if j < len(cols) and cols[j] == c:
            pieces.append(block[:, j])
            j += 1
        else:
            pieces.append((ca.MX if isinstance(like, ca.MX) else ca.SX)(block.shape[0], 1))
    return ca.horzcat(*pieces)


def regressor(model: Model, q: Any, dq: Any, ddq: Any, *, granularity: str = "point") -> Any:
    """Y(q, q̇, q̈) = ∂τ/∂Θ (n × len Θ) by the recursion, in the layout of ``model.theta``."""
    sw = Sweep(model, None, granularity)
    zero6 = sw.zeros(q, 6)
    base = {"eta": zero6, "eta_dot": zero6, "a": ca.DM(sw.gravity)}
    outs: list[dict[str, Any]] = []
    bodies: dict[int, tuple[int, Any]] = {}
    for i in range(sw.N):
        st = sw.start(i, outs, base)
        eta0, eta_dot0, a0 = st["eta"], st["eta_dot"], st["a"]
        o = linked(sw.kernels_of(i).regressor).call(
            {
                "q": sw.part(q, i),
                "dq": sw.part(dq, i),
                "ddq": sw.part(model.rayleigh_shift(ddq, dq), i),
                "eta0": eta0,
                "eta_dot0": eta_dot0,
                "a0": a0,
                "ell": sw.lengths[i],
                "drag_scale": sw.drag_scale(i),
                "profile": ca.DM(sw.profile(i)),
            }
        )
        outs.append(o)
        for k, bk, _ in sw.bodies_of(i):
            bodies[k] = (
                i,
                bk.regressor(
                    sw.part(q, i),
                    sw.part(dq, i),
                    sw.part(model.rayleigh_shift(ddq, dq), i),
                    eta0,
                    eta_dot0,
                    a0,
                ),
            )
    return ca.horzcat(_assemble(sw, q, dq, outs), _body_columns(sw, q, outs, bodies))


def slotine_li_regressor(
    model: Model, q: Any, dq: Any, dq_r: Any, ddq_r: Any, *, granularity: str = "point"
) -> Any:
    """Y_r(q, q̇, q̇_r, q̈_r) = ∂τ_r/∂Θ by the recursion (wrench columns of f_r, backward pass).

    The forward pass carries η = J q̇, η_r = J q̇_r and α_r = J q̈_r + J̇ q̇_r
    (:attr:`~pcs_sym.algorithms.kernels.SectionKernels.point_regressor_r`).
    """
    sw = Sweep(model, None, granularity)
    zero6 = sw.zeros(q, 6)
    base = {"eta": zero6, "eta_r": zero6, "alpha_r": zero6, "a": ca.DM(sw.gravity)}
    outs: list[dict[str, Any]] = []
    bodies: dict[int, tuple[int, Any]] = {}
    for i in range(sw.N):
        st = sw.start(i, outs, base)
        eta0, eta_r0, alpha_r0, a0 = st["eta"], st["eta_r"], st["alpha_r"], st["a"]
        o = linked(sw.kernels_of(i).regressor_r).call(
            {
                "q": sw.part(q, i),
                "dq": sw.part(dq, i),
                "dq_r": sw.part(dq_r, i),
                "ddq_r": sw.part(model.rayleigh_shift(ddq_r, dq_r), i),
                "eta0": eta0,
                "eta_r0": eta_r0,
                "alpha_r0": alpha_r0,
                "a0": a0,
                "ell": sw.lengths[i],
                "drag_scale": sw.drag_scale(i),
                "profile": ca.DM(sw.profile(i)),
            }
        )
        outs.append(o)
        for k, bk, _ in sw.bodies_of(i):
            args = (sw.part(q, i), sw.part(dq, i), eta0, eta_r0, alpha_r0, sw.part(dq_r, i))
            ddq_r_i = sw.part(model.rayleigh_shift(ddq_r, dq_r), i)
            bodies[k] = (i, bk.regressor_r(*args, ddq_r_i, a0))
    return ca.horzcat(_assemble(sw, q, dq_r, outs), _body_columns(sw, q, outs, bodies))


def _body_columns(
    sw: Sweep, q: Any, outs: list[dict[str, Any]], bodies: dict[int, tuple[int, Any]]
) -> Any:
    """The ten columns of each rigid body: its wrench columns (Sᵀ F, Pᵀ F) on its section,
    moved towards the base by the backward pass (zero on the sections beyond it)."""
    cols = []
    for k in range(len(sw.model.bodies)):
        i, (SF, PF) = bodies[k]
        per = [
            {
                "tau": SF if a == i else sw.zeros(q, sw.m_of(a), SF.shape[1]),
                "W": PF if a == i else sw.zeros(q, 6, SF.shape[1]),
            }
            | {"R_E": o["R_E"], "t_E": o["t_E"], "S_E": o["S_E"]}
            for a, o in enumerate(outs)
        ]
        cols.append(sw.backward(per, "tau", {}, cols=SF.shape[1]))
    return ca.horzcat(*cols) if cols else sw.zeros(q, sw.n, 0)


def _assemble(sw: Sweep, q: Any, dq_v: Any, outs: list[dict[str, Any]]) -> Any:
    """Y from the sections' wrench columns: inertia and weight moved towards the base,
    stiffness ℓ Bᵀ diag(B q), viscosity ℓ Bᵀ diag(B q̇_v), drag one backward pass."""
    model = sw.model
    N = sw.N
    layout = model.theta
    per = layout.per_section

    def local(kind: str) -> list[int]:
        sl = layout.block(kind, 0)
        return list(range(sl.start, sl.stop))

    inertia_cols = local("inertia") + local("weight")
    elastic_cols = local("stiffness") + local("viscosity")
    n_inertia = len(inertia_cols)
    rows: list[list[Any]] = [[sw.zeros(q, sw.m_of(a), per) for _ in range(N)] for a in range(N)]
    for i in range(N):
        SF, PF = outs[i]["SF"], outs[i]["PF"]
        W = PF[:, :n_inertia]
        rows[i][i] = _place(q, SF[:, :n_inertia], inertia_cols, per)
        for a, SW in sw.up(i, W, outs, n_inertia):  # the ancestors (zero across branches)
            rows[a][i] = _place(q, SW, inertia_cols, per)
        B = ca.DM(model.basis.B[i])
        ell = sw.lengths[i]
        if model.basis.variable:  # columns ∂(K q)/∂Θ_Σ,c = G_c q (Model.grams)
            G = model.grams[i]
            qi, dqi = sw.part(q, i), sw.part(dq_v, i)
            stiff = ca.horzcat(*[ca.mtimes(ca.DM(G[0, c]), qi) for c in range(6)])
            visc = ca.horzcat(*[ca.mtimes(ca.DM(G[1, c]), dqi) for c in range(6)])
        else:
            stiff = ell * ca.mtimes(B.T, ca.diag(ca.mtimes(B, sw.part(q, i))))
            visc = ell * ca.mtimes(B.T, ca.diag(ca.mtimes(B, sw.part(dq_v, i))))
        rows[i][i] = rows[i][i] + _place(q, ca.horzcat(stiff, visc), elastic_cols, per)
    drag = sw.backward(
        [
            {"tau": o["SF"][:, n_inertia:], "W": o["PF"][:, n_inertia:]}
            | {"R_E": o["R_E"], "t_E": o["t_E"], "S_E": o["S_E"]}
            for o in outs
        ],
        "tau",
        {},
        cols=2,
    )
    Y = ca.vertcat(*[ca.horzcat(*row) for row in rows])
    return ca.horzcat(Y, drag)
