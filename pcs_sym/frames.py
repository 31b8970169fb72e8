"""The world pose of a named frame as a function of q: g_WF(q) (4 × 4, SX).

A frame is ``"world"`` (the identity), a rod at arc length X — ``"rod"`` for ``[rod]`` or a
rod body's name (docs/bodies.md) — (that rod's body frame there, g_WF = g_r g(X), paper
eq. (pose), through the tree's kinematics: the rod starts where its joint puts it), or a
rigid body's name on any rod (its frame, g_WF = g_r g(X_b) g_XB with g_XB its fixed joints
from its rod), each times a constant offset. This is the one place that maps a frame's name
to the model's kinematics, so closed chains (:mod:`pcs_sym.constraints`) need nothing else
of the model's topology.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .algorithms.kinematics import rod_poses
from .config_constraints import ROD, WORLD
from .errors import ConfigError
from .model import Model

__all__ = ["frame_pose_world", "rod_location"]


def rod_location(model: Model, rod: str, at: float | None) -> tuple[int, float]:
    """(section of the tree, local abscissa) of arc length ``at`` (its tip if None) on the
    rod named ``rod`` (``"rod"`` or a rod body); a section end belongs to the section it
    ends. ConfigError if the model has no such rod."""
    if not model.rods:
        if rod != ROD:
            raise ConfigError(f'frame: expected "{ROD}" (the one rod), got {rod!r}')
        return model.locate(model.length if at is None else float(at))
    part = next((p for p in model.rods if p.name == rod), None)
    if part is None:
        have = ", ".join(p.name for p in model.rods)
        raise ConfigError(f"frame: expected a rod ({have}), got {rod!r}")
    first, last = part.first, part.first + part.count
    ends = model.ends[first:last]  # the rod's own arc lengths
    X = float(ends[-1]) if at is None else float(at)
    j = min(int(np.searchsorted(ends, X - 1e-12 * ends[-1], side="left")), part.count - 1)
    return first + j, float(X - model.starts[first + j])


def frame_pose_world(
    model: Model, q: Any, frame: str, at: float | None = None, offset: Any = None
) -> Any:
    """g_WF(q) of ``frame`` (``"world"``, a rod — ``"rod"`` or a rod body — at ``at``, or a
    rigid body's name) times ``offset`` (4 × 4, in that frame; identity by default), as a
    4 × 4 SX of ``q``."""
    g_offset = ca.DM(np.eye(4) if offset is None else np.asarray(offset, dtype=float))
    if frame == WORLD:
        return ca.SX(g_offset)
    g_r = ca.DM(np.asarray(model.g_r))
    bodies = {b.name: b for b in model.bodies}
    rods = [p.name for p in model.rods] or [ROD]
    if frame in rods:
        g_X = rod_poses(model, q, [rod_location(model, frame, at)])[0]
        return ca.mtimes(ca.mtimes(g_r, g_X), g_offset)
    if frame not in bodies:
        have = ", ".join([WORLD, *rods, *bodies])
        raise ConfigError(f"frame: expected one of {have}, got {frame!r}")
    body = bodies[frame]
    g_X = rod_poses(model, q, [(body.section, body.s)])[0]
    g_XB = ca.DM(np.asarray(body.offset))
    return ca.mtimes(ca.mtimes(ca.mtimes(g_r, g_X), g_XB), g_offset)
