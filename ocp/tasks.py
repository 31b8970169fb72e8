"""The MPC-versus-PD tasks on the planar 4-section cable-driven arm, and their metrics.

**The arm.** The paper's octopus arm (4 × 0.2 m, r = 0.1 m, E = 110 kPa, 50 kg) with
planar strains (kz, ex, ey per section, n = 12) and the paper's 10 N tip load along base +y,
driven by four cables at ±5 cm (±y in the cross-section): one pair to the tip, one pair
to mid-length (0.4 m), tensions 0 ≤ T ≤ T_max = 200 N. Under the paper's gravity
(along base +y, in the plane of bending) this arm cannot be held: its weight needs ≈ 4 kN
of cable tension, more than its axial stiffness EA ≈ 3.5 kN. So the arm moves in a
*horizontal* plane: gravity is along the world z axis, normal to the plane of motion and
carried by the support — it does no work in the plane (G(q) ≡ 0 for planar strains), and the
"gravity-compensated" PD compensates nothing but keeps its form.

**Setpoint task** (``setpoint_task``, the ``pcs-sym mpc`` default). From rest at the
arm's equilibrium under the tip load alone (tip bent towards +y), reach the strains q* that
the tensions T* = (0, 100, 0, 50) N hold against the load (the arm bent the other way,
tip ≈ 0.25 m away) — a setpoint that is reachable by construction, with two of the four
cables slack (on their lower bound).

**Tracking task** (``tracking_task``). The tip follows the closed curve traced by the
quasi-static equilibria of a periodic tension sweep T_d(t) (period 4 s); q_d(t), its
rate and the feedforward T_d(t) are Fourier series fitted to equilibria at 32 phases.

**Metrics** (``metrics``), the same for every law: tip error = ‖p_WT(t) − p_d(t)‖ (m),
its RMS and max over the run; steady-state error = mean ‖q − q_d‖/‖q_d‖ over the last 5 %
(docs/math.md); settling time = when the tip error last leaves 2 % of its initial value;
effort = RMS of ‖T‖ of the applied tensions (N); requested violation = the largest bound
violation of the tensions the law *asked for*, before any clip (N), and the clipped
fraction = the share of the law's samples whose request was clipped; compute time = the
wall time of the whole law call (median, max). The LQR has the MPC's weights, its tip
term included (:func:`lqr_weights`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

import pcs_sym
from pcs_sym.config import RobotConfig, config_from_dict
from pcs_sym.errors import ConfigError, UsageError
from pcs_sym.functions import PCSModel, build_model
from pcs_sym.input_bounds import input_bounds
from pcs_sym.simulate import Trajectory, closed_loop, simulate
from pcs_sym.statics import solve_statics

from .baselines import CableMappedPD, ClippedLQR, StrainReference, generalized_twin
from .mpc import (
    CLIP_TOL,
    ClosedLoopRun,
    MPCController,
    Plant,
    bound_excess,
    plant_method,
    run_mpc,
)
from .problem import (
    OCP,
    declare_ocp,
    linearized_state_weight,
    lqr_terminal_cost,
    tension_inputs,
)

__all__ = [
    "T_MAX",
    "SETPOINT_TENSIONS",
    "SETPOINT_FRACTION",
    "cable_limits",
    "default_tensions",
    "limits_text",
    "PAPER_GAINS",
    "SETPOINT_WEIGHTS",
    "TRACKING_WEIGHTS",
    "mpc_reference",
    "task_summary",
    "cable_actuators",
    "default_config",
    "ARM24_TENSIONS",
    "spatial_cable_actuators",
    "arm24_config",
    "perturbed_config",
    "Task",
    "setpoint_task",
    "tracking_task",
    "setpoint_ocp",
    "tracking_ocp",
    "lqr_weights",
    "run_baseline",
    "LAW_KEYS",
    "metrics",
    "compare",
]

#: Maximum cable tension (N).
T_MAX = 200.0
#: Tensions that hold the default setpoint (N): −y cable to the tip 100 N, to mid-length 50 N.
SETPOINT_TENSIONS = (0.0, 100.0, 0.0, 50.0)
#: The default setpoint of an arm that is not the planar task's (n_u ≠ 4, or T* above
#: T_max): this share of each cable's T_max (:func:`default_tensions`).
SETPOINT_FRACTION = 0.25
#: The paper's gains: a1/b2 (Kp 4, Kd 5.5) and c1's integral gain (Ki 0.5).
PAPER_GAINS = {"Kp": 4.0, "Kd": 5.5, "Ki": 0.5}


def cable_limits(model: PCSModel, t_max: float | None = None) -> np.ndarray:
    """The upper bound per input (n_u,): a cable's T_max (N) is ``t_max`` if given, else
    its ``[[actuators]]`` ``max`` where the config sets one, else :data:`T_MAX`; a joint
    motor keeps its own ``max`` (:func:`input_box`)."""
    _, hi = input_bounds(model)
    hi = np.where(np.isfinite(hi), hi, T_MAX)
    return hi if t_max is None else np.where(tension_inputs(model), float(t_max), hi)


def default_tensions(u_max: Any) -> np.ndarray:
    """The setpoint task's default T* (N) for cables of limits ``u_max`` (n_u,): the planar
    task's :data:`SETPOINT_TENSIONS` for four cables when they fit under their limits (as
    ever), otherwise :data:`SETPOINT_FRACTION` × each cable's T_max."""
    u_max = np.asarray(u_max, dtype=float).ravel()
    planar = np.asarray(SETPOINT_TENSIONS)
    if u_max.shape == planar.shape and np.all(planar <= u_max):
        return planar
    return SETPOINT_FRACTION * u_max


def cable_actuators(offset: float = 0.05, length: float = 0.8) -> list[dict[str, Any]]:
    """Two antagonistic cable pairs at ±``offset`` (y): one to the tip, one to mid-length."""
    return [
        {"kind": "cable", "offset": [0.0, offset, 0.0], "until": length},
        {"kind": "cable", "offset": [0.0, -offset, 0.0], "until": length},
        {"kind": "cable", "offset": [0.0, offset, 0.0], "until": length / 2},
        {"kind": "cable", "offset": [0.0, -offset, 0.0], "until": length / 2},
    ]


def default_config(**overrides: Any) -> RobotConfig:
    """The planar 4-section cable-driven arm in a horizontal plane (module docstring).

    Parameters
    ----------
    **overrides
        TOML-schema tables merged over the default (e.g. ``loads=[]``).

    Returns
    -------
    RobotConfig
    """
    data: dict[str, Any] = {
        "name": "planar-cable-arm",
        "rod": {"strain_modes": "planar"},
        "environment": {"gravity": [0.0, 0.0, -9.81]},
        "actuators": cable_actuators(),
    }
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    return pcs_sym.octopus_arm(**data)


#: Tensions whose equilibrium is the 24-strain arm's setpoint (N), in the order of
#: :func:`spatial_cable_actuators`: −y to the tip 100, +z to the tip 60, −y to mid-length
#: 50, +z to mid-length 30 (the arm bent about both axes, tip ≈ 0.1 m from its start).
ARM24_TENSIONS = (0.0, 100.0, 60.0, 0.0, 0.0, 50.0, 30.0, 0.0)


def spatial_cable_actuators(offset: float = 0.05, length: float = 0.8) -> list[dict[str, Any]]:
    """Eight cables at ``offset``: the pairs ±y, ±z to the tip, then the same to mid-length.

    One antagonistic pair per bending plane and half of the arm, as :func:`cable_actuators`
    has in its one plane; torsion, shear and stretch have no input of their own.
    """
    sides = ([0.0, offset, 0.0], [0.0, -offset, 0.0], [0.0, 0.0, offset], [0.0, 0.0, -offset])
    return [
        {"kind": "cable", "offset": list(side), "until": until}
        for until in (length, length / 2)
        for side in sides
    ]


def arm24_config() -> RobotConfig:
    """The paper's arm with all six strain modes (n = 24) and eight cables, hanging.

    ``examples/arm24_cables.toml``: :func:`spatial_cable_actuators`, the paper's 10 N tip
    load, gravity along the arm's axis (+x): the 50 kg arm hangs from its base, carried
    by its stretch, so the cables (T ≤ :data:`T_MAX`) need not hold its weight.
    """
    return pcs_sym.octopus_arm(
        name="arm24_cables",
        environment={"gravity": [9.81, 0.0, 0.0]},
        actuators=spatial_cable_actuators(),
    )


def perturbed_config(cfg: RobotConfig, stiffness_error: float) -> RobotConfig:
    """The same arm with Young's modulus (so every stiffness, bending to shear) × (1 + error),
    in ``[rod]`` and in every ``[[rod.segments]]`` (each its own modulus)."""
    if not stiffness_error:
        return cfg
    factor = 1.0 + float(stiffness_error)
    data = cfg.to_dict()
    rod = data["rod"]
    rod["youngs_modulus"] = rod["youngs_modulus"] * factor
    for seg in rod.get("segments", []):
        seg["youngs_modulus"] = seg["youngs_modulus"] * factor
    return config_from_dict(data)


@dataclass
class Task:
    """A control task: initial state, references for the MPC and for the strain-space laws."""

    name: str
    description: str
    model: PCSModel
    x0: np.ndarray
    duration: float
    q_lin: np.ndarray
    u_lin: np.ndarray
    strain_reference: StrainReference
    tip_reference: Any  # t ↦ p_d(t) (3,)
    u_max: np.ndarray
    extras: dict[str, Any] = field(default_factory=dict)
    #: the inputs' lower bounds (None: 0, tensions); a joint motor's from its ``min``
    u_min: np.ndarray | None = None
    #: the task's point (:class:`pcs_sym.body_point.BodyPoint`; None: the ``[rod]``'s tip)
    point: Any = None

    @property
    def point_pose(self) -> Any:
        """g_WP(q) of the task's point (the ``[rod]``'s tip unless ``point``)."""
        return task_pose(self.model, self.point)

    @property
    def lower(self) -> np.ndarray:
        """The inputs' lower bounds (n_u,)."""
        return np.zeros(self.model.n_u) if self.u_min is None else self.u_min

    def p_d(self, t: np.ndarray) -> np.ndarray:
        """Desired tip positions at times t, (len(t), 3)."""
        return np.array([self.tip_reference(float(s)) for s in np.atleast_1d(t)])

    def q_d(self, t: np.ndarray) -> np.ndarray:
        """Desired strains at times t, (len(t), n)."""
        return np.array([self.strain_reference(float(s))[0] for s in np.atleast_1d(t)])


def _statics(model: PCSModel, T: np.ndarray, q0: Any = None) -> Any:
    """The equilibrium under tensions T (constrained statics on a closed chain)."""
    st = solve_statics(model, u=np.asarray(T, dtype=float), q0=q0)
    if not st.converged:
        raise RuntimeError(f"statics did not converge for tensions {T}: {st.message}")
    return st


def _equilibrium(model: PCSModel, T: np.ndarray, q0: Any = None) -> np.ndarray:
    return _statics(model, T, q0).q


def limits_text(u_max: np.ndarray) -> str:
    """T_max for messages: one number if every cable has it, else the list."""
    u_max = np.asarray(u_max, dtype=float).ravel()
    if u_max.size == 0:
        return "-"  # no cables: joint motors only
    return f"{u_max[0]:g}" if np.all(u_max == u_max[0]) else str(u_max.tolist())


def input_box(model: PCSModel, u_max: Any) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of the inputs: tensions in [0, ``u_max``] (one T_max or one per
    input), joint motors (and any other input) within their ``[[actuators]]`` min/max."""
    lo, hi = input_bounds(model)
    pulls = tension_inputs(model)
    u_max = np.broadcast_to(np.asarray(u_max, dtype=float), (model.n_u,))
    return np.where(pulls, 0.0, lo), np.where(pulls, u_max, hi)


def setpoint_task(
    model: PCSModel,
    tensions: Any = SETPOINT_TENSIONS,
    *,
    u_max: Any = T_MAX,
    duration: float = 5.0,
    point: Any = None,
) -> Task:
    """Reach the strains that ``tensions`` hold under the tip load, from rest at T = 0.

    On a closed chain both equilibria are the constrained statics' (the multipliers in
    ``extras["lambda_star"]``), so the setpoint lies on the constraint manifold.

    Parameters
    ----------
    model : PCSModel
        The controller's (nominal) cable-driven model.
    tensions : array_like
        T* (N), within [0, u_max] (a joint motor's torque or force within its min/max,
        :func:`input_box`); the setpoint is its equilibrium.
    u_max : float or array_like
        T_max (N), one for all cables or one per input (a joint motor's entry is unused).
    duration : float
        Run length (s).
    point : pcs_sym.body_point.BodyPoint, optional
        The point whose position the task weighs and its metrics measure (any body's:
        :func:`pcs_sym.body_point.body_point`); default the ``[rod]``'s tip.

    Returns
    -------
    Task
    """
    T_star = np.asarray(tensions, dtype=float).reshape(model.n_u)
    lo, hi = input_box(model, u_max)
    if np.any(T_star < lo) or np.any(T_star > hi):
        raise UsageError(
            f"tensions: expected values in [0, {limits_text(hi[tension_inputs(model)])}] N "
            f"(joint motors within their min/max: {lo.tolist()} to {hi.tolist()}), got {T_star}"
        )
    q_free = _equilibrium(model, np.zeros(model.n_u))
    st = _statics(model, T_star)
    q_star = st.q
    p_star = np.asarray(task_pose(model, point)(q_star))[:3, 3]
    return Task(
        name="setpoint",
        description=(
            f"setpoint under the tip load: from rest at T = 0 to the equilibrium of "
            f"T* = {T_star.tolist()} N ({_point_name(point)} {np.round(p_star, 3).tolist()} m)"
        ),
        model=model,
        x0=np.concatenate([q_free, np.zeros(model.n)]),
        duration=float(duration),
        q_lin=q_star,
        u_lin=T_star,
        strain_reference=StrainReference.setpoint(q_star, T_star),
        tip_reference=lambda t: p_star,
        u_max=hi,
        extras={
            "T_star": T_star,
            "p_star": p_star,
            "q_star": q_star,
            "lambda_star": st.constraint_forces,
        },
        u_min=lo,
        point=point,
    )


def task_pose(model: PCSModel, point: Any = None) -> Any:
    """g_WP(q) of ``point`` (:func:`pcs_sym.body_point.body_point_pose`), or the ``[rod]``'s
    tip pose when None."""
    if point is None:
        return model.tip_pose
    from pcs_sym.body_point import body_point_pose

    return body_point_pose(model, point)


def _point_name(point: Any) -> str:
    if point is None:
        return "tip"
    at = "" if point.at is None else f" at {point.at:g} m"
    offset = "" if not any(point.point) else f" + {list(point.point)} m"
    return f"{point.body}{at}{offset}"


def _fourier_fit(t: np.ndarray, Y: np.ndarray, omega: float, harmonics: int):
    """Least-squares Fourier coefficients (c0, cos (H, m), sin (H, m)) of samples Y (len t, m)."""
    cols = [np.ones_like(t)]
    for k in range(1, harmonics + 1):
        cols += [np.cos(k * omega * t), np.sin(k * omega * t)]
    A = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(A, Y, rcond=None)
    return coef[0], coef[1::2], coef[2::2]


def tracking_task(
    model: PCSModel,
    *,
    period: float = 4.0,
    u_max: Any = T_MAX,
    duration: float = 8.0,
    phases: int = 32,
    harmonics: int = 5,
    point: Any = None,
) -> Task:
    """Follow the tip curve of a periodic tension sweep (module docstring).

    The sweep: T_d(t) = (0, 60 + 45 sin ωt, 0, 30 + 25 cos ωt) N, ω = 2π/period; q_d(t) is
    its quasi-static equilibrium (Fourier series of ``harmonics`` harmonics fitted to
    ``phases`` equilibria), p_d(t) its tip. The run starts at rest on q_d(0).

    Parameters
    ----------
    model : PCSModel
    period : float
        Period of the sweep (s).
    u_max : float or array_like
        T_max (N), one for all cables or one per cable.
    duration : float
        Run length (s).
    point : pcs_sym.body_point.BodyPoint, optional
        The point that follows the curve (default the ``[rod]``'s tip), as for
        :func:`setpoint_task`.

    Returns
    -------
    Task
    """
    if model.n_u != 4:
        raise ConfigError(f"actuators: the tracking task sweeps 4 cables, got {model.n_u}")
    omega = 2 * np.pi / period
    ts = np.arange(phases) * period / phases

    def T_of(t: Any) -> np.ndarray:
        return np.array(
            [0.0, 60.0 + 45.0 * np.sin(omega * t), 0.0, 30.0 + 25.0 * np.cos(omega * t)]
        )

    qs, q_prev = [], None
    for t in ts:
        q_prev = _equilibrium(model, T_of(t), q0=q_prev)
        qs.append(q_prev)
    Q = np.array(qs)
    q0c, qc, qsn = _fourier_fit(ts, Q, omega, harmonics)
    U = np.array([T_of(t) for t in ts])
    u0c, uc, usn = _fourier_fit(ts, U, omega, harmonics)
    ref = StrainReference(q0c, u0c, omega, qc, qsn, uc, usn)
    fit_error = float(np.max(np.abs(np.array([ref(t)[0] for t in ts]) - Q)))
    tip = task_pose(model, point)

    def p_d(t: float) -> np.ndarray:
        return np.asarray(tip(ref(t)[0]))[:3, 3]

    q_start = ref(0.0)[0]
    return Task(
        name="tracking",
        description=(
            f"tip tracking under the tip load: the tip curve of the tension sweep "
            f"T_d(t) = (0, 60 + 45 sin ωt, 0, 30 + 25 cos ωt) N, period {period:g} s"
        ),
        model=model,
        x0=np.concatenate([q_start, np.zeros(model.n)]),
        duration=float(duration),
        q_lin=_equilibrium(model, u0c, q0=q0c),
        u_lin=u0c,
        strain_reference=ref,
        tip_reference=p_d,
        u_max=np.broadcast_to(np.asarray(u_max, dtype=float), (model.n_u,)).copy(),
        extras={"period": period, "fourier_fit_error": fit_error},
        point=point,
    )


#: MPC weights: strain error, strain rate, tip error (per m²), tension (per N²).
SETPOINT_WEIGHTS = {"Q_q": 10.0, "Q_dq": 0.1, "W_tip": 0.0, "R": 1e-5}
TRACKING_WEIGHTS = {"Q_q": 1.0, "Q_dq": 0.1, "W_tip": 1e3, "R": 1e-5}


def _ocp(task: Task, weights: dict[str, Any], horizon: int, sample_time: float) -> OCP:
    problem = declare_ocp(
        task.model,
        horizon=horizon,
        sample_time=sample_time,
        u_min=task.lower,
        u_max=task.u_max,
        point_pose=None if task.point is None else task.point_pose,
        **weights,
    )
    return problem.with_terminal_cost(lqr_terminal_cost(problem, task.q_lin, task.u_lin))


def setpoint_ocp(task: Task, *, horizon: int = 10, sample_time: float = 0.1) -> OCP:
    """The MPC problem of a setpoint task: strain error, rates and tension effort, LQR tail."""
    return _ocp(task, SETPOINT_WEIGHTS, horizon, sample_time)


def tracking_ocp(task: Task, *, horizon: int = 10, sample_time: float = 0.1) -> OCP:
    """The MPC problem of a tracking task: mostly tip-position error, LQR tail."""
    return _ocp(task, TRACKING_WEIGHTS, horizon, sample_time)


def mpc_reference(task: Task, problem: OCP):
    """t ↦ stage reference (q_d(t), p_d(t), T_d(t)) for the MPC."""

    def ref(t: float) -> np.ndarray:
        q_d, _, u_d = task.strain_reference(t)
        return problem.reference(q_d, task.tip_reference(t), u_d)

    return ref


def lqr_weights(problem: OCP, q_lin: Any) -> tuple[np.ndarray, np.ndarray]:
    """The LQR baseline's (Q, R): the MPC's stage weights, tip term included.

    Q = :func:`ocp.problem.linearized_state_weight` (Q_q + J_pᵀ W_tip J_p at q_lin, Q_dq),
    R = the MPC's R — the weighting the MPC's terminal cost uses too.
    """
    return linearized_state_weight(problem, q_lin), problem.R.copy()


def run_baseline(
    task: Task,
    law: str,
    *,
    problem: OCP,
    plant_model: PCSModel | None = None,
    twin: PCSModel | None = None,
    dt_out: float = 0.02,
) -> tuple[Trajectory, Any]:
    """Simulate "PD", "PID" or "LQR" on the task in continuous time (:func:`pcs_sym.simulate`).

    Afterwards, on the output samples, the law is evaluated again to record the tensions it
    asked for before the clip (``traj.extras["requested"]``) and the wall time of each
    whole call of the law (``traj.extras["call_times_s"]``: the closed loop's ``u(t, x)``
    Function called from Python with NumPy in and out, as a sampled implementation would).

    Parameters
    ----------
    task : Task
    law : str
        "PD" (paper gains Kp 4, Kd 5.5), "PID" (+ Ki 0.5) or "LQR".
    problem : OCP
        The MPC's problem: the LQR takes its weights (:func:`lqr_weights`).
    plant_model : PCSModel, optional
        The true arm (default: the task's model).
    twin : PCSModel, optional
        The generalized twin of the task's model (built if not given).
    dt_out : float
        Output period (s).

    Returns
    -------
    Trajectory, controller
    """
    model = task.model
    plant_model = model if plant_model is None else plant_model
    if law in ("PD", "PID"):
        twin = generalized_twin(model) if twin is None else twin
        ctrl: Any = CableMappedPD(
            model,
            twin,
            Kp=PAPER_GAINS["Kp"],
            Kd=PAPER_GAINS["Kd"],
            Ki=PAPER_GAINS["Ki"] if law == "PID" else 0.0,
            reference=task.strain_reference,
            u_min=task.lower,
            u_max=task.u_max,
        )
    elif law == "LQR":
        Q, R = lqr_weights(problem, task.q_lin)
        ctrl = ClippedLQR(
            model,
            task.q_lin,
            Q=Q,
            R=R,
            reference=task.strain_reference,
            u_min=task.lower,
            u_max=task.u_max,
        )
    else:
        raise UsageError(f"law: expected PD, PID or LQR, got {law!r}")
    x0 = np.concatenate([task.x0, np.zeros(ctrl.n_z)])
    loop = closed_loop(plant_model, ctrl)
    method = plant_method(plant_model)
    traj = simulate(loop, task.duration, x0, method=method, rtol=1e-6, atol=1e-8, dt_out=dt_out)
    # The requested (unclipped) tensions on the output samples.
    n, n_z = model.n, ctrl.n_z
    ts, xs = ca.SX.sym("t"), ca.SX.sym("x", 2 * n + n_z)
    req = ca.Function(
        "requested", [ts, xs], [ctrl.requested(ts, xs[:n], xs[n : 2 * n], xs[2 * n :])]
    )
    X = traj.x
    traj.extras["requested"] = np.asarray(req.map(len(traj.t))(traj.t[None, :], X.T)).T
    # The wall time of each whole call of the law.
    law_fn = loop.u
    k = max(1, len(traj.t) // 50)
    times = []
    for t, x in zip(traj.t[::k], X[::k], strict=True):
        start = time.perf_counter()
        np.asarray(law_fn(t, x))
        times.append(time.perf_counter() - start)
    traj.extras["call_times_s"] = np.asarray(times)
    return traj, ctrl


def _settling_time(t: np.ndarray, err: np.ndarray, fraction: float = 0.02) -> float:
    band = fraction * err[0]
    outside = np.nonzero(err > band)[0]
    if not len(outside):
        return 0.0
    if outside[-1] == len(err) - 1:
        return float("inf")
    return float(t[outside[-1] + 1])


#: The keys of one law's entry in ``pcs-sym mpc``'s ``laws`` object.
LAW_KEYS = (
    "tip_error_rms_m",
    "tip_error_max_m",
    "steady_state_error",
    "effort_rms_N",
    "requested_violation_N",
    "clipped_fraction",
    "compute_ms",
)


def metrics(task: Task, run: ClosedLoopRun | Trajectory) -> dict[str, Any]:
    """The comparison's measures, the same for every law (module docstring).

    Parameters
    ----------
    task : Task
    run : ClosedLoopRun or Trajectory
        A sampled-data MPC run, or a continuous-time baseline from :func:`run_baseline`.

    Returns
    -------
    dict
        :data:`LAW_KEYS` — ``tip_error_rms_m``, ``tip_error_max_m``, ``steady_state_error``
        (relative), ``effort_rms_N`` (of the applied tensions), ``requested_violation_N``
        (largest bound violation of the tensions the law asked for, before the clip),
        ``clipped_fraction`` (of the law's samples: control steps, or output samples of a
        continuous law, whose request was clipped), ``compute_ms`` {median, max} (wall time
        of the whole law call) — and ``settling_time_s``, ``final_tip_error_m``,
        ``failed_steps``, ``delay_s``, ``success``, and ``constraint_violation_max``
        (largest |Φ| of a closed chain over the run's samples, m or rad; None without
        ``[[constraints]]``).
    """
    t = run.t
    tips = run.tip_position
    if task.point is not None:  # the task's point, not the [rod]'s tip
        tips = np.asarray(task.point_pose.map(len(t))(run.q.T))[:3, 3::4].T
    err = np.linalg.norm(tips - task.p_d(t), axis=1)
    q_d = task.q_d(t)
    k0 = int(np.floor(0.95 * (len(t) - 1)))
    rel = np.linalg.norm(run.q[k0:] - q_d[k0:], axis=1) / np.linalg.norm(q_d[k0:], axis=1)
    u = run.u
    out: dict[str, Any] = {
        "tip_error_rms_m": float(np.sqrt(np.mean(err**2))),
        "tip_error_max_m": float(np.max(err)),
        "final_tip_error_m": float(err[-1]),
        "steady_state_error": float(np.mean(rel)),
        "settling_time_s": _settling_time(t, err),
        "effort_rms_N": float(np.sqrt(np.mean(np.sum(u**2, axis=1)))),
        "success": bool(run.success),
    }
    lo, hi = task.lower, task.u_max
    if isinstance(run, ClosedLoopRun):
        out["requested_violation_N"] = run.requested_violation
        out["clipped_fraction"] = run.clipped_fraction
        out["compute_ms"] = run.compute_time_ms
        out["failed_steps"] = run.failed_steps
        out["delay_s"] = float(run.extras.get("delay_s", 0.0))
        out["constraint_violation_max"] = run.extras.get("constraint_violation_max")
    else:
        excess = bound_excess(run.extras["requested"], lo, hi)
        out["requested_violation_N"] = float(np.max(excess, initial=0.0))
        out["clipped_fraction"] = float(np.mean(excess > CLIP_TOL))
        calls = 1e3 * np.asarray(run.extras["call_times_s"])
        out["compute_ms"] = {"median": float(np.median(calls)), "max": float(np.max(calls))}
        out["failed_steps"] = 0
        out["delay_s"] = 0.0
        drift = run.extras.get("constraint_drift")  # simulate's max |Φ| over the samples
        out["constraint_violation_max"] = None if drift is None else float(drift)
    return out


def compare(
    task: Task,
    problem: OCP,
    *,
    laws: tuple[str, ...] = ("MPC", "PD", "PID", "LQR"),
    stiffness_error: float = 0.0,
    solver: str = "rti",
    method: str = "collocation",
    degree: int = 2,
    elements: int = 1,
    qpsol: str | None = None,
    delay: bool = False,
    outputs_per_sample: int = 5,
    progress: bool = False,
    compiled: bool | str = False,
) -> dict[str, dict[str, Any]]:
    """Run the laws on the task and return their metrics (and runs under key "run").

    Every law runs on the same plant (the task's model, or the perturbed one), from the
    same state, against the same references; the LQR has the MPC's weights.

    Parameters
    ----------
    task : Task
    problem : OCP
        The MPC's problem (its sample time fixes the MPC rate, its weights the LQR's).
    laws : tuple of str
        Any of "MPC", "PD", "PID", "LQR".
    stiffness_error : float
        Plant Young's modulus × (1 + error); the controllers keep the nominal model.
    solver, method, degree, elements, qpsol : str, int
        MPC options (:class:`MPCController`).
    delay : bool
        Computation delay of the sampled law: the MPC's input is applied one sample late
        (and the MPC plans from its prediction of the next sample). The baselines run in
        continuous time either way (their delay, a call of ≈ 0.1 ms, is not modelled).
    outputs_per_sample : int
        Plant samples per MPC period (the baselines use the same output grid).
    compiled : bool or "auto"
        The step solver's functions as generated C (:class:`MPCController`): the RTI's
        linearization, or IPOPT's and fatrop's NLP library.

    Returns
    -------
    dict
        law → metrics (:func:`metrics`) plus "run" (the trajectory) and "wall_time_s".
    """
    model = task.model
    plant_model = (
        build_model(perturbed_config(model.config, stiffness_error)) if stiffness_error else model
    )
    dt_out = problem.sample_time / outputs_per_sample
    results: dict[str, dict[str, Any]] = {}
    twin = None
    for law in laws:
        start = time.perf_counter()
        if law == "MPC":
            ctrl = MPCController(
                problem,
                method=method,
                solver=solver,
                degree=degree,
                elements=elements,
                qpsol=qpsol,
                reference=mpc_reference(task, problem),
                delay=delay,
                compiled=compiled,
            )
            run: Any = run_mpc(
                ctrl,
                Plant(plant_model, rtol=1e-6, atol=1e-8),
                task.x0,
                task.duration,
                outputs_per_sample=outputs_per_sample,
                progress=progress,
            )
        else:
            if law in ("PD", "PID") and twin is None:
                twin = generalized_twin(model)
            run, _ = run_baseline(
                task, law, problem=problem, plant_model=plant_model, twin=twin, dt_out=dt_out
            )
        entry = metrics(task, run)
        entry["wall_time_s"] = time.perf_counter() - start
        entry["run"] = run
        results[law] = entry
    return results


def task_summary(task: Task) -> dict[str, Any]:
    """A JSON-friendly description of a task."""
    return {
        "name": task.name,
        "description": task.description,
        "duration_s": task.duration,
        "T_max_N": float(np.max(task.u_max[tension_inputs(task.model)], initial=0.0)),
        "T_max_per_cable_N": task.u_max.tolist(),
        "arm": task.model.config.name,
        "n": task.model.n,
        "n_u": task.model.n_u,
        "point": None
        if task.point is None
        else {"body": task.point.body, "at": task.point.at, "point": list(task.point.point)},
    }
