"""The joint limits' generalized force and potential (:mod:`pcs_sym.joint_limits`).

Each limited joint section acts on its own coordinate q_i alone (θ = θ* + q_i):

    Q_l,i = k s(lo − θ) max(0, 1 − c θ̇) − k s(θ − hi) max(0, 1 + c θ̇),
    U_l = Σ k (U(lo − θ) + U(θ − hi)),

a known force of the state (not linear in Θ: outside Y Θ, like the obstacles' Q_c).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

from ..contact import penalty, penalty_potential
from ..model import Model

__all__ = ["LimitTerms", "limit_terms"]


@dataclass
class LimitTerms:
    """Expressions of (q, q̇): Q_l (n) and the penalty energy U_l."""

    generalized_force: Any
    potential: Any


def limit_terms(mdl: Model, q: Any, dq: Any) -> LimitTerms:
    """Q_l and U_l of the joints of ``mdl`` with limits (zero without)."""
    Q = ca.SX.zeros(q.shape[0], 1)
    U = ca.SX(0.0)
    for jt in mdl.joints:
        lim = jt.limit
        if lim is None:
            continue
        i = mdl.basis.slices[jt.section].start
        theta, rate = lim.rest + q[i], dq[i]
        k, c, eps = lim.stiffness, lim.damping, lim.smoothing
        below, above = lim.lo - theta, theta - lim.hi
        Q[i] = k * penalty(below, eps) * ca.fmax(0.0, 1.0 - c * rate) - k * penalty(
            above, eps
        ) * ca.fmax(0.0, 1.0 + c * rate)
        U = U + k * (penalty_potential(below, eps) + penalty_potential(above, eps))
    return LimitTerms(Q, U)
