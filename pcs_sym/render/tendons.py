"""A tendon's polyline through its guides at q (straight between guides), on any body.

Guide k sits at p_k(q) = p(X_k) + R(X_k) r_k in the base frame
(:func:`pcs_sym.algorithms.tendon.guide_positions`, the points whose distances make the
tendon's length ℓ(q), math.md (13b)): on the ``[rod]``, on any rod of a tree or on a rigid
body (moved to its rod's frame), and a guide on a body fixed to the world at r_k; in the
world at g_r p_k.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..algorithms.tendon import guide_positions
from .adapter import base_pose

__all__ = ["guide_abscissae", "tendon_polylines"]


def _on_rod(model: Any, act: Any) -> bool:
    """A tendon with every guide on the ``[rod]``."""
    return act.via is not None and all(0 <= i < model.model.rod_sections for i, _ in act.via_at)


def guide_abscissae(model: Any) -> list[float]:
    """The arc lengths X of the ``[rod]``'s tendon guides (the tube mesh samples them)."""
    acts = [a for a in model.model.actuators if _on_rod(model, a)]
    return [float(x) for a in acts for x in a.via[:, 0]]


def _guides_function(model: Any, k: int, act: Any) -> ca.Function:
    """q ↦ the world positions (3 × guides) of actuator ``k``'s guides, built once."""

    def build() -> ca.Function:
        q = ca.SX.sym("q", int(model.n))
        p_B = ca.horzcat(*guide_positions(model.model, act.via, q, act.via_at))
        g_WB = base_pose(model)
        p_W = ca.mtimes(ca.DM(g_WB[:3, :3]), p_B) + ca.repmat(ca.DM(g_WB[:3, 3]), 1, p_B.shape[1])
        return ca.Function("tendon_guides", [q], [p_W], ["q"], ["p_W"])

    return model.cached(f"render_tendon_guides:{k}", build)  # type: ignore[no-any-return]


def tendon_polylines(model: Any, mesh: Any) -> list[np.ndarray]:
    """One (guides × 3) array of world guide positions per tendon of ``model``, at the
    configuration ``mesh.q`` was built at (every tendon of a tree, whatever it runs on)."""
    return [
        np.asarray(_guides_function(model, k, act)(mesh.q)).T
        for k, act in enumerate(model.model.actuators)
        if act.via is not None
    ]
