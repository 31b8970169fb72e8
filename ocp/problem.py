"""Declaration of an optimal-control problem (OCP) of a PCS arm, before any transcription.

States x = (q, q̇) (2n), inputs u as the model's actuators: generalized forces (B = I),
cable tensions 0 ≤ T ≤ T_max, or chamber pressures. Over a horizon of N samples of
length h the problem is

    min  Σ_{k<N} h ℓ(x_k, u_k; r_k) + V_f(x_N; r_N)
    s.t. ẋ = (q̇, fd(q, q̇, u)),  x_0 = x̂,  u_min ≤ u_k ≤ u_max,  q_min ≤ q ≤ q_max,
         [q_N = q_ref,N]                                    (optional terminal constraint)

with the least-squares stage cost ℓ = ½‖r(x, u)‖²,

    r = (L_q (q − q_ref), L_dq q̇, L_p (p_WT(q) − p_ref), L_u (u − u_ref)),   Q = Lᵀ L,

p_WT the world tip position, and the terminal cost V_f = ½ (x − x_ref)ᵀ P (x − x_ref).
References r_k = (q_ref, p_ref, u_ref) are parameters per stage, so the same
transcription serves setpoints and trajectories. P comes from the discrete-time LQR of the
linearization (:func:`lqr_terminal_cost`, python-control ``dlqr``), so a short horizon
approximates the infinite-horizon cost.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from pcs_sym.config import TENSION_KINDS
from pcs_sym.config_motors import input_widths
from pcs_sym.errors import ConfigError, ShapeError, UsageError
from pcs_sym.functions import PCSModel
from pcs_sym.inverse_statics import input_bounds

__all__ = [
    "INPUT_KINDS",
    "OCP",
    "declare_ocp",
    "input_kind",
    "tension_inputs",
    "equilibrium_input",
    "check_setpoint",
    "lqr_terminal_cost",
    "linearized_state_weight",
    "tip_position_jacobian_world",
    "tip_jacobian",
    "discretize",
]

INPUT_KINDS = ("generalized", "cable", "chamber", "joint")


def input_kind(model: PCSModel) -> str:
    """The kind of the model's inputs: "generalized", "cable" (tensions, of cables and
    tendons through guides alike), "chamber" or "joint" (joint motors only; motors beside
    inputs of another kind take that kind).

    Parameters
    ----------
    model : PCSModel

    Returns
    -------
    str

    Raises
    ------
    ValueError
        If the model has no actuators or mixes kinds.
    """
    kinds = {"cable" if a.kind in TENSION_KINDS else a.kind for a in model.config.actuators}
    if not kinds:
        raise ConfigError("actuators: the OCP needs at least one actuator, got none")
    if len(kinds) > 1:  # joint motors join the others' kind (their bounds are per input)
        kinds.discard("joint")
    if len(kinds) > 1:
        raise ConfigError(f"actuators: expected one kind of actuator, got {sorted(kinds)}")
    return kinds.pop()


def tension_inputs(model: PCSModel) -> np.ndarray:
    """A mask over the inputs: True where the input is a cable's or tendon's tension."""
    widths = input_widths(model.config, model.n)
    kinds = [a.kind in TENSION_KINDS for a in model.config.actuators]
    return np.repeat(np.asarray(kinds, dtype=bool), widths)


def _matrix(value: Any, size: int, name: str) -> np.ndarray:
    """A weight given as a scalar (× I), a diagonal (size,) or a full (size, size) matrix."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        out = float(arr) * np.eye(size)
    elif arr.shape == (size,):
        out = np.diag(arr)
    elif arr.shape == (size, size):
        out = arr
    else:
        raise ShapeError(
            f"{name}: expected a scalar, ({size},) or ({size}, {size}), got shape {arr.shape}"
        )
    if not np.allclose(out, out.T) or np.min(np.linalg.eigvalsh(0.5 * (out + out.T))) < -1e-12:
        raise UsageError(f"{name}: expected a symmetric positive semidefinite weight")
    return 0.5 * (out + out.T)


def _vector(value: Any, size: int, name: str, default: float) -> np.ndarray:
    if value is None:
        return np.full(size, default)
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(size, float(arr))
    if arr.shape != (size,):
        raise ShapeError(f"{name}: expected a scalar or shape ({size},), got {arr.shape}")
    return arr.copy()


def _factor(W: np.ndarray) -> np.ndarray:
    """L with Lᵀ L = W for a PSD W (eigen-decomposition, so singular weights are fine)."""
    lam, V = np.linalg.eigh(W)
    keep = lam > 1e-14 * max(1.0, float(np.max(np.abs(lam), initial=0.0)))
    return (np.sqrt(lam[keep])[:, None] * V[:, keep].T).reshape(-1, W.shape[0])


@dataclass(frozen=True)
class OCP:
    """An optimal-control problem of a :class:`PCSModel` (see the module docstring).

    Create it with :func:`declare_ocp`; transcribe it with :func:`ocp.transcribe`.

    Attributes
    ----------
    model : PCSModel
        The prediction model (its ``fd``, ``id``, ``B`` and ``tip_pose``).
    horizon : int
        Number of intervals N.
    sample_time : float
        Interval length h (s); also the MPC sample time.
    input_kind : str
        "generalized", "cable", "chamber" or "joint" (:func:`input_kind`).
    u_min, u_max : ndarray
        Input bounds (N or N·m for generalized forces, N for tensions, Pa for pressures).
    q_min, q_max : ndarray
        Strain bounds (±inf where unbounded), at every node and collocation point.
    Q_q, Q_dq, W_tip, R : ndarray
        Stage weights on q − q_ref, q̇, p_WT − p_ref and u − u_ref.
    P : ndarray
        Terminal weight on x_N − x_ref (2n × 2n); zeros for no terminal cost.
    terminal_constraint : bool
        Impose q_N = q_ref,N exactly.
    point_pose : casadi.Function, optional
        g_WP(q) (world 4 × 4) of the task's point, whose position the W_tip term weighs
        (:func:`pcs_sym.body_point.body_point_pose`: any body's point); None: the
        ``[rod]``'s tip, ``model.tip_pose``.
    residual_function, terminal_function : casadi.Function
        r(x, u, ref) of the stage cost ℓ = ½‖r‖², and V_f(x, ref); built once from the
        fields at construction (so :func:`dataclasses.replace` rebuilds them).
    """

    model: PCSModel
    horizon: int
    sample_time: float
    input_kind: str
    u_min: np.ndarray
    u_max: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    Q_q: np.ndarray
    Q_dq: np.ndarray
    W_tip: np.ndarray
    R: np.ndarray
    P: np.ndarray
    terminal_constraint: bool = False
    point_pose: Any = None
    residual_function: ca.Function = field(init=False, repr=False, compare=False)
    terminal_function: ca.Function = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # Derived, immutable attributes of a frozen dataclass (no mutable cache).
        object.__setattr__(self, "residual_function", self._residual_function())
        object.__setattr__(self, "terminal_function", self._terminal_function())

    @property
    def task_pose(self) -> ca.Function:
        """g_WP(q) of the task's point: ``point_pose``, else the ``[rod]``'s tip."""
        return self.model.tip_pose if self.point_pose is None else self.point_pose

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def nx(self) -> int:
        return 2 * self.model.n

    @property
    def nu(self) -> int:
        return self.model.n_u

    @property
    def n_ref(self) -> int:
        """Length of one stage's reference (q_ref, p_ref, u_ref)."""
        return self.n + 3 + self.nu

    @property
    def u_scale(self) -> np.ndarray:
        """Input scaling of the NLP variables (u = u_scale · v): the bound magnitude, else 1."""
        mag = np.maximum(np.abs(self.u_min), np.abs(self.u_max))
        return np.where(np.isfinite(mag) & (mag > 0), mag, 1.0)

    def with_terminal_cost(self, P: Any) -> OCP:
        """The same problem with terminal weight P (2n × 2n)."""
        return replace(self, P=_matrix(P, self.nx, "P"))

    def reference(self, q_ref: Any = None, p_ref: Any = None, u_ref: Any = None) -> np.ndarray:
        """One stage's reference vector (q_ref, p_ref, u_ref); defaults: zeros, tip of q_ref."""
        q_ref = _vector(q_ref, self.n, "q_ref", 0.0)
        if p_ref is None:
            p_ref = self.tip_position(q_ref)
        p_ref = _vector(p_ref, 3, "p_ref", 0.0)
        u_ref = _vector(u_ref, self.nu, "u_ref", 0.0)
        return np.concatenate([q_ref, p_ref, u_ref])

    def tip_position(self, q: Any) -> np.ndarray:
        """World position p_WT(q) of the task's point (m; the ``[rod]``'s tip by default)."""
        return np.asarray(self.task_pose(np.asarray(q, dtype=float)))[:3, 3]

    def _residual_function(self) -> ca.Function:
        """r(x, u, ref) of the stage cost ℓ = ½‖r‖² (SX)."""
        n, nu = self.n, self.nu
        x, u = ca.SX.sym("x", 2 * n), ca.SX.sym("u", nu)
        ref = ca.SX.sym("ref", self.n_ref)
        q, dq = x[:n], x[n:]
        q_ref, p_ref, u_ref = ref[:n], ref[n : n + 3], ref[n + 3 :]
        parts = []
        for W, e in (
            (self.Q_q, q - q_ref),
            (self.Q_dq, dq),
            (self.W_tip, self.task_pose(q)[0:3, 3] - p_ref),
            (self.R, u - u_ref),
        ):
            L = _factor(W)
            if L.shape[0]:
                parts.append(ca.mtimes(ca.DM(L), e))
        r = ca.vertcat(*parts) if parts else ca.SX(0, 1)
        return ca.Function("stage_residual", [x, u, ref], [r], ["x", "u", "ref"], ["r"])

    def _terminal_function(self) -> ca.Function:
        """V_f(x, ref) = ½ (x − x_ref)ᵀ P (x − x_ref), x_ref = (q_ref, 0) (SX)."""
        n = self.n
        x, ref = ca.SX.sym("x", 2 * n), ca.SX.sym("ref", self.n_ref)
        e = x - ca.vertcat(ref[:n], ca.SX.zeros(n))
        V = 0.5 * ca.dot(e, ca.mtimes(ca.DM(self.P), e))
        return ca.Function("terminal_cost", [x, ref], [V], ["x", "ref"], ["V"])


def declare_ocp(
    model: PCSModel,
    *,
    horizon: int = 10,
    sample_time: float = 0.1,
    u_min: Any = None,
    u_max: Any = None,
    q_min: Any = None,
    q_max: Any = None,
    Q_q: Any = 0.0,
    Q_dq: Any = 0.0,
    W_tip: Any = 0.0,
    R: Any = 0.0,
    P: Any = 0.0,
    terminal_constraint: bool = False,
    point_pose: Any = None,
) -> OCP:
    """Declare an OCP of ``model`` (states (q, q̇), inputs the model's actuators).

    Parameters
    ----------
    model : PCSModel
        Prediction model; its actuators fix the input kind.
    horizon : int
        Number of intervals N ≥ 1.
    sample_time : float
        Interval length h (s) > 0.
    u_min, u_max : float or array_like, optional
        Input bounds; default: the config's ``[[actuators]]`` ``min``/``max`` (cables
        0 ≤ T, which need a finite ``max`` or ``u_max``; generalized forces and chamber
        pressures unbounded unless given).
    q_min, q_max : float or array_like, optional
        Strain bounds (default unbounded).
    Q_q, Q_dq, W_tip, R : float or array_like
        Stage weights (scalar × I, diagonal, or full PSD) on strain error, strain rate,
        world tip-position error (m) and input (per unit input squared).
    P : float or array_like
        Terminal weight on x − x_ref (2n × 2n); see :func:`lqr_terminal_cost`.
    terminal_constraint : bool
        Impose q_N = q_ref,N.
    point_pose : casadi.Function, optional
        g_WP(q) of the point whose world position W_tip weighs (default the ``[rod]``'s tip).

    Returns
    -------
    OCP

    Examples
    --------
    >>> import pcs_sym, ocp
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"},
    ...     actuators=[{"kind": "cable", "offset": [0, 0.05, 0], "until": 0.8}])
    >>> problem = ocp.declare_ocp(pcs_sym.build_model(cfg), u_max=100.0, Q_q=1.0)
    >>> problem.input_kind, problem.nx, problem.nu
    ('cable', 6, 1)
    """
    kind = input_kind(model)
    n, nu = model.n, model.n_u
    if not (isinstance(horizon, (int, np.integer)) and horizon >= 1):
        raise UsageError(f"horizon: expected a positive integer, got {horizon!r}")
    if not (np.isfinite(sample_time) and sample_time > 0):
        raise UsageError(f"sample_time: expected a positive duration (s), got {sample_time}")
    cfg_lo, cfg_hi = input_bounds(model)  # the config's [[actuators]] min/max
    lo = cfg_lo if u_min is None else _vector(u_min, nu, "u_min", 0.0)
    hi = cfg_hi if u_max is None else _vector(u_max, nu, "u_max", np.inf)
    if kind == "cable":  # the tensions' bounds (joint motors keep theirs)
        pulls = tension_inputs(model)
        lo_t, hi_t = lo[pulls], hi[pulls]
        if not np.all(np.isfinite(hi_t)):
            raise UsageError(
                "u_max: cables need a maximum tension T_max (N): pass u_max or set max in "
                "[[actuators]]"
            )
        if np.any(lo_t < 0):
            raise UsageError("u_min: cable tensions cannot be negative (cables only pull)")
    if np.any(lo > hi):
        raise UsageError("u_min, u_max: expected u_min ≤ u_max")
    qlo = _vector(q_min, n, "q_min", -np.inf)
    qhi = _vector(q_max, n, "q_max", np.inf)
    if np.any(qlo > qhi):
        raise UsageError("q_min, q_max: expected q_min ≤ q_max")
    return OCP(
        model=model,
        horizon=int(horizon),
        sample_time=float(sample_time),
        input_kind=kind,
        u_min=lo,
        u_max=hi,
        q_min=qlo,
        q_max=qhi,
        Q_q=_matrix(Q_q, n, "Q_q"),
        Q_dq=_matrix(Q_dq, n, "Q_dq"),
        W_tip=_matrix(W_tip, 3, "W_tip"),
        R=_matrix(R, nu, "R"),
        P=_matrix(P, 2 * n, "P"),
        terminal_constraint=bool(terminal_constraint),
        point_pose=point_pose,
    )


def equilibrium_input(
    model: PCSModel, q: Any, u_min: Any = None, u_max: Any = None
) -> tuple[np.ndarray, float]:
    """The constant input that best holds q at rest: B(q) u ≈ K q − F(q) − G(q).

    Bounded least squares (scipy ``lsq_linear``), so cable tensions stay in [u_min, u_max].
    On a closed chain the constraint forces take their share, B u − A(q)ᵀ λ ≈ K q − F − G
    (the static balance of docs/constraints.md), with the multipliers λ free.

    Parameters
    ----------
    model : PCSModel
    q : array_like
        Strains (n,).
    u_min, u_max : array_like, optional
        Input bounds (default unbounded).

    Returns
    -------
    u : ndarray
        The input (n_u,).
    residual : float
        ‖B u − (K q − F − G)‖∞ (N or N·m): zero when q is an equilibrium of some admissible u.
    """
    from scipy.optimize import lsq_linear

    q = np.asarray(q, dtype=float).reshape(model.n)
    B = np.asarray(model.B(q))
    need = model.K_matrix @ q - np.asarray(model.F(q)).ravel() - np.asarray(model.G(q)).ravel()
    lo = _vector(u_min, model.n_u, "u_min", -np.inf)
    hi = _vector(u_max, model.n_u, "u_max", np.inf)
    if model.n_lambda:  # [B, −Aᵀ] (u, λ), λ unbounded
        A = np.asarray(model.constraint_state(q, np.zeros(model.n))[2], dtype=float)
        free = np.full(A.shape[0], np.inf)
        B_all = np.hstack([B, -A.T])
        sol = lsq_linear(
            B_all, need, bounds=(np.r_[lo, -free], np.r_[hi, free]), method="bvls", tol=1e-12
        )
        u = np.clip(sol.x[: model.n_u], lo, hi)
        return u, float(np.max(np.abs(B_all @ np.r_[u, sol.x[model.n_u :]] - need)))
    sol = lsq_linear(B, need, bounds=(lo, hi), method="bvls", tol=1e-12)
    u = np.clip(sol.x, lo, hi)
    return u, float(np.max(np.abs(B @ u - need)))


def check_setpoint(problem: OCP, q_ref: Any, tol: float = 1e-6) -> tuple[bool, str]:
    """Whether a strain setpoint can be held at rest within the OCP's bounds, and why not.

    Parameters
    ----------
    problem : OCP
    q_ref : array_like
        Strains (n,).
    tol : float
        Relative tolerance on the force balance and absolute on the strain bounds.

    Returns
    -------
    feasible : bool
    status : str
        "feasible", or what fails: the strain bounds, a closed chain's Φ(q) = 0, or the
        force balance B(q) u = K q − F − G (+ Aᵀλ on a closed chain) with u in its bounds
        (e.g. cables would have to push).
    """
    model = problem.model
    q_ref = _vector(q_ref, model.n, "q_ref", 0.0)
    out = np.nonzero((q_ref < problem.q_min - tol) | (q_ref > problem.q_max + tol))[0]
    if len(out):
        return False, f"infeasible setpoint: strains {out.tolist()} outside their bounds"
    if model.n_lambda:  # a closed chain rests only on its constraint manifold Φ(q) = 0
        phi = np.asarray(model.constraint_state(q_ref, np.zeros(model.n))[0], dtype=float)
        if phi.size and float(np.max(np.abs(phi))) > tol:
            return False, (
                f"infeasible setpoint: it violates the closed chains' equations "
                f"(max |Φ| = {float(np.max(np.abs(phi))):.3g} m or rad)"
            )
    u, residual = equilibrium_input(model, q_ref, problem.u_min, problem.u_max)
    need = model.K_matrix @ q_ref - np.asarray(model.F(q_ref)).ravel()
    need = need - np.asarray(model.G(q_ref)).ravel()
    if residual > tol * max(1.0, float(np.max(np.abs(need)))):
        return False, (
            f"infeasible setpoint: no input in its bounds holds it at rest "
            f"(force residual {residual:.3g} N or N·m)"
        )
    return True, "feasible"


def discretize(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretization (A_d, B_d) = (e^{Ah}, ∫₀ʰ e^{As} ds B)."""
    from scipy.linalg import expm

    nx, nu = B.shape
    aug = np.zeros((nx + nu, nx + nu))
    aug[:nx, :nx], aug[:nx, nx:] = A, B
    E = expm(aug * h)
    return E[:nx, :nx], E[:nx, nx:]


def tip_position_jacobian_world(model: PCSModel, q: Any, pose: Any = None) -> np.ndarray:
    """J_p(q) = ∂p_WT/∂q (3 × n), the Jacobian of the world tip position (m per strain unit);
    of the point of ``pose`` (g_WP(q)) if given."""
    qs = ca.SX.sym("q", model.n)
    pose = model.tip_pose if pose is None else pose
    J = ca.Function("J_p", [qs], [ca.jacobian(pose(qs)[0:3, 3], qs)])
    return np.asarray(J(np.asarray(q, dtype=float).reshape(model.n)))


tip_jacobian = tip_position_jacobian_world
"""Deprecated name of :func:`tip_position_jacobian_world` (3 × n, world); the model's
``tip_jacobian`` is the 6 × n body Jacobian
(:attr:`pcs_sym.functions.PCSModel.tip_jacobian_body`)."""


def linearized_state_weight(problem: OCP, q_lin: Any) -> np.ndarray:
    """The stage cost's state weight linearized at q_lin: Q_x = diag(Q_q + J_pᵀ W_tip J_p, Q_dq).

    ½‖r‖² with the tip term L_p (p_WT(q) − p_ref) is, to second order about q_lin with
    p_ref = p_WT(q_lin), ½ δqᵀ (Q_q + J_pᵀ W_tip J_p) δq + ½ q̇ᵀ Q_dq q̇ (+ the input term).
    The one weighting shared by the MPC's terminal cost (:func:`lqr_terminal_cost`) and the
    LQR baseline, so both carry the MPC's tip weight.

    Parameters
    ----------
    problem : OCP
    q_lin : array_like
        Linearization strains (n,).

    Returns
    -------
    ndarray
        Q_x (2n × 2n), symmetric positive semidefinite.
    """
    n = problem.n
    Qx = np.zeros((2 * n, 2 * n))
    Qx[:n, :n] = problem.Q_q
    if np.any(problem.W_tip):
        Jp = tip_position_jacobian_world(problem.model, q_lin, problem.task_pose)
        Qx[:n, :n] += Jp.T @ problem.W_tip @ Jp
    Qx[n:, n:] = problem.Q_dq
    return 0.5 * (Qx + Qx.T)


def lqr_terminal_cost(problem: OCP, q_eq: Any, u_eq: Any = None) -> np.ndarray:
    """Terminal weight P: the discrete LQR cost-to-go of the linearization about (q_eq, 0, u_eq).

    The stage cost is linearized at q_eq (:func:`linearized_state_weight`: the tip-position
    term becomes J_pᵀ W_tip J_p on δq) and discretized with the OCP's sample time (Q_d = h Q,
    R_d = h R, ZOH dynamics); P solves the discrete Riccati equation
    (python-control ``dlqr``).

    Parameters
    ----------
    problem : OCP
    q_eq : array_like
        Linearization strains (an equilibrium under ``u_eq``).
    u_eq : array_like, optional
        Input holding q_eq (default: :func:`equilibrium_input` within the bounds).

    Returns
    -------
    ndarray
        P (2n × 2n), symmetric positive semidefinite.
    """
    import control

    from pcs_sym.modal import linearize

    model = problem.model
    n, h = model.n, problem.sample_time
    q_eq = np.asarray(q_eq, dtype=float).reshape(n)
    if u_eq is None:
        u_eq, _ = equilibrium_input(model, q_eq, problem.u_min, problem.u_max)
    A, B = linearize(model, q_eq, np.asarray(u_eq, dtype=float))
    Ad, Bd = discretize(A, B, h)
    Qx = linearized_state_weight(problem, q_eq)
    R = problem.R.copy()
    if np.min(np.linalg.eigvalsh(R)) <= 0:  # dlqr needs R > 0: a tiny effort weight
        R = R + 1e-9 * max(1.0, float(np.max(np.abs(Qx)))) * np.eye(model.n_u)
    # Scale the input so the Riccati iteration is well conditioned for tensions of ~100 N.
    S = np.diag(problem.u_scale)
    _, P, _ = control.dlqr(Ad, Bd @ S, h * Qx, h * (S @ R @ S))
    P = np.asarray(P)
    return 0.5 * (P + P.T)
