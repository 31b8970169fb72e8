"""Case 5: one step of the MPC's real-time iteration (``mpc/rti-step``, ``mpc/rti-step/arm24``).

The setpoint task of ``pcs-sym mpc`` (horizon 10, sample time 0.1 s, collocation of
degree 2, RTI, its linearization and expansion as generated C when a compiler is there,
as ``pcs-sym mpc`` runs it; on the 24-strain arm the linearization over the section
kernels, :func:`ocp.kernel_stage.kernel_stage`) for
``mpc_time`` seconds, on the planar cable arm
(``mpc/rti-step``, :func:`ocp.tasks.default_config`) and on the paper's 24-strain arm with
eight cables (``mpc/rti-step/arm24``, :func:`ocp.tasks.arm24_config`, the setpoint of
:data:`ocp.tasks.ARM24_TENSIONS`): the median and largest wall time of the whole MPC law
call per step (``compute_ms``), the same for the CPU time of the calling thread
(``cpu_ms``: the wall time less the waits for a core on a shared machine), and the
median of each part of a step. Baseline: the
sample time (a ratio below 1 is a step that fits in its period).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..functions import build_model
from .common import case, failed, say
from .settings import BenchSettings

__all__ = ["mpc_cases", "MPC_ID", "MPC_ARM24_ID", "MPC_ARMS"]

MPC_ID = "mpc/rti-step"
MPC_ARM24_ID = "mpc/rti-step/arm24"


#: The arms of :func:`mpc_cases`, in the order they run.
MPC_ARMS = ("planar", "arm24")


def mpc_cases(
    settings: BenchSettings, progress: bool = False, arms: tuple[str, ...] = MPC_ARMS
) -> list[dict[str, Any]]:
    """``mpc/rti-step`` and ``mpc/rti-step/arm24``: seconds = the median RTI step;
    ``compute_ms`` {median, max} (also as ``median_ms``, ``max_ms``).

    Parameters
    ----------
    arms : tuple of str
        Any of :data:`MPC_ARMS`: "planar" (``mpc/rti-step``), "arm24"
        (``mpc/rti-step/arm24``); both as generated C when a compiler is there.

    Returns
    -------
    list of dict
        One case per arm; a failed step makes its case an "error" case.
    """
    from ocp import tasks
    from ocp.compiled import compiler_available

    out = []
    for arm in arms:
        if arm == "planar":
            cfg, tensions, case_id, name = tasks.default_config(), None, MPC_ID, "mpc: RTI step"
            compiled = compiler_available()
        elif arm == "arm24":
            cfg, tensions = tasks.arm24_config(), tasks.ARM24_TENSIONS
            case_id, name = MPC_ARM24_ID, "mpc: RTI step, 24-strain arm"
            compiled = compiler_available()
        else:
            raise ValueError(f"arms: expected names from {MPC_ARMS}, got {arm!r}")
        out.append(_rti_case(settings, case_id, name, cfg, tensions, compiled, progress))
    return out


def _rti_case(
    settings: BenchSettings,
    case_id: str,
    name: str,
    cfg: Any,
    tensions: Any,
    compiled: bool,
    progress: bool,
) -> dict[str, Any]:
    """One arm's setpoint task under the RTI, as ``pcs-sym mpc`` runs it."""
    from ocp import tasks

    say(progress, f"{name}: {settings.mpc_time:g} s of the setpoint task under the RTI")
    model = build_model(cfg)
    if tensions is None:
        task = tasks.setpoint_task(model, duration=settings.mpc_time)
    else:
        task = tasks.setpoint_task(model, tensions, duration=settings.mpc_time)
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
        name,
        1e-3 * ms["median"],
        f"sample time ({sample:g} s)",
        sample,
        case_id=case_id,
        compute_ms=dict(ms),
        cpu_ms=run.compute_cpu_ms,
        median_ms=ms["median"],
        max_ms=ms["max"],
        steps=len(run.steps),
        failed_steps=run.failed_steps,
        breakdown_ms=breakdown,
        rti_compiled=compiled,
        tracking_error_m=res["tip_error_rms_m"],
        final_tip_error_m=res["final_tip_error_m"],
        n=model.n,
        n_u=model.n_u,
        horizon=problem.horizon,
        duration_s=settings.mpc_time,
    )
    if run.failed_steps:
        return failed(
            name, entry["baseline"], f"{run.failed_steps} RTI steps failed", case_id=case_id
        )
    return entry
