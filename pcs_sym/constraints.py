"""Closed chains at the model's level: reports of the multipliers, refusals where the
constraints are not carried yet, and the null space of A (docs/constraints.md; the equations
are :mod:`pcs_sym.constraint_terms`, the checks :mod:`pcs_sym.constraint_analysis`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import UsageError

if TYPE_CHECKING:
    from .config_constraints import ConstraintConfig
    from .functions import PCSModel

__all__ = ["constraint_labels", "constraint_report", "require_unconstrained", "null_space"]


def constraint_labels(constraints: tuple[ConstraintConfig, ...]) -> list[str]:
    """``kind a to b`` of each constraint (``rod@X``: a rod — ``rod`` or a rod body's name —
    at arc length X), for ``info``."""

    def name(ref: Any) -> str:
        return ref.frame if ref.at is None else f"{ref.frame}@{ref.at:g}"

    return [f"{c.kind} {name(c.a)} to {name(c.b)}" for c in constraints]


def constraint_report(model: PCSModel, q: Any, lam: Any) -> list[dict[str, Any]]:
    """Per constraint: ``kind``, ``a``, ``b``, ``multipliers`` (its rows of λ: N, and N·m
    first for a weld; on frame A, world frame) and ``violation`` (‖Φ‖∞, m or rad; for a weld
    its rotation part is the angle between the frames, which Φ's sin θ rows miss near π)."""
    import casadi as ca

    from .constraint_terms import weld_angles

    cons = model.config.constraints
    phi = np.asarray(model.constraint_state(q, np.zeros(model.n))[0], dtype=float).ravel()

    def build() -> ca.Function:
        return ca.Function("weld_angles", [model.q], [weld_angles(model.model, cons, model.q)])

    angles = iter(np.asarray(model.cached("weld_angles", build)(q), dtype=float).ravel())
    lam = np.asarray(lam, dtype=float).ravel()
    out, k = [], 0
    for c in cons:
        rows = slice(k, k + c.rows)
        violation = float(np.max(np.abs(phi[rows])))
        if c.kind == "weld":
            violation = max(violation, float(next(angles)))
        out.append(
            {
                "kind": c.kind,
                "a": c.a.to_dict(),
                "b": c.b.to_dict(),
                "multipliers": lam[rows].tolist(),
                "violation": violation,
            }
        )
        k += c.rows
    return out


def require_unconstrained(model: Any, what: str) -> None:
    """:class:`UsageError` (exit 2) when ``model`` has ``[[constraints]]`` and ``what`` does
    not carry them yet."""
    config = getattr(model, "config", model)
    if getattr(config, "constraints", ()):
        raise UsageError(
            f"{what}: closed chains ([[constraints]]) are not supported here yet "
            "(statics, modes, simulate, check, render, reach, workspace, export, branches, "
            "codegen, identify and mpc are; docs/constraints.md)"
        )


def null_space(A: np.ndarray) -> np.ndarray:
    """An orthonormal basis (columns) of the null space of A (SVD, relative rank 1e-10)."""
    _, s, Vt = np.linalg.svd(A)
    rank = int(np.sum(s > 1e-10 * max(float(s.max()) if s.size else 0.0, 1e-300)))
    return np.asarray(Vt[rank:].T)
