"""Case 5: one step of the MPC's real-time iteration (``mpc/rti-step``).

The setpoint task of ``pcs-sym mpc`` (the cable-driven arm, horizon 10, sample time
0.1 s, collocation of degree 2, RTI, its linearization and expansion as generated C when
a compiler is there, as ``pcs-sym mpc`` runs it) for ``mpc_time`` seconds: the median and
largest wall time of the whole MPC law call per step, and the median of each part of a step.
Baseline: the sample time (a ratio below 1 is a step that fits in its period).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..functions import build_model
from .common import case, failed, say
from .settings import BenchSettings

__all__ = ["mpc_cases", "MPC_ID"]

MPC_ID = "mpc/rti-step"


def mpc_cases(settings: BenchSettings, progress: bool = False) -> list[dict[str, Any]]:
    """``mpc/rti-step``: seconds = the median RTI step; ``median_ms``, ``max_ms``.

    Returns
    -------
    list of dict
        One case; an "error" case when a step of the MPC fails.
    """
    from ocp import tasks
    from ocp.compiled import compiler_available

    compiled = compiler_available()
    say(progress, f"mpc: {settings.mpc_time:g} s of the setpoint task under the RTI")
    model = build_model(tasks.default_config())
    task = tasks.setpoint_task(model, duration=settings.mpc_time)
    problem = tasks.setpoint_ocp(task)
    res = tasks.compare(task, problem, laws=("MPC",), compiled=compiled)["MPC"]
    run = res["run"]
    ms = run.compute_time_ms
    parts = ("jacobians", "to_numpy", "elimination", "condensing", "qp", "expansion")
    breakdown = {
        key: 1e3 * float(np.median([s.extras.get(f"{key}_s", np.nan) for s in run.steps]))
        for key in parts
        if run.steps and f"{key}_s" in run.steps[0].extras
    }
    sample = problem.sample_time
    entry = case(
        "mpc: RTI step",
        1e-3 * ms["median"],
        f"sample time ({sample:g} s)",
        sample,
        case_id=MPC_ID,
        median_ms=ms["median"],
        max_ms=ms["max"],
        steps=len(run.steps),
        failed_steps=run.failed_steps,
        breakdown_ms=breakdown,
        rti_compiled=compiled,
        tracking_error_m=res["tip_error_rms_m"],
        horizon=problem.horizon,
        duration_s=settings.mpc_time,
    )
    if run.failed_steps:
        return [
            failed(
                "mpc: RTI step",
                entry["baseline"],
                f"{run.failed_steps} RTI steps failed",
                case_id=MPC_ID,
            )
        ]
    return [entry]
