"""RNEA: τ = M q̈ + C q̇ + D q̇ − G − F in one forward and one backward pass; G(q).

Forward (Renda et al. 2018, eq. 20; Featherstone 2008, Table 5.1): η, η̇ of every
quadrature point from the section-start state (:mod:`pcs_sym.algorithms.kernels`);
at each point the body wrench per unit length (paper eq. 5, Featherstone eq. 5.9)

    f_p = w (𝕄_a η̇ + ad*_η 𝕄_a η + 𝒟(η) η − w_g (0, R_pᵀ a)),

a the base-frame gravity; backward: τ = Σ J_pᵀ f_p − Σ J(X̄)ᵀ ℱ
(:mod:`pcs_sym.algorithms.sweeps`, :mod:`pcs_sym.algorithms.loads`). The same pass
gives the kinetic energy ½ Σ w ηᵀ 𝕄_a η and the potentials.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca

from .linkage import linked
from .loads import load_terms
from .sweeps import Sweep

if TYPE_CHECKING:
    from ..model import Model, Parameters

__all__ = ["rnea", "forward_dynamics_terms", "gravity_force"]


def rnea(
    model: Model,
    q: Any,
    dq: Any = None,
    ddq: Any = None,
    *,
    gravity: bool = True,
    drag: bool = True,
    loads: bool = True,
    params: Parameters | None = None,
    granularity: str = "point",
) -> dict[str, Any]:
    """τ = M q̈ + C q̇ + D q̇ − G − F (the terms switched on), kinetic and potential energy.

    ``dq``/``ddq`` None means zero. Returns ``tau``, ``kinetic``, ``U_gravity``,
    ``U_load``.
    """
    sw = Sweep(model, params, granularity)
    return _rnea_pass(sw, "rnea", q, dq, ddq, gravity, drag, loads)[0]


def forward_dynamics_terms(
    model: Model,
    q: Any,
    dq: Any,
    *,
    params: Parameters | None = None,
    granularity: str = "point",
) -> tuple[Any, Any]:
    """(M, C q̇ + D q̇ − G − F) from one kernel per section (shared kinematics; CRBA + RNEA)."""
    sw = Sweep(model, params, granularity)
    out, local = _rnea_pass(sw, "dynamics", q, dq, None, True, True, True)
    return sw.symmetric(q, local, force_key="Wm")[0], out["tau"]


def _rnea_pass(
    sw: Sweep,
    kernel: str,
    q: Any,
    dq: Any,
    ddq: Any,
    gravity: bool,
    drag: bool,
    loads: bool,
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    z = sw.zeros(q, sw.n)
    dq = z if dq is None else dq
    ddq = z if ddq is None else ddq
    zero6 = sw.zeros(q, 6)
    a_base: Any = ca.DM(sw.gravity) if gravity else ca.DM.zeros(3)
    base = {"eta": zero6, "eta_dot": zero6, "a": a_base}
    heights: list[Any] = []
    starts: list[Any] = []
    outs: list[dict[str, Any]] = []
    kinetic: Any = 0.0
    U_gravity: Any = 0.0
    inertial: dict[int, list[Any]] = {}
    for i in range(sw.N):
        st = sw.start(i, outs, base)
        eta0, eta_dot0, a0 = st["eta"], st["eta_dot"], st["a"]
        starts.append(a0)
        height = sw.start_height(i, outs, heights, starts) if gravity else 0.0
        heights.append(height)
        o = linked(getattr(sw.kernels_of(i), kernel)).call(
            sw.rnea_inputs(
                i, sw.part(q, i), sw.part(dq, i), sw.part(ddq, i), eta0, eta_dot0, a0, drag
            )
        )
        outs.append(o)
        kinetic = kinetic + o["kinetic"]
        if gravity:
            U_gravity = U_gravity + o["U_gravity"] - o["weight_sum"] * height
        for _, bk, pi in sw.bodies_of(i):  # a rigid body: one more point (algorithms.bodies)
            b = bk.rnea(sw.part(q, i), sw.part(dq, i), sw.part(ddq, i), eta0, eta_dot0, a0, pi)
            inertial.setdefault(i, []).append((-b[0], -b[1]))
            kinetic = kinetic + b[2]
            if gravity:
                U_gravity = U_gravity + b[3] - b[4] * height
            if kernel == "dynamics":
                o["diag"], o["Wm"], o["Xc"] = o["diag"] + b[5], o["Wm"] + b[6], o["Xc"] + b[7]
    load, U_load = load_terms(sw, q, outs) if loads else ({}, 0.0)
    for i, extra in inertial.items():
        load = {**load, i: [*load.get(i, []), *extra]}
    result = {
        "tau": sw.backward(outs, "tau", load),
        "kinetic": kinetic,
        "U_gravity": U_gravity,
        "U_load": U_load,
    }
    return result, outs


def gravity_force(
    model: Model, q: Any, *, params: Parameters | None = None, granularity: str = "point"
) -> Any:
    """G(q) = Σ w w_g Jᵀ (0, Rᵀ a): one backward pass over the weights (poses only)."""
    sw = Sweep(model, params, granularity)
    base = {"a": ca.DM(sw.gravity)}
    outs: list[dict[str, Any]] = []
    weights: dict[int, list[Any]] = {}
    for i in range(sw.N):
        a0 = sw.start(i, outs, base)["a"]
        o = linked(sw.kernels_of(i).gravity).call(
            {"q": sw.part(q, i), "a0": a0, "ell": sw.lengths[i], "weight": sw.weight(i)}
        )
        outs.append(o)
        for _, bk, pi in sw.bodies_of(i):
            G_b, W_b = bk.gravity(sw.part(q, i), a0, pi)
            weights.setdefault(i, []).append((-G_b, -W_b))
    return sw.backward(outs, "G", weights)
