"""Contact forces of the obstacles on the rod (docs/math.md eqs. (23)–(25)).

At the contact points X_k of the Model (each rod's quadrature points and tip, on a tree of
rods too: the Jacobian J_k of a branch point carries its ancestors' columns) with contact lengths
w_k, pose g_k (world rotation R_k, centreline point p_k) and body twist η_k = J_k q̇ =
(ω_k, v_k), each obstacle's outward normal n_k in the body frame n_B = R_kᵀ n_k picks the
section's surface point r_k (the support point of the outline in the direction −n_B, at the
support distance h_k). The penetration is δ_k = h_k − d_k (d_k: the centreline's distance from
the obstacle's surface, :func:`pcs_sym.contact.signed_distance`), the surface point moves
with v_k + ω_k × r_k, and the force w_k (f_n n + f_t) of eqs. (23)–(24) acts there: the
body wrench (r_k × f, f) enters Q_c = Σ_k J_kᵀ (r_k × f, f); the penalty energy
Σ_k w_k k U(δ_k) joins the energy.

A moving rigid body with a ``shape`` touches them too (``Model.contact_body_points``): a
sphere at its centre c with radius r (surface point c − r n, h = r), a box at its eight
corners (h = 0), each with the stiffness k_j (N/m) of the Model. The force acts at the
surface point p_s = p + R r_B (r_B = Rᵀ(−h n) held fixed in the body): Q_c += J_sᵀ f with
J_s = ∂p_s/∂q at fixed r_B, and the point moves with J_s q̇.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..contact import SLIP_VELOCITY, penalty, penalty_potential, signed_distance
from ..frames import frame_pose_world
from ..model import Model
from .kinematics import rod_kinematics

__all__ = ["ContactTerms", "contact_terms", "point_force"]


@dataclass
class ContactTerms:
    """Expressions of (q, q̇): Q_c (n), the penalty energy, and per point and obstacle the
    penetration δ (P × O) and normal-force magnitude w f_n (N, P × O); per point the world
    normal force Σ w f_n n (3 × P), the whole contact force with friction (3 × P) and its
    moment about the centreline Σ r × f (world, 3 × P)."""

    generalized_force: Any
    potential: Any
    penetration: Any
    normal_force: Any
    normal_force_W: Any
    force_W: Any
    moment_W: Any
    stiffness: np.ndarray


def point_force(ob: Any, k: float, delta: Any, eps: float, nrm: Any, v_W: Any) -> tuple[Any, Any]:
    """(f_n, f) of one point on one obstacle (eqs. (23)–(24)): the penalty k s(δ) with
    Hunt–Crossley damping max(0, 1 + c δ̇), δ̇ = −n · v, along n, and regularized Coulomb
    friction −μ f_n v_t / √(‖v_t‖² + v_s²) (world)."""
    f_n = k * penalty(delta, eps) * ca.fmax(0.0, 1.0 - ob.damping * ca.dot(nrm, v_W))
    f = f_n * nrm
    if ob.friction > 0:
        v_t = v_W - ca.dot(nrm, v_W) * nrm
        f = f - ob.friction * f_n * v_t / ca.sqrt(ca.dot(v_t, v_t) + SLIP_VELOCITY**2)
    return f_n, f


def contact_terms(mdl: Model, q: Any, dq: Any) -> ContactTerms:
    """Contact terms of ``mdl.obstacles`` at ``mdl.contact_where`` (every rod's contact
    points) as expressions of (q, q̇)."""
    n = q.shape[0]
    if not mdl.obstacles:
        zero = ca.SX.zeros(0, 0)
        return ContactTerms(
            ca.SX.zeros(n, 1), ca.SX(0.0), zero, zero, zero, zero, zero, np.zeros((0, 0))
        )
    R_r, p_r = ca.DM(mdl.R_r), ca.DM(mdl.p_r)
    points = rod_kinematics(mdl, q, dq, mdl.contact_where, with_rates=False)
    Q = ca.SX.zeros(n, 1)
    energy = ca.SX(0.0)
    pen: list[list[Any]] = []
    fn_mag: list[list[Any]] = []
    forces: list[Any] = []
    moments: list[Any] = []
    normals: list[Any] = []
    for k, pk in enumerate(points):
        R_W = ca.mtimes(R_r, pk.g[0:3, 0:3])
        p_W = ca.mtimes(R_r, pk.g[0:3, 3]) + p_r
        omega_B, v_B = pk.eta[0:3], pk.eta[3:6]
        section, w_k, t_k = mdl.contact_sections[k], mdl.contact_w[k], mdl.contact_radius[k]
        wrench_B = ca.SX.zeros(6, 1)
        f_point = ca.SX.zeros(3, 1)
        m_point = ca.SX.zeros(3, 1)
        f_normal = ca.SX.zeros(3, 1)
        row_pen, row_fn = [], []
        for o, ob in enumerate(mdl.obstacles):
            d, nrm = signed_distance(ob, p_W)
            n_B = ca.mtimes(R_W.T, nrm)
            h, y, z = section.support((-n_B[1], -n_B[2]))
            r_B = ca.vertcat(0.0, y, z)
            delta = h - d
            eps = ob.smoothing * t_k
            v_W = ca.mtimes(R_W, v_B + ca.cross(omega_B, r_B))  # the surface point's velocity
            k_point = float(mdl.contact_stiffness[o, k]) * float(w_k)
            f_n, f = point_force(ob, k_point, delta, eps, nrm, v_W)
            f_normal = f_normal + f_n * nrm
            f_B = ca.mtimes(R_W.T, f)
            m_B = ca.cross(r_B, f_B)
            wrench_B = wrench_B + ca.vertcat(m_B, f_B)
            f_point = f_point + f
            m_point = m_point + ca.mtimes(R_W, m_B)
            energy = energy + k_point * penalty_potential(delta, eps)
            row_pen.append(delta)
            row_fn.append(f_n)
        Q = Q + ca.mtimes(pk.J.T, wrench_B)
        forces.append(f_point)
        moments.append(m_point)
        normals.append(f_normal)
        pen.append(row_pen)
        fn_mag.append(row_fn)
    for j, (body, point, h) in enumerate(mdl.contact_body_points):
        g_W = frame_pose_world(mdl, q, body)
        R_W = g_W[0:3, 0:3]
        p_W = g_W[0:3, 3] + ca.mtimes(R_W, ca.DM(point))
        r_sym = ca.SX.sym("r_B", 3)  # the surface point's offset, held fixed in the body
        s_W = p_W + ca.mtimes(R_W, r_sym)
        J_s = ca.jacobian(s_W, q)
        f_point = ca.SX.zeros(3, 1)
        f_normal = ca.SX.zeros(3, 1)
        m_point = ca.SX.zeros(3, 1)
        Q_j = ca.SX.zeros(n, 1)
        row_pen, row_fn = [], []
        for o, ob in enumerate(mdl.obstacles):
            d, nrm = signed_distance(ob, p_W)
            r_B = ca.mtimes(R_W.T, -h * nrm)
            J_o = ca.substitute(J_s, r_sym, r_B)
            delta = h - d
            eps = ob.smoothing * float(mdl.contact_body_length[j])
            v_W = ca.mtimes(J_o, dq)
            k_point = float(mdl.contact_body_stiffness[o, j])
            f_n, f = point_force(ob, k_point, delta, eps, nrm, v_W)
            f_normal = f_normal + f_n * nrm
            Q_j = Q_j + ca.mtimes(J_o.T, f)
            f_point = f_point + f
            m_point = m_point + ca.cross(ca.mtimes(R_W, r_B), f)
            energy = energy + k_point * penalty_potential(delta, eps)
            row_pen.append(delta)
            row_fn.append(f_n)
        Q = Q + Q_j
        forces.append(f_point)
        moments.append(m_point)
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
        moment_W=ca.horzcat(*moments),
        stiffness=np.asarray(mdl.contact_stiffness),
    )
