"""A tendon's polyline through its guides, from a tube mesh (straight between guides).

Guide k at r_k in the rod's frame at X_k (:class:`pcs_sym.model.Actuator` ``via``) is at
p_W(X_k) + R_W(X_k) r_k in the world; the mesh samples every guide's X
(:func:`pcs_sym.render.mesh.sample_abscissae`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["guide_abscissae", "tendon_polylines"]


def guide_abscissae(model: Any) -> list[float]:
    """The arc lengths X of every tendon guide of ``model`` (a PCSModel)."""
    return [float(x) for a in model.model.actuators if a.via is not None for x in a.via[:, 0]]


def tendon_polylines(model: Any, mesh: Any) -> list[np.ndarray]:
    """One (k × 3) array of world guide positions per tendon of ``model``, at ``mesh``."""
    out = []
    for act in model.model.actuators:
        if act.via is None:
            continue
        rows = [int(np.argmin(np.abs(mesh.X - x))) for x in act.via[:, 0]]
        out.append(
            np.array(
                [mesh.p_W[j] + mesh.R_W[j] @ r for j, r in zip(rows, act.via[:, 1:4], strict=True)]
            )
        )
    return out
