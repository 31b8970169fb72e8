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

from ..config import RobotConfig
from ..dynamics import PCSModel, build_model
from ..simulate import ClosedLoop, closed_loop, simulate
from .common import case, failed, first_line, say, skipped
from .settings import ATOL, RTOL, BenchSettings

__all__ = ["realtime_cases", "compiled_support"]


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
            method=method,
            n=model.n,
        )
    return case(
        name,
        traj.wall_time_s,
        f"simulated time ({T:g} s)",
        T,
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
        One case per method, then the compiled case: "skipped" without a C compiler,
        an "error" case if a run fails (the cases after it are not run).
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
        cases.append(skipped(name, f"simulated time ({T:g} s)", why))
        return cases
    say(progress, "realtime: BDF with compiled dynamics (cold build in a fresh cache)")
    try:
        with tempfile.TemporaryDirectory(prefix="pcs-sym-bench-") as cache:
            cm, facts = _compile(model, cache)
            cloop = _pd_loop(model, exp, compiled=cm)
            entry = _run_realtime(name, model, cloop, T, "BDF", facts)
    except Exception as exc:  # pcs-sym's own code generation failed: an error
        message = f"compiled run failed ({first_line(exc)})"
        cases.append(failed(name, f"simulated time ({T:g} s)", message))
        return cases
    plain = next((c for c in cases if c["name"] == "realtime BDF"), None)
    if plain is not None and plain["seconds"] and entry["seconds"]:
        entry["speedup_vs_casadi_vm"] = plain["seconds"] / entry["seconds"]
    cases.append(entry)
    return cases
