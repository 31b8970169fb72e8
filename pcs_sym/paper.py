"""The paper's experiments a1–a4, b1–b2, c1–c2 (§ Numerical Setup and Results), and the CLI.

Setting (the paper and its code): the 4-section octopus arm, strains regulated
per section towards ξ_d = (0,0,0,1,d,0), i.e. a shear-along-y deviation d
(component ``ey``, the "ξ_y" of the paper's figures), d = 0.5, from rest at
the straight rod, under a constant tip load along +y of the base frame,
scalar gains × I. "Twist" experiments regulate the strain rate q̇ to
q̇_d = d (1/s) (reference q_d(t) = q̇_d t); "position" experiments regulate q
to q_d. Gains from the paper's text and code; where it gives none, our choice
is stated in ``EXPERIMENTS``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .config import RobotConfig, config_from_dict, octopus_arm
from .control import PDController, Reference
from .dynamics import PCSModel, build_model
from .simulate import Trajectory, closed_loop, simulate

__all__ = [
    "Experiment",
    "EXPERIMENTS",
    "run_experiment",
    "run_paper",
    "steady_state_error",
]


@dataclass(frozen=True)
class Experiment:
    """One of the paper's figures: plant, law and gains."""

    key: str
    title: str
    kind: str  # "rate" (strain twist) or "position"
    cable: bool  # cable-driven law (cancels F) vs fluid-driven (F = 0 in the law)
    tip_load: float  # N along +y of the base frame
    Kp: float
    Kd: float
    Ki: float = 0.0
    underwater: bool = False
    compensate_gravity: bool = False
    compensate_drag: bool = False
    gains_source: str = "paper"
    both_readings: bool = False


def _experiments(*items: Experiment) -> dict[str, Experiment]:
    return {e.key: e for e in items}


_CABLE_10N: dict[str, Any] = {"cable": True, "tip_load": 10.0, "Kp": 4.0, "Kd": 5.5}

EXPERIMENTS: dict[str, Experiment] = _experiments(
    Experiment(
        key="a1",
        title="a1) cable-driven, strain-twist setpoint, terrestrial, 10 N",
        kind="rate",
        **_CABLE_10N,
        gains_source="paper code: Kp 4.0, Kd 5.5 (cable, 10 N)",
    ),
    Experiment(
        key="a2",
        title="a2) fluid-actuated, strain-twist setpoint, terrestrial, 10 N",
        kind="rate",
        cable=False,
        tip_load=10.0,
        Kp=3.5,
        Kd=0.34,
        gains_source="paper figure: Kp 3.5, Kd 0.34",
    ),
    Experiment(
        key="a3",
        title="a3) fluid-actuated, strain-twist setpoint, underwater (drag), 10 N",
        kind="rate",
        cable=False,
        tip_load=10.0,
        Kp=4.0,
        Kd=0.5,
        underwater=True,
        compensate_drag=True,
        gains_source="paper figure: Kp 4.0, Kd 0.5 (drag)",
    ),
    Experiment(
        key="a4",
        title="a4) cable-driven, strain-twist regulation, 0.2 N",
        kind="rate",
        cable=True,
        tip_load=0.2,
        Kp=50.0,
        Kd=5.42,
        gains_source="paper figure: Kp 50, Kd 5.42",
    ),
    Experiment(
        key="b1",
        title="b1) cable-driven position control, no gravity compensation, 10 N",
        kind="position",
        **_CABLE_10N,
        gains_source="ours: the a1 gains",
        both_readings=True,
    ),
    Experiment(
        key="b2",
        title="b2) gravity-compensated position control, 10 N",
        kind="position",
        **_CABLE_10N,
        compensate_gravity=True,
        gains_source="ours: the a1 gains",
        both_readings=True,
    ),
    Experiment(
        key="c1",
        title="c1) cable-driven gravity-compensated position control (PID), 10 N",
        kind="position",
        **_CABLE_10N,
        Ki=0.5,
        compensate_gravity=True,
        gains_source="paper code: Ki 0.5 (benchmark.sh)",
        both_readings=True,
    ),
    Experiment(
        key="c2",
        title="c2) cable-driven gravity-compensated velocity control, 10 N",
        kind="rate",
        **_CABLE_10N,
        compensate_gravity=True,
        gains_source="ours: the a1 gains",
    ),
)

DESIRED_STRAIN = 0.5


def experiment_config(exp: Experiment, base: RobotConfig | None = None) -> RobotConfig:
    """The plant of an experiment: the paper's arm with its tip load and medium."""
    base = octopus_arm() if base is None else base
    env = {"fluid_density": 997.0 if exp.underwater else 0.0}
    loads = [{"kind": "tip_wrench", "force": [0.0, exp.tip_load, 0.0], "frame": "base"}]
    return config_from_dict(
        {"environment": env, "loads": loads, "actuators": [{"kind": "generalized"}]}, base=base
    )


def reference_for(exp: Experiment, model: PCSModel, d: float = DESIRED_STRAIN) -> Reference:
    idx = model.config.rod.strain_modes.index("ey")
    m = len(model.config.rod.strain_modes)
    target = np.zeros(model.n)
    target[idx::m] = d
    return Reference.rate(target) if exp.kind == "rate" else Reference.setpoint(target)


def controller_for(
    exp: Experiment, model: PCSModel, reading: str = "paper", d: float = DESIRED_STRAIN
) -> PDController:
    return PDController(
        Kp=exp.Kp,
        Kd=exp.Kd,
        Ki=exp.Ki,
        reference=reference_for(exp, model, d),
        cancel_load=exp.cable,
        compensate_gravity=exp.compensate_gravity,
        compensate_drag=exp.compensate_drag,
        reading=reading,
        name=exp.key,
    )


def steady_state_error(
    traj: Trajectory, reference: Reference, *, rate: bool, fraction: float = 0.05
) -> float:
    """Mean over the last ``fraction`` of the run of ‖y − y_d‖ / ‖y_d‖ (y = q or q̇)."""
    k0 = int(np.floor((1 - fraction) * (len(traj.t) - 1)))
    t = traj.t[k0:]
    if rate:
        y, y_d = traj.dq[k0:], np.tile(reference.dq_d, (len(t), 1))
    else:
        y = traj.q[k0:]
        y_d = reference.q_d[None, :] + t[:, None] * reference.dq_d[None, :]
    return float(np.mean(np.linalg.norm(y - y_d, axis=1) / np.linalg.norm(y_d, axis=1)))


def _response_metrics(
    traj: Trajectory, model: PCSModel, reference: Reference, rate: bool
) -> dict[str, float]:
    """Settling time (2 %) and overshoot of each section's ξ_y, worst section (python-control)."""
    import control

    idx = model.config.rod.strain_modes.index("ey")
    m = len(model.config.rod.strain_modes)
    settling, overshoot = [], []
    for i in range(model.config.rod.sections):
        k = i * m + idx
        y = traj.dq[:, k] if rate else traj.q[:, k]
        y_final = reference.dq_d[k] if rate else reference.q_d[k]
        try:
            info = control.step_info(y, T=traj.t, yfinal=y_final, SettlingTimeThreshold=0.02)
            settling.append(float(info["SettlingTime"]))
            overshoot.append(float(info["Overshoot"]))
        except (IndexError, ValueError):  # never reaches the band step_info needs: by hand
            outside = np.nonzero(np.abs(y - y_final) > 0.02 * abs(y_final))[0]
            never = len(outside) and outside[-1] == len(y) - 1
            settling.append(
                np.inf if never else float(traj.t[outside[-1] + 1]) if len(outside) else 0.0
            )
            peak = np.max(np.sign(y_final) * y)
            overshoot.append(max(0.0, 100 * (peak - abs(y_final)) / abs(y_final)))
    return {
        "settling_time_s": float(np.max(settling)),
        "overshoot_percent": float(np.max(overshoot)),
    }


def run_experiment(
    key: str,
    *,
    T: float = 25.0,
    reading: str = "paper",
    method: str = "BDF",
    base: RobotConfig | None = None,
    gravity: Any = None,
    dt_out: float = 1e-2,
    progress: bool = False,
    model: PCSModel | None = None,
) -> tuple[Trajectory, dict[str, Any], PCSModel, Reference]:
    """Simulate one experiment; returns the trajectory, its metrics, the model and the reference."""
    exp = EXPERIMENTS[key]
    if model is None:
        cfg = experiment_config(exp, base)
        if gravity is not None:
            gx, gy, gz = (float(g) for g in gravity)
            cfg = replace(cfg, environment=replace(cfg.environment, gravity=(gx, gy, gz)))
        model = build_model(cfg)
    ctrl = controller_for(exp, model, reading)
    traj = simulate(closed_loop(model, ctrl), T, method=method, dt_out=dt_out, progress=progress)
    rate = exp.kind == "rate"
    metrics = {
        "steady_state_error": steady_state_error(traj, ctrl.reference, rate=rate)
        if traj.success
        else None,
        "wall_time_s": traj.wall_time_s,
        "rhs_evaluations": traj.n_rhs,
        "steps": traj.n_steps,
        "success": traj.success,
        "message": traj.message,
        "reading": reading,
        "method": method,
        "horizon_s": T,
    }
    if traj.success:
        metrics.update(_response_metrics(traj, model, ctrl.reference, rate))
    return traj, metrics, model, ctrl.reference


def run_paper(
    out: str | Path,
    *,
    quick: bool = False,
    progress: bool = True,
    method: str = "BDF",
    base: RobotConfig | None = None,
) -> dict[str, Any]:
    """Run every experiment, write one PNG each, a GIF, ``report.md`` and ``results.json``."""
    from .plotting import animate_backbone, plot_backbones, plot_strains

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    T = 5.0 if quick else 25.0
    results: dict[str, Any] = {}
    models: dict[tuple[float, bool], PCSModel] = {}
    for key, exp in EXPERIMENTS.items():
        mkey = (exp.tip_load, exp.underwater)
        if mkey not in models:
            models[mkey] = build_model(experiment_config(exp, base))
        model = models[mkey]
        readings = ("paper", "physical") if exp.both_readings else ("paper",)
        entry: dict[str, Any] = {
            "title": exp.title,
            "gains": {"Kp": exp.Kp, "Kd": exp.Kd, "Ki": exp.Ki},
            "gains_source": exp.gains_source,
            "kind": exp.kind,
        }
        for reading in readings:
            if progress:
                print(f"[paper] {key} ({reading} reading), {T:g} s …", flush=True)
            traj, metrics, model, ref = run_experiment(
                key, T=T, reading=reading, method=method, model=model
            )
            if reading == "paper":
                entry.update(metrics)
                fig_path = out / f"{key}.png"
                rate = exp.kind == "rate"
                ann = f"Kp={exp.Kp:g}, Kd={exp.Kd:g}" + (f", Ki={exp.Ki:g}" if exp.Ki else "")
                ann += f", tip load {exp.tip_load:g} N"
                if traj.success:
                    plot_strains(
                        traj,
                        model,
                        rate=rate,
                        reference=DESIRED_STRAIN if rate else DESIRED_STRAIN,
                        title=exp.title,
                        path=fig_path,
                        annotation=ann,
                    )
                    entry["figure"] = str(fig_path)
                else:
                    entry["figure"] = None
                if key == "b2" and traj.success:
                    entry["animation"] = str(
                        animate_backbone(traj, model, out / "b2_shape.gif", title=exp.title)
                    )
                    plot_backbones(traj, model, path=out / "b2_shapes.png", title=exp.title)
            else:
                entry["physical_reading"] = metrics
        results[key] = entry
    report = out / "report.md"
    report.write_text(_report_markdown(results, T, quick, method))
    summary = {"experiments": results, "report": str(report), "horizon_s": T, "quick": quick}
    (out / "results.json").write_text(json.dumps(_clean(summary), indent=2))
    return summary


def _clean(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _fmt(x: Any, spec: str = ".3g") -> str:
    if x is None:
        return "—"
    if isinstance(x, float) and not np.isfinite(x):
        return "—"
    return format(x, spec) if isinstance(x, (float, int)) else str(x)


def _report_markdown(results: dict[str, Any], T: float, quick: bool, method: str) -> str:
    lines = [
        "# pcs-sym: the paper's experiments",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M:%S')} by `pcs-sym paper`"
        f"{' --quick' if quick else ''}; horizon {T:g} s, integrator {method} "
        "(rtol 1e-7, atol 1e-9, exact Jacobian), output every 10 ms.",
        "",
        "Steady-state error: mean of ‖y − y_d‖/‖y_d‖ over the last 5 % of the run, y = q "
        "(position experiments) or q̇ (twist experiments), all 24 strains. Settling time (2 %) and "
        "overshoot: worst section's ξ_y (python-control `step_info`).",
        "",
        "| exp | law | reading | steady-state error | settling (s) | overshoot (%) | wall (s) "
        "| RHS evals |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for key, e in results.items():
        law = (
            "PID" if e["gains"]["Ki"] else "PD"
        ) + f" Kp={e['gains']['Kp']:g} Kd={e['gains']['Kd']:g}"
        rows = [("paper", e)]
        if "physical_reading" in e:
            rows.append(("physical", e["physical_reading"]))
        for reading, m in rows:
            lines.append(
                f"| {key} | {law} | {reading} | {_fmt(m.get('steady_state_error'))} | "
                f"{_fmt(m.get('settling_time_s'))} | {_fmt(m.get('overshoot_percent'))} | "
                f"{_fmt(m.get('wall_time_s'), '.2f')} | {m.get('rhs_evaluations')} |"
            )
    lines += [
        "",
        "Figures: "
        + ", ".join(f"[{k}]({k}.png)" for k in results)
        + "; shape: [b2_shape.gif](b2_shape.gif).",
        "",
    ]
    for key, e in results.items():
        lines += [
            f"## {e['title']}",
            "",
            f"- gains: {e['gains_source']}",
            f"- solver: {e.get('message')}",
        ]
        if e.get("figure"):
            lines += ["", f"![{key}]({key}.png)"]
        lines.append("")
    return "\n".join(lines)
