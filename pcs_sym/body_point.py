"""The point that inverse statics places: on a rod or on a rigid body, by name.

A point is a rod's body frame at arc length X — ``"rod"`` for ``[rod]`` or a rod body's
name (docs/bodies.md), its tip by default — or a movable rigid body's frame, each times an
offset ``point`` p_F given in that frame: g_WP(q) = g_WF(q) (R = 1, p_F), the world pose of
:func:`pcs_sym.frames.frame_pose_world` (paper eq. (pose) through the tree's kinematics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .config_bodies import rod_lengths
from .config_constraints import ROD
from .errors import UsageError
from .frames import frame_pose_world
from .functions import PCSModel
from .validate import vector

__all__ = ["BodyPoint", "body_point", "body_point_pose"]


@dataclass(frozen=True)
class BodyPoint:
    """``body`` (a rod or a rigid body), ``at`` (m along a rod; None on a rigid body) and
    ``point`` (m, the offset in that body's frame)."""

    body: str
    at: float | None
    point: tuple[float, float, float]

    @property
    def key(self) -> str:
        return f"{self.body}:{self.at!r}:{self.point!r}"


def body_point(
    model: PCSModel, body: str | None = None, at: float | None = None, point: Any = None
) -> BodyPoint:
    """The point named by ``body`` (default ``"rod"``), ``at`` and ``point``, checked:
    UsageError (exit 2) for a body that is not a rod or a movable rigid body, ``at`` outside
    [0, the rod's length] or given on a rigid body, or a point that is not 3 finite numbers."""
    cfg = model.config
    lengths = rod_lengths(cfg.rod.length, cfg.bodies)
    rigid = [b.name for b in model.model.bodies]
    name = ROD if body is None else body
    p_F = np.zeros(3) if point is None else vector(point, 3, "point")
    offset = (float(p_F[0]), float(p_F[1]), float(p_F[2]))
    if name in lengths:
        length = lengths[name]
        X = length if at is None else float(at)
        if not (math.isfinite(X) and 0.0 <= X <= length * (1 + 1e-12)):
            raise UsageError(
                f"at: expected an arc length in [0, {length:g}] (m, along {name!r}), got {at!r}"
            )
        return BodyPoint(name, min(X, length), offset)
    if name in rigid:
        if at is not None:
            raise UsageError(
                f"at: only on a rod ({', '.join(lengths)}); {name!r} is a rigid body "
                "(its frame's origin, or --point X Y Z in its frame)"
            )
        return BodyPoint(name, None, offset)
    static = [b.name for b in model.model.static_bodies]
    why = f" ({name!r} is fixed to the world: it cannot move)" if name in static else ""
    have = ", ".join([*lengths, *rigid])
    raise UsageError(f"body: expected a rod or a movable rigid body ({have}), got {name!r}{why}")


def body_point_pose(model: PCSModel, target: BodyPoint) -> ca.Function:
    """g_WP(q) of the point (world, 4 × 4), built once per point."""

    def build() -> ca.Function:
        q = ca.SX.sym("q", model.n)
        offset = np.eye(4)
        offset[0:3, 3] = target.point
        g_WP = frame_pose_world(model.model, q, target.body, target.at, offset)
        return ca.Function("point_pose", [q], [g_WP], ["q"], ["g_W"])

    return model.cached(f"body_point_pose:{target.key}", build)
