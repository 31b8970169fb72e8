"""Actuation B(q): the generalized force of each input is a column (paper eq. 8–9).

Cable with body offset d, routed parallel to the backbone up to X̄: its length is
ℓ_c = Σ x_i ‖e_i + k_i × d‖ (x_i = length of section i it spans), and a tension T ≥ 0
does virtual work −T δℓ_c, so its column is −∂ℓ_c/∂q = −Σ x_i B_iᵀ [d̂ t; t], t the
unit cable tangent (body frame). A chamber of area A_c at offset d does work p A_c δℓ_c:
column +A_c ∂ℓ_c/∂q. Generalized forces add the n columns of I.

A routed cable (offset d(X) linear between points, issue 25) runs along p + R d(X), whose
tangent is R (ν + k × d + d'): ℓ_c = ∫ ‖ν + k × d(X) + d'(X)‖ dX and the same column with
t = (ν + k × d + d')/‖·‖, integrated by Gauss (8 points) on each piece where d is linear.

A joint motor (docs/bodies.md) drives the joint's own coordinates: a revolute joint's
torque τ and a prismatic joint's force f are unit entries on θ and d (ω = θ̇ a, v = ḋ a
exactly). A spherical joint's torque τ_J, components in the joint frame J, does the work
τ_J · (δR Rᵀ)^∨ = τ_J · R J_r(ψ) δψ (R = exp ψ̂, J_r the top-left block of T(ξ), ξ = (ψ, 0)):
its three columns are (R J_r)ᵀ, the unit entries at ψ = 0.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from .. import lie
from .tendon import tendon_column

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["actuation_matrix"]


def actuation_matrix(model: Model, q: Any) -> Any:
    """B(q) (n × n_u), SX or MX like ``q``."""
    basis = model.basis
    n = basis.n
    zeros = ca.MX if isinstance(q, ca.MX) else ca.SX
    cols: list[Any] = []
    for index, act in enumerate(model.actuators):
        if act.kind == "generalized":
            cols.extend(zeros(ca.DM.eye(n)[:, j]) for j in range(n))
            continue
        if act.kind == "joint":
            cols.extend(_motor_columns(model, act.joint, q, zeros))
            continue
        if act.via is not None:
            path = f"actuators[{index}].via"
            cols.append(tendon_column(model, act.via, q, path, act.via_at))
            continue
        if act.routing is not None:
            cols.append(-_routed_gradient(model, act.routing, act.spans, q, zeros))
            continue
        d = ca.DM(act.offset)
        d_hat = lie.hat3(d)
        grad = zeros(n, 1)
        for i, (B_i, sl, x_i) in enumerate(zip(basis.B, basis.slices, act.spans, strict=True)):
            if x_i <= 0.0:
                continue
            if basis.variable:  # ∫₀^{x_i} (BΦ)ᵀ [d̂ t; t] dX by Gauss (8 points)
                grad[sl] = grad[sl] + _variable_block(model, i, q[sl], x_i, d, d_hat)
                continue
            xi = ca.DM(model.section_rest(i)) + ca.mtimes(ca.DM(B_i), q[sl])
            w = xi[3:6] + ca.cross(xi[0:3], d)
            t = w / ca.norm_2(w)
            block = x_i * ca.mtimes(ca.DM(B_i).T, ca.vertcat(ca.mtimes(d_hat, t), t))
            grad[sl] = grad[sl] + block
        cols.append(-grad if act.kind == "cable" else act.area * grad)
    return ca.horzcat(*cols) if cols else zeros(n, 0)


def _motor_columns(model: Model, section: int, q: Any, zeros: Any) -> list[Any]:
    """The columns of a motor on the joint of ``section`` (one, or three if spherical)."""
    sl = model.basis.slices[section]
    width = sl.stop - sl.start
    if width == 1:  # revolute or prismatic: τ on θ, f on d
        col = zeros(model.basis.n, 1)
        col[sl.start] = 1.0
        return [col]
    xi = ca.vertcat(q[sl], zeros(3, 1))  # spherical: ξ = (ψ, 0) on a unit section
    R_J = ca.mtimes(lie.exp(xi)[0:3, 0:3], lie.tangent(xi)[0:3, 0:3])  # R J_r: δψ ↦ δφ_J
    cols = []
    for k in range(width):
        col = zeros(model.basis.n, 1)
        col[sl] = R_J[k, :].T  # (R J_r)ᵀ e_k
        cols.append(col)
    return cols


def _variable_block(model: Model, i: int, q_i: Any, span: float, d: Any, d_hat: Any) -> Any:
    """∂ℓ_c/∂q_i of the part [0, span] of section i for a variable-strain basis."""
    basis = model.basis
    poly = basis.polynomial
    modes = list(basis.modes)
    ell = float(model.lengths[i])
    x, w = np.polynomial.legendre.leggauss(8)
    block: Any = 0
    for xk, wk in zip(0.5 * (x + 1.0) * span, 0.5 * w * span, strict=True):
        BPhi = ca.DM(poly.strain_matrix(xk / ell, modes))
        xi = ca.DM(model.section_rest(i)) + ca.mtimes(BPhi, q_i)
        v = xi[3:6] + ca.cross(xi[0:3], d)
        t = v / ca.norm_2(v)
        block = block + wk * ca.mtimes(BPhi.T, ca.vertcat(ca.mtimes(d_hat, t), t))
    return block


def _routed_gradient(model: Model, routing: np.ndarray, spans: Any, q: Any, zeros: Any) -> Any:
    """∂ℓ_c/∂q of a cable with offset d(X) = (0, d_y, d_z) linear between ``routing`` points."""
    basis = model.basis
    X_pts, d_pts = routing[:, 0], np.column_stack([np.zeros(len(routing)), routing[:, 1:]])
    x, w = np.polynomial.legendre.leggauss(8)
    grad = zeros(basis.n, 1)
    for i, (B_i, sl, x_i) in enumerate(zip(basis.B, basis.slices, spans, strict=True)):
        if x_i <= 0.0:
            continue
        start, ell = float(model.starts[i]), float(model.lengths[i])
        cuts = [X for X in X_pts if start < X < start + x_i]
        edges = [start, *cuts, start + x_i]
        modes = [int(np.flatnonzero(B_i[:, j])[0]) for j in range(B_i.shape[1])]
        for a, b in zip(edges, edges[1:], strict=False):
            k = min(int(np.searchsorted(X_pts, 0.5 * (a + b))) - 1, len(X_pts) - 2)
            slope = (d_pts[k + 1] - d_pts[k]) / (X_pts[k + 1] - X_pts[k])
            for xk, wk in zip(a + 0.5 * (x + 1.0) * (b - a), 0.5 * w * (b - a), strict=True):
                d_np = d_pts[k] + slope * (xk - X_pts[k])
                s_k = (xk - start) / ell
                BPhi = ca.DM(basis.polynomial.strain_matrix(s_k, modes) if basis.variable else B_i)
                xi = ca.DM(model.section_rest(i)) + ca.mtimes(BPhi, q[sl])
                d = ca.DM(d_np)
                v = xi[3:6] + ca.cross(xi[0:3], d) + ca.DM(slope)
                t = v / ca.norm_2(v)
                grad[sl] = grad[sl] + wk * ca.mtimes(
                    BPhi.T, ca.vertcat(ca.mtimes(lie.hat3(d), t), t)
                )
    return grad
