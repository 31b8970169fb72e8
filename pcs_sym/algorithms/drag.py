"""Fluid drag: the one algebraic form of 𝒟(η), used by every algorithm.

Per unit length (docs/math.md; paper eq. loads_full_form's D),

    𝒟(η) = diag(0, 0, 0, c_ax |v_x|, c ‖v⊥‖, c ‖v⊥‖),   c = ½ ρ_f C_d (2r),
    c_ax = ½ ρ_f C_ax π (2r),   v = the linear part of η, v⊥ = (v_y, v_z),

and D = Σ w Jᵀ 𝒟(η) J (:mod:`pcs_sym.algorithms.dissipation`). The drag force 𝒟(η) η
of :func:`drag_force` is the term of the RNEA and, being linear in (c, c_ax), gives the
regressor's drag columns too.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

__all__ = ["safe_norm", "drag_diagonal", "drag_force"]


def safe_norm(v: Any) -> Any:
    """‖v‖ with derivative 0 (not NaN) at v = 0, as d(‖v‖ v)/dv is there."""
    t = ca.dot(v, v)
    positive = t > 0
    return ca.if_else(positive, ca.sqrt(ca.if_else(positive, t, 1.0)), 0.0)


def drag_diagonal(eta: Any, drag: Any) -> Any:
    """𝒟(η) = (0, 0, 0, c_ax |v_x|, c ‖v⊥‖, c ‖v⊥‖), drag = (c, c_ax) per unit length."""
    v = eta[3:6]
    vn = safe_norm(v[1:3])
    return ca.vertcat(0, 0, 0, drag[1] * safe_norm(v[0]), drag[0] * vn, drag[0] * vn)


def drag_force(eta: Any, drag: Any) -> Any:
    """The drag wrench per unit length 𝒟(η) η (opposing the motion when moved to the right)."""
    return drag_diagonal(eta, drag) * eta
