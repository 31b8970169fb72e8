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

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_path, save_figure, write_json, write_text
from .config import RobotConfig, config_from_dict, octopus_arm
from .control import PDController, Reference
from .control.registry import DESIRED_STRAIN, ControllerOptions, pd_law, strain_reference
from .functions import PCSModel, build_model
from .simulate import ClosedLoop, Trajectory, closed_loop, simulate

__all__ = [
    "Experiment",
    "EXPERIMENTS",
    "Setting",
    "settings_for",
    "slowest_mode",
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
    theorem: str = ""
    gravity: bool = True  # the theorem's setting: the config's (paper's) 𝒢, or none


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
        theorem="Theorem 2 (cable-driven PD, eq. pd_controller_no_grav), without gravity",
        gravity=False,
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
        theorem="Corollary 1 (fluid-driven PD, eq. pd_controller_fluidic), without gravity",
        gravity=False,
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
        theorem="Corollary 1 (fluid-driven PD, eq. pd_controller_fluidic), without gravity",
        gravity=False,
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
        theorem="Theorem 2 (cable-driven PD, eq. pd_controller_no_grav), without gravity",
        gravity=False,
    ),
    Experiment(
        key="b1",
        title="b1) cable-driven position control, no gravity compensation, 10 N",
        kind="position",
        **_CABLE_10N,
        gains_source="ours: the a1 gains",
        both_readings=True,
        theorem="Theorem 2's law under the paper's gravity, uncompensated: the offset that "
        "Theorem 3 announces",
        gravity=True,
    ),
    Experiment(
        key="b2",
        title="b2) gravity-compensated position control, 10 N",
        kind="position",
        **_CABLE_10N,
        compensate_gravity=True,
        gains_source="ours: the a1 gains",
        both_readings=True,
        theorem="Theorem 3 (gravity/buoyancy-compensated PD, eq. control_grav_buoy), with gravity",
        gravity=True,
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
        theorem="Theorem 3 (gravity-compensated PID, eq. cable_control_grav_all), with gravity",
        gravity=True,
    ),
    Experiment(
        key="c2",
        title="c2) cable-driven gravity-compensated velocity control, 10 N",
        kind="rate",
        **_CABLE_10N,
        compensate_gravity=True,
        gains_source="ours: the a1 gains",
        theorem="Theorem 3 (gravity/buoyancy-compensated PD, eq. control_grav_buoy), with gravity",
        gravity=True,
    ),
)


def experiment_config(exp: Experiment, base: RobotConfig | None = None) -> RobotConfig:
    """The plant of an experiment: the paper's arm with its tip load and medium."""
    base = octopus_arm() if base is None else base
    env = {"fluid_density": 997.0 if exp.underwater else 0.0}
    loads = [{"kind": "tip_wrench", "force": [0.0, exp.tip_load, 0.0], "frame": "base"}]
    return config_from_dict(
        {"environment": env, "loads": loads, "actuators": [{"kind": "generalized"}]}, base=base
    )


def reference_for(exp: Experiment, model: PCSModel, d: float = DESIRED_STRAIN) -> Reference:
    """ξ_y = ξ*_y + d along the rod: a rate (twist) or position setpoint
    (:func:`pcs_sym.control.registry.strain_reference`, as the CLI's laws)."""
    return strain_reference(model, d, rate=exp.kind == "rate")


def controller_for(
    exp: Experiment, model: PCSModel, reading: str = "paper", d: float = DESIRED_STRAIN
) -> PDController:
    """The experiment's law: the registry's PD/PID family (:func:`pcs_sym.control.registry.
    pd_law`, as ``--controller pd…``) with its gains, reference and compensations."""
    gains = ControllerOptions(setpoint=d, kp=exp.Kp, kd=exp.Kd, ki=exp.Ki, reading=reading)
    law = pd_law(
        reference_for(exp, model, d),
        gains,
        cable=exp.cable,
        gravity=exp.compensate_gravity,
        integral=exp.Ki != 0,
        drag=exp.compensate_drag,
    )
    law.name = exp.key
    return law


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

    layout = model.basis
    ys = layout.section_means(traj.dq if rate else traj.q, "ey")
    finals = layout.section_means(reference.dq_d if rate else reference.q_d, "ey")
    settling, overshoot = [], []
    for i in range(layout.sections):
        y, y_final = ys[:, i], finals[i]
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


@dataclass(frozen=True)
class Setting:
    """One run of an experiment: gravity on (the config's 𝒢) or off, and the reading of u."""

    label: str
    gravity: bool
    reading: str
    description: str


def settings_for(exp: Experiment) -> list[Setting]:
    """The theorem's setting first (label ``"theorem"``), then the labelled extras.

    a1–a4 (no gravity by hypothesis) also run under the paper's 𝒢, uncompensated;
    b1 also runs with gravity off (the setting of the paper's code); the laws with
    two readings (b1, b2, c1) also run in the physical reading.
    """
    grav = "the paper's gravity" if exp.gravity else "no gravity"
    if exp.compensate_gravity:
        grav += ", compensated"
    elif exp.gravity:
        grav += ", uncompensated"
    out = [Setting("theorem", exp.gravity, "paper", f"{grav} (the theorem's setting)")]
    if not exp.gravity:
        out.append(
            Setting(
                "gravity_uncompensated",
                True,
                "paper",
                "the paper's gravity, uncompensated (outside the theorem's hypothesis)",
            )
        )
    elif not exp.compensate_gravity:
        out.append(Setting("gravity_off", False, "paper", "gravity off (as in the paper's code)"))
    if exp.both_readings:
        out.append(Setting("physical", exp.gravity, "physical", f"{grav}, physical reading"))
        if exp.gravity and not exp.compensate_gravity:
            out.append(
                Setting("gravity_off_physical", False, "physical", "gravity off, physical reading")
            )
    return out


def _setting(exp: Experiment, label: str) -> Setting:
    for s in settings_for(exp):
        if s.label == label:
            return s
    labels = ", ".join(s.label for s in settings_for(exp))
    raise ValueError(f"setting: expected one of {labels} for {exp.key}, got {label!r}")


#: the steady-state error an experiment must reach to count as settled
SETTLED = 1e-2


def slowest_mode(loop: ClosedLoop, reference: Reference, t: float) -> dict[str, float]:
    """The closed loop's slowest mode, linearized about the reference state at time ``t``.

    Eigenvalues λ of ∂ẋ/∂x (exact CasADi Jacobian of the closed loop) at
    x = (q_d(t), q̇_d, 0); the slowest is the one of largest real part. Returns its
    decay rate σ = −Re λ (1/s; negative: unstable), its frequency |Im λ|/2π (Hz)
    and the time constant 1/σ (s).
    """
    x = np.concatenate([reference.q_d + reference.dq_d * t, reference.dq_d, np.zeros(loop.n_z)])
    lam = np.linalg.eigvals(np.asarray(loop.jac(t, x), dtype=float).reshape(loop.nx, loop.nx))
    k = int(np.argmax(lam.real))
    sigma = float(-lam[k].real)
    return {
        "decay_rate_per_s": sigma,
        "frequency_hz": float(abs(lam[k].imag) / (2 * np.pi)),
        "time_constant_s": 1.0 / sigma if sigma > 0 else float("inf"),
        "at_time_s": float(t),
    }


def _max_shear(traj: Trajectory, model: PCSModel) -> float:
    """Largest |ξ_y| deviation (section mean) over the sections at the end of the run."""
    if not len(traj.t):
        return float("nan")
    return float(np.abs(model.basis.section_means(traj.q[-1], "ey")).max())


def experiment_model(
    exp: Experiment, gravity_on: bool, base: RobotConfig | None = None, gravity: Any = None
) -> PCSModel:
    """The plant of an experiment with the config's gravity (``gravity_on``) or none."""
    cfg = experiment_config(exp, base)
    g = gravity if gravity is not None else (None if gravity_on else (0.0, 0.0, 0.0))
    if g is not None:
        gx, gy, gz = (float(v) for v in g)
        cfg = replace(cfg, environment=replace(cfg.environment, gravity=(gx, gy, gz)))
    return build_model(cfg)


def run_experiment(
    key: str,
    *,
    T: float = 25.0,
    setting: str = "theorem",
    reading: str | None = None,
    method: str = "BDF",
    base: RobotConfig | None = None,
    gravity: Any = None,
    dt_out: float = 1e-2,
    progress: bool = False,
    model: PCSModel | None = None,
) -> tuple[Trajectory, dict[str, Any], PCSModel, Reference]:
    """Simulate one experiment in one setting; returns the trajectory, metrics, model, reference.

    ``setting`` is a label of :func:`settings_for` (default: the theorem's);
    ``gravity`` (a world vector) and ``reading`` override it. The metrics hold the
    steady-state error, settling time and overshoot and, where the theorem's
    hypotheses hold (paper reading, gravity absent or compensated:
    ``hypotheses_hold``), the slowest closed-loop mode about the reference at ``T``
    (:func:`slowest_mode`) and, when the error is above
    :data:`SETTLED`, ``horizon_needed_s``: T + ln(error / SETTLED) / σ, the horizon at
    which the slowest mode, decaying at its rate at T from the error measured at T,
    would bring the error below :data:`SETTLED`.
    """
    exp = EXPERIMENTS[key]
    st = _setting(exp, setting)
    reading = st.reading if reading is None else reading
    if model is None:
        model = experiment_model(exp, st.gravity, base, gravity)
    ctrl = controller_for(exp, model, reading)
    loop = closed_loop(model, ctrl)
    traj = simulate(loop, T, method=method, dt_out=dt_out, progress=progress)
    rate = exp.kind == "rate"
    err = steady_state_error(traj, ctrl.reference, rate=rate) if traj.success else None
    g = np.asarray(model.config.environment.gravity, dtype=float)
    metrics: dict[str, Any] = {
        "steady_state_error": err,
        "setting": st.label,
        "setting_description": st.description,
        "gravity": g.tolist(),
        "wall_time_s": traj.wall_time_s,
        "rhs_evaluations": traj.n_rhs,
        "steps": traj.n_steps,
        "success": traj.success,
        "message": traj.message,
        "reading": reading,
        "method": method,
        "horizon_s": T,
        "max_shear_at_end": _max_shear(traj, model),
    }
    # Theorems 2/3 make the reference the closed loop's attractor only in the paper reading
    # and with gravity absent or compensated; elsewhere a linearization about it means little
    hypotheses = reading == "paper" and (not np.any(g != 0) or exp.compensate_gravity)
    metrics["hypotheses_hold"] = hypotheses
    if traj.success:
        metrics.update(_response_metrics(traj, model, ctrl.reference, rate))
    if traj.success and hypotheses:
        mode = slowest_mode(loop, ctrl.reference, T)
        metrics["slowest_mode"] = mode
        sigma = mode["decay_rate_per_s"]
        if err is not None and err > SETTLED:
            metrics["horizon_needed_s"] = (
                T + float(np.log(err / SETTLED)) / sigma if sigma > 0 else float("inf")
            )
    return traj, metrics, model, ctrl.reference


#: experiments whose shape is animated (a twist experiment, the offset case, the compensated one)
ANIMATED = ("a1", "b1", "b2")


def _figure(traj: Trajectory, model: PCSModel, exp: Experiment, path: Path, title: str) -> str:
    from .plotting import plot_strains

    ann = f"Kp={exp.Kp:g}, Kd={exp.Kd:g}" + (f", Ki={exp.Ki:g}" if exp.Ki else "")
    ann += f", tip load {exp.tip_load:g} N"
    rate = exp.kind == "rate"
    fig = plot_strains(
        traj, model, rate=rate, reference=DESIRED_STRAIN, title=title, annotation=ann
    )
    save_figure(fig, path, dpi=120)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return str(path)


def _animation(traj: Trajectory, model: PCSModel, path: Path, title: str) -> str:
    from .plotting import animate_backbone

    with atomic_path(path, suffix=".gif") as tmp:
        animate_backbone(traj, model, tmp, title=title)
    return str(path)


def run_paper(
    out: str | Path,
    *,
    quick: bool = False,
    progress: bool = True,
    method: str = "BDF",
    base: RobotConfig | None = None,
) -> dict[str, Any]:
    """Run every experiment in every setting; one PNG per run, GIFs, ``report.md``, JSON.

    Each entry of ``experiments`` holds the theorem's setting at its top level
    (``steady_state_error``, ``figure``, ``slowest_mode``, ...) and the other
    settings under ``extras`` (label → metrics and figure).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    T = 5.0 if quick else 25.0
    results: dict[str, Any] = {}
    models: dict[tuple[float, bool, bool], PCSModel] = {}
    for key, exp in EXPERIMENTS.items():
        entry: dict[str, Any] = {
            "title": exp.title,
            "theorem": exp.theorem,
            "gains": {"Kp": exp.Kp, "Kd": exp.Kd, "Ki": exp.Ki},
            "gains_source": exp.gains_source,
            "kind": exp.kind,
            "extras": {},
        }
        for st in settings_for(exp):
            mkey = (exp.tip_load, exp.underwater, st.gravity)
            if mkey not in models:
                models[mkey] = experiment_model(exp, st.gravity, base)
            if progress:
                print(f"[paper] {key} ({st.description}), {T:g} s …", flush=True)
            traj, metrics, model, _ = run_experiment(
                key, T=T, setting=st.label, method=method, model=models[mkey]
            )
            primary = st.label == "theorem"
            stem = key if primary else f"{key}_{st.label}"
            title = exp.title + ("" if primary else f"\n[{st.description}]")
            metrics["figure"] = (
                _figure(traj, model, exp, out / f"{stem}.png", title) if traj.success else None
            )
            if primary:
                entry.update(metrics)
                if key in ANIMATED and traj.success:
                    entry["animation"] = _animation(traj, model, out / f"{key}_shape.gif", title)
                if key == "b2" and traj.success:
                    from .plotting import plot_backbones

                    fig = plot_backbones(traj, model, title=exp.title)
                    save_figure(fig, out / "b2_shapes.png", dpi=120)
                    import matplotlib.pyplot as plt

                    plt.close(fig)
            else:
                entry["extras"][st.label] = metrics
        results[key] = entry
    report = out / "report.md"
    write_text(report, _report_markdown(results, T, quick, method))
    summary = {"experiments": results, "report": str(report), "horizon_s": T, "quick": quick}
    write_json(out / "results.json", _clean(summary))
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


def _twist_note(results: dict[str, Any], T: float) -> list[str]:
    shear = DESIRED_STRAIN * T
    b1 = results.get("b1", {})
    return [
        f"**What the twist numbers mean.** The twist reference q_d(t) = q̇_d t grows without "
        f"bound: at {T:g} s it asks for ξ_y = {shear:g} in every section, i.e. each "
        f"cross-section displaced {shear:g} times the section's length sideways — the arm sheared "
        f"{shear:g}-fold, far outside any physical regime of a soft arm (the model is exact "
        "kinematics, so it follows; a real rod would not). b1 in its theorem's setting ends at "
        f"ξ_y = {_fmt(b1.get('max_shear_at_end'))} (largest section). The animations "
        "[a1_shape.gif](a1_shape.gif) (twist) and [b1_shape.gif](b1_shape.gif) show what "
        "these strains do to the arm's shape; [b2_shape.gif](b2_shape.gif) is the "
        "compensated setpoint for comparison.",
        "",
    ]


def _a2_rate_note(results: dict[str, Any]) -> str:
    """a2's slowest-mode rate as this run measured it (nothing when the run has none)."""
    mode = results.get("a2", {}).get("slowest_mode") or {}
    if mode.get("decay_rate_per_s") is None:
        return ""
    return (
        f" (a2 in this run: σ = {_fmt(mode['decay_rate_per_s'], '.2g')} 1/s at "
        f"{_fmt(mode['at_time_s'], 'g')} s; `tests/test_paper.py` checks that a2's rate at 25 s "
        "predicts its error at 60 s within a factor 2)"
    )


def _report_markdown(results: dict[str, Any], T: float, quick: bool, method: str) -> str:
    lines = [
        "# pcs-sym: the paper's experiments",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M:%S')} by `pcs-sym paper`"
        f"{' --quick' if quick else ''}; horizon {T:g} s, integrator {method} "
        "(rtol 1e-7, atol 1e-9, exact Jacobian), output every 10 ms.",
        "",
        "Each experiment runs first in the setting of the result it illustrates (paper "
        "numbering; Theorem 1 is the structural properties): a1–a4 without gravity (Theorem 2, "
        "cable PD; Corollary 1, fluid PD: both are stated without gravity), b1 with the paper's "
        "gravity and no compensation (the offset Theorem 3 announces), b2, c1, c2 with gravity "
        "and its compensation (Theorem 3). The other settings follow as labelled extra rows.",
        "",
        "Steady-state error: mean of ‖y − y_d‖/‖y_d‖ over the last 5 % of the run, y = q "
        "(position experiments) or q̇ (twist experiments), all 24 strains. Settling time (2 %) and "
        "overshoot: worst section's ξ_y (python-control `step_info`). Slowest mode: eigenvalue "
        "of largest real part of the closed loop's exact Jacobian at the reference state at "
        f"t = {T:g} s; decay rate σ = −Re λ (only where the theorem's hypotheses hold, so that "
        f"the reference is the loop's attractor). Horizon needed (runs above {SETTLED:g}): "
        f"T + ln(error/{SETTLED:g})/σ, an estimate: σ changes as the twist arm shears"
        f"{_a2_rate_note(results)}.",
        "",
        "| exp | setting | reading | steady-state error | settling (s) | overshoot (%) "
        "| slowest σ (1/s) | horizon needed (s) | max ξ_y at end | wall (s) | RHS evals |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for key, e in results.items():
        rows = [("theorem", e)] + list(e["extras"].items())
        for label, m in rows:
            mode = m.get("slowest_mode") or {}
            name = f"**{key}**" if label == "theorem" else key
            lines.append(
                f"| {name} | {m.get('setting_description')} | {m.get('reading')} | "
                f"{_fmt(m.get('steady_state_error'))} | "
                f"{_fmt(m.get('settling_time_s'))} | {_fmt(m.get('overshoot_percent'))} | "
                f"{_fmt(mode.get('decay_rate_per_s'))} | {_fmt(m.get('horizon_needed_s'), '.0f')} "
                f"| {_fmt(m.get('max_shear_at_end'))} | {_fmt(m.get('wall_time_s'), '.2f')} "
                f"| {m.get('rhs_evaluations')} |"
            )
    lines += ["", *_twist_note(results, T)]
    lines += [
        "Figures: "
        + ", ".join(f"[{k}]({k}.png)" for k in results)
        + "; shapes: "
        + ", ".join(f"[{k}_shape.gif]({k}_shape.gif)" for k in ANIMATED)
        + ".",
        "",
    ]
    for key, e in results.items():
        lines += [
            f"## {e['title']}",
            "",
            f"- result illustrated: {e['theorem']}",
            f"- gains: {e['gains_source']}",
            f"- solver: {e.get('message')}",
        ]
        mode = e.get("slowest_mode")
        if e.get("horizon_needed_s") is not None and mode:
            lines.append(
                f"- not settled within {T:g} s with the paper's gains: slowest closed-loop mode "
                f"σ = {_fmt(mode['decay_rate_per_s'])} 1/s at {_fmt(mode['frequency_hz'])} Hz "
                f"(time constant {_fmt(mode['time_constant_s'])} s); error "
                f"{_fmt(e.get('steady_state_error'))} would fall below {SETTLED:g} after "
                f"≈ {_fmt(e['horizon_needed_s'], '.0f')} s at that rate"
            )
        if e.get("figure"):
            lines += ["", f"![{key}]({key}.png)"]
        if e["kind"] == "rate":
            lines += [
                "",
                f"The twist reference q_d = q̇_d t reaches ξ_y = {DESIRED_STRAIN * T:g} at {T:g} s: "
                f"the arm sheared {DESIRED_STRAIN * T:g}-fold (largest section at the end: "
                f"{_fmt(e.get('max_shear_at_end'))}), far outside any physical regime.",
            ]
        for label, m in e["extras"].items():
            if m.get("figure"):
                lines += ["", f"{m['setting_description']}: ![{key} {label}]({key}_{label}.png)"]
        if e.get("animation"):
            lines += ["", f"Shape: ![{key} shape]({key}_shape.gif)"]
        lines.append("")
    return "\n".join(lines)
