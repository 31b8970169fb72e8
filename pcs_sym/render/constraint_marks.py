"""Closed chains in a figure: each ``[[constraints]]`` entry marked where it acts.

Frame B's origin is a black cross labelled with the constraint's kind, and a dashed line joins
it to frame A's origin (a closed loop draws no visible line: A sits on B).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = ["constraint_points", "draw_constraints"]


def constraint_points(model: Any, q: Any) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(kind, p_A, p_B) of each constraint at q: its frames' world origins (m)."""
    from ..frames import frame_pose_world

    def build() -> ca.Function:
        mdl, qs = model.model, model.q
        outs = []
        for c in model.config.constraints:
            for ref in (c.a, c.b):
                outs.append(frame_pose_world(mdl, qs, ref.frame, ref.at, ref.offset)[0:3, 3])
        return ca.Function("constraint_points", [qs], [ca.horzcat(*outs)] if outs else [])

    if not model.config.constraints:
        return []
    P = np.asarray(model.cached("constraint_points", build)(q), dtype=float)
    return [(c.kind, P[:, 2 * k], P[:, 2 * k + 1]) for k, c in enumerate(model.config.constraints)]


def draw_constraints(ax: Any, model: Any, q: Any) -> None:
    """Mark each constraint on the 3-D axes ``ax`` at q (module docstring)."""
    for kind, p_A, p_B in constraint_points(model, q):
        ax.plot(*[[a, b] for a, b in zip(p_A, p_B, strict=True)], "k--", linewidth=1.0)
        ax.scatter(*p_B, color="k", marker="x", s=60, depthshade=False)
        ax.text(*p_B, f"  {kind}", fontsize=8, color="k")
