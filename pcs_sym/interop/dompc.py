"""The model as a ``do_mpc.model.Model``: states (q, q̇), inputs u, ẋ from the symbolic fd.

The right-hand side is ``model.fd`` called on do-mpc's own SX symbols (one expression,
exact derivatives for its collocation NLP); the tip position p_WT is an auxiliary
expression ``"tip"`` for costs and constraints. do-mpc keeps bounds on its controller,
not on the model: :func:`actuator_bounds` gives them and :func:`apply_actuator_bounds`
sets them on a ``do_mpc.controller.MPC``.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..errors import UsageError

__all__ = ["to_do_mpc", "actuator_bounds", "apply_actuator_bounds"]


def _do_mpc() -> Any:
    try:
        import do_mpc
    except ImportError:
        raise UsageError(
            "to_do_mpc needs do-mpc: pip install do-mpc (or pcs-sym[do-mpc])"
        ) from None
    return do_mpc


def actuator_bounds(model: Any) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of u: the config's ``min``/``max`` where given, else a cable's
    tension ≥ 0 (cables pull, they cannot push) and ±inf otherwise
    (:func:`pcs_sym.input_bounds.input_bounds`)."""
    from ..input_bounds import input_bounds

    return input_bounds(model)


def to_do_mpc(model: Any, *, with_tip: bool = True) -> Any:
    """A set-up ``do_mpc.model.Model`` ("continuous", SX) of ``model``.

    States ``q`` (n) and ``dq`` (n), input ``u`` (n_u), rhs q̇ and fd(q, q̇, u); with
    ``with_tip`` the auxiliary expression ``tip`` = p_WT(q) (world, m).

    Examples
    --------
    >>> import pcs_sym
    >>> from pcs_sym.interop import to_do_mpc
    >>> m = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"}))
    >>> dm = to_do_mpc(m)  # doctest: +SKIP
    >>> dm.n_x, dm.n_u  # doctest: +SKIP
    (6, 3)
    """
    do_mpc = _do_mpc()
    n, n_u = int(model.n), int(model.n_u)
    dm = do_mpc.model.Model("continuous", "SX")
    q = dm.set_variable("_x", "q", shape=(n, 1))
    dq = dm.set_variable("_x", "dq", shape=(n, 1))
    u = dm.set_variable("_u", "u", shape=(n_u, 1))
    if with_tip:
        dm.set_expression("tip", model.tip_pose(q)[0:3, 3])
    dm.set_rhs("q", dq)
    dm.set_rhs("dq", model.fd(q, dq, u))
    dm.setup()
    return dm


def apply_actuator_bounds(mpc: Any, model: Any) -> None:
    """Set ``mpc.bounds`` of the input ``u`` from :func:`actuator_bounds` (finite ones)."""
    lower, upper = actuator_bounds(model)
    if np.any(np.isfinite(lower)):
        mpc.bounds["lower", "_u", "u"] = np.where(np.isfinite(lower), lower, -ca.inf)
    if np.any(np.isfinite(upper)):
        mpc.bounds["upper", "_u", "u"] = np.where(np.isfinite(upper), upper, ca.inf)
