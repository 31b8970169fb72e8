"""Contact forces of the obstacles on the rod (docs/math.md eqs. (23)–(25)).

At the contact points X_k of the Model (quadrature points and the tip), with p_k = p_W(X_k),
v_k = (∂p_k/∂q) q̇ and the penetration δ_k = r_k − d_k (d_k: the distance from the obstacle's
surface, :func:`pcs_sym.contact.signed_distance`), the force f_k = f_n n_k + f_t of eqs.
(23)–(24) acts on the rod and Q_c = Σ_k (∂p_k/∂q)ᵀ f_k on the generalized coordinates; the
penalty energy Σ_k k U(δ_k) joins the energy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

from ..contact import SLIP_VELOCITY, penalty, penalty_potential, signed_distance
from ..model import Model
from .kinematics import locations, rod_poses

__all__ = ["ContactTerms", "contact_terms"]


@dataclass
class ContactTerms:
    """Expressions of (q, q̇): Q_c (n), the penalty energy, and per point and obstacle the
    penetration δ (P × O) and normal-force magnitude f_n (P × O); per point the world
    normal force Σ f_n n (3 × P) and the whole contact force with friction (3 × P)."""

    generalized_force: Any
    potential: Any
    penetration: Any
    normal_force: Any
    normal_force_W: Any
    force_W: Any
    stiffness: tuple[float, ...]


def contact_terms(mdl: Model, q: Any, dq: Any) -> ContactTerms:
    """Contact terms of ``mdl.obstacles`` at ``mdl.contact_X`` as expressions of (q, q̇)."""
    n = q.shape[0]
    if not mdl.obstacles:
        zero = ca.SX.zeros(0, 0)
        return ContactTerms(ca.SX.zeros(n, 1), ca.SX(0.0), zero, zero, zero, zero, ())
    R_r, p_r = ca.DM(mdl.R_r), ca.DM(mdl.p_r)
    poses = rod_poses(mdl, q, locations(mdl, mdl.contact_X))
    p_W = [ca.mtimes(R_r, g[0:3, 3]) + p_r for g in poses]
    radii = mdl.contact_radius
    Q = ca.SX.zeros(n, 1)
    energy = ca.SX(0.0)
    pen: list[list[Any]] = []
    fn_mag: list[list[Any]] = []
    forces: list[Any] = []
    normals: list[Any] = []
    k_all = mdl.contact_stiffness
    for p, r in zip(p_W, radii, strict=True):
        Jp = ca.jacobian(p, q)
        v = ca.mtimes(Jp, dq)
        f_point = ca.SX.zeros(3, 1)
        f_normal = ca.SX.zeros(3, 1)
        row_pen, row_fn = [], []
        for ob, k in zip(mdl.obstacles, k_all, strict=True):
            d, nrm = signed_distance(ob, p)
            delta = r - d
            eps = ob.smoothing * r
            ddelta = -ca.dot(nrm, v)
            f_n = k * penalty(delta, eps) * ca.fmax(0.0, 1.0 + ob.damping * ddelta)
            f = f_n * nrm
            f_normal = f_normal + f
            if ob.friction > 0:
                v_t = v - ca.dot(nrm, v) * nrm
                f = f - ob.friction * f_n * v_t / ca.sqrt(ca.dot(v_t, v_t) + SLIP_VELOCITY**2)
            f_point = f_point + f
            energy = energy + k * penalty_potential(delta, eps)
            row_pen.append(delta)
            row_fn.append(f_n)
        Q = Q + ca.mtimes(Jp.T, f_point)
        forces.append(f_point)
        normals.append(f_normal)
        pen.append(row_pen)
        fn_mag.append(row_fn)
    to_mat = lambda rows: ca.vertcat(*[ca.horzcat(*row) for row in rows])  # noqa: E731
    return ContactTerms(
        generalized_force=Q,
        potential=energy,
        penetration=to_mat(pen),
        normal_force=to_mat(fn_mag),
        normal_force_W=ca.horzcat(*normals),
        force_W=ca.horzcat(*forces),
        stiffness=k_all,
    )
