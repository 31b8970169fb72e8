"""A tendon through guides: its length ℓ(q) and its column −∂ℓ/∂q of B(q) (math.md (13b)).

Guide k sits at r_k in the rod's frame at X_k (a rod point's section offset, or a rigid
body's point moved to its rod frame), so in the base frame p_k(q) = p(X_k) + R(X_k) r_k;
on a tree of rods X_k is a point of any rod (its pose through the tree's kinematics), and
a guide on a body fixed to the world is the constant p_k = r_k.
Between guides the tendon is straight and slides without friction, so

    ℓ(q) = Σ_k ‖p_{k+1} − p_k‖,

and a tension T ≥ 0 does the virtual work −T δℓ: the column is −∂ℓ/∂q (CasADi's exact
jacobian of ℓ). It equals Σ_k J_kᵀ (r_k × f_k, f_k) with the point force at each guide
f_k = T (û_k − û_{k−1}) (body frame; û the unit segment directions).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ..errors import ConfigError
from .kinematics import rod_poses

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["guide_positions", "segment_lengths", "tendon_length", "tendon_column"]

#: each guide's (section, local s) in the tree, section −1 a fixed guide (Actuator.via_at)
Where = Sequence[tuple[int, float]]


def guide_positions(model: Model, via: np.ndarray, q: Any, where: Where = ()) -> list[Any]:
    """p_k(q) = p(X_k) + R(X_k) r_k (base frame, 3 × 1 each) of the guides ``via`` (k × 4);
    ``where``: each guide's (section, s) in the tree (section −1: fixed, p_k = r_k), by
    default X_k on the ``[rod]``."""
    pairs = list(where) or [model.locate(float(x)) for x in via[:, 0]]
    moving = sorted({p for p in pairs if p[0] >= 0})  # rod_poses: ascending, each once
    at = dict(zip(moving, rod_poses(model, q, moving), strict=True))
    out = []
    for row, p in zip(via, pairs, strict=True):
        if p[0] < 0:
            out.append(ca.DM(row[1:4]))
            continue
        g = at[p]
        out.append(g[0:3, 3] + ca.mtimes(g[0:3, 0:3], ca.DM(row[1:4])))
    return out


def segment_lengths(model: Model, via: np.ndarray, q: Any, where: Where = ()) -> list[Any]:
    """‖p_{k+1} − p_k‖ (m) of each straight segment between consecutive guides."""
    p = guide_positions(model, via, q, where)
    return [ca.norm_2(b - a) for a, b in zip(p, p[1:], strict=False)]


def tendon_length(model: Model, via: np.ndarray, q: Any, where: Where = ()) -> Any:
    """ℓ(q) = Σ_k ‖p_{k+1} − p_k‖ (m), straight between the guides (q an SX vector)."""
    return sum(segment_lengths(model, via, q, where), ca.SX(0))


def tendon_column(
    model: Model, via: np.ndarray, q: Any, path: str = "actuator.via", where: Where = ()
) -> Any:
    """The column −∂ℓ/∂q (n × 1) of a tendon, SX or MX like ``q``.

    Raises ConfigError (``path``) if two consecutive guides coincide in the rest shape (q = 0):
    ℓ is not differentiable where a segment has no length; or if no guide moves with q.
    """
    q_sx = ca.SX.sym("q", model.basis.n)
    segments = segment_lengths(model, via, q_sx, where)
    at_rest = ca.Function("segments", [q_sx], [ca.vertcat(*segments)])(np.zeros(q_sx.shape[0]))
    short = np.flatnonzero(np.asarray(at_rest).ravel() <= 1e-9 * model.length)
    if short.size:
        k = int(short[0])
        raise ConfigError(
            f"{path}[{k + 1}]: expected a guide apart from via[{k}], got the same point "
            "in the rest shape (a segment of no length)"
        )
    column = -ca.jacobian(sum(segments, ca.SX(0)), q_sx).T
    if column.nnz() == 0:  # e.g. guides on bodies fixed to the world and rod bases only
        raise ConfigError(
            f"{path}: expected a guide that moves with q, got only fixed guides (the tendon's "
            "length is constant)"
        )
    if isinstance(q, ca.SX):  # the same expression graph as the other columns
        return ca.substitute(column, q_sx, q)
    return ca.Function("tendon_column", [q_sx], [column])(q)
