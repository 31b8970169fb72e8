"""`pcs-sym mpc`: nonlinear MPC of the cable-driven arm against the paper's PD, on one task.

Registered by ``pcs_sym.cli`` (``register``). The default task is
:func:`ocp.tasks.setpoint_task` on :func:`ocp.tasks.default_config` (planar 4-section arm,
four cables, 10 N tip load, horizontal plane); ``--config`` replaces the arm (it must be
cable-driven), ``--tensions`` the setpoint.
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
    p.add_argument("--time", type=float, default=5.0, help="run length, s")
    p.add_argument("--sample-time", type=float, default=0.1, help="MPC sample time, s")
    p.add_argument("--horizon", type=int, default=10, help="MPC horizon (intervals)")
    p.add_argument("--solver", default="rti", help="rti (real-time iteration), ipopt or fatrop")
    p.add_argument("--method", default="collocation", help="collocation or multiple_shooting")
    p.add_argument("--degree", type=int, default=2, help="collocation points per interval")
    p.add_argument("--t-max", type=float, default=None, help="maximum cable tension, N")
    p.add_argument(
        "--tensions", type=float, nargs="+", default=None, help="tensions holding the setpoint, N"
    )
    p.add_argument(
        "--mismatch",
        type=float,
        default=0.0,
        help="plant stiffness error (e.g. 0.1: the real arm is 10 %% stiffer)",
    )
    p.add_argument("--progress", action="store_true", help="show progress on stderr")
    return {"mpc": cmd_mpc}


def cmd_mpc(args: Any) -> dict[str, Any]:
    """Run the MPC and the clipped PD on the setpoint task; the contract's keys and more."""
    from pcs_sym.config import load_config
    from pcs_sym.dynamics import build_model
    from pcs_sym.errors import UsageError

    from . import tasks
    from .problem import input_kind
    from .solve import available_solvers
    from .transcription import METHODS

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
    t_max = tasks.T_MAX if args.t_max is None else args.t_max
    if not (np.isfinite(t_max) and t_max > 0):
        raise UsageError(f"--t-max: expected a positive tension (N), got {t_max}")

    start = time.perf_counter()
    cfg = load_config(args.config) if args.config else tasks.default_config()
    model = build_model(cfg)
    try:
        kind = input_kind(model)
    except ValueError as exc:
        raise UsageError(f"--config: {exc}") from None
    if kind != "cable":
        raise UsageError(f"--config: the mpc task needs cable actuators, got {kind!r}")
    if args.tensions is not None:
        tensions = np.asarray(args.tensions, dtype=float)
    elif model.n_u == len(tasks.SETPOINT_TENSIONS):
        tensions = np.asarray(tasks.SETPOINT_TENSIONS)
    else:
        raise UsageError(f"--tensions: expected {model.n_u} tensions (N) for this arm's cables")
    if tensions.shape != (model.n_u,):
        raise UsageError(f"--tensions: expected {model.n_u} values, got {tensions.size}")
    if np.any(tensions < 0) or np.any(tensions > t_max):
        raise UsageError(f"--tensions: expected values in [0, {t_max:g}] N")
    try:
        task = tasks.setpoint_task(model, tensions, u_max=t_max, duration=args.time)
    except RuntimeError as exc:
        raise UsageError(f"--tensions: no equilibrium found ({exc})") from None
    problem = tasks.setpoint_ocp(task, horizon=args.horizon, sample_time=args.sample_time)
    res = tasks.compare(
        task,
        problem,
        laws=("MPC", "PD"),
        stiffness_error=args.mismatch,
        solver=args.solver,
        method=args.method,
        degree=args.degree,
        progress=args.progress and not args.json,
    )
    mpc, pd = res["MPC"], res["PD"]
    run = mpc["run"]
    planned = np.array([s.u_planned for s in run.steps])
    at_upper = int(np.sum(np.any(planned >= task.u_max - 1e-6, axis=1)))
    at_lower = int(np.sum(np.any(planned <= 1e-6, axis=1)))
    solve_ms = mpc["compute_time_ms"]
    sample_ms = 1e3 * args.sample_time
    return {
        "solve_time_ms": solve_ms,
        "sample_time_ms": sample_ms,
        "constraint_violation": mpc["constraint_violation"],
        "tracking_error": mpc["tracking_error"],
        "pd_tracking_error": pd["tracking_error"],
        "real_time": bool(solve_ms["max"] < sample_ms),
        "tracking_error_definition": "RMS over the run of the world tip-position error (m)",
        "steady_state_error": mpc["steady_state_error"],
        "pd_steady_state_error": pd["steady_state_error"],
        "settling_time_s": mpc["settling_time_s"],
        "pd_settling_time_s": pd["settling_time_s"],
        "effort_rms_N": mpc["effort_rms_N"],
        "pd_effort_rms_N": pd["effort_rms_N"],
        "pd_constraint_violation": pd["constraint_violation"],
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
        "method": args.method,
        "horizon": args.horizon,
        "degree": args.degree,
        "stiffness_error": args.mismatch,
        "pd_law": "paper's gravity-compensated PD (Kp 4, Kd 5.5, paper reading), "
        "least squares onto B(q), clipped to [0, T_max], continuous time",
        "task": tasks.task_summary(task),
        "success": bool(run.success and pd["success"]),
        "wall_time_s": time.perf_counter() - start,
    }
