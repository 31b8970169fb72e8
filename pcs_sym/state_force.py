"""Q_s(q, q̇), the force of the state outside Y Θ: obstacles and joint limits, for the library.

Q_s = Q_c + Q_l (docs/math.md eq. (23), docs/bodies.md) enters q̈ = M⁻¹ (B u − bias − K q −
V q̇ + Q_s) and id = M q̈ + bias + K q + V q̇ − Q_s. The compiled library
(:func:`pcs_sym.codegen.library_functions`) calls it as two SX Functions of the model's own
terms: :func:`state_force_function` in ``fd`` and ``id`` (the force only), and
:func:`state_force_jacobian` in ``jac_fd`` and ``jac_id`` (∂Q_s/∂q, ∂Q_s/∂q̇), so a right-hand
side does not evaluate the Jacobians. Both are None on a model without obstacles or limits.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

__all__ = ["state_force_function", "state_force_jacobian"]


def _memo(model: Any) -> dict[str, Any]:
    return model.__dict__.setdefault("_state_force_memo", {})


def state_force_function(model: Any) -> ca.Function | None:
    """``state_force(q, dq)`` → Q_s (n), or None without obstacles and joint limits."""
    if not model.has_state_force:
        return None
    memo = _memo(model)
    if "Q" not in memo:
        Q = model.state_force(model.q, model.dq)
        memo["Q"] = ca.Function("state_force", [model.q, model.dq], [Q], ["q", "dq"], ["Q_s"])
    return memo["Q"]


def state_force_jacobian(model: Any) -> ca.Function | None:
    """``jac_state_force(q, dq)`` → (∂Q_s/∂q, ∂Q_s/∂q̇) (n × n each), or None."""
    if not model.has_state_force:
        return None
    memo = _memo(model)
    if "J" not in memo:
        Q = model.state_force(model.q, model.dq)
        jac = [ca.jacobian(Q, v) for v in (model.q, model.dq)]
        names = ["Q_q", "Q_dq"]
        memo["J"] = ca.Function("jac_state_force", [model.q, model.dq], jac, ["q", "dq"], names)
    return memo["J"]
