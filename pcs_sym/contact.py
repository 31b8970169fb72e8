"""Contact of the rod's surface with rigid obstacles: penalty, Hunt–Crossley, Coulomb.

Contact points are the backbone points X_k (the quadrature points and the tip), each a
sphere of the section's radius r around p_W(X_k). With d_k the distance from p_W(X_k) to
the obstacle's surface along its outward unit normal n_k, the penetration is
δ_k = r − d_k and the force on the rod at X_k, in the world frame,

    f_k = f_n n_k + f_t,
    f_n = k s(δ) max(0, 1 + c δ̇),                         (Hunt & Crossley 1975)
    f_t = −μ f_n v_t / √(‖v_t‖² + v_s²),                   (regularized Coulomb)

with δ̇ = −n_k · v_k, v_t = v_k − (n_k · v_k) n_k, v_k = ∂p_W(X_k)/∂q q̇, and the C¹ penalty

    s(δ) = 0 (δ ≤ 0),  δ² / (2ε) (0 < δ < ε),  δ − ε/2 (δ ≥ ε),

whose potential U(δ) = ∫₀^δ s = δ³/(6ε), resp. ε²/6 + δ²/2 − εδ/2, enters the energy.
The generalized force is Q_c = Σ_k (∂p_W(X_k)/∂q)ᵀ f_k (:mod:`pcs_sym.algorithms.contact`).
Damping and friction only remove energy (docs/math.md, eqs. (23)–(25)).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from .config import ObstacleConfig, RobotConfig

__all__ = [
    "SLIP_VELOCITY",
    "contact_abscissae",
    "default_stiffness",
    "signed_distance",
    "penalty",
    "penalty_potential",
    "contact_report",
]

#: v_s of the regularized Coulomb law (m/s): below it friction grows linearly with slip.
SLIP_VELOCITY = 1e-4

#: Penetration the default stiffness allows under the model's weight and loads (× radius).
DEFAULT_PENETRATION = 5e-3


def contact_abscissae(X_quadrature: Sequence[float] | np.ndarray, length: float) -> np.ndarray:
    """The contact points X_k: the quadrature points and the tip (ascending, unique)."""
    return np.unique(np.concatenate([np.asarray(X_quadrature, dtype=float), [float(length)]]))


def default_stiffness(cfg: RobotConfig) -> float:
    """k (N/m) that keeps a point's penetration ≤ 0.5 % of r under the whole weight and loads.

    k = F / (0.005 r), F = m ‖g‖ |1 − ρ_f/ρ| + Σ ‖load forces‖ (or 1e-3 E A when both vanish),
    so even one point carrying everything penetrates ≤ 0.5 % r + ε/2: the 1 % of the docs.
    """
    rod, env = cfg.rod, cfg.environment
    buoyant = abs(1.0 - env.fluid_density / rod.density) if rod.density > 0 else 1.0
    weight = rod.mass * float(np.linalg.norm(env.gravity)) * buoyant
    loads = sum(float(np.linalg.norm(ld.force)) for ld in cfg.loads)
    force = weight + loads
    if force <= 0.0:
        force = 1e-3 * rod.youngs_modulus * rod.area
    return force / (DEFAULT_PENETRATION * rod.radius)


def signed_distance(ob: ObstacleConfig, p_W: Any) -> tuple[Any, Any]:
    """(d, n): distance from p_W to the obstacle's surface (negative inside) and the unit
    outward normal at the nearest surface point, as CasADi expressions."""
    if ob.kind == "plane":
        n = ca.DM(ob.normal)
        return ca.dot(n, p_W - ca.DM(ob.point)), n
    if ob.kind == "sphere":
        rel = p_W - ca.DM(ob.center)
    else:  # capsule: nearest point of the segment a–b
        a, b = np.asarray(ob.a, dtype=float), np.asarray(ob.b, dtype=float)
        ab = ca.DM(b - a)
        t = ca.dot(p_W - ca.DM(a), ab) / float(np.dot(b - a, b - a))
        t = ca.fmin(1.0, ca.fmax(0.0, t))
        rel = p_W - (ca.DM(a) + t * ab)
    # ‖rel‖ with a finite derivative at rel = 0 (the centre: any normal will do)
    r2 = ca.dot(rel, rel)
    dist = ca.sqrt(ca.if_else(r2 > 0, r2, 1.0))
    n = ca.if_else(r2 > 0, rel / dist, ca.DM([0.0, 0.0, 1.0]))
    return ca.if_else(r2 > 0, dist, 0.0) - ob.radius, n


def penalty(delta: Any, eps: float) -> Any:
    """s(δ): 0, δ²/(2ε), δ − ε/2 (C¹ in δ)."""
    return ca.if_else(
        delta <= 0, 0.0, ca.if_else(delta < eps, delta**2 / (2 * eps), delta - eps / 2)
    )


def penalty_potential(delta: Any, eps: float) -> Any:
    """U(δ) = ∫₀^δ s: 0, δ³/(6ε), ε²/6 + δ²/2 − εδ/2."""
    return ca.if_else(
        delta <= 0,
        0.0,
        ca.if_else(delta < eps, delta**3 / (6 * eps), eps**2 / 6 + delta**2 / 2 - eps * delta / 2),
    )


def contact_report(model: Any, q: Any, dq: Any = None) -> dict[str, Any]:
    """``contact`` of the JSON outputs: active points, max penetration (m), total normal
    force (N, world vector) at (q, q̇) (default q̇ = 0).

    Examples
    --------
    >>> import pcs_sym
    >>> floor = {"kind": "plane", "point": [0, 0, -0.2], "normal": [0, 0, 1]}  # r = 0.1 m
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"}, obstacles=[floor])
    >>> contact_report(pcs_sym.build_model(cfg), [0.0, 0.0, 0.0])["active_points"]
    0
    """
    dq = np.zeros(model.n) if dq is None else np.asarray(dq, dtype=float)
    if not model.config.obstacles:
        return {"active_points": 0, "max_penetration": 0.0, "total_normal_force": [0.0] * 3}
    pen, f_n, f_nW, _ = (np.asarray(v) for v in model.contact_state(q, dq))
    active = f_n > 0
    return {
        "active_points": int(np.count_nonzero(np.any(active, axis=1))),
        "max_penetration": float(max(0.0, np.max(pen))),
        "total_normal_force": np.sum(f_nW, axis=1).tolist(),
    }
