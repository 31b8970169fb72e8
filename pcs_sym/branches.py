"""Equilibria as branches: pseudo-arclength continuation, stability and bifurcations.

The equilibria R(q, p) = 0 of :mod:`pcs_sym.branch_parameter` form curves in (q, p). With
the scaled unknowns y = (q / √n, (p − p_start) / (p_stop − p_start)), one step is

- predictor y + h t, t the unit tangent, [R_y; t_prevᵀ] t = (0, 1) (Keller 1977);
- corrector: Newton on R = 0, tᵀ (y − y_pred) = 0 (the pseudo-arclength condition), with
  the exact Jacobian of the model; h grows after an easy step and halves after a failure.

Stability: the eigenvalues of the tangent stiffness K_t = −∂R/∂q (stable: all positive;
with M positive definite, the same signs as the squared frequencies of K_t φ = ω² M φ).

Test functions, evaluated at every point: τ_fold = dp/ds (the parameter component of t)
changes sign at a fold (limit point); τ_bp = det [R_y; tᵀ] changes sign at a simple branch
point and not at a fold (the tangent's orientation is carried along). A sign change is
located by Newton on an augmented system with exact second derivatives
(ψ a left null vector, L = ψᵀ R, x = (q, p)):

- fold (2n + 1 unknowns q, p, ψ): R = 0, ∂L/∂q = R_qᵀ ψ = 0, ψᵀψ − 1 = 0;
- branch point (2n + 2 unknowns q, p, ψ, μ; Moore 1980): R + μ ψ = 0, ∂L/∂x = 0
  (R_qᵀ ψ = 0 and R_pᵀ ψ = 0), ψᵀψ − 1 = 0 (μ = 0 at the solution).

Branch switching: at a simple branch point the kernel of R_y is two-dimensional and the
branches' tangents are the roots of the algebraic bifurcation equation ψᵀ R_yy[v, v] = 0 in
it (Keller 1977): orthogonal to the incoming tangent at a symmetry-breaking pitchfork (Euler
buckling), oblique at a transcritical point. A double point (a round rod buckling in two
planes at once) is located, not switched at: the rod's rotations about its axis turn one
buckled equilibrium into a circle of them, so the bifurcating set is a surface, not a
branch (its continuation would need a phase condition).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from .branch_parameter import BranchParameter, branch_parameter
from .config import RobotConfig
from .constraints import null_space
from .errors import SolverError, UsageError
from .functions import PCSModel, build_model
from .stability import tangent_eigenvalues
from .statics import solve_statics
from .validate import finite_scalar

__all__ = [
    "BranchPoint",
    "SpecialPoint",
    "ContinuationResult",
    "continuation",
    "check_options",
]


@dataclass
class BranchPoint:
    """One equilibrium on a branch: parameter, q, world tip position, tip rotation angle
    (rad, relative to the base), stability, the smallest eigenvalues of K_t."""

    parameter: float
    q: np.ndarray
    tip_position: np.ndarray
    tip_angle: float
    stable: bool
    eigenvalues: np.ndarray
    branch: int
    unstable_modes: int = 0  # how many eigenvalues of K_t are negative
    u: np.ndarray = field(default_factory=lambda: np.zeros(0))  # the actuator inputs
    #: closed chains: λ, every row of Φ (zeros at the rows dropped), as in ``statics``
    constraint_forces: np.ndarray | None = None

    def as_dict(self) -> dict[str, Any]:
        extra = {}
        if self.constraint_forces is not None:
            extra = {"constraint_forces": self.constraint_forces.tolist()}
        return {
            "parameter": self.parameter,
            "u": self.u.tolist(),
            "tip_position": self.tip_position.tolist(),
            "tip_angle": self.tip_angle,
            "stable": self.stable,
            "eigenvalues": self.eigenvalues.tolist(),
            "unstable_modes": self.unstable_modes,
            "branch": self.branch,
            **extra,
        }


@dataclass
class SpecialPoint:
    """A fold or branch point, located by Newton on its augmented system."""

    kind: str  # "fold" | "branch_point"
    parameter: float
    q: np.ndarray
    tip_position: np.ndarray
    tip_angle: float
    eigenvalues: np.ndarray
    branch: int
    located: bool
    newton_steps: int
    last_step: float  # |Δp| of the last Newton step (the location's accuracy), parameter units
    residual: float  # ‖augmented residual‖∞ at the solution
    after_point: int = -1  # index in ``points`` of the point before it on its branch
    multiplicity: int = 1  # eigenvalues of K_t crossing zero there (2: a double branch point)
    tangent: np.ndarray | None = None  # the incoming branch's unit tangent (scaled y)
    u: np.ndarray = field(default_factory=lambda: np.zeros(0))  # the actuator inputs
    x: np.ndarray | None = None  # the unknowns: q, or (q, u_k) with a held tip; then μ
    constraint_forces: np.ndarray | None = None  # closed chains: λ, as in BranchPoint

    def as_dict(self) -> dict[str, Any]:
        extra = {}
        if self.constraint_forces is not None:
            extra = {"constraint_forces": self.constraint_forces.tolist()}
        return {
            **extra,
            "kind": self.kind,
            "parameter": self.parameter,
            "u": self.u.tolist(),
            "tip_position": self.tip_position.tolist(),
            "tip_angle": self.tip_angle,
            "eigenvalues": self.eigenvalues.tolist(),
            "branch": self.branch,
            "located": self.located,
            "newton_steps": self.newton_steps,
            "last_step": self.last_step,
            "residual": self.residual,
            "after_point": self.after_point,
            "multiplicity": self.multiplicity,
        }


@dataclass
class ContinuationResult:
    """The traced branches: every point, the special points, and how each branch ended."""

    parameter: str
    unit: str
    start: float
    stop: float
    points: list[BranchPoint]
    special_points: list[SpecialPoint]
    branches: list[dict[str, Any]] = field(default_factory=list)

    @property
    def success(self) -> bool:
        """Every branch reached its end (the range's end or the point budget)."""
        return all(b["completed"] for b in self.branches)

    def as_dict(self) -> dict[str, Any]:
        return {
            "param": self.parameter,
            "unit": self.unit,
            "start": self.start,
            "stop": self.stop,
            "points": [p.as_dict() for p in self.points],
            "special_points": [s.as_dict() for s in self.special_points],
            "branches": list(self.branches),
            "success": self.success,
        }


class _System:
    """R and its exact derivatives in the scaled unknowns y, and the augmented systems."""

    def __init__(self, model: PCSModel, bp: BranchParameter, start: float, stop: float):
        self.model, self.bp, self.start, self.span = model, bp, start, stop - start
        n = int(bp.residual.size1_in(0))  # the unknowns: q, or (q, u_k) with a held tip
        self.n, self.nq, self.sq = n, model.n, float(np.sqrt(max(n, 1)))
        q, p = ca.SX.sym("q", n), ca.SX.sym("p")
        R = bp.residual(q, p)
        self.f = ca.Function("R_all", [q, p], [R, ca.jacobian(R, q), ca.jacobian(R, p)])
        self._q, self._p, self._R = q, p, R
        self._hessian: ca.Function | None = None
        self.scale = np.full(n, self.sq)  # x = scale · y
        if n > self.nq:  # a free input, multipliers: each scaled so that a unit moves q as a
            x0 = bp.unknowns(np.zeros(self.nq))  # unit of q does
            J = np.asarray(self.f(x0, start)[1], dtype=float)
            dq = np.linalg.lstsq(J[: self.nq, : self.nq], J[: self.nq, self.nq :], rcond=None)[0]
            self.scale[self.nq :] = self.sq / np.maximum(np.linalg.norm(dq, axis=0), 1e-300)
        self.R_base = np.asarray(model.config.base.rotation, dtype=float)  # R of g_r

    # scaled <-> physical
    def x_of(self, y: np.ndarray) -> tuple[np.ndarray, float]:
        return y[: self.n] * self.scale, self.start + float(y[self.n]) * self.span

    def y_of(self, q: np.ndarray, p: float) -> np.ndarray:
        return np.concatenate([q / self.scale, [(p - self.start) / self.span]])

    def eval(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """R, R_q and R_y (n × (n+1)) at y."""
        q, p = self.x_of(y)
        R, Rq, Rp = (np.asarray(a, dtype=float) for a in self.f(q, p))
        Ry = np.hstack([Rq * self.scale, Rp.reshape(-1, 1) * self.span])
        return R.reshape(-1), Rq, Ry

    def forces(self, x: np.ndarray) -> np.ndarray | None:
        """λ (every row of Φ) of the unknowns x on a closed chain, else None."""
        m = self.bp.multipliers
        if not m:
            return None
        lam = self.model.constraint_terms.full(ca.DM(x[len(x) - m :]))
        return np.asarray(lam, dtype=float).ravel()

    def stiffness(self, Rq: np.ndarray) -> np.ndarray:
        """K_t = −∂r/∂q at the point's inputs (the q block of the unknowns' Jacobian); on a
        closed chain the reduced Zᵀ K_t Z, Z a basis of the null space of A = ∂Φ/∂q (the
        last rows) and K_t = −∂(r − Aᵀμ)/∂q: the Hessian of the Lagrangian on the motions
        the constraints allow."""
        Kt = -Rq[: self.nq, : self.nq]
        m = self.bp.multipliers
        if not m:
            return Kt
        Z = null_space(Rq[Rq.shape[0] - m :, : self.nq])
        return np.asarray(Z.T @ Kt @ Z)

    def hessian(self) -> ca.Function:
        """H(q, p, ψ) = ∂²(ψᵀR)/∂x², x = (q, p): the second derivatives of both systems."""
        if self._hessian is None:
            psi = ca.SX.sym("psi", self.n)
            H, _ = ca.hessian(ca.dot(psi, self._R), ca.vertcat(self._q, self._p))
            self._hessian = ca.Function("H_psiR", [self._q, self._p, psi], [H])
        return self._hessian

    def augmented(self, kind: str, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The fold or branch-point system G(z) and its exact Jacobian (module docstring)."""
        n = self.n
        q, p, psi = z[:n], float(z[n]), z[n + 1 : 2 * n + 1]
        R, Rq, Rp = (np.asarray(a, dtype=float) for a in self.f(q, p))
        R, Rx = R.reshape(-1), np.hstack([Rq, Rp.reshape(-1, 1)])
        H = np.asarray(self.hessian()(q, p, psi), dtype=float)
        if kind == "fold":  # z = (q, p, ψ)
            G = np.concatenate([R, Rq.T @ psi, [psi @ psi - 1.0]])
            J = np.zeros((2 * n + 1, 2 * n + 1))
            J[:n, : n + 1] = Rx
            J[n : 2 * n, : n + 1] = H[:n, :]
            J[n : 2 * n, n + 1 :] = Rq.T
            J[2 * n, n + 1 :] = 2.0 * psi
            return G, J
        mu = float(z[2 * n + 1])  # z = (q, p, ψ, μ)
        G = np.concatenate([R + mu * psi, Rx.T @ psi, [psi @ psi - 1.0]])
        J = np.zeros((2 * n + 2, 2 * n + 2))
        J[:n, : n + 1] = Rx
        J[:n, n + 1 : 2 * n + 1] = mu * np.eye(n)
        J[:n, 2 * n + 1] = psi
        J[n : 2 * n + 1, : n + 1] = H
        J[n : 2 * n + 1, n + 1 : 2 * n + 1] = Rx.T
        J[2 * n + 1, n + 1 : 2 * n + 1] = 2.0 * psi
        return G, J


def check_options(
    start: Any, stop: Any, initial_step: Any, max_step: Any, max_points: Any, switch: Any
) -> tuple[float, float]:
    """The options of :func:`continuation` (UsageError naming the bad one); (start, stop).
    Cheap: the CLI calls it before building a model."""
    start = finite_scalar(start, "--from")
    stop = finite_scalar(stop, "--to")
    if start == stop:
        raise UsageError(f"--to: expected a value different from --from ({start:g})")
    for name, value in (("--initial-step", initial_step), ("--max-step", max_step)):
        if not finite_scalar(value, name) > 0:
            raise UsageError(f"{name}: expected a positive step, got {value}")
    if not isinstance(max_points, int) or max_points < 2:
        raise UsageError(f"--max-points: expected an integer of at least 2, got {max_points!r}")
    if not isinstance(switch, int) or switch < 0:
        raise UsageError(f"--switch: expected a non-negative integer, got {switch!r}")
    return start, stop


def continuation(
    model: PCSModel | RobotConfig,
    parameter: str | BranchParameter,
    start: float,
    stop: float,
    *,
    u: Any = None,
    free: int | None = None,
    initial_step: float = 0.02,
    max_step: float = 0.05,
    min_step: float = 1e-8,
    max_points: int = 400,
    switch: int = 1,
    eigenvalue_count: int = 3,
    progress: bool = False,
) -> ContinuationResult:
    """Trace the equilibria of ``model`` as ``parameter`` goes from ``start`` to ``stop``.

    Parameters
    ----------
    model : PCSModel or RobotConfig
        A built model, or a config (built here).
    parameter : str or BranchParameter
        A config path: ``loads[i].force[j]``, ``loads[i].moment[j]`` (tip loads), ``u[k]``,
        ``environment.gravity[j]``, ``rod.youngs_modulus``, ``rod.rest_strain[j]`` or
        ``tip_position[j]`` with ``free`` (:mod:`pcs_sym.branch_parameter`); or a
        BranchParameter of the caller's own residual R(x, p) (started from the config's
        equilibrium at p = its nominal value).
    start, stop : float
        The parameter range (its unit: that of the path). The branch starts at the
        equilibrium at ``start`` (reached from the config's equilibrium by Newton steps in p).
    u : array_like, optional
        Actuator inputs held constant (default zero).
    free : int, optional
        With ``parameter`` = ``tip_position[j]`` (the world tip coordinate held at p):
        the actuator input solved for (an unknown of the branch, its start value from ``u``).
    initial_step, max_step, min_step : float
        Arclength steps in the scaled unknowns (the parameter range is 1).
    max_points : int
        Points per branch at most.
    switch : int
        How many branch points to switch at (onto the bifurcating branch), in the order found.
    eigenvalue_count : int
        How many of the smallest eigenvalues of K_t each point reports.
    progress : bool
        A tqdm progress bar on stderr.

    Returns
    -------
    ContinuationResult

    Examples
    --------
    >>> import pcs_sym
    >>> cfg = pcs_sym.config_from_dict({"rod": {"sections": 2, "strain_modes": "planar"},
    ...     "environment": {"gravity": [0, 0, 0]}})
    >>> res = pcs_sym.continuation(cfg, "loads[0].force[1]", 0.0, 5.0)
    >>> res.points[-1].parameter
    5.0
    """
    if isinstance(model, RobotConfig):
        model = build_model(model)
    start, stop = check_options(start, stop, initial_step, max_step, max_points, switch)
    if model.n == 0:
        raise UsageError("continuation: the model has no strain coordinates (n = 0)")
    if isinstance(parameter, BranchParameter):  # a residual R(x, p) of the caller's
        bp = parameter
    else:
        bp = branch_parameter(model, parameter, u, free)
    system = _System(model, bp, start, stop)
    y0 = _start_point(system)
    tracer = _Tracer(system, initial_step, max_step, min_step, max_points, eigenvalue_count)
    result = ContinuationResult(bp.path, bp.unit, start, stop, [], [])
    bar = _bar(progress)
    queue: list[tuple[np.ndarray, np.ndarray | None, int, int | None]] = [(y0, None, 0, None)]
    switches = 0
    try:
        while queue:
            y_b, t_b, branch, origin = queue.pop(0)
            info = tracer.trace(y_b, t_b, branch, result, bar)
            info["from_special_point"] = origin
            result.branches.append(info)
            for idx in info.pop("_branch_points"):
                if switches >= switch:
                    break
                sp = result.special_points[idx]
                if not sp.located or sp.multiplicity > 1:
                    continue  # a round rod's buckled equilibria form a surface: not isolated
                direction = tracer.switch_direction(sp)
                if direction is None:
                    continue
                switches += 1
                x = sp.x if sp.x is not None else sp.q
                queue.append((system.y_of(x, sp.parameter), direction, switches, idx))
    finally:
        if bar is not None:
            bar.close()
    return result


def _bar(enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(unit="point", file=sys.stderr, desc="branches")


def _start_point(system: _System) -> np.ndarray:
    """y at p = start: the config's equilibrium, then Newton steps in p to the start."""
    bp = system.bp
    st = solve_statics(system.model, u=bp.u)
    if not st.converged:
        raise SolverError(
            f"continuation: no equilibrium at the config's {bp.path} = {bp.nominal:g}: "
            f"{st.message}",
            state=st.as_dict(),
        )
    mu = None
    if bp.multipliers:  # the kept rows' multipliers of the statics
        assert st.constraint_forces is not None
        mu = np.asarray(st.constraint_forces)[system.model.constraint_terms.keep]
    q, p, step = bp.unknowns(st.q, mu), bp.nominal, system.start - bp.nominal
    while p != system.start:
        target = system.start if abs(system.start - p) <= abs(step) else p + step
        y = system.y_of(q, target)
        ok, y, _ = _newton_fixed(system, y)
        if ok:
            q, p = system.x_of(y)[0], target
            step *= 2.0
        else:
            step *= 0.5
            if abs(step) < 1e-9 * max(1.0, abs(system.start - bp.nominal)):
                raise SolverError(
                    f"continuation: no equilibrium path from {bp.path} = {bp.nominal:g} to "
                    f"{system.start:g} (stalled at {p:g})",
                    state={"q": q.tolist(), "parameter": p},
                )
    return system.y_of(q, system.start)


_NEWTON_TOL = 1e-11  # scaled unknowns (q / √n, the parameter over its range)
_NEWTON_MAX = 12


def _newton_fixed(system: _System, y: np.ndarray) -> tuple[bool, np.ndarray, int]:
    """Newton on R(q, p) = 0 at the fixed parameter of y."""
    y = y.copy()
    n = system.n
    for it in range(1, _NEWTON_MAX + 1):
        R, _, Ry = system.eval(y)
        try:
            dq = np.linalg.solve(Ry[:, :n], -R)
        except np.linalg.LinAlgError:
            return False, y, it
        if not np.all(np.isfinite(dq)):
            return False, y, it
        y[:n] += dq
        if np.max(np.abs(dq)) <= _NEWTON_TOL:
            return True, y, it
    return False, y, _NEWTON_MAX


class _Tracer:
    """One branch at a time: steps, test functions, special points, stop criteria."""

    def __init__(
        self,
        system: _System,
        h0: float,
        h_max: float,
        h_min: float,
        max_points: int,
        k_eig: int,
    ) -> None:
        self.s, self.h0, self.h_max, self.h_min = system, h0, h_max, h_min
        self.max_points, self.k_eig = max_points, k_eig

    # ------------------------------------------------------------------ pieces
    def tangent(self, Ry: np.ndarray, t_prev: np.ndarray) -> np.ndarray:
        A = np.vstack([Ry, t_prev])
        rhs = np.zeros(len(t_prev))
        rhs[-1] = 1.0
        t = np.linalg.solve(A, rhs)
        return np.asarray(t / np.linalg.norm(t))

    def correct(self, y_pred: np.ndarray, t: np.ndarray) -> tuple[bool, np.ndarray, int]:
        """Newton on R = 0, tᵀ (y − y_pred) = 0."""
        y = y_pred.copy()
        for it in range(1, _NEWTON_MAX + 1):
            R, _, Ry = self.s.eval(y)
            A = np.vstack([Ry, t])
            rhs = -np.concatenate([R, [t @ (y - y_pred)]])
            try:
                dy = np.linalg.solve(A, rhs)
            except np.linalg.LinAlgError:
                return False, y, it
            if not np.all(np.isfinite(dy)) or np.max(np.abs(dy)) > 10.0:
                return False, y, it
            y = y + dy
            if np.max(np.abs(dy)) <= _NEWTON_TOL:
                return True, y, it
        return False, y, _NEWTON_MAX

    def point(self, y: np.ndarray, Rq: np.ndarray, branch: int) -> BranchPoint:
        x, p = self.s.x_of(y)
        eig = tangent_eigenvalues(self.s.stiffness(Rq))
        pos, angle = self.tip(x)
        negative = int(np.sum(eig < 0))
        q, u = x[: self.s.nq], self.s.bp.inputs(x, self.s.nq, p)
        stable = negative == 0
        lam = self.s.forces(x)
        return BranchPoint(p, q, pos, angle, stable, eig[: self.k_eig], branch, negative, u, lam)

    def tip(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        g = np.asarray(self.s.model.tip_pose(x[: self.s.nq]), dtype=float)
        R_rel = self.s.R_base.T @ g[:3, :3]
        angle = float(np.arccos(np.clip((np.trace(R_rel) - 1.0) / 2.0, -1.0, 1.0)))
        return g[:3, 3].copy(), angle

    # ------------------------------------------------------------------ one branch
    def trace(
        self,
        y: np.ndarray,
        t: np.ndarray | None,
        branch: int,
        result: ContinuationResult,
        bar: Any,
    ) -> dict[str, Any]:
        s = self.s
        _, Rq, Ry = s.eval(y)
        if t is None:  # the first branch: towards the stop
            t = self.tangent(Ry, np.eye(s.n + 1)[-1])
        else:  # a switched branch: leave the branch point along t first
            ok, y1, _ = self.correct(y + self.h0 * t, t)
            if not ok:
                return self._info(branch, 0, False, "could not leave the branch point", [])
            y, (_, Rq, Ry) = y1, s.eval(y1)
            t = self.tangent(Ry, t)
        result.points.append(self.point(y, Rq, branch))
        count, h = 1, self.h0
        det_prev = _det_sign(Ry, t)
        found: list[int] = []
        message, completed = "reached the end of the parameter range", True
        while True:
            if count >= self.max_points:
                message = f"stopped after {self.max_points} points (max_points)"
                break
            ok, y_new, its = self.correct(y + h * t, t)
            if ok:
                _, Rq_new, Ry_new = s.eval(y_new)
                t_new = self.tangent(Ry_new, t)
                ok = float(t_new @ t) > 0.9  # a sharp turn: probably a jump between branches
            if not ok:
                h *= 0.5
                if h < self.h_min:
                    message, completed = f"step below {self.h_min:g} (no convergence)", False
                    break
                continue
            lam = float(y_new[-1])
            leaving = lam > 1.0 or lam < 0.0
            if leaving:  # land exactly on the range's end
                end = 1.0 if lam > 1.0 else 0.0
                frac = (end - y[-1]) / (lam - y[-1])
                y_try = y + frac * (y_new - y)
                y_try[-1] = end
                ok_end, y_end, _ = _newton_fixed(s, y_try)
                if ok_end:
                    y_new = y_end
                    _, Rq_new, Ry_new = s.eval(y_new)
                    t_new = self.tangent(Ry_new, t)
            det_new = _det_sign(Ry_new, t_new)
            if det_new != det_prev and det_prev != 0 and det_new != 0:
                idx = self.locate("branch_point", y, y_new, Rq, Rq_new, branch, result)
                result.special_points[idx].tangent = _unit(t + t_new)
                found.append(idx)
            simple = det_new != det_prev and det_prev != 0 and det_new != 0
            fold = bool(np.sign(t_new[-1]) != np.sign(t[-1]) and not leaving)
            if fold:
                self.locate("fold", y, y_new, Rq, Rq_new, branch, result)
            new_point = self.point(y_new, Rq_new, branch)
            crossed = new_point.unstable_modes - result.points[-1].unstable_modes
            held = s.bp.free is not None  # K_t is then not the Jacobian of the unknowns
            if not simple and not fold and not held and crossed != 0 and crossed % 2 == 0:
                self.locate_multiple(y, y_new, abs(crossed), branch, result)
            result.points.append(new_point)
            count += 1
            if bar is not None:
                bar.update(1)
                bar.set_postfix(branch=branch, p=f"{s.x_of(y_new)[1]:.4g}")
            y, t, Rq, Ry, det_prev = y_new, t_new, Rq_new, Ry_new, det_new
            if leaving:
                break
            h = min(self.h_max, h * (1.5 if its <= 3 else (1.0 if its <= 5 else 0.5)))
        return self._info(branch, count, completed, message, found)

    @staticmethod
    def _info(
        branch: int, count: int, completed: bool, message: str, found: list[int]
    ) -> dict[str, Any]:
        return {
            "branch": branch,
            "points": count,
            "completed": completed,
            "message": message,
            "_branch_points": found,
        }

    # ------------------------------------------------------------------ special points
    def locate(
        self,
        kind: str,
        y_a: np.ndarray,
        y_b: np.ndarray,
        Rq_a: np.ndarray,
        Rq_b: np.ndarray,
        branch: int,
        result: ContinuationResult,
    ) -> int:
        """Newton on the augmented system from the interpolated zero of the eigenvalue of
        K_t nearest zero; the special point's index in ``result.special_points``."""
        s, n = self.s, self.s.n
        ea, eb = _nearest_zero(-Rq_a), _nearest_zero(-Rq_b)
        frac = ea / (ea - eb) if ea != eb else 0.5
        frac = float(np.clip(frac, 0.0, 1.0))
        y_g = y_a + frac * (y_b - y_a)
        q, p = s.x_of(y_g)
        _, Rq, _ = s.eval(y_g)
        w, V = np.linalg.eig(Rq.T)
        psi = np.real(V[:, int(np.argmin(np.abs(w)))])
        psi /= np.linalg.norm(psi)
        tail = np.zeros(1 if kind == "branch_point" else 0)  # μ = 0
        z: np.ndarray = np.concatenate([q, np.array([p]), psi, tail])
        located, steps, last = False, 0, float("inf")
        while steps < 30:
            steps += 1
            G, JG = s.augmented(kind, z)
            try:
                dz = np.linalg.solve(JG, -G.reshape(-1))
            except np.linalg.LinAlgError:
                break
            if not np.all(np.isfinite(dz)):
                break
            z = z + dz
            last = abs(float(dz[n]))
            scaled = np.concatenate([dz[:n] / s.scale, [dz[n] / abs(s.span)]])
            if np.max(np.abs(scaled)) <= 1e-13 or (
                last <= 1e-12 * max(1.0, abs(z[n])) and np.max(np.abs(scaled)) <= 1e-10
            ):
                located = True
                break
        G = s.augmented(kind, z)[0]
        q_s, p_s = z[:n], float(z[n])
        y_s = s.y_of(q_s, p_s)
        near = np.linalg.norm(y_s - 0.5 * (y_a + y_b)) <= np.linalg.norm(y_b - y_a)
        if not located or not near:
            located = False  # diverged, or converged to another special point
            q_s, p_s = q, p
        _, Rq_s, _ = s.eval(s.y_of(q_s, p_s))
        record = (located, steps, last, float(np.max(np.abs(G))))
        return self.record(kind, q_s, p_s, Rq_s, branch, record, result)

    def record(
        self,
        kind: str,
        q: np.ndarray,
        p: float,
        Rq: np.ndarray,
        branch: int,
        how: tuple[bool, int, float, float],
        result: ContinuationResult,
        multiplicity: int = 1,
    ) -> int:
        """Append a special point at the unknowns q (``how``: located, steps, last step,
        residual); its index."""
        pos, angle = self.tip(q)
        located, steps, last, residual = how
        nq = self.s.nq
        result.special_points.append(
            SpecialPoint(
                kind=kind,
                parameter=p,
                q=q[:nq],
                x=q,
                u=self.s.bp.inputs(q, nq, p),
                tip_position=pos,
                tip_angle=angle,
                eigenvalues=tangent_eigenvalues(self.s.stiffness(Rq))[: self.k_eig],
                branch=branch,
                located=located,
                newton_steps=steps,
                last_step=last,
                residual=residual,
                after_point=len(result.points) - 1,
                multiplicity=multiplicity,
                constraint_forces=self.s.forces(q),
            )
        )
        return len(result.special_points) - 1

    def locate_multiple(
        self,
        y_a: np.ndarray,
        y_b: np.ndarray,
        multiplicity: int,
        branch: int,
        result: ContinuationResult,
    ) -> int | None:
        """A branch point where an even number of eigenvalues of K_t cross zero together
        (τ_bp keeps its sign): the zero of the eigenvalue that changes sign, located by the
        Illinois (regula falsi) method along the branch between y_a and y_b, each trial point
        corrected onto the branch on the hyperplane normal to y_b − y_a; its index, or None."""
        s = self.s
        chord = y_b - y_a
        t = chord / np.linalg.norm(chord)
        k = result.points[-1].unstable_modes  # the eigenvalue index that changes sign

        def on_branch(frac: float) -> tuple[float, np.ndarray, np.ndarray] | None:
            ok, y, _ = self.correct(y_a + frac * chord, t)
            if not ok:
                return None
            _, Rq, _ = s.eval(y)
            return float(tangent_eigenvalues(s.stiffness(Rq))[k]), y, Rq

        a, b = on_branch(0.0), on_branch(1.0)
        if a is None or b is None:
            return None
        (fa, _, _), (fb, yb, Rq) = a, b
        lo, hi, side, steps, last, y_s = 0.0, 1.0, 0, 0, float("inf"), yb
        p_prev = s.x_of(yb)[1]
        while steps < 60:
            steps += 1
            frac = (lo * fb - hi * fa) / (fb - fa)
            trial = on_branch(frac)
            if trial is None:
                break
            f, y_s, Rq = trial
            p_now = s.x_of(y_s)[1]
            last, p_prev = abs(p_now - p_prev), p_now
            if f * fb > 0:  # replaces the b end (Illinois: halve fa if b moved twice)
                hi, fb = frac, f
                fa, side = (fa / 2 if side == -1 else fa), -1
            else:
                lo, fa = frac, f
                fb, side = (fb / 2 if side == 1 else fb), 1
            if f == 0.0 or last <= 1e-12 * max(1.0, abs(p_now)):
                break
        q_s, p_s = s.x_of(y_s)
        R, _, _ = s.eval(y_s)
        how = (last <= 1e-10 * max(1.0, abs(p_s)), steps, last, float(np.max(np.abs(R))))
        return self.record("branch_point", q_s, p_s, Rq, branch, how, result, multiplicity)

    def switch_direction(self, sp: SpecialPoint) -> np.ndarray | None:
        """The bifurcating branch's tangent at a branch point (scaled y), or None.

        Simple point (kernel of R_y spanned by e₁, e₂): the tangents v = a e₁ + b e₂ solve the
        algebraic bifurcation equation ψᵀ R_yy[v, v] = 0 (ψ the left null vector; Keller
        1977); of its two roots, the one farther from the incoming tangent (a pitchfork: the
        direction orthogonal to it; a transcritical point: oblique)."""
        s = self.s
        y = s.y_of(sp.x if sp.x is not None else sp.q, sp.parameter)
        _, _, Ry = s.eval(y)
        U, sv, Vt = np.linalg.svd(Ry)
        if sv[-1] > 1e-6 * sv[0]:
            return None  # not a two-dimensional kernel: no bifurcating branch to switch to
        kernel = Vt[-2:].T  # (n+1) × 2
        incoming = sp.tangent if sp.tangent is not None else np.eye(s.n + 1)[-1]
        c_in = kernel.T @ incoming
        if np.linalg.norm(c_in) < 1e-12:
            return None
        c_in /= np.linalg.norm(c_in)
        t2 = kernel @ self._bifurcation_root(U[:, -1], y, kernel, c_in)
        t2 /= np.linalg.norm(t2)
        return np.asarray(t2 if t2[int(np.argmax(np.abs(t2)))] > 0 else -t2)

    def _bifurcation_root(
        self, psi: np.ndarray, y: np.ndarray, kernel: np.ndarray, c_in: np.ndarray
    ) -> np.ndarray:
        """Coefficients (a, b) in the kernel of the root of ψᵀ R_yy[v, v] = 0 farther from
        c_in (the direction orthogonal to c_in if the equation is degenerate)."""
        s = self.s
        x, p = s.x_of(y)
        D = np.concatenate([s.scale, [s.span]])  # x = D y (up to the offset of p)
        H = np.asarray(s.hessian()(x, p, psi), dtype=float)
        E = kernel * D[:, None]
        C = E.T @ H @ E  # the 2 × 2 quadratic form in the kernel coordinates
        c11, c12, c22 = float(C[0, 0]), float(C[0, 1]), float(C[1, 1])
        disc = c12 * c12 - c11 * c22
        orthogonal = np.array([-c_in[1], c_in[0]])
        if disc <= 0 or np.max(np.abs(C)) == 0:
            return orthogonal
        root = np.sqrt(disc)
        if abs(c22) >= abs(c11):  # b/a = (−c12 ± √disc)/c22
            roots = [np.array([c22, -c12 + sg * root]) for sg in (1.0, -1.0)]
        else:  # a/b = (−c12 ± √disc)/c11
            roots = [np.array([-c12 + sg * root, c11]) for sg in (1.0, -1.0)]
        roots = [r / np.linalg.norm(r) for r in roots]
        return min(roots, key=lambda r: abs(float(r @ c_in)))


def _unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v / np.linalg.norm(v))


def _det_sign(Ry: np.ndarray, t: np.ndarray) -> int:
    sign, _ = np.linalg.slogdet(np.vstack([Ry, t]))
    return int(np.sign(sign))


def _nearest_zero(Kt: np.ndarray) -> float:
    eig = tangent_eigenvalues(Kt)
    return float(eig[int(np.argmin(np.abs(eig)))])
