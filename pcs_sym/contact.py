"""Contact of the rod's surface with rigid obstacles: a line contact with penalty,
Hunt–Crossley damping and Coulomb friction.

The rod touches along its length (per unit length, integrated with the quadrature weights
w_k at the quadrature points X_k) and with its end cap at the tip (a contact length of the
tip's half-thickness). With d_k the distance of the centreline point p_W(X_k) from the
obstacle's surface along its outward unit normal n_k, the surface point of the section
nearest the obstacle is r_k, the support point of the section's outline in the direction
−n_k (body frame; :meth:`pcs_sym.geometry.Section.support`), at the support distance h_k:
r for a circle whose plane contains n_k, h/2 or w/2 for a rectangle lying on a face. The
penetration is δ_k = h_k − d_k and the force on the rod at the surface point, in the world
frame,

    f_k = w_k (f_n n_k + f_t),
    f_n = k s(δ) max(0, 1 + c δ̇),                         (Hunt & Crossley 1975)
    f_t = −μ f_n v_t / √(‖v_t‖² + v_s²),                   (regularized Coulomb)

with k the stiffness per unit length (N/m²), the slip velocity v = v_c + ω × r_k of the
surface point (centreline velocity and the section's spin), δ̇ = −n_k · v, v_t = v − (n_k · v) n_k,
and the C¹ penalty

    s(δ) = 0 (δ ≤ 0),  δ² / (2ε) (0 < δ < ε),  δ − ε/2 (δ ≥ ε),

whose potential U(δ) = ∫₀^δ s = δ³/(6ε), resp. ε²/6 + δ²/2 − εδ/2, enters the energy as
Σ_k w_k k U(δ_k). The force acts at the surface point: its moment about the centreline
r_k × f_k (friction resisting spin and rolling) is part of the generalized force
Q_c = Σ_k J_kᵀ (r_k × f_k, f_k) (body frame; :mod:`pcs_sym.algorithms.contact`). Damping
and friction only remove energy (docs/math.md, eqs. (23)–(25)).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from .config import ObstacleConfig

__all__ = [
    "SLIP_VELOCITY",
    "DEFAULT_PENETRATION",
    "contact_points",
    "default_stiffness",
    "signed_distance",
    "penalty",
    "penalty_potential",
    "contact_report",
]

#: v_s of the regularized Coulomb law (m/s): below it friction grows linearly with slip.
SLIP_VELOCITY = 1e-4

#: Penetration the default stiffness allows, as a fraction of the local half-thickness,
#: when a contact length of one half-thickness carries the model's whole weight and loads.
DEFAULT_PENETRATION = 5e-3


def contact_points(
    X: Sequence[float] | np.ndarray,
    w: Sequence[float] | np.ndarray,
    length: float,
    cap: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(X_k, w_k): the quadrature points with their weights (m), a point shared by two
    sections (uniform rule) once with the sum, and the tip with the end cap's length
    ``cap`` added (ascending).

    >>> contact_points([0.25, 0.5, 0.5, 1.0], [0.25, 0.25, 0.25, 0.25], 1.0, 0.01)
    (array([0.25, 0.5 , 1.  ]), array([0.25, 0.5 , 0.26]))
    """
    X_all = np.concatenate([np.asarray(X, dtype=float), [float(length)]])
    w_all = np.concatenate([np.asarray(w, dtype=float), [float(cap)]])
    X_c, inverse = np.unique(X_all, return_inverse=True)
    w_c = np.zeros(X_c.size)
    np.add.at(w_c, inverse, w_all)
    return X_c, w_c


def default_stiffness(force: float, half_thickness: float) -> float:
    """k (N/m²) per unit length at a point of half-thickness t: F / (0.005 t²).

    F is the model's whole (buoyant) weight plus the magnitudes of its load forces; a contact
    length t (the end cap, or any stretch of the rod as long as its half-thickness) carrying
    all of F then penetrates 0.5 % of t (+ ε/2 of the smoothing); a rod lying on a surface,
    its weight per length q spread along it, penetrates q/k = 0.5 % t · (q t / F), about
    0.5 % t · t/L (in the quadratic branch of s when that is below ε: √(2ε q/k)).

    >>> round(default_stiffness(1.0, 0.01))
    2000000
    """
    return float(force) / (DEFAULT_PENETRATION * float(half_thickness) ** 2)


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
