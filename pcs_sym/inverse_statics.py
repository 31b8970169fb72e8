"""Inverse statics: the actuation that holds a point of the rod at a target.

One nonlinear program over the equilibrium q and the inputs u (CasADi ``nlpsol`` with
IPOPT and exact derivatives), the equilibrium as equality constraints:

    r(q, u) = F(q) + G(q) + B(q) u − K q = 0          (statics, the loads of the config)
    u_min ≤ u ≤ u_max                                  (the actuators' bounds)
    q_j = q̄_j,  j ∈ prescribed                         (mixed problems, as in SoRoSim)

solved in two phases. Phase A finds the reachable point nearest the target,

    min ½ ‖p_W(q) − p*‖² / L² + ½ ‖e_R(q)‖² + ρ (½‖W u‖² / s_u² + ½ ε ‖q‖²),

(ρ small, so the effort only breaks ties); the target is reachable when that distance is
below ``tol`` (× L). Phase B, for reachable targets, minimises the stated effort
½‖W u‖² + ½ ε‖q‖² with the target as an equality constraint, warm-started from phase A.
An unreachable target is returned with ``reachable = False`` and the nearest point, never
as a converged solution. e_R = ½ (R*ᵀR − RᵀR*)^∨ is the orientation error when a target
rotation is given (zero at R = R*).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from . import lie
from .algorithms.kinematics import locations, rod_poses
from .errors import SolverError, UsageError
from .functions import PCSModel
from .statics import solve_statics, statics_residual
from .validate import vector

__all__ = [
    "InverseStaticsResult",
    "input_bounds",
    "point_pose_function",
    "inverse_statics",
]


@dataclass
class InverseStaticsResult:
    """The actuation u and equilibrium q that put the point ``at`` nearest the target.

    ``tip_error`` is ‖p_W(q) − p*‖ (m); ``reachable`` says whether it is within the
    tolerance; ``residual`` is ‖r(q, u)‖∞ (N, N·m); ``active_bounds`` lists the inputs at a
    bound as ``{"index": i, "bound": "min" | "max", "value": u_i}``.
    """

    u: np.ndarray
    q: np.ndarray
    tip_position: np.ndarray
    tip_rotation: np.ndarray
    tip_error: float
    rotation_error: float | None
    reachable: bool
    residual: float
    active_bounds: list[dict[str, Any]]
    effort: float
    at: float
    message: str

    def as_dict(self) -> dict[str, Any]:
        return {
            "u": self.u.tolist(),
            "q": self.q.tolist(),
            "tip_position": self.tip_position.tolist(),
            "tip_rotation": self.tip_rotation.tolist(),
            "tip_error": self.tip_error,
            "rotation_error": self.rotation_error,
            "reachable": self.reachable,
            "residual": self.residual,
            "active_bounds": self.active_bounds,
            "effort": self.effort,
            "at": self.at,
            "message": self.message,
        }


def input_bounds(model: PCSModel) -> tuple[np.ndarray, np.ndarray]:
    """(u_min, u_max), one entry per input, from the config's ``[[actuators]]`` min/max.

    A generalized actuator contributes n inputs with its bounds; cables default to
    [0, inf), the others to (-inf, inf).

    Examples
    --------
    >>> import pcs_sym
    >>> cable = {"kind": "cable", "offset": [0, 0.05, 0], "max": 50.0}
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"}, actuators=[cable])
    >>> input_bounds(pcs_sym.build_model(cfg))
    (array([0.]), array([50.]))
    """
    lo: list[float] = []
    hi: list[float] = []
    for act in model.config.actuators:
        count = model.n if act.kind == "generalized" else 1
        low, high = act.bounds
        lo.extend([low] * count)
        hi.extend([high] * count)
    return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)


def point_pose_function(model: PCSModel, at: float | None = None) -> ca.Function:
    """g_W(q) of the backbone point at arc length ``at`` (default: the tip), world 4×4."""
    length = float(model.config.rod.length)
    X = length if at is None else float(at)
    if not (math.isfinite(X) and 0.0 <= X <= length * (1 + 1e-12)):
        raise UsageError(f"at: expected an arc length in [0, {length:g}] (m), got {at!r}")
    q = ca.SX.sym("q", model.n)
    (g_B,) = rod_poses(model.model, q, locations(model.model, [min(X, length)]))
    R_r = ca.DM(np.asarray(model.config.base.rotation, dtype=float))
    p_r = ca.DM(np.asarray(model.config.base.position, dtype=float))
    g_W = ca.vertcat(
        ca.horzcat(ca.mtimes(R_r, g_B[0:3, 0:3]), ca.mtimes(R_r, g_B[0:3, 3]) + p_r),
        ca.DM([[0, 0, 0, 1]]),
    )
    return ca.Function("point_pose", [q], [g_W], ["q"], ["g_W"])


def _rotation(value: Any) -> np.ndarray:
    R = vector(np.ravel(np.asarray(value, dtype=float)), 9, "target_rotation").reshape(3, 3)
    if np.max(np.abs(R.T @ R - np.eye(3))) > 1e-6 or np.linalg.det(R) < 0:
        raise UsageError("target_rotation: expected a rotation matrix (RᵀR = I, det R = 1)")
    return R


def _active_bounds(u: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> list[dict[str, Any]]:
    """Inputs within a relative 1e-6 of a finite bound."""
    out: list[dict[str, Any]] = []
    for i, (ui, a, b) in enumerate(zip(u, lo, hi, strict=True)):
        scale = 1e-6 * max(
            1.0, abs(a) if np.isfinite(a) else 0.0, abs(b) if np.isfinite(b) else 0.0
        )
        if np.isfinite(a) and ui - a <= scale:
            out.append({"index": i, "bound": "min", "value": float(ui)})
        elif np.isfinite(b) and b - ui <= scale:
            out.append({"index": i, "bound": "max", "value": float(ui)})
    return out


def _movable_rows(e: Any, q: Any, n: int, trials: int = 3) -> Any:
    """The rows of e(q) that q can move (e.g. not z of a planar rod), as one vector.

    A row whose gradient vanishes at several seeded random q is constant: imposing it as
    an equality would over-determine the NLP (it already holds, or never can).
    """
    grad = ca.Function("grad", [q], [ca.jacobian(e, q)])
    rng = np.random.default_rng(0)
    moving = np.zeros(e.shape[0], dtype=bool)
    for _ in range(trials):
        G = np.asarray(grad(rng.uniform(-0.5, 0.5, n)))
        moving |= np.max(np.abs(G), axis=1) > 1e-12
    return ca.vertcat(*[e[i] for i in np.flatnonzero(moving)])


def inverse_statics(
    model: PCSModel,
    target_position: Any,
    target_rotation: Any = None,
    *,
    at: float | None = None,
    weights: Any = None,
    q_regularization: float = 1e-8,
    prescribed: Mapping[int, float] | None = None,
    tol: float = 1e-8,
    max_iter: int = 500,
) -> InverseStaticsResult:
    """Actuation within bounds and equilibrium that put a backbone point at a target.

    Parameters
    ----------
    model : PCSModel
        With at least one actuator input (``[[actuators]]``; bounds from min/max).
    target_position : array_like, shape (3,)
        p* in the world frame (m).
    target_rotation : array_like, shape (3, 3), optional
        R* (world), also imposed when given.
    at : float, optional
        Arc length of the point (m); default the tip.
    weights : array_like, shape (n_u,), optional
        W in the effort ½‖W u‖² (default ones).
    q_regularization : float
        ε in ½ ε ‖q‖² (relative to the effort's scale), which keeps q unique.
    prescribed : mapping {index: value}, optional
        Strains q_j held at given values (mixed problems).
    tol : float
        Reachability tolerance on ‖p − p*‖ / L (and on ‖e_R‖).

    Returns
    -------
    InverseStaticsResult

    Raises
    ------
    UsageError
        No actuator, a bad target, weights or prescribed index.
    SolverError
        IPOPT failed to find any equilibrium (exit 1; the state reached attached).

    Examples
    --------
    >>> import pcs_sym
    >>> cable = {"kind": "cable", "offset": [0, 0.01, 0], "max": 5.0}
    >>> cfg = pcs_sym.octopus_arm(
    ...     rod={"sections": 2, "length": 0.4, "radius": 0.02, "strain_modes": "planar"},
    ...     environment={"gravity": [0, 0, 0]}, loads=[], actuators=[cable])
    >>> model = pcs_sym.build_model(cfg)
    >>> goal = pcs_sym.solve_statics(model, u=[2.0]).tip_position
    >>> res = pcs_sym.inverse_statics(model, goal)
    >>> bool(res.reachable), round(float(res.u[0]), 6)
    (True, 2.0)
    """
    if model.n_u == 0:
        raise UsageError("actuators: inverse statics needs at least one actuator ([[actuators]])")
    p_star = vector(target_position, 3, "target_position")
    R_star = None if target_rotation is None else _rotation(target_rotation)
    W = np.ones(model.n_u) if weights is None else vector(weights, model.n_u, "weights")
    if np.any(W <= 0):
        raise UsageError("weights: expected positive numbers, one per input")
    if not (math.isfinite(q_regularization) and q_regularization >= 0):
        raise UsageError(
            f"q_regularization: expected a non-negative number, got {q_regularization}"
        )
    fixed = dict(prescribed or {})
    for j, v in fixed.items():
        if not (isinstance(j, int) and 0 <= j < model.n):
            raise UsageError(f"prescribed: expected strain indices in 0…{model.n - 1}, got {j!r}")
        if not math.isfinite(float(v)):
            raise UsageError(f"prescribed[{j}]: expected a finite strain, got {v!r}")
    lo, hi = input_bounds(model)
    length = float(model.config.rod.length)
    at_X = length if at is None else float(at)

    # Scales: u by its bound (or the stiffness force of a unit strain), r by the stiffness.
    K = np.asarray(model.K_matrix, dtype=float)
    k_scale = max(1.0, float(np.max(np.abs(np.diag(K))))) if model.n else 1.0
    finite = np.concatenate([np.abs(lo[np.isfinite(lo)]), np.abs(hi[np.isfinite(hi)])])
    u_scale = float(np.max(finite)) if finite.size and np.max(finite) > 0 else k_scale

    q = ca.SX.sym("q", model.n)
    u = ca.SX.sym("u", model.n_u)
    r = statics_residual(model)(q, 1.0, u, ca.DM.zeros(6)) / k_scale
    g_W = point_pose_function(model, at_X)(q)
    p_err = (g_W[0:3, 3] - ca.DM(p_star)) / length
    rot_err = None
    if R_star is not None:
        S = ca.mtimes(ca.DM(R_star).T, g_W[0:3, 0:3])
        rot_err = 0.5 * lie.vee3(S - S.T)
    effort = 0.5 * ca.sumsqr(ca.DM(W) * u / u_scale) + 0.5 * q_regularization * ca.sumsqr(q)
    eq = [r] + [q[j] - float(v) for j, v in fixed.items()]
    g_eq = ca.vertcat(*eq)
    lbx = np.concatenate([np.full(model.n, -np.inf), lo / u_scale])
    ubx = np.concatenate([np.full(model.n, np.inf), hi / u_scale])
    u_scaled = ca.SX.sym("u_scaled", model.n_u)  # the NLP's variables: x = (q, u / u_scale)

    def nlp(objective: Any, constraints: Any) -> dict[str, Any]:
        f = ca.substitute(objective, u, u_scaled * u_scale)
        g = ca.substitute(constraints, u, u_scaled * u_scale)
        return {"x": ca.vertcat(q, u_scaled), "f": f, "g": g}

    opts: dict[str, Any] = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.tol": 1e-12,
        "ipopt.max_iter": max_iter,
    }
    # Warm start: forward statics with u at its lower bound (or zero), clipped into bounds.
    u0 = np.clip(np.zeros(model.n_u), lo, hi)
    st = solve_statics(model, u=u0)
    x0 = np.concatenate([st.q if st.converged else np.zeros(model.n), u0 / u_scale])

    distance = ca.sumsqr(p_err) + (0 if rot_err is None else ca.sumsqr(rot_err))
    rho = 1e-10
    phase_a = ca.nlpsol("reach_nearest", "ipopt", nlp(0.5 * distance + rho * effort, g_eq), opts)
    sol_a = phase_a(x0=x0, lbx=lbx, ubx=ubx, lbg=0, ubg=0)
    stats_a = phase_a.stats()
    xa = np.asarray(sol_a["x"]).reshape(-1)

    evaluate = ca.Function(
        "evaluate",
        [q, u],
        [ca.norm_inf(r) * k_scale, ca.norm_2(p_err) * length]
        + ([ca.norm_2(rot_err)] if rot_err is not None else [ca.DM(0)])
        + [g_W, effort],
    )

    def state(
        xv: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, float, float, float, np.ndarray, float]:
        qv, uv = xv[: model.n], xv[model.n :] * u_scale
        res, err, rerr, g, eff = (np.asarray(v) for v in evaluate(qv, uv))
        return qv, uv, res.item(), err.item(), rerr.item(), g, eff.item()

    qa, ua, res_a, err_a, rerr_a, g_a, eff_a = state(xa)
    res_tol = 1e-6 * k_scale
    if not np.isfinite(res_a) or res_a > res_tol:
        raise SolverError(
            f"inverse statics: no equilibrium found (IPOPT: {stats_a.get('return_status')}, "
            f"residual {res_a:.3g} N)",
            state={"q": qa.tolist(), "u": ua.tolist(), "residual": res_a},
        )
    best = (qa, ua, res_a, err_a, rerr_a, g_a, eff_a)
    reachable = False
    message = f"nearest reachable point {err_a:.3g} m from the target"
    # Least squares stalls at ‖p − p*‖ ≈ √tol: near the target, feasibility of the
    # constrained problem decides reachability.
    if err_a <= 1e-3 * length and rerr_a <= 1e-3:
        target = p_err if rot_err is None else ca.vertcat(p_err, rot_err)
        target_eq = ca.vertcat(g_eq, _movable_rows(target, q, model.n))
        phase_b = ca.nlpsol("reach_effort", "ipopt", nlp(effort, target_eq), opts)
        sol_b = phase_b(x0=xa, lbx=lbx, ubx=ubx, lbg=0, ubg=0)
        cand = state(np.asarray(sol_b["x"]).reshape(-1))
        reachable = cand[2] <= res_tol and cand[3] <= tol * length and cand[4] <= max(tol, 1e-12)
        if reachable:
            best = cand
            message = "reached with least effort"
            if not phase_b.stats()["success"]:
                message += f" (IPOPT: {phase_b.stats()['return_status']})"
    qv, uv, res, err, rerr, g, eff = best
    uv = np.clip(uv, lo, hi)
    return InverseStaticsResult(
        u=uv,
        q=qv,
        tip_position=g[0:3, 3].copy(),
        tip_rotation=g[0:3, 0:3].copy(),
        tip_error=err,
        rotation_error=None if R_star is None else rerr,
        reachable=bool(reachable),
        residual=res,
        active_bounds=_active_bounds(uv, lo, hi),
        effort=eff,
        at=at_X,
        message=message,
    )
