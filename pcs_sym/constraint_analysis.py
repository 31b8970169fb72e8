"""Closed chains checked and linearized: ``check``'s drift, work and stabilized-constraint
residual, and the modes' reduction to the constraint manifold (docs/constraints.md)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from .constraints import null_space

if TYPE_CHECKING:
    from .functions import PCSModel

__all__ = [
    "CHECK_TOLERANCES",
    "CHECK_HORIZON_S",
    "constraint_acceleration_residual",
    "constraint_check",
    "balancing_multipliers",
    "reduce_to_manifold",
]


#: ``check``'s limits on a closed chain: drift max |Φ| (m, rad) over :data:`CHECK_HORIZON_S`
#: of motion at u = 0, the constraint forces' work relative to the largest kinetic energy, and the
#: relative residual of the stabilized constraint A q̈ = γ at random states.
CHECK_TOLERANCES = {"drift": 1e-8, "work": 1e-7, "acceleration": 1e-9}
CHECK_HORIZON_S = 0.2


def constraint_acceleration_residual(model: PCSModel, q: Any, dq: Any, u: Any) -> float:
    """‖A q̈ − γ‖∞ / (‖A q̈‖∞ + ‖γ‖∞) with q̈ = ``fd``: the KKT solve keeps the stabilized
    constraint Φ̈ + 2α Φ̇ + β² Φ = 0 (γ from its own Function of the terms)."""
    terms = model.constraint_terms
    f = model.cached(
        "constraint_gamma",
        lambda: ca.Function("gamma", [model.q, model.dq], [terms.A, terms.gamma()]),
    )
    A, gamma = (np.asarray(v, dtype=float) for v in f(q, dq))
    Addq = A @ np.asarray(model.fd(q, dq, u), dtype=float).ravel()
    gamma = gamma.ravel()
    scale = float(np.max(np.abs(Addq)) + np.max(np.abs(gamma)))
    err = float(np.max(np.abs(Addq - gamma))) if Addq.size else 0.0
    return err / scale if scale > 0 else err


def constraint_check(model: PCSModel, q0: Any, seed: int = 0) -> dict[str, Any]:
    """A short run at u = 0 from (q0, q̇0), q̇0 a seeded random rate in the null space of A
    (so Φ̇(0) = 0): the drift max |Φ|, the work ∫ Φ̇ · λ dt of the constraint forces relative
    to the largest kinetic energy, and the limits (:data:`CHECK_TOLERANCES`)."""
    from .simulate import simulate

    n = model.n
    null = null_space(np.asarray(model.constraint_state(q0, np.zeros(n))[2], dtype=float)).T
    rng = np.random.default_rng([seed, 7])
    # a rate that moves the rod by about 0.1 of its strain scale over the horizon
    dq0 = null.T @ rng.normal(size=null.shape[0]) if null.size else np.zeros(n)
    if null.size:
        dq0 *= 0.1 / CHECK_HORIZON_S / max(float(np.max(np.abs(dq0))), 1e-300)
    tr = simulate(
        model,
        CHECK_HORIZON_S,
        np.concatenate([q0, dq0]),
        method="cvodes",
        rtol=1e-10,
        atol=1e-12,
        dt_out=CHECK_HORIZON_S / 200,
    )
    k = len(tr.t)
    phi_dot = np.asarray(model.constraint_state.map(k)(tr.q.T, tr.dq.T)[1]).T
    power = np.sum(phi_dot * tr.extras["constraint_forces"], axis=1)
    work = float(np.abs(np.trapezoid(power, tr.t)))
    kinetic = np.asarray(model.energy.map(k)(tr.q.T, tr.dq.T)[1]).ravel()
    scale = float(np.max(kinetic)) or 1.0
    return {
        "drift": float(tr.extras["constraint_drift"]),
        "work": work / scale,
        "horizon_s": CHECK_HORIZON_S,
        "success": bool(tr.success),
        "tolerances": dict(CHECK_TOLERANCES),
    }


def balancing_multipliers(model: PCSModel, q: Any, u: Any = None) -> np.ndarray:
    """λ of the rows kept that balance the static residual at (q, u): the least-squares
    solution of Aᵀλ = r = F + G + B u − K q (exact at an equilibrium)."""
    from .statics import constraint_equations, statics_residual

    q = np.asarray(q, dtype=float).ravel()
    u_val = np.zeros(model.n_u) if u is None else np.asarray(u, dtype=float).ravel()
    A = np.asarray(constraint_equations(model)(q)[1], dtype=float)
    r = np.asarray(statics_residual(model)(q, 1.0, u_val, np.zeros(6)), dtype=float).ravel()
    return np.asarray(np.linalg.lstsq(A.T, r, rcond=None)[0])


def reduce_to_manifold(
    model: PCSModel, q: Any, u: Any, Kt: np.ndarray, M: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Zᵀ K_c Z, Zᵀ M Z, Z) about q: Z an orthonormal basis of the null space of A(q) (the
    motions the constraints allow), K_c = K_t + ∂²(λᵀΦ)/∂q² with λ the multipliers that
    balance the static residual there (least squares of Aᵀλ = F + G + B u − K q)."""
    terms = model.constraint_terms
    q = np.asarray(q, dtype=float).ravel()
    lam = ca.SX.sym("lam", len(terms.keep))
    f = model.cached(
        "constraint_hessian",
        lambda: ca.Function(
            "H", [model.q, lam], [terms.A, ca.hessian(ca.dot(lam, terms.phi), model.q)[0]]
        ),
    )
    A = np.asarray(f(q, np.zeros(len(terms.keep)))[0], dtype=float)
    H = np.asarray(f(q, balancing_multipliers(model, q, u))[1], dtype=float)
    Z = null_space(A)
    Kc = Kt + H
    return Z.T @ Kc @ Z, Z.T @ M @ Z, Z
