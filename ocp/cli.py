"""`pcs-sym mpc`: nonlinear MPC of the cable-driven arm against the paper's PD and PID and an
LQR with the MPC's weights, on one task, all on the same plant.

Registered by ``pcs_sym.cli`` (``register``). ``--task setpoint`` (default):
:func:`ocp.tasks.setpoint_task` on :func:`ocp.tasks.default_config` (planar 4-section arm,
four cables, 10 N tip load, horizontal plane); ``--task tracking``:
:func:`ocp.tasks.tracking_task`. ``--config`` replaces the arm (it must be cable-driven),
``--tensions`` the setpoint; ``--delay`` applies each MPC input one sample late.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

__all__ = ["register", "cmd_mpc"]


def register(sub: Any, common: Any) -> dict[str, Any]:
    """Add the ``mpc`` command to the ``pcs-sym`` parser."""
    p = sub.add_parser(
        "mpc",
        parents=[common],
        help="nonlinear MPC of the cable-driven arm vs the paper's clipped PD",
    )
    p.add_argument("--task", default="setpoint", help="setpoint (default) or tracking (tip curve)")
    p.add_argument(
        "--time", type=float, default=None, help="run length, s (setpoint 5, tracking 8)"
    )
    p.add_argument("--sample-time", type=float, default=0.1, help="MPC sample time, s")
    p.add_argument("--horizon", type=int, default=10, help="MPC horizon (intervals)")
    p.add_argument("--solver", default="rti", help="rti (real-time iteration), ipopt or fatrop")
    p.add_argument(
        "--qpsol",
        default=None,
        help="QP solver of the real-time iteration: daqp (default) or qpoases",
    )
    p.add_argument(
        "--delay",
        action="store_true",
        help="computation delay: apply each MPC input one sample late (the MPC predicts ahead)",
    )
    p.add_argument("--method", default="collocation", help="collocation or multiple_shooting")
    p.add_argument("--degree", type=int, default=2, help="collocation points per interval")
    p.add_argument("--t-max", type=float, default=None, help="maximum cable tension, N")
    p.add_argument(
        "--tensions",
        type=float,
        nargs="+",
        default=None,
        help="inputs holding the setpoint: tensions, N (a joint motor: N m or N)",
    )
    p.add_argument(
        "--mismatch",
        type=float,
        default=0.0,
        help="plant stiffness error (e.g. 0.1: the real arm is 10 %% stiffer)",
    )
    p.add_argument(
        "--no-codegen",
        action="store_true",
        help="evaluate the RTI's linearization in CasADi's VM, not as generated C",
    )
    p.add_argument(
        "--compiled",
        action="store_true",
        help="the step solver's functions as generated C, and fail if that is impossible: "
        "IPOPT's and fatrop's NLP library (compiled once, cached); the RTI's linearization "
        "(its default when a compiler is there)",
    )
    p.add_argument("--progress", action="store_true", help="show progress on stderr")
    from pcs_sym.cli.reach import add_point_options

    add_point_options(p)  # the task's point: any body's (default the [rod]'s tip)
    p.add_argument(
        "--target",
        nargs=3,
        type=float,
        default=None,
        metavar=("X", "Y", "Z"),
        help="setpoint as a world position of the task's point, m: its inputs by inverse "
        "statics (as reach), instead of --tensions",
    )
    return {"mpc": cmd_mpc}


TASKS = ("setpoint", "tracking")
LAWS = ("MPC", "PD", "PID", "LQR")


def cmd_mpc(args: Any) -> dict[str, Any]:
    """Run the MPC and the clipped PD on the setpoint task; the contract's keys and more."""
    from pcs_sym.body_point import body_point
    from pcs_sym.config import load_config
    from pcs_sym.errors import CodegenError, UsageError
    from pcs_sym.functions import build_model

    from . import tasks
    from .backends import BACKENDS
    from .compiled import compiler_available
    from .problem import input_kind
    from .solve import available_solvers, check_qpsol
    from .transcription import METHODS

    if args.task not in TASKS:
        raise UsageError(f"--task: expected one of {', '.join(TASKS)}, got {args.task!r}")
    if args.time is None:
        args.time = 5.0 if args.task == "setpoint" else 8.0
    backend = BACKENDS.get(args.solver)
    if args.qpsol is not None:
        if backend is None or not backend.uses_qp:
            raise UsageError("--qpsol: only the real-time iteration (--solver rti) uses a QP")
        check_qpsol(args.qpsol)  # a one-line UsageError for a solver that cannot run
    if args.task == "tracking" and args.tensions is not None:
        raise UsageError("--tensions: only the setpoint task has a setpoint")
    if args.target is not None:
        if args.task == "tracking":
            raise UsageError("--target: only the setpoint task has a setpoint")
        if args.tensions is not None:
            raise UsageError("--target: give either --target or --tensions, not both")
        if not np.all(np.isfinite(args.target)):
            raise UsageError(f"--target: expected 3 finite numbers (m), got {args.target}")
    if not (np.isfinite(args.time) and args.time > 0):
        raise UsageError(f"--time: expected a positive duration (s), got {args.time}")
    if not (np.isfinite(args.sample_time) and 0 < args.sample_time <= args.time):
        raise UsageError(
            f"--sample-time: expected a period in (0, --time] (s), got {args.sample_time}"
        )
    if args.horizon < 1:
        raise UsageError(f"--horizon: expected a positive integer, got {args.horizon}")
    if args.solver not in available_solvers():
        raise UsageError(
            f"--solver: expected one of {', '.join(available_solvers())}, got {args.solver!r}"
        )
    if args.method not in METHODS:
        raise UsageError(f"--method: expected one of {', '.join(METHODS)}, got {args.method!r}")
    if not 1 <= args.degree <= 9:
        raise UsageError(f"--degree: expected an integer in 1…9, got {args.degree}")
    if not (np.isfinite(args.mismatch) and args.mismatch > -1):
        raise UsageError(f"--mismatch: expected a stiffness error > -1, got {args.mismatch}")
    if args.t_max is not None and not (np.isfinite(args.t_max) and args.t_max > 0):
        raise UsageError(f"--t-max: expected a positive tension (N), got {args.t_max}")

    if args.compiled and args.no_codegen:
        raise UsageError("--compiled: contradicts --no-codegen")
    if args.compiled and not compiler_available():
        raise CodegenError(
            "--compiled: no C compiler (gcc) on PATH; install one, or drop --compiled "
            "to evaluate the solver's functions in CasADi's VM"
        )
    # the RTI's linearization as generated C (cached) unless asked not to or no compiler;
    # IPOPT's and fatrop's NLP library when asked for (its first compile takes minutes)
    backend = BACKENDS[args.solver]  # available, so registered
    if backend.compile_by_default:
        # asked for: compile or fail; by default: "auto" skips a library too large to build
        compiled: bool | str = args.compiled or (
            "auto" if not args.no_codegen and compiler_available() else False
        )
    else:
        compiled = bool(args.compiled)
    start = time.perf_counter()
    cfg = load_config(args.config) if args.config else tasks.default_config()
    model = build_model(cfg)
    kind = input_kind(model)  # a ConfigError naming `actuators` (exit 2) if mixed or none
    if kind not in ("cable", "joint"):
        raise UsageError(
            f"--config: the mpc task needs cable, tendon or joint-motor actuators, got {kind!r}"
        )
    named = args.body is not None or args.at is not None or args.point is not None
    point = body_point(model, args.body, args.at, args.point) if named else None
    t_max = tasks.cable_limits(model, args.t_max)  # per input: --t-max, the config's, 200 N
    if args.task == "tracking":
        if model.n_u != 4:
            raise UsageError(f"--config: the tracking task sweeps 4 cables, got {model.n_u}")
        try:
            task = tasks.tracking_task(model, u_max=t_max, duration=args.time, point=point)
        except RuntimeError as exc:
            raise UsageError(f"--config: no equilibrium along the sweep ({exc})") from None
        problem = tasks.tracking_ocp(task, horizon=args.horizon, sample_time=args.sample_time)
    else:
        if args.target is not None:
            tensions = _target_inputs(model, args.target, point)
        else:
            tensions = _setpoint_tensions(args.tensions, model, t_max)
        try:
            task = tasks.setpoint_task(
                model, tensions, u_max=t_max, duration=args.time, point=point
            )
        except RuntimeError as exc:
            raise UsageError(f"--tensions: no equilibrium found ({exc})") from None
        problem = tasks.setpoint_ocp(task, horizon=args.horizon, sample_time=args.sample_time)
    res = tasks.compare(
        task,
        problem,
        laws=LAWS,
        stiffness_error=args.mismatch,
        solver=args.solver,
        method=args.method,
        degree=args.degree,
        qpsol=args.qpsol,
        delay=args.delay,
        progress=args.progress and not args.json,
        compiled=compiled,
    )
    mpc, pd = res["MPC"], res["PD"]
    chain_keys = ("final_tip_error_m", "constraint_violation_max")
    run = mpc["run"]
    planned = run.requested_inputs
    at_upper = int(np.sum(np.any(planned >= task.u_max - 1e-6, axis=1)))
    at_lower = int(np.sum(np.any(planned <= task.lower + 1e-6, axis=1)))
    solve_ms = mpc["compute_ms"]
    sample_ms = 1e3 * args.sample_time
    laws = {
        law.lower(): {
            **{key: res[law][key] for key in tasks.LAW_KEYS},
            "settling_time_s": res[law]["settling_time_s"],
            "delay_s": res[law]["delay_s"],
            "failed_steps": res[law]["failed_steps"],
            **{key: res[law][key] for key in chain_keys},
        }
        for law in LAWS
    }
    # Median per-step time of each part of a real-time iteration (ms).
    breakdown = {
        key: 1e3 * float(np.median([s.extras.get(f"{key}_s", np.nan) for s in run.steps]))
        for key in ("jacobians", "to_numpy", "elimination", "condensing", "qp", "expansion")
        if run.steps and f"{key}_s" in run.steps[0].extras
    }
    return {
        "solve_time_ms": solve_ms,
        "solve_time_definition": "wall time of the whole MPC law call per step (ms)",
        "sample_time_ms": sample_ms,
        "constraint_violation": mpc["requested_violation_N"],
        "tracking_error": mpc["tip_error_rms_m"],
        "pd_tracking_error": pd["tip_error_rms_m"],
        "real_time": bool(solve_ms["max"] < sample_ms),
        "tracking_error_definition": "RMS over the run of the world tip-position error (m)",
        "steady_state_error": mpc["steady_state_error"],
        "pd_steady_state_error": pd["steady_state_error"],
        "settling_time_s": mpc["settling_time_s"],
        "pd_settling_time_s": pd["settling_time_s"],
        "final_tip_error_m": mpc["final_tip_error_m"],
        "constraint_violation_max": mpc["constraint_violation_max"],
        "constraint_violation_max_definition": (
            "largest |Φ| (m, rad) of the closed chains' equations over the closed loop's "
            "plant samples; null without [[constraints]]"
        ),
        "effort_rms_N": mpc["effort_rms_N"],
        "pd_effort_rms_N": pd["effort_rms_N"],
        "pd_constraint_violation": pd["requested_violation_N"],
        "laws": laws,
        "laws_definition": (
            "same plant, task and references for every law; LQR with the MPC's weights "
            "(tip term included); requested_violation_N: largest bound violation of the "
            "tensions asked for before the clip; clipped_fraction: share of control steps "
            "(MPC) or output samples (continuous-time laws) clipped; compute_ms: wall time "
            "of the whole law call; delay_s: input delay (PD, PID, LQR run in continuous "
            "time, undelayed)"
        ),
        "delay": bool(args.delay),
        "rti_step_breakdown_ms": breakdown,
        "rti_compiled": bool(run.extras["compiled"]) and backend.uses_qp,
        "nlp_compiled": bool(run.extras["compiled"]) and not backend.uses_qp,
        "compile": _compile_summary(run.extras.get("compile_facts")),
        "failed_steps": mpc["failed_steps"],
        "steps": len(run.steps),
        "steps_at_bounds": {"T_max": at_upper, "zero": at_lower},
        "statuses": run.statuses,
        "initial_solve": {
            "status": run.extras["initial_status"],
            "time_s": run.extras["initial_solve_time_s"],
            "iterations": run.extras["initial_iterations"],
        },
        "solver": args.solver,
        "qpsol": run.extras.get("qpsol"),
        "method": args.method,
        "horizon": args.horizon,
        "degree": args.degree,
        "stiffness_error": args.mismatch,
        "pd_law": "paper's gravity-compensated PD (Kp 4, Kd 5.5, paper reading), "
        "least squares onto B(q), clipped to [0, T_max], continuous time",
        "task": tasks.task_summary(task),
        "success": bool(all(res[law]["success"] for law in LAWS)),
        "wall_time_s": time.perf_counter() - start,
    }


def _setpoint_tensions(values: Any, model: Any, t_max: np.ndarray) -> np.ndarray:
    """``--tensions`` (default :func:`ocp.tasks.default_tensions`), checked against the
    inputs' box: the cables' limits ``t_max`` (n_u,), the joint motors' min/max."""
    from pcs_sym.errors import UsageError

    from . import tasks
    from .problem import tension_inputs

    n_u, pulls = len(t_max), tension_inputs(model)
    tensions = tasks.default_tensions(t_max) if values is None else np.asarray(values, float)
    if tensions.shape != (n_u,):
        raise UsageError(f"--tensions: expected {n_u} values, got {tensions.size}")
    lo, hi = tasks.input_box(model, t_max)  # joint motors: their own min/max
    if np.any(tensions < lo) or np.any(tensions > hi):
        raise UsageError(
            f"--tensions: expected values in [0, {tasks.limits_text(t_max[pulls])}] N (joint "
            f"motors within their min/max: from {lo.tolist()} to {hi.tolist()})"
        )
    return tensions


def _target_inputs(model: Any, target: Any, point: Any) -> np.ndarray:
    """The inputs (within the config's bounds) whose equilibrium puts the task's point at
    ``target`` (:func:`pcs_sym.inverse_statics`), or a UsageError when none does."""
    from pcs_sym.errors import UsageError
    from pcs_sym.inverse_statics import inverse_statics

    where = {} if point is None else {"body": point.body, "at": point.at, "point": point.point}
    res = inverse_statics(model, np.asarray(target, dtype=float), **where)
    if res.reachable is not True:
        raise UsageError(
            f"--target: {list(target)} m is not reachable within the inputs' bounds "
            f"(the nearest equilibrium is {res.tip_error:.3g} m away: {res.message})"
        )
    return np.asarray(res.u, dtype=float)


def _compile_summary(facts: dict[str, Any] | None) -> dict[str, Any] | None:
    """The build facts of the step solver's compiled library (None: not compiled)."""
    if not facts:
        return None
    keys: tuple[str, ...] = ("cached", "rebuilt", "generate_s", "compile_s", "source_bytes")
    keys += ("flags", "library", "skipped")
    return {k: facts[k] for k in keys if k in facts}
