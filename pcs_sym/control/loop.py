"""The symbols of a closed loop: the plant's state, the law's internal states, u(t, x).

Shared by :mod:`pcs_sym.simulate` and :mod:`pcs_sym.integrators`, so both build the loop
x = (q, q̇, z), ẋ = (q̇, fd(q, q̇, u), ż) from the same expressions of the law.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

__all__ = ["loop_symbols"]


def loop_symbols(model: Any, controller: Any) -> tuple[Any, ...]:
    """(t, q, q̇, z, x = (q, q̇, z), u(t, x), ż(t, x)) of a closed loop as SX (z: the law's
    internal states, e.g. a PID integral; u = 0 without a law)."""
    n_z = int(getattr(controller, "n_z", 0)) if controller is not None else 0
    t = ca.SX.sym("t")
    q, dq, z = ca.SX.sym("q", model.n), ca.SX.sym("dq", model.n), ca.SX.sym("z", n_z)
    if controller is None:
        u, z_dot = ca.SX.zeros(model.n_u), ca.SX(0, 1)
    else:
        u, z_dot = controller.expressions(model, t, q, dq, z)
    return t, q, dq, z, ca.vertcat(q, dq, z), u, z_dot
