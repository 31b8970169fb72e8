"""The projector onto a closed chain's free motions: P(q) = I − A⁺A (docs/constraints.md).

On a closed chain the equations of motion carry the unknown constraint forces,
Y(q, q̇, q̈) Θ = τ + Aᵀλ (A = ∂Φ/∂q of the rows kept, the Baumgarte-stabilized or the
DAE's λ alike). P(q) Aᵀ = 0, so P Y Θ = P τ holds without λ: the equations of the
motions the constraints allow. P is the orthogonal projector onto the null space of A,
smooth in q (unlike a null-space basis, whose choice may jump between samples), so its
rows can be filtered over time like Y's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["constraint_projectors"]


def constraint_projectors(model: Any, Q: np.ndarray) -> np.ndarray:
    """P(q_k) = I − A_k⁺ A_k (K × n × n) at the rows q_k of Q (K × n), one mapped call."""
    K, n = Q.shape
    A = np.asarray(model.constraint_state.map(K)(Q.T, np.zeros((n, K)))[2], dtype=float)
    A = A.reshape(-1, K, n).transpose(1, 0, 2)  # (K, rows, n)
    return np.eye(n) - np.linalg.pinv(A) @ A
