"""The one place where rendering and export read the model's kinematics.

Everything in :mod:`pcs_sym.render` and :mod:`pcs_sym.interop` that needs poses along
the rod calls :func:`world_poses_function`; re-point it here when the kinematics move.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from ..algorithms.kinematics import locations, rod_poses

__all__ = ["world_poses_function", "base_pose", "body_poses", "bodies_in_world"]


def base_pose(model: Any) -> np.ndarray:
    """g_r, the base pose in the world frame (4×4)."""
    base = model.config.base
    g_WB = np.eye(4)
    g_WB[:3, :3] = np.asarray(base.rotation, dtype=float)
    g_WB[:3, 3] = np.asarray(base.position, dtype=float)
    return g_WB


def world_poses_function(
    model: Any, X: Sequence[float] | np.ndarray, where: Sequence[tuple[int, float]] | None = None
) -> ca.Function:
    """(q, q̇) ↦ (g_W, p_W, v_W) at the ascending abscissae X of the ``[rod]`` (or at the
    points ``where`` = [(section, local s), …], sections ascending: any rod of a tree).

    g_W(X) = g_r g(X) with g(X) = exp(ℓ1 ξ̂1) ⋯ exp((X − L_{i−1}) ξ̂_i) (docs/conventions.md,
    conventions), ``g_W`` 4 × 4P (poses side by side), ``p_W`` = the 3 × P positions and
    ``v_W`` = ṗ_W = (∂p_W/∂q) q̇ (CasADi ``jtimes``, exact).
    """
    n = int(model.n)
    q, dq = ca.SX.sym("q", n), ca.SX.sym("dq", n)
    g_WB = ca.DM(base_pose(model))
    if where is None:
        where = locations(model.model, np.asarray(X, dtype=float))
    poses = rod_poses(model.model, q, where)
    g_W = [ca.mtimes(g_WB, g) for g in poses]
    p_W = ca.horzcat(*[g[0:3, 3] for g in g_W])
    v_W = ca.reshape(ca.jtimes(ca.vec(p_W), q, dq), p_W.shape)
    return ca.Function(
        "world_poses", [q, dq], [ca.horzcat(*g_W), p_W, v_W], ["q", "dq"], ["g_W", "p_W", "v_W"]
    )


def body_poses(model: Any, q: Any) -> list[np.ndarray]:
    """g_WB of each rigid body (docs/bodies.md): g_r g(X) g_XB, numeric 4 × 4 at q."""
    bodies = model.model.bodies
    if not bodies:
        return []
    where = sorted({(int(b.section), float(b.s)) for b in bodies})
    poses = model.cached("body_poses", lambda: world_poses_function(model, [], where))
    g_W = np.asarray(poses(q, np.zeros(int(model.n)))[0])
    k = [where.index((int(b.section), float(b.s))) for b in bodies]
    return [g_W[:, 4 * j : 4 * j + 4] @ b.offset for j, b in zip(k, bodies, strict=True)]


def bodies_in_world(model: Any, q: Any) -> list[tuple[Any, np.ndarray]]:
    """(body, g_WB) of every rigid body at q: the moving ones (:func:`body_poses`), then
    those fixed to the world (their ``offset`` is their world pose)."""
    moving = list(zip(model.model.bodies, body_poses(model, q), strict=True))
    return moving + [(b, np.asarray(b.offset)) for b in model.model.static_bodies]
