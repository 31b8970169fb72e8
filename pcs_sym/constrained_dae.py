"""A closed chain as the index-1 DAE with the multipliers λ as algebraic states (IDAS).

States x = (q, q̇, z), algebraic λ (the rows of Φ kept by
:func:`pcs_sym.constraint_terms.independent_rows`):

    q̇ = v,   v̇ = q̈_free(q, v, u) − M⁻¹ Aᵀ λ,   ż = (the controller's),
    0 = A v̇ + Ȧ v + 2α Φ̇ + β² Φ

(∂/∂λ of the last row is −A M⁻¹ Aᵀ, regular: index 1), integrated by CasADi's
``integrator("idas", …)``. With α = β = 0 the constraint is kept at the acceleration
level only; the default rates also correct the drift (docs/constraints.md).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = ["run_dae", "consistent_multipliers"]


def consistent_multipliers(model: Any, q: Any, dq: Any, u: Any) -> np.ndarray:
    """λ (kept rows) that solves the algebraic equation at (q, q̇, u): the KKT solve's."""
    lam_full = np.asarray(model.constraint_forces(q, dq, u), dtype=float).ravel()
    return lam_full[model.constraint_terms.keep]


def run_dae(loop: Any, t_grid: np.ndarray, x0: np.ndarray, rtol: float, atol: float):
    """IDAS over the output grid: (t, X, n_rhs, n_steps, success, message, Λ) with Λ the
    multipliers (every row) at the samples."""
    model = loop.model
    n, nx = model.n, loop.nx
    keep = model.constraint_terms.keep
    t, x = ca.SX.sym("t"), ca.SX.sym("x", nx)
    lam = ca.SX.sym("lam", len(keep))
    q, v = x[:n], x[n : 2 * n]
    u = loop.u(t, x)
    ddq, alg = model.constraint_dae(q, v, u, lam)
    z_dot = loop.f(t, x)[2 * n :]  # the controller's states do not depend on q̈
    dae = {"t": t, "x": x, "z": lam, "ode": ca.vertcat(v, ddq, z_dot), "alg": alg}
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 100000}
    integ = ca.integrator("constrained_dae", "idas", dae, 0.0, t_grid[1:], opts)
    u0 = np.asarray(loop.u(0.0, x0), dtype=float).ravel()
    z0 = consistent_multipliers(model, x0[:n], x0[n : 2 * n], u0)
    try:
        res = integ(x0=x0, z0=z0)
    except RuntimeError as exc:
        text = str(exc).strip()
        msg = f"idas (DAE) failed: {text.splitlines()[-1] if text else 'integrator error'}"
        return t_grid[:1], x0.reshape(1, -1), 0, 0, False, msg, np.zeros((1, model.n_lambda))
    X = np.hstack([x0.reshape(-1, 1), np.asarray(res["xf"])]).T
    Z = np.hstack([z0.reshape(-1, 1), np.asarray(res["zf"]).reshape(len(keep), -1)]).T
    lam_all = np.zeros((len(t_grid), model.n_lambda))
    lam_all[:, keep] = Z
    stats = integ.stats()
    ok = bool(stats.get("success", True)) and bool(np.all(np.isfinite(X)))
    msg = "reached the final time" if ok else "idas (DAE) failed"
    n_rhs, n_steps = int(stats.get("nfevals", 0)), int(stats.get("nsteps", 0))
    return t_grid, X, n_rhs, n_steps, ok, msg, lam_all
