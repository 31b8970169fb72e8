"""The world pose of a named frame as a function of q: g_WF(q) (4 × 4, SX).

A frame is ``"world"`` (the identity), ``"rod"`` at arc length X (the rod's body frame there,
g_WF = g_r g(X), paper eq. (pose)), or a rigid body's name (its frame, g_WF = g_r g(X_b)
g_XB with g_XB its fixed joints from the rod, docs/bodies.md), each times a constant offset.
This is the one place that maps a frame's name to the model's kinematics, so closed chains
(:mod:`pcs_sym.constraints`) need nothing else of the model's topology.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .algorithms.kinematics import rod_poses
from .config_constraints import ROD, WORLD
from .errors import ConfigError
from .model import Model

__all__ = ["frame_pose_world"]


def frame_pose_world(
    model: Model, q: Any, frame: str, at: float | None = None, offset: Any = None
) -> Any:
    """g_WF(q) of ``frame`` (``"world"``, ``"rod"`` at ``at``, or a body's name) times
    ``offset`` (4 × 4, in that frame; identity by default), as a 4 × 4 SX of ``q``."""
    g_offset = ca.DM(np.eye(4) if offset is None else np.asarray(offset, dtype=float))
    if frame == WORLD:
        return ca.SX(g_offset)
    g_r = ca.DM(np.asarray(model.g_r))
    if frame == ROD:
        X = model.length if at is None else float(at)
        g_X = rod_poses(model, q, [model.locate(X)])[0]
        return ca.mtimes(ca.mtimes(g_r, g_X), g_offset)
    bodies = {b.name: b for b in model.bodies}
    if frame not in bodies:
        have = ", ".join([WORLD, ROD, *bodies])
        raise ConfigError(f"frame: expected one of {have}, got {frame!r}")
    body = bodies[frame]
    g_X = rod_poses(model, q, [(body.section, body.s)])[0]
    g_XB = ca.DM(np.asarray(body.offset))
    return ca.mtimes(ca.mtimes(ca.mtimes(g_r, g_X), g_XB), g_offset)
