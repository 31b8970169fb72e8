"""Case 4: the paper's own PyTorch code (robotsorcerer/DCM), an optional peer.

A checkout kept outside this repository (``PCS_SYM_DCM_PATH``) run by
``_dcm_driver.py`` (beside this file) under an interpreter with PyTorch
(``PCS_SYM_DCM_PYTHON``): one right-hand-side evaluation and a fixed-step midpoint run of
its 4-section closed loop, against pcs-sym on the same setting (paper reading: the
elastic forces are cancelled by the law, as DCM omits them; DCM's zero gravity). DCM or
PyTorch missing gives a "skipped" case; a failure of the driver is an "error" case.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ...config import octopus_arm
from ...functions import PCSModel, build_model
from ...simulate import ClosedLoop, simulate
from ..common import case, failed, first_line, say, skipped, time_per_call
from ..realtime import _arm_experiment, _pd_loop
from ..settings import ATOL, RTOL, BenchSettings

__all__ = ["dcm_cases", "DCM_PATH_ENV", "DCM_PYTHON_ENV"]

DCM_PATH_ENV = "PCS_SYM_DCM_PATH"
DCM_PYTHON_ENV = "PCS_SYM_DCM_PYTHON"


def _dcm_location() -> tuple[str | None, str]:
    """(DCM's python/ folder, interpreter) from the environment, or (None, reason)."""
    raw = os.environ.get(DCM_PATH_ENV)
    if not raw:
        return None, f"DCM not available (set {DCM_PATH_ENV} to a checkout's python/ folder)"
    path = Path(raw).expanduser()
    if (path / "python" / "pde_solvers").is_dir():
        path = path / "python"
    if not (path / "pde_solvers" / "cosserat_derivs.py").is_file():
        return None, f"DCM not available ({DCM_PATH_ENV}={raw} has no pde_solvers/)"
    python = os.environ.get(DCM_PYTHON_ENV, sys.executable)
    try:
        probe = subprocess.run(
            [python, "-c", "import torch, absl"], capture_output=True, text=True, timeout=300
        )
        missing = probe.returncode != 0
    except (OSError, subprocess.SubprocessError):
        missing = True
    if missing:
        return None, (
            f"DCM needs PyTorch and absl-py: set {DCM_PYTHON_ENV} to an interpreter that has them"
        )
    return str(path), python


def _dcm_setting(sections: int = 4) -> tuple[PCSModel, ClosedLoop]:
    """pcs-sym on DCM's setting: sections of 0.2 m, 41 uniform microsolids each, no gravity,
    10 N tip load along base +y, cable-driven PD (cancels F) towards ξ_y = 0.5, Kp 4, Kd 5.5,
    paper reading (the law cancels K q + V q̇, as DCM's closed loop leaves them out)."""
    base = octopus_arm(
        rod={
            "sections": sections,
            "length": 0.2 * sections,
            "quadrature": "uniform",
            "quadrature_points": 41,
        },
        environment={"gravity": [0.0, 0.0, 0.0]},
    )
    cfg, exp = _arm_experiment(base)
    model = build_model(cfg)
    return model, _pd_loop(model, exp)


def _run_dcm_driver(python: str, path: str, spec: dict[str, Any]) -> dict[str, Any]:
    """Run ``_dcm_driver.py`` (beside this file) with DCM's interpreter; its JSON as a dict."""
    driver = Path(__file__).with_name("_dcm_driver.py")
    try:
        proc = subprocess.run(
            [python, str(driver), path, json.dumps(spec)],
            capture_output=True,
            text=True,
            timeout=3600,
            cwd=path,
        )
    except (OSError, subprocess.SubprocessError) as exc:
        raise RuntimeError(f"DCM driver failed: {first_line(exc)}") from exc
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"DCM driver failed: {tail}")
    return dict(json.loads(lines[-1]))


def _midpoint(loop: ClosedLoop, x0: np.ndarray, h: float, steps: int) -> tuple[np.ndarray, float]:
    """The explicit midpoint rule, as DCM's fixed-grid ``midpoint`` (wall time included)."""
    f = loop.f
    x = x0.copy()
    start = time.perf_counter()
    for k in range(steps):
        t = k * h
        k1 = np.asarray(f(t, x)).ravel()
        x = x + h * np.asarray(f(t + 0.5 * h, x + 0.5 * h * k1)).ravel()
    return x, time.perf_counter() - start


def dcm_cases(
    settings: BenchSettings, progress: bool = False, location: tuple[str | None, str] | None = None
) -> list[dict[str, Any]]:
    """Case 4: the paper's PyTorch code against pcs-sym on the same setting.

    ``dcm: rhs``: one right-hand-side evaluation (pcs-sym: the closed-loop CasADi
    Function with 41 uniform points per section, as DCM; also reported with 5 Gauss
    points). ``dcm: run``: wall time per simulated second, DCM's fixed-step midpoint
    (``dcm_steps`` steps of ``dcm_step``, stable: h |λ_max| ≈ 1) against pcs-sym's BDF
    over ``dcm_pcs_horizon``; the final strains of DCM are compared with pcs-sym's
    midpoint run with the same steps and with its BDF run to the same time.
    """
    path, python_or_reason = location if location is not None else _dcm_location()
    if path is None:
        return [skipped("dcm: rhs", "DCM (PyTorch)", python_or_reason, case_id="peer/dcm-rhs")]
    python = python_or_reason
    h, steps = settings.dcm_step, settings.dcm_steps
    spec = {
        "sections": 4,
        "steps": steps,
        "step": h,
        "tip_load": 10.0,
        "desired_strain": 0.5,
        "Kp": 4.0,
        "Kd": 5.5,
        "threads": 1,
        "rhs_repeats": 3,
        "grid_steps": settings.dcm_grid_steps,
    }
    say(progress, f"dcm: one RHS and {steps} midpoint steps of the paper's code")
    try:
        dcm = _run_dcm_driver(python, path, spec)
        one = _run_dcm_driver(python, path, {**spec, "sections": 1, "steps": 0, "grid_steps": 0})
    except RuntimeError as exc:  # DCM and PyTorch are there but the run failed: an error
        return [failed("dcm: rhs", "DCM (PyTorch)", str(exc), case_id="peer/dcm-rhs")]

    say(progress, "dcm: pcs-sym on the same setting")
    start = time.perf_counter()
    model, loop = _dcm_setting()
    build_s = time.perf_counter() - start
    x0 = np.zeros(loop.nx)
    f = loop.f
    rhs_s = time_per_call(lambda: f(0.0, x0), calls=40)
    gauss_model = build_model(_arm_experiment(octopus_arm(environment={"gravity": [0, 0, 0]}))[0])
    gauss_loop = _pd_loop(gauss_model, _arm_experiment(None)[1])
    rhs_gauss_s = time_per_call(lambda: gauss_loop.f(0.0, x0), calls=100)
    xdot = np.asarray(f(0.0, x0)).ravel()
    dcm_xdot = np.asarray(dcm["rhs_at_rest"], dtype=float)
    rhs_gap = float(np.linalg.norm(dcm_xdot - xdot) / np.linalg.norm(xdot))
    _, loop_1 = _dcm_setting(1)
    xdot_1 = np.asarray(loop_1.f(0.0, np.zeros(loop_1.nx))).ravel()
    gap_1 = np.linalg.norm(np.asarray(one["rhs_at_rest"]) - xdot_1) / np.linalg.norm(xdot_1)
    rhs = case(
        "dcm: rhs",
        rhs_s,
        "DCM (PyTorch), one RHS",
        dcm["rhs_seconds"],
        case_id="peer/dcm-rhs",
        pcs_quadrature="uniform, 41 points per section (DCM's microsolids)",
        pcs_seconds_gauss5=rhs_gauss_s,
        ratio_gauss5=rhs_gauss_s / dcm["rhs_seconds"],
        dcm_rhs_seconds_all=dcm["rhs_seconds_all"],
        dcm_torch=dcm["torch"],
        dcm_threads=dcm["threads"],
        pcs_build_s=build_s,
        rhs_at_rest_relative_difference=rhs_gap,
        rhs_at_rest_relative_difference_1_section=float(gap_1),
        dcm_rhs_seconds_1_section=one["rhs_seconds"],
    )

    t_end = steps * h
    x_mid, mid_s = _midpoint(loop, x0, h, steps)
    T = settings.dcm_pcs_horizon
    traj = simulate(loop, T, method="BDF", rtol=RTOL, atol=ATOL, dt_out=1e-2)
    short = simulate(loop, t_end, method="BDF", rtol=RTOL, atol=ATOL, dt_out=t_end)
    n = model.n
    q_dcm = np.asarray(dcm["final_strain_deviation"], dtype=float).reshape(n)
    q_mid, q_bdf = x_mid[:n], short.q[-1]
    lam = np.max(np.abs(np.linalg.eigvals(np.asarray(loop.jac(0.0, x0)))))
    run = case(
        "dcm: run",
        traj.wall_time_s / T,
        "DCM (PyTorch), fixed-step midpoint, per simulated second",
        dcm["run_seconds"] / dcm["run_time"],
        case_id="peer/dcm-run",
        unit="wall seconds per simulated second",
        pcs_method="BDF",
        pcs_horizon_s=T,
        pcs_success=traj.success,
        pcs_rhs_per_simulated_second=traj.n_rhs / T,
        dcm_steps=steps,
        dcm_step=h,
        dcm_simulated_s=dcm["run_time"],
        dcm_wall_s=dcm["run_seconds"],
        dcm_final_finite=dcm["final_finite"],
        step_times_lambda_max=h * lam,
        pcs_midpoint_per_simulated_second=mid_s / t_end,
        final_strain_max_abs_difference_vs_pcs_midpoint=float(np.max(np.abs(q_dcm - q_mid))),
        final_strain_relative_difference_vs_pcs_midpoint=float(
            np.linalg.norm(q_dcm - q_mid) / np.linalg.norm(q_mid)
        ),
        final_strain_relative_difference_vs_pcs_bdf=float(
            np.linalg.norm(q_dcm - q_bdf) / np.linalg.norm(q_bdf)
        ),
        pcs_midpoint_vs_bdf_relative=float(np.linalg.norm(q_mid - q_bdf) / np.linalg.norm(q_bdf)),
        dcm_grid_1ms_steps=dcm.get("grid_steps"),
        dcm_grid_1ms_seconds=dcm.get("grid_seconds"),
        dcm_grid_1ms_max_abs_strain=dcm.get("grid_max_abs_strain"),
        dcm_grid_1ms_step_times_lambda_max=1e-3 * lam,
    )
    if not (traj.success and short.success):  # pcs-sym's own run: an error, never a skip
        run["error"] = (
            f"pcs-sym simulation failed: {traj.message if not traj.success else short.message}"
        )
    return [rhs, run]
