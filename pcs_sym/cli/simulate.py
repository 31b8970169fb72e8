"""``pcs-sym simulate`` (a closed loop) and ``pcs-sym paper`` (the paper's experiments)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..constraints import require_unconstrained
from ..control import READINGS
from ..control.registry import (
    DEFAULT_CONTROLLER,
    DEFAULTS,
    controller_names,
    entry_for,
    make_controller,
    options_from,
)
from ..errors import SolverError
from ..paper import run_paper, steady_state_error
from ..simulate import ATOL, DEFAULT_METHOD, FIXED_STEP_METHODS, METHODS, RTOL, simulate
from ..validate import finite_scalar
from .common import UsageError, check_writable_dir, cli_config, cli_model

__all__ = ["register"]


def register(sub: Any, common: Any) -> dict[str, Any]:
    """Add ``simulate`` and ``paper``."""
    p = sub.add_parser("simulate", parents=[common], help="simulate the arm under a feedback law")
    p.add_argument(
        "--controller",
        default=DEFAULT_CONTROLLER,
        help=f"one of {', '.join(controller_names())} (pcs_sym.control.registry)",
    )
    p.add_argument("--time", type=float, default=5.0, help="horizon, s")
    p.add_argument(
        "--setpoint",
        type=float,
        default=DEFAULTS.setpoint,
        help="shear strain deviation ξ_y per section",
    )
    p.add_argument("--kp", type=float, default=DEFAULTS.kp)
    p.add_argument("--kd", type=float, default=DEFAULTS.kd)
    p.add_argument("--ki", type=float, default=DEFAULTS.ki)
    p.add_argument(
        "--reading", default=DEFAULTS.reading, help="paper (u replaces τ(q)) or physical"
    )
    p.add_argument("--method", default=DEFAULT_METHOD, help=", ".join(METHODS))
    p.add_argument("--dt", type=float, default=None, help="fixed step of rk4/rk38/gauss, s")
    p.add_argument("--progress", action="store_true")
    p.add_argument("--compiled", action="store_true", help="use the compiled C fd (codegen)")
    p.add_argument(
        "--constraints",
        default="baumgarte",
        help="closed chains: baumgarte (stabilized ODE, the --method's) or dae (IDAS, "
        "λ algebraic); docs/constraints.md",
    )
    p.add_argument(
        "--animate", metavar="FILE", help="3-D tube animation (.gif, or .mp4 with ffmpeg)"
    )
    p.add_argument("--vtk", metavar="DIR", help="ParaView files: one .vtp per sample and a .pvd")
    p.add_argument(
        "--force",
        action="store_true",
        help="build even above the size guard's limit (600 s), and run a fixed-step method "
        "(rk4, rk38, gauss) even above the step budget (1e7 steps)",
    )
    p.add_argument(
        "--background-build",
        action="store_true",
        help="with --method auto: when the VM answers because the compiled loop is not cached "
        "but would run faster, build it in a background process for the next run",
    )
    _add_accuracy_and_output(p)
    p.add_argument(
        "--batch",
        metavar="FILE.npz",
        help="many rollouts in one call (pcs_sym.rollouts): arrays x0 (B × 2n) and optionally "
        "u and theta (parameter sets); open loop (--controller none), rk4/rk38; the arrays go "
        "to --out FILE.npz",
    )
    p.add_argument("--threads", type=int, default=1, help="threads of --batch (default 1)")
    p = sub.add_parser(
        "paper", parents=[common], help="reproduce the paper's experiments with figures"
    )
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--quick", action="store_true", help="5 s horizons instead of 25 s")
    p.add_argument("--method", default="BDF")
    return {"simulate": cmd_simulate, "paper": cmd_paper}


def _check_method(method: str) -> None:

    if method not in METHODS:
        choices = ", ".join(METHODS)
        raise UsageError(f"--method: expected one of {choices}, got {method!r}")


def cmd_simulate(args: Any) -> dict[str, Any]:

    entry = entry_for(args.controller, "--controller")
    if args.reading not in READINGS:
        raise UsageError(f"--reading: expected one of {', '.join(READINGS)}, got {args.reading!r}")
    _check_method(args.method)
    if args.batch is not None:
        return _cmd_batch(args)
    from .viz import check_run_outputs, write_run

    check_run_outputs(args.animate, args.vtk)
    rtol, atol = _tolerances(args)
    if not (np.isfinite(args.time) and args.time > 0):
        raise UsageError(f"--time: expected a positive duration (s), got {args.time}")
    cfg = cli_config(args)
    if entry.generalized and any(a.kind != "generalized" for a in cfg.actuators):
        kinds = ", ".join(sorted({a.kind for a in cfg.actuators}))
        raise UsageError(
            f"--controller {args.controller}: the feedback laws compute generalized forces τ "
            f"and need [[actuators]] kind = 'generalized', but this config has {kinds} "
            "actuators (pd-cable is the paper's PD that cancels the tip cable load, not a "
            "cable-actuated law); drive cable or chamber actuators with `pcs-sym mpc`, "
            "or simulate them open loop with --controller none"
        )
    model = cli_model(args)
    ctrl = make_controller(args.controller, model, options_from(vars(args)), what="--controller")
    traj = simulate(
        model,
        args.time,
        controller=ctrl,
        method=args.method,
        dt_out=1e-2,
        progress=args.progress,
        compiled=args.compiled,
        dt=args.dt,
        max_steps=float("inf") if args.force else None,
        rtol=rtol,
        atol=atol,
        constraints=args.constraints,
        background_build=args.background_build,
    )
    out = traj.summary()
    out.update(_accuracy_and_output(traj, model, args, rtol, atol))
    if not traj.success:  # exit 1; q_final is the last state reached
        raise SolverError(f"simulate: {traj.message}", state=out)
    if ctrl is not None and hasattr(ctrl, "reference"):
        out["steady_state_error"] = steady_state_error(traj, ctrl.reference, rate=False)
    if args.animate or args.vtk:  # pcs_sym.render: the run as a 3-D tube
        out.update(write_run(traj, model, args.animate, args.vtk, progress=args.progress))
    return out


#: The methods of ``--batch`` (``auto`` runs rk4 there).
BATCH_METHODS = ("auto", "rk4", "rk38")


def _cmd_batch(args: Any) -> dict[str, Any]:
    """``simulate --batch FILE.npz --out OUT.npz``: :func:`pcs_sym.rollouts` on the file's x0s
    and inputs, written atomically (:mod:`pcs_sym.batch_file`); exit 1 if one diverged."""
    from ..batch_file import check_batch_out, read_batch, write_batch
    from ..batch_rollouts import rollouts

    if args.controller != "none":
        raise UsageError(
            f"--batch: rollouts are open loop (inputs u from the file), got --controller "
            f"{args.controller}; pass --controller none"
        )
    if args.method not in BATCH_METHODS:
        raise UsageError(
            f"--method: --batch runs {', '.join(BATCH_METHODS)} (auto: rk4), got {args.method!r}"
        )
    for option in ("rtol", "atol", "animate", "vtk"):
        if getattr(args, option) is not None:
            raise UsageError(f"--{option}: not with --batch (fixed steps; arrays in --out)")
    if args.constraints != "baumgarte":
        raise UsageError(
            f"--constraints: --batch integrates the Baumgarte ODE (fixed-step RK), expected "
            f"baumgarte, got {args.constraints!r}"
        )
    if not (np.isfinite(args.time) and args.time > 0):
        raise UsageError(f"--time: expected a positive duration (s), got {args.time}")
    if args.threads < 1:
        raise UsageError(f"--threads: expected a positive integer, got {args.threads}")
    out_path = check_batch_out(args.out)
    cli_config(args)
    model = cli_model(args)
    x0s, u, theta = read_batch(args.batch, model.n, len(model.theta_names))
    scheme = "rk4" if args.method == "auto" else args.method
    r = rollouts(
        model,
        x0s,
        u,
        args.time,
        dt_out=1e-2,
        dt=args.dt,
        scheme=scheme,
        threads=args.threads,
        compiled=args.compiled,
        params=theta,
    )
    written = write_batch(r, out_path, model.basis.names, model.theta_names)
    out: dict[str, Any] = {
        "t": float(r.t[-1]),
        "q_final": r.q[:, -1].tolist(),
        "tip_position": r.tip_position[:, -1].tolist(),
        "wall_time_s": r.wall_time_s,
        "success": bool(r.success.all()),
        "method": args.method,
        "method_chosen": scheme,
        "batch": int(len(x0s)),
        "parameter_sets": theta is not None,
        "samples": int(len(r.t)),
        "dt": r.dt,
        "steps_per_sample": r.steps_per_sample,
        "threads": args.threads,
        "failed": [int(b) for b in np.flatnonzero(~r.success)],
        "out": str(written),
    }
    if r.constraint_drift is not None:  # closed chains: the worst finite rollout's max |Φ|
        finite = r.constraint_drift[np.isfinite(r.constraint_drift)]
        out["constraint_drift"] = float(finite.max()) if finite.size else None
    if not out["success"]:
        raise SolverError(f"simulate --batch: rollouts {out['failed']} diverged", state=out)
    return out


def _add_accuracy_and_output(p: Any) -> None:
    """``simulate``'s --rtol, --atol (adaptive methods) and --out (the trajectory file)."""
    p.add_argument(
        "--rtol", type=float, default=None, help=f"relative tolerance (default {RTOL:g})"
    )
    p.add_argument(
        "--atol", type=float, default=None, help=f"absolute tolerance (default {ATOL:g})"
    )
    p.add_argument(
        "--out",
        metavar="FILE",
        help="the trajectory (t, q, dq, u, tip pose) as .npz or .csv",
    )


def _tolerances(args: Any) -> tuple[float, float]:
    """(rtol, atol) of the run, checked before anything is built (UsageError: exit 2).

    Positive finite numbers; a fixed-step method has no tolerance and refuses them. Also
    checks ``--out`` (a .npz or .csv file in an existing folder).
    """
    if args.out is not None:
        from ..trajectory_file import check_trajectory_path

        check_trajectory_path(args.out, "--out")
    given = {"--rtol": args.rtol, "--atol": args.atol}
    for option, value in given.items():
        if value is not None and not finite_scalar(value, option) > 0:
            raise UsageError(f"{option}: expected a positive tolerance, got {value}")
    if args.method in FIXED_STEP_METHODS:
        for option, value in given.items():
            if value is not None:
                raise UsageError(
                    f"{option}: {args.method} takes a fixed step and has no tolerance; set "
                    "its step with --dt, or use an adaptive method (e.g. --method BDF)"
                )
    return (RTOL if args.rtol is None else args.rtol, ATOL if args.atol is None else args.atol)


def _accuracy_and_output(
    traj: Any, model: Any, args: Any, rtol: float, atol: float
) -> dict[str, Any]:
    """The tolerances an adaptive run used and the trajectory file written (``--out``)."""
    out: dict[str, Any] = {}
    if traj.extras.get("method_chosen", traj.method) not in FIXED_STEP_METHODS:
        out.update(rtol=rtol, atol=atol)
    if args.out is not None:  # also after a failure: the samples up to the state reached
        from ..trajectory_file import write_trajectory

        out["out"] = str(write_trajectory(traj, args.out, model.basis.names))
    return out


def cmd_paper(args: Any) -> dict[str, Any]:
    out = check_writable_dir(args.out, "--out")
    existing = out / "report.md"
    overwrote = existing.exists()
    _check_method(args.method)
    base = cli_config(args)
    require_unconstrained(base, "pcs-sym paper")
    if "ey" not in base.rod.strain_modes:
        raise UsageError("rod.strain_modes: the paper's experiments regulate 'ey'; include it")
    summary = run_paper(
        out, quick=args.quick, progress=not args.json, method=args.method, base=base
    )
    experiments = {k: _paper_entry(v) for k, v in summary["experiments"].items()}
    result = {
        "experiments": experiments,
        "report": summary["report"],
        "horizon_s": summary["horizon_s"],
    }
    if overwrote:
        result["overwrote"] = str(existing)
    return result


def _paper_entry(v: dict[str, Any]) -> dict[str, Any]:
    """The JSON of one experiment: the theorem's setting on top, the others under ``extras``."""
    keep = (
        "steady_state_error",
        "figure",
        "success",
        "setting_description",
        "gravity",
        "reading",
        "slowest_mode",
        "horizon_needed_s",
        "max_shear_at_end",
        "settling_time_s",
        "hypotheses_hold",
    )
    entry: dict[str, Any] = {"theorem": v.get("theorem"), **{k: v.get(k) for k in keep}}
    if "animation" in v:
        entry["animation"] = v["animation"]
    entry["extras"] = {
        label: {k: m.get(k) for k in keep} for label, m in v.get("extras", {}).items()
    }
    if "physical" in v.get("extras", {}):
        entry["physical_reading_steady_state_error"] = v["extras"]["physical"].get(
            "steady_state_error"
        )
    return entry
