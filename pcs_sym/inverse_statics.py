"""Inverse statics: the actuation that holds a point of the robot at a target.

Nonlinear programs over the equilibrium q and the inputs u (CasADi ``nlpsol`` with
IPOPT and exact derivatives), the equilibrium as equality constraints:

    r(q, u) = F(q) + G(q) + B(q) u − K q = 0          (statics, the loads of the config)
    u_min ≤ u ≤ u_max                                  (the actuators' bounds, held exactly)
    q_j = q̄_j,  j ∈ prescribed                         (mixed problems, as in SoRoSim)

and on a closed chain ([[constraints]]) the equilibrium of forward statics with the
multipliers μ of the rows kept as unknowns too (:func:`pcs_sym.statics.constrained_residual`):

    r(q, u) − A(q)ᵀ μ = 0,    Φ(q) = 0.

The point is a rod's backbone point at an arc length or a rigid body's frame, times an
offset (:mod:`pcs_sym.body_point`).

From each of several warm starts (the workspace samples whose point lies nearest the
target, and the lower bound), phase A finds the reachable point nearest the target,

    min ½ ‖p_W(q) − p*‖² / L² + (1 − cos θ) + ρ (½‖W u‖² / s_u² + ½ ε ‖q‖²),

(ρ = 1e-10, so the effort only breaks ties). Within 1e-3 L of the target, phase B
minimises the effort ½‖W u‖² + ½ ε‖q‖² with the target as an equality constraint. When the
target has more movable directions than there are free inputs (one cable, a planar
target) phase B is over-determined: the answer is then phase A's least-squares point
(ρ = 0). ``reachable`` is True when a start reaches the target within ``tol`` × L (a
loop's constraints held within ``tol`` × L, or rad), False when the starts give evidence
that it cannot (see :func:`inverse_statics`), "unknown" otherwise. θ is the angle of R*ᵀR
when a target rotation is given (1 − cos θ = ½ (3 − tr R*ᵀR)); phase B imposes
e_R = ½ (R*ᵀR − RᵀR*)^∨ = 0, which also holds at θ = π, so a point is reached only when
θ itself is within ``tol``. The equilibrium returned carries its stability
(:mod:`pcs_sym.stability`; on a loop the reduced Hessian on the manifold).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from . import lie
from .body_point import BodyPoint, body_point, body_point_pose
from .constraint_analysis import balancing_multipliers
from .constraint_terms import weld_angles
from .constraints import null_space
from .errors import SolverError, UsageError
from .functions import PCSModel
from .input_bounds import input_bounds
from .stability import equilibrium_stability
from .statics import (
    constrained_residual,
    constraint_equations,
    constraint_results,
    solve_statics,
    statics_residual,
)
from .validate import vector
from .workspace import sample_workspace

__all__ = [
    "InverseStaticsResult",
    "input_bounds",
    "point_pose_function",
    "inverse_statics",
]


@dataclass
class InverseStaticsResult:
    """The actuation u and equilibrium q that put the point (``body``, ``at``, ``point``)
    nearest the target.

    ``tip_error`` is ‖p_W(q) − p*‖ (m), the distance reached; ``reachable`` is True, False
    or ``"unknown"``; ``residual`` is ‖r(q, u)‖∞ (N, N·m) at exactly the (q, u) returned;
    ``active_bounds`` lists the inputs at a bound as ``{"index": i, "bound": "min" | "max",
    "value": u_i}``. ``starts`` warm starts were tried; ``start_distances`` holds the
    distance (m) of each one's phase-A point (None: no equilibrium from it).
    ``least_squares``: the target over-determines the inputs, u is the least-squares point.
    ``min_eigenvalue`` of the tangent stiffness (on a loop: of the reduced Hessian) and
    ``stable`` (positive definite). On a closed chain ``constraint_forces`` (λ, every row),
    ``constraints`` (the report of forward statics) and ``constraint_violation`` (the largest
    of their violations, m or rad); None otherwise.
    """

    u: np.ndarray
    q: np.ndarray
    tip_position: np.ndarray
    tip_rotation: np.ndarray
    tip_error: float
    rotation_error: float | None
    reachable: bool | str
    residual: float
    active_bounds: list[dict[str, Any]]
    effort: float
    at: float | None
    message: str
    starts: int
    start_distances: list[float | None]
    least_squares: bool
    min_eigenvalue: float
    stable: bool
    body: str = "rod"
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    constraint_forces: np.ndarray | None = None
    constraints: list[dict[str, Any]] | None = None
    constraint_violation: float | None = None

    def as_dict(self) -> dict[str, Any]:
        extra: dict[str, Any] = {}
        if self.constraint_forces is not None:  # the keys and shapes of `statics`
            extra = {
                "constraint_forces": self.constraint_forces.tolist(),
                "constraints": self.constraints,
                "constraint_violation": self.constraint_violation,
            }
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
            "body": self.body,
            "at": self.at,
            "point": list(self.point),
            "message": self.message,
            "starts": self.starts,
            "start_distances": list(self.start_distances),
            "least_squares": self.least_squares,
            "min_eigenvalue": self.min_eigenvalue,
            "stable": self.stable,
            **extra,
        }


def point_pose_function(
    model: PCSModel, at: float | None = None, body: str | None = None, point: Any = None
) -> ca.Function:
    """g_W(q) of the point (world 4×4): ``body``'s frame (default the ``[rod]``) at arc length
    ``at`` (a rod's; default its tip) times the offset ``point`` (m, in that frame)."""
    return body_point_pose(model, body_point(model, body, at, point))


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


#: A target is declared unreachable only when every converged start ended at least this far
#: (× L, and in rotation) from it: nearer, a failed phase B proves nothing ("unknown").
UNREACHABLE_GAP = 1e-6
#: Phase B is tried from a phase-A point within this distance (× L, and in rotation).
NEAR_GATE = 1e-3
#: IPOPT statuses that end at a local minimum (a KKT point).
_CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class _ReachProgram:
    """The NLPs of one model, point and problem kind; the target is a parameter p.

    p = (p* (3), R* by rows (9), ρ); x = (q, u / s_u, μ / s_u), μ the multipliers of a
    loop's rows kept (none without ``[[constraints]]``).
    """

    nearest: ca.Function
    effort: ca.Function | None
    evaluate: ca.Function
    target_rows: int
    u_scale: float
    k_scale: float


def _reach_program(
    model: PCSModel,
    target: BodyPoint,
    rotation: bool,
    rows: np.ndarray,
    W: np.ndarray,
    q_regularization: float,
    fixed: Mapping[int, float],
) -> _ReachProgram:
    """Phase A (eq. 26) and, unless over-determined, phase B (eq. 27); built once per key.
    ``rows`` (k × 3 or 6) projects the target's errors on the directions q moves them."""
    key = (
        f"reach:{target.key}:{rotation}:{rows.round(12).tolist()}:{tuple(W.tolist())}:"
        f"{q_regularization!r}:{sorted(fixed.items())}"
    )

    def build() -> _ReachProgram:
        u_scale, k_scale = _scales(model)
        n_mu = len(model.constraint_terms.keep) if model.n_lambda else 0
        q = ca.SX.sym("q", model.n)
        u_scaled = ca.SX.sym("u_scaled", model.n_u)
        mu_scaled = ca.SX.sym("mu_scaled", n_mu)  # the multipliers in the inputs' scale
        p = ca.SX.sym("p", 13)
        u = u_scaled * u_scale
        length = float(model.config.rod.length)
        if n_mu:  # the loop: r − Aᵀμ = 0 and Φ = 0 (forward statics' equations)
            r, phi = constrained_residual(model)(q, 1.0, u, ca.DM.zeros(6), mu_scaled * u_scale)
            cons = model.config.constraints
            violation = ca.mmax(ca.vertcat(ca.fabs(phi), weld_angles(model.model, cons, q)))
        else:
            r, phi = statics_residual(model)(q, 1.0, u, ca.DM.zeros(6)), ca.SX(0, 1)
            violation = ca.SX(0)
        r = r / k_scale
        g_W = body_point_pose(model, target)(q)
        errors, angle, misalignment = _target_errors(g_W, p, length, rotation)
        p_err = errors[0:3]
        distance = 0.5 * ca.sumsqr(p_err) + 0.5 * misalignment
        effort = 0.5 * ca.sumsqr(ca.DM(W) * u_scaled) + 0.5 * q_regularization * ca.sumsqr(q)
        g_eq = ca.vertcat(r, phi, *[q[j] - float(v) for j, v in fixed.items()])
        x = ca.vertcat(q, u_scaled, mu_scaled)
        opts: dict[str, Any] = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.tol": 1e-12,
            # bounds held exactly: the u returned is the u whose residual is reported
            "ipopt.bound_relax_factor": 0.0,
        }
        nearest = ca.nlpsol(
            "reach_nearest",
            "ipopt",
            {"x": x, "p": p, "f": distance + p[12] * effort, "g": g_eq},
            opts,
        )
        free = model.n_u - len(fixed) - rows.shape[0]
        phase_b = None
        if free >= 0:
            g_b = ca.vertcat(g_eq, ca.mtimes(ca.DM(rows), errors))
            phase_b = ca.nlpsol(
                "reach_effort", "ipopt", {"x": x, "p": p, "f": effort, "g": g_b}, opts
            )
        evaluate = ca.Function(
            "evaluate",
            [x, p],
            [
                ca.norm_inf(r) * k_scale,
                ca.norm_2(p_err) * length,
                angle,
                g_W,
                effort,
                violation,
            ],
        )
        return _ReachProgram(nearest, phase_b, evaluate, rows.shape[0], u_scale, k_scale)

    return model.cached(key, build)


def _scales(model: PCSModel) -> tuple[float, float]:
    """(s_u, s_K): the inputs' scale (their largest finite bound; else s_K) and the
    residual's (the largest diagonal entry of K, at least 1)."""
    lo, hi = input_bounds(model)
    K = np.asarray(model.K_matrix, dtype=float)
    k_scale = max(1.0, float(np.max(np.abs(np.diag(K))))) if model.n else 1.0
    finite = np.concatenate([np.abs(lo[np.isfinite(lo)]), np.abs(hi[np.isfinite(hi)])])
    u_scale = float(np.max(finite)) if finite.size and np.max(finite) > 0 else k_scale
    return u_scale, k_scale


def _target_errors(g_W: Any, p: Any, length: float, rotation: bool) -> tuple[Any, Any, Any]:
    """(p − p*)/L and e_R = ½ (R*ᵀR − RᵀR*)^∨ stacked (the rows phase B imposes), the
    rotation angle θ of R*ᵀR (rad) and 3 − tr(R*ᵀR) = 2 (1 − cos θ) (phase A's term).

    e_R vanishes at θ = π as well as at R = R*; θ and 3 − tr vanish only at R = R*.
    """
    p_err = (g_W[0:3, 3] - p[0:3]) / length
    if not rotation:
        return p_err, ca.DM(0), ca.DM(0)
    R_star = ca.reshape(p[3:12], 3, 3).T  # p holds R* by rows
    S = ca.mtimes(R_star.T, g_W[0:3, 0:3])
    e_R = 0.5 * lie.vee3(S - S.T)
    angle = ca.atan2(ca.norm_2(e_R), 0.5 * (ca.trace(S) - 1))
    return ca.vertcat(p_err, e_R), angle, 3 - ca.trace(S)


def _movable(
    model: PCSModel, target: BodyPoint, p: np.ndarray, rotation: bool, states: list[np.ndarray]
) -> np.ndarray:
    """An orthonormal basis (rows) of the target directions q can move (e.g. not z of a
    planar rod; a finger's radial plane at 120°: not the normal of that plane).

    The column space of the errors' Jacobian J, stacked at several seeded random q
    (relative rank 1e-12): imposing a direction that stays constant would over-determine the
    NLP (it already holds, or never can). On a closed chain, of J Z at the equilibria
    ``states``. For a coordinate plane the basis is the unit rows.
    """

    def build() -> ca.Function:
        q = ca.SX.sym("q", model.n)
        ps = ca.SX.sym("p", 13)
        e = _target_errors(body_point_pose(model, target)(q), ps, 1.0, rotation)[0]
        return ca.Function("grad", [q, ps], [ca.jacobian(e, q)])

    grad = model.cached(f"reach_rows:{target.key}:{rotation}", build)
    rng = np.random.default_rng(0)
    G = np.hstack([np.asarray(grad(rng.uniform(-0.5, 0.5, model.n), p)) for _ in range(3)])
    scale = float(np.max(np.abs(G))) if G.size else 0.0
    rows = _row_space(G, np.eye(G.shape[0]), scale)
    if not model.n_lambda or not rows.size:
        return rows
    # a loop: only the motions the constraints allow, δq = Z ξ (Z the null space of A), at
    # the equilibria the starts hold (a pin leaves its point's components no direction)
    A = constraint_equations(model)
    GZ = [rows @ np.asarray(grad(q, p)) @ null_space(np.asarray(A(q)[1])) for q in states]
    return _row_space(np.hstack(GZ), rows, scale)


def _row_space(G: np.ndarray, rows: np.ndarray, scale: float) -> np.ndarray:
    """An orthonormal basis (rows) of the column space of G (rank: singular values above
    1e-12 ``scale``, the unconstrained Jacobian's largest entry) in the coordinates of
    ``rows``: unit rows when whole components move (the usual case)."""
    tiny = 1e-12 * max(scale, 1e-300)
    U, sv, _ = np.linalg.svd(G, full_matrices=False)
    rank = int(np.sum(sv > tiny))
    moving = np.max(np.abs(G), axis=1) > tiny if G.size else np.zeros(len(G), dtype=bool)
    if rank == int(np.sum(moving)):
        return np.asarray(rows[moving])
    return np.asarray(U[:, :rank].T @ rows)


@dataclass
class _Candidate:
    """One (q, u, μ) with the numbers evaluated at exactly that (q, u, μ)."""

    q: np.ndarray
    u: np.ndarray
    mu: np.ndarray
    residual: float
    error: float
    rotation_error: float
    g_W: np.ndarray
    effort: float
    violation: float

    def distance(self, length: float) -> float:
        """√(‖p − p*‖²/L² + θ²), θ the angle of R*ᵀR: a dimensionless distance."""
        return math.hypot(self.error / length, self.rotation_error)


def _warm_starts(
    model: PCSModel,
    count: int,
    p_star: np.ndarray,
    target: BodyPoint,
    workspace: Any,
    u_scale: float,
) -> tuple[list[tuple[str, np.ndarray, np.ndarray]], np.ndarray]:
    """Up to ``count`` (source, q, u): the workspace samples whose point lies nearest the
    target, the lower bound (the rest shape for slack cables) second.

    Also returns the distances (m) of all sampled points to the target.
    """

    lo, hi = input_bounds(model)
    if workspace is None:
        box_lo = np.where(np.isfinite(lo), lo, -u_scale)
        box_hi = np.where(np.isfinite(hi), hi, box_lo + 2 * u_scale)
        workspace = sample_workspace(model, 4 * count, seed=0, bounds=(box_lo, box_hi))
    if workspace.q.shape[1:] != (model.n,) or workspace.u.shape[1:] != (model.n_u,):
        raise UsageError(
            f"workspace: expected samples of this model (q of {model.n}, u of {model.n_u})"
        )
    ok = np.flatnonzero(workspace.converged)
    pose = body_point_pose(model, target)
    points = np.array([np.asarray(pose(workspace.q[k]))[0:3, 3] for k in ok]).reshape(-1, 3)
    gaps = np.linalg.norm(points - p_star, axis=1)
    nearest = [
        ("workspace sample", workspace.q[ok[k]], workspace.u[ok[k]]) for k in np.argsort(gaps)
    ]
    u0 = np.clip(np.zeros(model.n_u), lo, hi)
    st = solve_statics(model, u=u0)
    rest = ("lower bound", st.q if st.converged else np.zeros(model.n), u0)
    starts = nearest[:1] + [rest] + nearest[1:]
    chosen: list[tuple[str, np.ndarray, np.ndarray]] = []
    for s in starts:
        if len(chosen) == count:
            break
        if not any(np.allclose(s[2], c[2], rtol=1e-9, atol=1e-12) for c in chosen):
            chosen.append(s)
    return chosen, gaps


def inverse_statics(
    model: PCSModel,
    target_position: Any,
    target_rotation: Any = None,
    *,
    at: float | None = None,
    body: str | None = None,
    point: Any = None,
    weights: Any = None,
    q_regularization: float = 1e-8,
    prescribed: Mapping[int, float] | None = None,
    tol: float = 1e-8,
    max_iter: int = 500,
    starts: int = 8,
    workspace: Any = None,
) -> InverseStaticsResult:
    """Actuation within bounds and equilibrium that put a point of the robot at a target.

    Parameters
    ----------
    model : PCSModel
        With at least one actuator input (``[[actuators]]``; bounds from min/max). On a
        closed chain (``[[constraints]]``) the loop is held at the equilibrium and its
        multipliers are reported, as by :func:`pcs_sym.solve_statics`.
    target_position : array_like, shape (3,)
        p* in the world frame (m).
    target_rotation : array_like, shape (3, 3), optional
        R* (world), also imposed when given.
    at : float, optional
        Arc length of the point on the rod ``body`` (m); default its tip.
    body : str, optional
        The body the point is on: ``"rod"`` (the default, ``[rod]``), a rod body, or a
        movable rigid body (then its frame's origin; no ``at``).
    point : array_like, shape (3,), optional
        An offset of the point in the body's frame there (m); default the origin.
    weights : array_like, shape (n_u,), optional
        W in the effort ½‖W u‖² (default ones).
    q_regularization : float
        ε in ½ ε ‖q‖² (relative to the effort's scale), which keeps q unique.
    prescribed : mapping {index: value}, optional
        Strains q_j held at given values (mixed problems).
    tol : float
        Reachability tolerance on ‖p − p*‖ / L (and on the angle θ of R*ᵀR, rad; and on a
        loop's violation, / L or rad), L the ``[rod]``'s length.
    starts : int
        Most warm starts tried (default 8): the workspace samples nearest the target and
        the lower bound. A reachable target stops at the first start that reaches it.
    workspace : WorkspaceResult, optional
        Samples of this model to start from (default: 4 × ``starts`` Sobol samples of the
        input box, infinite bounds replaced by ± the input scale).

    Returns
    -------
    InverseStaticsResult
        ``reachable`` is True (reached within ``tol``), False (every start converged to a
        local minimum of the distance at least 1e-6 L away, two or more of them, at least
        half of those tried, and no workspace sample nearer) or ``"unknown"``.

    Raises
    ------
    UsageError
        No actuator, a bad target, body, at, point, weights, prescribed index or
        ``starts``.
    SolverError
        IPOPT failed to find any equilibrium from any start (exit 1; the state reached
        attached).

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
    >>> res.reachable is True, round(float(res.u[0]), 6), res.stable
    (True, 2.0, True)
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
    if isinstance(starts, bool) or not isinstance(starts, (int, np.integer)) or starts < 1:
        raise UsageError(f"--starts: expected a positive integer, got {starts!r}")
    fixed = dict(prescribed or {})
    for j, v in fixed.items():
        if not (isinstance(j, int) and 0 <= j < model.n):
            raise UsageError(f"prescribed: expected strain indices in 0…{model.n - 1}, got {j!r}")
        if not math.isfinite(float(v)):
            raise UsageError(f"prescribed[{j}]: expected a finite strain, got {v!r}")
    lo, hi = input_bounds(model)
    length = float(model.config.rod.length)
    target = body_point(model, body, at, point)
    rotation = R_star is not None
    p = np.concatenate([p_star, (np.eye(3) if R_star is None else R_star).ravel(), [0.0]])
    u_scale, k_scale = _scales(model)
    warm, sample_gaps = _warm_starts(model, int(starts), p_star, target, workspace, u_scale)
    rows = _movable(model, target, p, rotation, [q0 for _, q0, _ in warm])
    prog = _reach_program(model, target, rotation, rows, W, q_regularization, fixed)
    least_squares = prog.effort is None
    p[12] = 0.0 if least_squares else 1e-10  # ρ: the effort only breaks ties
    n_mu = len(model.constraint_terms.keep) if model.n_lambda else 0
    free_mu = np.full(n_mu, np.inf)
    lbx = np.concatenate([np.full(model.n, -np.inf), lo / prog.u_scale, -free_mu])
    ubx = np.concatenate([np.full(model.n, np.inf), hi / prog.u_scale, free_mu])
    res_tol = 1e-6 * prog.k_scale
    nu = model.n + model.n_u

    def candidate(xv: np.ndarray) -> _Candidate:
        # u is put inside its bounds before anything is evaluated (IPOPT holds them
        # exactly; this only guards the last ulp): every number belongs to this (q, u, μ).
        qv, uv = xv[: model.n], np.clip(xv[model.n : nu] * prog.u_scale, lo, hi)
        out = [np.asarray(v) for v in prog.evaluate(np.r_[qv, uv / prog.u_scale, xv[nu:]], p)]
        res, err, rerr, g, eff, vio = out
        return _Candidate(
            qv,
            uv,
            xv[nu:] * prog.u_scale,
            res.item(),
            err.item(),
            rerr.item(),
            g,
            eff.item(),
            vio.item(),
        )

    def equilibrium(c: _Candidate) -> bool:
        return bool(np.isfinite(c.residual) and c.residual <= res_tol) and (
            c.violation <= NEAR_GATE * length
        )

    def reached(c: _Candidate) -> bool:
        return (
            c.residual <= res_tol
            and c.violation <= tol * length
            and c.error <= tol * length
            and c.rotation_error <= tol
        )

    def start_point(q0: np.ndarray, u0: np.ndarray) -> np.ndarray:
        mu0 = balancing_multipliers(model, q0, u0) if n_mu else np.zeros(0)
        return np.concatenate([q0, u0 / prog.u_scale, mu0 / prog.u_scale])

    best: _Candidate | None = None
    hit: _Candidate | None = None
    distances: list[float | None] = []
    converged: list[float] = []
    status, source, how = "", "", ""
    for label, q0, u0 in warm:
        sol = prog.nearest(x0=start_point(q0, u0), lbx=lbx, ubx=ubx, lbg=0, ubg=0, p=p)
        status = str(prog.nearest.stats().get("return_status"))
        near = candidate(np.asarray(sol["x"]).reshape(-1))
        if not equilibrium(near):
            distances.append(None)  # no equilibrium (with the loop closed) from this start
            continue
        distances.append(near.error)
        if status in _CONVERGED:
            converged.append(near.distance(length))
        if best is None or near.distance(length) < best.distance(length):
            best = near
        if least_squares:
            if reached(near):
                hit, how, source = near, "least-squares point", label
                break
            continue
        if near.error <= NEAR_GATE * length and near.rotation_error <= NEAR_GATE:
            assert prog.effort is not None
            sol_b = prog.effort(x0=sol["x"], lbx=lbx, ubx=ubx, lbg=0, ubg=0, p=p)
            cand = candidate(np.asarray(sol_b["x"]).reshape(-1))
            if reached(cand):
                hit, how, source = cand, "least effort", label
                status = str(prog.effort.stats().get("return_status"))
                break
            if reached(near):  # reached, but the effort could not be minimised from here
                effort_status = prog.effort.stats().get("return_status")
                hit, source = near, label
                how = f"nearest point; least effort failed: {effort_status}"
                break
    if best is None:
        raise SolverError(
            f"inverse statics: no equilibrium found from {len(warm)} starts (IPOPT: {status})",
            state={"starts": len(warm), "status": status},
        )
    verdict: bool | str
    if hit is not None:
        final, verdict = hit, True
        message = f"reached ({how}; start {len(distances)} of {len(warm)}: {source})"
        if status not in _CONVERGED:
            message += f" (IPOPT: {status})"
    else:
        final = best
        gap = best.distance(length)
        nearer_sample = not rotation and bool(np.any(sample_gaps < best.error * (1 - 1e-6)))
        evidence = (
            len(converged) >= max(2, math.ceil(len(distances) / 2))
            and gap > UNREACHABLE_GAP
            and not nearer_sample
        )
        verdict = False if evidence else "unknown"
        message = (
            f"{'not reachable' if evidence else 'not reached, unknown'}: nearest point "
            f"{best.error:.3g} m from the target after {len(distances)} starts "
            f"({len(converged)} converged)"
            + ("; over-determined, least-squares point" if least_squares else "")
        )
    stab = equilibrium_stability(model, final.q, final.u)
    held = constraint_results(model, final.q, final.mu)
    return InverseStaticsResult(
        u=final.u,
        q=final.q,
        tip_position=final.g_W[0:3, 3].copy(),
        tip_rotation=final.g_W[0:3, 0:3].copy(),
        tip_error=final.error,
        rotation_error=None if R_star is None else final.rotation_error,
        reachable=verdict,
        residual=final.residual,
        active_bounds=_active_bounds(final.u, lo, hi),
        effort=final.effort,
        at=target.at,
        message=message,
        starts=len(distances),
        start_distances=distances,
        least_squares=least_squares,
        min_eigenvalue=stab.min_eigenvalue,
        stable=stab.stable,
        body=target.body,
        point=target.point,
        constraint_violation=final.violation if n_mu else None,
        **held,
    )
