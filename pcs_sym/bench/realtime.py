"""Case 1: the paper's arm against real time (wall time over simulated time).

The b2 experiment (gravity-compensated PD, paper reading, 10 N tip load) simulated for
``horizon`` seconds at the paper's tolerances with each of ``methods``, and with compiled
dynamics when :mod:`pcs_sym.codegen` and a C compiler are there (a cold build in a fresh
cache). Baseline: the simulated time, so a ratio below 1 is faster than real time.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from typing import Any

import numpy as np

from ..config import RobotConfig
from ..functions import PCSModel, build_model
from ..simulate import ClosedLoop, closed_loop, simulate
from .common import cache_env, case, failed, first_line, say, skipped, time_evaluation
from .settings import ATOL, RTOL, BenchSettings

__all__ = ["realtime_cases", "compiled_support", "REALTIME_ID", "DERIVATIVES_ID"]


def _arm_experiment(base: RobotConfig | None) -> tuple[RobotConfig, Any]:
    from ..paper import EXPERIMENTS, experiment_config

    exp = EXPERIMENTS["b2"]
    return experiment_config(exp, base), exp


def _pd_loop(model: PCSModel, exp: Any, compiled: Any = None) -> ClosedLoop:
    """The b2 law (paper reading) closed around ``model``; ``compiled``: a CompiledModel."""
    from ..paper import controller_for

    ctrl = controller_for(exp, model, "paper")
    if compiled is not None:
        return closed_loop(model, ctrl, compiled=compiled)  # type: ignore[call-arg]
    return closed_loop(model, ctrl)


def _compile(model: PCSModel, cache: str) -> tuple[Any, dict[str, Any]]:
    """Generate and compile ``model``'s C library into a fresh cache (a cold build)."""
    from ..codegen import compile_model

    start = time.perf_counter()
    cm = compile_model(model, cache=cache)
    wall = time.perf_counter() - start
    facts = {
        "compile_s": float(getattr(cm, "compile_time_s", wall)),
        "generate_s": float(getattr(cm, "generate_time_s", 0.0)),
        "codegen_wall_s": wall,
    }
    return cm, facts


def compiled_support() -> tuple[bool, str]:
    """Whether compiled dynamics can be benchmarked here, and why not.

    The one optional part of this case is the C compiler that
    :func:`pcs_sym.codegen.compile_model` calls (``BuildOptions().compiler``, gcc); once
    it is there, a failure to generate, compile or run is an error, not a skip.
    """
    from ..codegen import BuildOptions

    compiler = BuildOptions().compiler
    if shutil.which(compiler) is None:
        return False, f"no C compiler ({compiler}) on PATH"
    return True, ""


def _method_id(name: str) -> str:
    """``realtime BDF compiled`` → ``realtime/arm-b2/bdf-compiled``."""
    return "realtime/arm-b2/" + "-".join(name.split()[1:]).lower()


def _run_realtime(
    name: str, model: PCSModel, loop: ClosedLoop, T: float, method: str, extra: dict[str, Any]
) -> dict[str, Any]:
    from ..paper import steady_state_error

    traj = simulate(loop, T, method=method, rtol=RTOL, atol=ATOL, dt_out=1e-2)
    ref = loop.controller.reference
    if not traj.success:  # pcs-sym's own case: an error, never a skip
        return failed(
            name,
            f"simulated time ({T:g} s)",
            f"simulation failed at t = {traj.t[-1]:.4g} s: {traj.message}",
            case_id=_method_id(name),
            method=method,
            n=model.n,
        )
    return case(
        name,
        traj.wall_time_s,
        f"simulated time ({T:g} s)",
        T,
        case_id=_method_id(name),
        method=method,
        horizon_s=T,
        rtol=RTOL,
        atol=ATOL,
        success=traj.success,
        message=traj.message,
        rhs_evaluations=traj.n_rhs,
        steps=traj.n_steps,
        rhs_per_simulated_second=traj.n_rhs / T,
        steady_state_error=steady_state_error(traj, ref, rate=False) if traj.success else None,
        n=model.n,
        **extra,
    )


def realtime_cases(
    settings: BenchSettings, base: RobotConfig | None = None, progress: bool = False
) -> list[dict[str, Any]]:
    """Case 1: the arm under gravity-compensated PD, wall time over simulated time.

    Parameters
    ----------
    settings : BenchSettings
        ``horizon`` (simulated seconds) and ``methods``.
    base : RobotConfig, optional
        The arm (default: the paper's); the b2 experiment's load and actuation are added.

    Returns
    -------
    list of dict
        One case per method (``realtime/arm-b2/<method>``), then the compiled case,
        ``derivatives/jac-over-fd`` and the compiled closed loop
        (``realtime/arm-b2/bdf-compiled-loop``; "skipped" without a C compiler), then the summary
        ``realtime/arm-b2`` (the fastest run); an "error" case if a run fails (the cases
        after it are not run).
    """
    cfg, exp = _arm_experiment(base)
    start = time.perf_counter()
    model = build_model(cfg)
    loop = _pd_loop(model, exp)
    build_s = time.perf_counter() - start
    T = settings.horizon
    cases = []
    for method in settings.methods:
        say(progress, f"realtime: {method}, {T:g} s of the {model.n}-DoF arm")
        cases.append(
            _run_realtime(f"realtime {method}", model, loop, T, method, {"build_s": build_s})
        )
        if "error" in cases[-1]:
            return cases
    name = "realtime BDF compiled"
    ok, why = compiled_support()
    if not ok:
        cases.append(skipped(name, f"simulated time ({T:g} s)", why, case_id=_method_id(name)))
        cases.append(
            skipped("derivatives: jac_fd / fd", "compiled fd", why, case_id=DERIVATIVES_ID)
        )
        loop_name = "realtime bdf compiled loop"
        cases.append(
            skipped(loop_name, f"simulated time ({T:g} s)", why, case_id=_method_id(loop_name))
        )
        return _with_summary(cases, T)
    say(progress, "realtime: BDF with compiled dynamics (cold build in a fresh cache)")
    try:
        with tempfile.TemporaryDirectory(prefix="pcs-sym-bench-") as cache:
            cm, facts = _compile(model, cache)
            cloop = _pd_loop(model, exp, compiled=cm)
            entry = _run_realtime(name, model, cloop, T, "BDF", facts)
            derivatives = _derivative_case(model, cm, settings)
    except Exception as exc:  # pcs-sym's own code generation failed: an error
        message = f"compiled run failed ({first_line(exc)})"
        cases.append(failed(name, f"simulated time ({T:g} s)", message, case_id=_method_id(name)))
        return cases
    plain = next((c for c in cases if c["name"] == "realtime BDF"), None)
    if plain is not None and plain["seconds"] and entry["seconds"]:
        entry["speedup_vs_casadi_vm"] = plain["seconds"] / entry["seconds"]
    cases.append(entry)
    cases.append(derivatives)
    say(progress, "realtime: the compiled closed loop (plant and law in C), CVODES BDF")
    loop_case = _compiled_loop_case(model, loop, T)
    if plain is not None and plain["seconds"] and loop_case.get("seconds"):
        loop_case["speedup_vs_casadi_vm"] = plain["seconds"] / loop_case["seconds"]
    cases.append(loop_case)
    return _with_summary(cases, T)


def _compiled_loop_case(model: PCSModel, loop: ClosedLoop, T: float) -> dict[str, Any]:
    """``realtime/arm-b2/bdf-compiled-loop``: ``simulate(..., method="bdf")``, the closed
    loop and its Jacobian as one generated library (:mod:`pcs_sym.integrators`), built
    cold in a fresh cache (its build is reported, not timed as simulation)."""
    from ..integrators import compile_loop

    name = "realtime bdf compiled loop"
    try:
        with tempfile.TemporaryDirectory(prefix="pcs-sym-bench-") as cache, cache_env(cache):
            start = time.perf_counter()
            cl = compile_loop(loop)
            facts = {
                "compile_s": cl.compile_time_s,
                "codegen_wall_s": time.perf_counter() - start,
                "structure": cl.facts.get("structure"),
            }
            return _run_realtime(name, model, loop, T, "bdf", facts)
    except Exception as exc:  # pcs-sym's own code generation failed: an error
        message = f"compiled loop failed ({first_line(exc)})"
        return failed(name, f"simulated time ({T:g} s)", message, case_id=_method_id(name))


#: The id of the headline real-time case and of the derivative case.
REALTIME_ID, DERIVATIVES_ID = "realtime/arm-b2", "derivatives/jac-over-fd"


def _with_summary(cases: list[dict[str, Any]], T: float) -> list[dict[str, Any]]:
    """``cases`` and ``realtime/arm-b2``: the fastest of its runs (wall / simulated time)."""
    runs = [
        c for c in cases if c["id"].startswith(REALTIME_ID + "/") and c.get("seconds") is not None
    ]
    if not runs:
        return cases
    best = min(runs, key=lambda c: c["seconds"])
    summary = case(
        "realtime: arm b2, fastest path",
        best["seconds"],
        f"simulated time ({T:g} s)",
        T,
        case_id=REALTIME_ID,
        fastest=best["id"],
        method=best["method"],
        unit="wall seconds per simulated second (ratio)",
        runs={c["id"]: c["ratio"] for c in runs},
    )
    return [*cases, summary]


def _derivative_case(model: PCSModel, cm: Any, settings: BenchSettings) -> dict[str, Any]:
    """``derivatives/jac-over-fd``: compiled ``jac_fd`` per evaluation over compiled ``fd``.

    Both through ``Function.buffer`` (:func:`pcs_sym.codegen.buffered_time_per_call`) at one
    random state, as CPU time of the calling thread (``time.thread_time``: the time of the
    other processes on a shared machine does not enter), in five interleaved rounds
    (medians; ``ratio_rounds`` the rounds' own ratios, ``ratio_spread`` their range).
    The same run also times ``jac_fd`` built as before issue 13's work
    (:func:`pcs_sym.algorithms.derivatives.reference_products`, compiled into a fresh
    cache: ``ratio_reference``) and the ratio in CasADi's virtual machine.
    """
    from ..algorithms.derivatives import reference_products
    from ..codegen import BuildOptions, buffered_time_per_call, compile_model

    def cpu_s(f: Any, args: list[Any], calls: int) -> float:
        return buffered_time_per_call(f, args, calls, 1, clock=time.thread_time)

    rng = np.random.default_rng(3)
    q, dq = 0.05 * rng.standard_normal(model.n), 0.05 * rng.standard_normal(model.n)
    u = np.zeros(model.n_u)
    ddq = np.asarray(cm.fd(q, dq, u)).ravel()
    calls = 10 * settings.fd_calls
    with tempfile.TemporaryDirectory(prefix="pcs-sym-bench-") as cache, reference_products():
        ref = compile_model(model, BuildOptions(functions=("fd", "jac_fd")), cache=cache)
        rounds: list[tuple[float, float, float]] = []
        for _ in range(5):
            jac_args, jac_calls = [q, dq, u, ddq], max(2, calls // 10)
            fd_r = cpu_s(cm.fd, [q, dq, u], calls)
            jac_r = cpu_s(cm.jac_fd, jac_args, jac_calls)
            ref_r = cpu_s(ref.jac_fd, jac_args, jac_calls)
            rounds.append((fd_r, jac_r, ref_r))
    fd_s, jac_s, ref_s = (float(np.median([r[k] for r in rounds])) for k in range(3))
    ratios = [r[1] / r[0] for r in rounds]
    ref_ratios = [r[2] / r[0] for r in rounds]
    sym = cm.symbolic
    fd_vm = time_evaluation(sym["fd"], [q, dq, u], calls=max(10, calls // 10))
    jac_vm = time_evaluation(sym["jac_fd"], [q, dq, u, ddq], calls=max(5, calls // 100))
    return case(
        "derivatives: jac_fd / fd",
        jac_s,
        "compiled fd",
        fd_s,
        case_id=DERIVATIVES_ID,
        n=model.n,
        jacobian=cm.options.jacobian,
        opt=cm.options.opt,
        jac_fd_compiled_s=jac_s,
        fd_compiled_s=fd_s,
        jac_fd_reference_s=ref_s,
        ratio_rounds=ratios,
        ratio_spread=[min(ratios), max(ratios)],
        ratio_reference=float(np.median(ref_ratios)),
        ratio_reference_spread=[min(ref_ratios), max(ref_ratios)],
        jac_fd_vm_s=jac_vm,
        fd_vm_s=fd_vm,
        ratio_vm=jac_vm / fd_vm if fd_vm > 0 else None,
    )
