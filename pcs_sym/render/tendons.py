"""A tendon's polyline through its guides, from a tube mesh (straight between guides).

Guide k at r_k in the rod's frame at X_k (:class:`pcs_sym.model.Actuator` ``via``) is at
p_W(X_k) + R_W(X_k) r_k in the world; the mesh samples every guide's X
(:func:`pcs_sym.render.mesh.sample_abscissae`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["guide_abscissae", "tendon_polylines"]


def _on_rod(model: Any, act: Any) -> bool:
    """A tendon with every guide on the ``[rod]`` (the mesh's rod); a tree's tendons that
    leave it are not drawn."""
    return act.via is not None and all(0 <= i < model.model.rod_sections for i, _ in act.via_at)


def guide_abscissae(model: Any) -> list[float]:
    """The arc lengths X of every tendon guide of ``model`` (a PCSModel) on the ``[rod]``."""
    acts = [a for a in model.model.actuators if _on_rod(model, a)]
    return [float(x) for a in acts for x in a.via[:, 0]]


def tendon_polylines(model: Any, mesh: Any) -> list[np.ndarray]:
    """One (k × 3) array of world guide positions per tendon of ``model`` on the ``[rod]``,
    at ``mesh``."""
    out = []
    for act in model.model.actuators:
        if not _on_rod(model, act):
            continue
        rows = [int(np.argmin(np.abs(mesh.X - x))) for x in act.via[:, 0]]
        out.append(
            np.array(
                [mesh.p_W[j] + mesh.R_W[j] @ r for j, r in zip(rows, act.via[:, 1:4], strict=True)]
            )
        )
    return out
