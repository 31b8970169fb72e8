"""``peer/mujoco-dynamics`` at equal accuracy: each code refined until its tip error meets a target.

The rod, loads and horizon are those of :mod:`pcs_sym.bench.peers.mujoco_cable`; both codes
are inextensible and unshearable there (pcs-sym's strain mode ``kz``, MuJoCo's cable), so
stretch plays no part in the comparison.

- **reference**: pcs-sym's bending-only rod with N/4, N/2 and N sections
  (N = ``reference_sections``), CVODES at rtol 1e-10 / atol 1e-12, tips every millisecond;
  the observed order p = log₂(‖y_{N/2} − y_{N/4}‖ / ‖y_N − y_{N/2}‖) checks that the
  sections' error is in its asymptotic c/N² range, and the reference is the Richardson
  value R = y_N + (y_N − y_{N/2}) / 3 (order 2). Its error is bounded by two estimates:
  ‖y_N − y_{N/2}‖ / 3 (y_N's) and R's change from the extrapolation of N/4 and N/2.
- **ladders**: pcs-sym as a user runs it (``simulate`` with its default method,
  :func:`~pcs_sym.bench.default_path.default_run`) for each section count of
  ``mujoco_pcs_ladder`` and each rtol of ``mujoco_pcs_rtols`` (atol = rtol / 100; the
  tightest first, to see whether N is fine enough, then the loosest first); MuJoCo for each
  segment count of ``mujoco_ladder`` at a step of 1/ω_max (half its stability limit).
  MuJoCo's ladder runs first and stops at the first rung whose largest tip error against
  R, over L, is ≤ ``mujoco_target_error_L``; pcs-sym's stops at the first rung at least as
  accurate as both that target and MuJoCo's chosen rung (``pcs_target_tip_error_L``), so
  pcs-sym is timed at an equal or better tip error.
- **timing**: the first rung that meets the target of each code, best of ``repeats`` runs;
  MuJoCo's step halved at its rung measures its time-step error (``mujoco_dt_halved_change_L``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ...simulate import closed_loop, simulate
from ..common import best_of, say
from ..default_path import default_run
from ..settings import ATOL, RTOL, BenchSettings
from .pyelastica import _peer_rod_model, _tip_error

__all__ = ["richardson_reference", "equal_accuracy_dynamics"]

#: Tolerances of the reference runs.
REFERENCE_RTOL, REFERENCE_ATOL = 1e-10, 1e-12


def richardson_reference(
    tips: list[np.ndarray], length: float
) -> tuple[np.ndarray, dict[str, Any]]:
    """R = y_N + (y_N − y_{N/2}) / 3 from tips at N/4, N/2, N sections (same time grid).

    Returns
    -------
    (R, facts): ``reference_convergence_L`` (largest ‖y_{N/2} − y_{N/4}‖ and ‖y_N − y_{N/2}‖
    over the run, over L), ``reference_order`` (their observed order, log₂ of the ratio),
    ``reference_error_estimate_L`` (‖y_N − y_{N/2}‖ / 3 / L: y_N's estimated error) and
    ``reference_extrapolation_change_L`` (R against the same extrapolation from N/4 and N/2:
    the coarser R's estimated error, an upper estimate of R's).

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 5)[:, None] * np.ones(3)
    >>> R, facts = richardson_reference([t + 16.0, t + 4.0, t + 1.0], 1.0)  # y = t + c/N²
    >>> float(np.max(np.abs(R - t))), facts["reference_order"]
    (0.0, 2.0)
    """
    quarter, half, full = tips
    d1 = float(np.max(np.linalg.norm(half - quarter, axis=1)))
    d2 = float(np.max(np.linalg.norm(full - half, axis=1)))
    order = float(np.log2(d1 / d2)) if d2 > 0 else None
    coarse, R = half + (half - quarter) / 3.0, full + (full - half) / 3.0
    return R, {
        "reference_convergence_L": [d1 / length, d2 / length],
        "reference_order": order,
        "reference_error_estimate_L": d2 / 3.0 / length,
        "reference_extrapolation_change_L": float(
            np.max(np.linalg.norm(R - coarse, axis=1)) / length
        ),
    }


def _pcs_ladder(
    settings: BenchSettings,
    error: Callable[[Any], float],
    errors: list[str],
    progress: bool,
    target: float,
) -> tuple[list[dict[str, Any]], tuple[Any, Any, dict[str, Any]]]:
    """pcs-sym's rungs: per section count, the tightest rtol first (is N fine enough?), then,
    if it met the target, the looser ones from the loosest; the first (N, rtol) that meets it.

    Returns the rungs run (``sections``, ``rtol``, ``tip_error_L``, ``seconds``,
    ``pcs_method``, ``chosen``) and the chosen one's (loop, trajectory, :func:`default_run`
    facts); when none meets the target, the last section count at its tightest rtol.
    """
    rod, T = settings.rod, settings.rod_horizon
    rungs: list[dict[str, Any]] = []
    last: tuple[Any, Any, dict[str, Any]] | None = None
    for n in settings.mujoco_pcs_ladder:
        loop = closed_loop(_peer_rod_model(rod, n, settings.rod_quadrature_points, ("kz",)))
        *looser, tightest = sorted(settings.mujoco_pcs_rtols, reverse=True)
        for k, rtol in enumerate([tightest, *looser]):
            say(progress, f"mujoco: pcs-sym with {n} sections at rtol {rtol:g}")
            traj, path = default_run(loop, T, rtol=rtol, atol=rtol * ATOL / RTOL)
            if not traj.success:
                errors.append(f"pcs-sym simulation failed ({n} sections): {traj.message}")
            err = error(traj)
            rungs.append(
                {
                    "sections": n,
                    "rtol": rtol,
                    "tip_error_L": err,
                    "seconds": traj.wall_time_s,
                    "pcs_method": path["pcs_method"],
                    "chosen": False,
                }
            )
            if k == 0:
                last = (loop, traj, {**path, "rung": len(rungs) - 1})
                if err > target:
                    break  # N too coarse at any tolerance
            elif err <= target:
                last = (loop, traj, {**path, "rung": len(rungs) - 1})
                break
        else:
            break  # N met the target at its tightest rtol, none looser did
        if err <= target:
            break
    assert last is not None, "mujoco_pcs_ladder is empty"
    loop, traj, path = last
    rungs[path.pop("rung")]["chosen"] = True
    return rungs, (loop, traj, path)


def equal_accuracy_dynamics(
    mj: Any, settings: BenchSettings, progress: bool, mujoco_dynamics: Callable[..., dict[str, Any]]
) -> dict[str, Any]:
    """The facts of ``peer/mujoco-dynamics`` (the module docstring); the caller makes the case.

    Returns
    -------
    dict
        ``seconds`` and ``baseline_seconds`` (pcs-sym's and MuJoCo's wall time at their
        chosen rungs), ``tip_error_L`` {"pcs_sym", "peer"}, ``target_tip_error_L``,
        ``pcs_target_tip_error_L`` (the smaller of it and MuJoCo's chosen error),
        ``equal_accuracy`` (MuJoCo met the target, pcs-sym its own), ``pcs_ladder``,
        ``mujoco_ladder`` and the reference's facts; ``errors``: what failed (empty when all ran).
    """
    rod, L, T = settings.rod, settings.rod.length, settings.rod_horizon
    points, target = settings.rod_quadrature_points, settings.mujoco_target_error_L
    N = settings.reference_sections
    levels = [max(1, N // 4), max(1, N // 2), N]
    say(progress, f"mujoco: the reference, pcs-sym at {levels} sections, {T:g} s")
    runs = [
        simulate(
            closed_loop(_peer_rod_model(rod, n, points, modes=("kz",))),
            T,
            method="cvodes",
            rtol=REFERENCE_RTOL,
            atol=REFERENCE_ATOL,
            dt_out=1e-3,
        )
        for n in levels
    ]
    errors = [
        f"pcs-sym reference ({n} sections): {r.message}"
        for n, r in zip(levels, runs, strict=True)
        if not r.success
    ]
    ref_t = runs[-1].t
    ref_tip, facts = richardson_reference([np.asarray(r.tip_position) for r in runs], L)
    swing = np.linalg.norm(ref_tip - ref_tip[0], axis=1) / L

    def pcs_error(traj: Any) -> float:
        return _tip_error(traj.t, traj.tip_position, ref_t, ref_tip) / L

    mj_rungs: list[dict[str, Any]] = []
    mdyn: dict[str, Any] = {}
    n_el = 0
    for n_el in settings.mujoco_ladder:
        say(progress, f"mujoco: MuJoCo with {n_el} segments")
        mdyn = mujoco_dynamics(mj, rod, n_el, T)
        err = (
            _tip_error(mdyn["t"], mdyn["tip"], ref_t, ref_tip) / L
            if mdyn["finite"]
            else float("inf")
        )
        if not mdyn["finite"]:
            errors.append(f"MuJoCo rollout diverged ({n_el} segments)")
        mj_rungs.append(
            {
                "elements": n_el,
                "tip_error_L": err,
                "seconds": mdyn["wall_s"],
                "dt": mdyn["dt"],
                "steps": mdyn["steps"],
                "omega_max": mdyn["omega_max"],
            }
        )
        if err <= target:
            break
    finest = n_el
    mj_seconds = best_of(
        lambda: float(mujoco_dynamics(mj, rod, finest, T)["wall_s"]),
        settings.repeats,
        mdyn["wall_s"],
    )
    halved = mujoco_dynamics(mj, rod, finest, T, dt_factor=0.5)
    dt_change = _tip_error(halved["t"], halved["tip"], mdyn["t"], mdyn["tip"]) / L

    # pcs-sym at least as accurate as the target and as MuJoCo's chosen rung
    pcs_target = min(target, mj_rungs[-1]["tip_error_L"])
    pcs_rungs, (loop, traj, path) = _pcs_ladder(settings, pcs_error, errors, progress, pcs_target)
    rtol, atol = path["pcs_tolerances"]

    calls: list[float] = []

    def pcs_once() -> float:
        method = path["pcs_default_method"]
        start = time.perf_counter()
        run = simulate(loop, T, method=method, rtol=rtol, atol=atol, dt_out=1e-3)
        calls.append(time.perf_counter() - start)
        return run.wall_time_s

    pcs_seconds = best_of(pcs_once, max(2, settings.repeats), traj.wall_time_s)
    vm = simulate(loop, T, method="cvodes", rtol=rtol, atol=atol, dt_out=1e-3)
    chosen = next(r for r in pcs_rungs if r["chosen"])

    err_pcs, err_mj = chosen["tip_error_L"], mj_rungs[-1]["tip_error_L"]
    return {
        "seconds": pcs_seconds,
        "baseline_seconds": mj_seconds,
        "tip_error_L": {"pcs_sym": err_pcs, "peer": err_mj},
        "target_tip_error_L": target,
        "pcs_target_tip_error_L": pcs_target,
        "equal_accuracy": bool(err_pcs <= pcs_target and err_mj <= target),
        "pcs_sections": chosen["sections"],
        "pcs_rtol": chosen["rtol"],
        "mujoco_elements": finest,
        "pcs_ladder": pcs_rungs,
        "mujoco_ladder": mj_rungs,
        "horizon_s": T,
        **path,
        "pcs_cvodes_seconds": vm.wall_time_s,
        # the whole simulate call (its output's tip poses and validity check too), best run
        "pcs_call_seconds": min(calls),
        "pcs_success": traj.success,
        "pcs_rhs_evaluations": traj.n_rhs,
        "mujoco_dt": mdyn["dt"],
        "mujoco_steps": mdyn["steps"],
        "mujoco_omega_max": mdyn["omega_max"],
        "mujoco_dt_halved_change_L": dt_change,
        "reference": (
            f"Richardson extrapolation (order 2) of pcs-sym, strain mode kz, {levels[1]} and "
            f"{levels[2]} sections, CVODES rtol {REFERENCE_RTOL:g} atol {REFERENCE_ATOL:g}"
        ),
        "reference_sections": levels,
        **facts,
        "reference_seconds": float(sum(r.wall_time_s for r in runs)),
        "reference_success": all(r.success for r in runs),
        "tip_swing_max_over_L": float(np.max(swing)),
        "errors": errors,
    }
