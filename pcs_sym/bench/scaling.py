"""Case 2: pcs-sym against itself as the number of sections N grows.

N = ``sections`` of the same arm, all six strain modes: symbolic build, per-call ``fd``,
its evaluation in CasADi's virtual machine, a short simulation, and the compile time and
compiled ``fd`` when code generation is there; baseline: the smallest N, with the fitted
exponent p of t ∝ N^p and a log-log plot (:func:`pcs_sym.bench.report.scaling_plot`).
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..config import RobotConfig, config_from_dict, octopus_arm
from ..functions import build_model
from ..integrators import compile_loop
from ..simulate import simulate
from .common import (
    cache_env,
    case,
    failed,
    first_line,
    fit_exponent,
    say,
    skipped,
    time_evaluation,
    time_per_call,
)
from .realtime import _arm_experiment, _compile, _pd_loop, compiled_support
from .report import scaling_plot
from .settings import ATOL, RTOL, BenchSettings

__all__ = ["scaling_cases"]


def _scaling_point(
    N: int, settings: BenchSettings, base: RobotConfig | None, compiled: bool, rng: Any
) -> dict[str, Any]:
    base_cfg = base if base is not None else octopus_arm()
    arm = config_from_dict(
        {"rod": {"sections": N, "length": base_cfg.rod.length}, "loads": []}, base=base_cfg
    )
    cfg, exp = _arm_experiment(arm)
    start = time.perf_counter()
    model = build_model(cfg)
    build_s = time.perf_counter() - start
    start = time.perf_counter()
    loop = _pd_loop(model, exp)
    loop_s = time.perf_counter() - start
    q = 0.05 * rng.standard_normal(model.n)
    dq = 0.05 * rng.standard_normal(model.n)
    u = np.zeros(model.n_u)
    fd = model.fd
    fd_s = time_per_call(lambda: fd(q, dq, u), calls=settings.fd_calls)
    fd_vm_s = time_evaluation(ca.Function(fd), [q, dq, u], calls=10 * settings.fd_calls)
    traj = simulate(loop, settings.scaling_horizon, method="BDF", rtol=RTOL, atol=ATOL)
    point: dict[str, Any] = {
        "sections": N,
        "n": model.n,
        "build_s": build_s,
        "closed_loop_build_s": loop_s,
        "symbolic_s": build_s + loop_s,
        "fd_s": fd_s,
        "fd_vm_s": fd_vm_s,
        "fd_instructions": int(fd.n_instructions()),
        "simulate_s": traj.wall_time_s if traj.success else None,
        "simulate_rhs": traj.n_rhs,
        "simulate_success": traj.success,
    }
    if not traj.success:  # pcs-sym's own case: an error, never a skip
        point["error"] = f"N = {N}: simulation failed at t = {traj.t[-1]:.4g} s: {traj.message}"
        return point
    if compiled:
        try:
            with tempfile.TemporaryDirectory(prefix="pcs-sym-bench-") as cache:
                cm, facts = _compile(model, cache)
                point.update(facts)
                point["fd_compiled_s"] = time_evaluation(
                    cm.fd, [q, dq, u], calls=10 * settings.fd_calls
                )
            with tempfile.TemporaryDirectory(prefix="pcs-sym-bench-") as cache:
                point.update(_loop_build(loop, Path(cache) / "cold"))
                if point["loop_structure"] == "kernels":
                    # the same build over kernels compiled before (any loop of this rod):
                    # a fresh cache holding only the kernels, and a fresh loop
                    shutil.copytree(
                        Path(cache) / "cold" / "kernels", Path(cache) / "warm" / "kernels"
                    )
                    warm = _loop_build(_pd_loop(model, exp), Path(cache) / "warm")
                    point["loop_codegen_kernels_cached_s"] = warm["loop_codegen_wall_s"]
        except Exception as exc:  # pcs-sym's own code generation failed: an error
            point["error"] = f"N = {N}: compile failed ({first_line(exc)})"
    return point


def _loop_build(loop: Any, cache: Path) -> dict[str, Any]:
    """Wall time of :func:`~pcs_sym.integrators.compile_loop` in ``cache`` and its facts."""
    with cache_env(str(cache)):
        start = time.perf_counter()
        cl = compile_loop(loop)
        wall = time.perf_counter() - start
    return {
        "loop_codegen_wall_s": wall,
        "loop_compile_s": cl.compile_time_s,
        "loop_structure": cl.facts.get("structure"),
        "loop_kernels": cl.facts.get("kernels"),
        "loop_kernels_wait_s": cl.facts.get("kernels_wait_s"),
    }


def scaling_cases(
    settings: BenchSettings,
    base: RobotConfig | None = None,
    out: Path | None = None,
    progress: bool = False,
) -> list[dict[str, Any]]:
    """Case 2: build, fd, simulation (and compile) time against N, with fitted exponents.

    Parameters
    ----------
    settings : BenchSettings
        ``sections`` (N values), ``scaling_horizon`` (simulated seconds), ``fd_calls``.
    base : RobotConfig, optional
        The arm whose length is split into N sections (default: the paper's).
    out : Path, optional
        Folder for ``scaling.png``.

    Returns
    -------
    list of dict
        One case per timed quantity: seconds at the largest N, ratio to N = smallest,
        ``exponent`` p of t ∝ N^p fitted over all N, and every point; or, when a
        simulation or a compile fails, one "error" case ``scaling`` with the points
        measured up to it (the larger N are not run).
    """
    compiled, why = compiled_support()
    rng = np.random.default_rng(7)
    points = []
    for N in settings.sections:
        say(progress, f"scaling: N = {N}")
        points.append(_scaling_point(N, settings, base, compiled, rng))
        if "error" in points[-1]:
            return [
                failed(
                    "scaling",
                    "N = smallest",
                    points[-1]["error"],
                    case_id="scaling/failed",
                    points=points,
                )
            ]
    sizes = [p["sections"] for p in points]
    keys = ["symbolic_s", "fd_s", "fd_vm_s", "simulate_s"]
    if compiled:
        keys += ["compile_s", "fd_compiled_s"]
    fits = {k: fit_exponent(sizes, [p.get(k) for p in points]) for k in keys}
    plot = scaling_plot(points, fits, out / "scaling.png") if out is not None else None
    first, last = points[0], points[-1]
    baseline = f"N = {first['sections']}"
    cases = []
    titles = {
        "symbolic_s": "scaling: symbolic build",
        "fd_s": "scaling: fd per call",
        "fd_vm_s": "scaling: fd evaluation",
        "simulate_s": f"scaling: simulate {settings.scaling_horizon:g} s",
        "compile_s": "scaling: compile",
        "fd_compiled_s": "scaling: fd compiled evaluation",
    }
    ids = {
        "symbolic_s": "symbolic-build",
        "fd_s": "fd-call",
        "fd_vm_s": "fd-vm",
        "simulate_s": "simulate",
        "compile_s": "compile",
        "fd_compiled_s": "fd-compiled",
    }
    for key in keys:
        cases.append(
            case(
                titles[key],
                last.get(key),
                baseline,
                first.get(key),
                case_id=f"scaling/{ids[key]}",
                sections=last["sections"],
                exponent=fits[key],
                points=[
                    {"sections": p["sections"], "n": p["n"], "seconds": p.get(key)} for p in points
                ],
                plot=plot,
            )
        )
    cases[0]["details"] = points
    if not compiled:  # no C compiler here: the one optional part of this case
        cases.append(skipped("scaling: compile", baseline, why, case_id="scaling/compile"))
    cases += _build_cases(points, compiled)
    return cases


def _build_cases(points: list[dict[str, Any]], compiled: bool) -> list[dict[str, Any]]:
    """``build/closed-loop/N=…``: the closed loop with its exact Jacobian made ready to
    simulate, per N.

    Seconds: symbolic build of the model and of the closed loop, plus, when a C compiler
    is there, the cold generation and compilation of the loop's library (``cl_f`` and
    ``jac_cl_f``, :func:`pcs_sym.integrators.compile_loop`, what ``simulate(...,
    method="bdf")`` runs) in an empty cache, its kernels included; ``kernels_cached_s``:
    the same with the kernels already compiled (:mod:`pcs_sym.kernel_library`: by any loop
    of the same rod, e.g. at another N); baseline: the smallest N.
    """
    first = points[0]

    def ready(p: dict[str, Any]) -> float:
        return float(p["symbolic_s"] + (p.get("loop_codegen_wall_s", 0.0) if compiled else 0.0))

    def cached(p: dict[str, Any]) -> float | None:
        s = p.get("loop_codegen_kernels_cached_s")
        return None if s is None else float(p["symbolic_s"] + s)

    return [
        case(
            f"build: closed loop N = {p['sections']}",
            ready(p),
            f"N = {first['sections']}",
            ready(first),
            case_id=f"build/closed-loop/N={p['sections']}",
            sections=p["sections"],
            n=p["n"],
            symbolic_s=p["symbolic_s"],
            codegen_s=p.get("loop_codegen_wall_s") if compiled else None,
            compile_s=p.get("loop_compile_s") if compiled else None,
            structure=p.get("loop_structure"),
            kernels=p.get("loop_kernels"),
            kernels_wait_s=p.get("loop_kernels_wait_s"),
            kernels_cached_s=cached(p),
            includes_compile=compiled,
        )
        for p in points
    ]
