"""Closed loops: convergence, offsets against static predictions, integral action,
Lyapunov decrease, integrator agreement and clean failure reports."""

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.control import (
    PDController,
    Reference,
    SlotineLiController,
    adaptive_lyapunov_function,
    lqr_controller,
    lyapunov_function,
)
from pcs_sym.simulate import DIVERGENCE, closed_loop, simulate

PLANAR = {"rod": {"sections": 2, "length": 0.4, "strain_modes": "planar"}}


@pytest.fixture(scope="module")
def arm2():
    """Planar 2-section arm with gravity and the 10 N tip load, generalized actuation."""
    return pcs_sym.build_model(pcs_sym.octopus_arm(**PLANAR))


def target(model, d=0.3):
    q_d = np.zeros(model.n)
    q_d[2::3] = d  # ey of each section
    return q_d


def rest_equilibrium(model, ctrl):
    """Root of the closed loop at rest: F + G + B u(q, 0) − K q = 0 (no integrator involved)."""
    q = ca.SX.sym("q", model.n)
    u, _ = ctrl.expressions(model, 0.0, q, ca.SX.zeros(model.n), ca.SX(0, 1))
    r = model.F(q) + model.G(q) + ca.mtimes(model.B(q), u) - ca.mtimes(ca.DM(model.K_matrix), q)
    rf = ca.rootfinder("rest", "newton", ca.Function("r", [q], [r]), {"abstol": 1e-12})
    return np.asarray(rf(ctrl.reference.q_d)).ravel()


def test_gravity_compensated_pd_reaches_setpoint(arm2):
    q_d = target(arm2)
    ctrl = PDController(Kp=60.0, Kd=8.0, reference=Reference.setpoint(q_d), compensate_gravity=True)
    tr = simulate(arm2, 6.0, controller=ctrl, method="BDF", dt_out=0.01)
    assert tr.success, tr.message
    err = np.linalg.norm(tr.q[-1] - q_d) / np.linalg.norm(q_d)
    assert err < 1e-3


@pytest.mark.parametrize("reading", ["paper", "physical"])
def test_uncompensated_offset_matches_static_prediction(arm2, reading):
    q_d = target(arm2)
    ctrl = PDController(Kp=60.0, Kd=8.0, reference=Reference.setpoint(q_d), reading=reading)
    tr = simulate(arm2, 8.0, controller=ctrl, method="BDF", dt_out=0.01)
    assert tr.success, tr.message
    q_eq = rest_equilibrium(arm2, ctrl)
    offset_sim = np.linalg.norm(tr.q[-1] - q_d)
    offset_static = np.linalg.norm(q_eq - q_d)
    assert offset_static > 0.05 * np.linalg.norm(q_d), "gravity must leave a visible offset"
    assert np.linalg.norm(tr.q[-1] - q_eq) < 0.01 * offset_static
    assert abs(offset_sim - offset_static) < 0.01 * offset_static


def test_integral_action_removes_offset(arm2):
    q_d = target(arm2)
    pid = PDController(Kp=60.0, Kd=8.0, Ki=60.0, reference=Reference.setpoint(q_d))
    tr = simulate(arm2, 15.0, controller=pid, method="BDF", dt_out=0.01)
    assert tr.success, tr.message
    pd = PDController(Kp=60.0, Kd=8.0, reference=Reference.setpoint(q_d))
    offset_pd = np.linalg.norm(rest_equilibrium(arm2, pd) - q_d)
    assert np.linalg.norm(tr.q[-1] - q_d) < 1e-3 * offset_pd


def test_lyapunov_function_decreases_along_pd():
    # the paper's PD theorem: no gravity, the law cancels F, u replaces τ(q) ⇒ V̇ = −q̇ᵀ(K_D + D)q̇ ≤ 0
    cfg = pcs_sym.octopus_arm(**PLANAR, environment={"gravity": [0, 0, 0], "fluid_density": 997.0})
    model = pcs_sym.build_model(cfg)
    q_d = target(model)
    ctrl = PDController(Kp=20.0, Kd=2.0, reference=Reference.setpoint(q_d), cancel_load=True)
    tr = simulate(model, 3.0, controller=ctrl, method="BDF", rtol=1e-10, atol=1e-12, dt_out=0.005)
    assert tr.success
    V = lyapunov_function(model, 20.0, q_d).map(len(tr.t))(tr.q.T, tr.dq.T)
    V = np.asarray(V).ravel()
    assert V[0] > 10 * V[-1], "the run must dissipate most of V"
    assert np.all(np.diff(V) <= 1e-7 * V[0])


@pytest.mark.parametrize("method", ["cvodes", "idas"])
def test_rk45_and_sundials_agree(arm2, method):
    ctrl = PDController(
        Kp=10.0, Kd=1.0, reference=Reference.setpoint(target(arm2)), compensate_gravity=True
    )
    loop = closed_loop(arm2, ctrl)
    a = simulate(loop, 1.0, method="RK45", rtol=1e-9, atol=1e-11, dt_out=0.05)
    b = simulate(loop, 1.0, method=method, rtol=1e-9, atol=1e-11, dt_out=0.05)
    assert a.success and b.success, b.message
    scale = np.abs(a.x).max()
    assert np.abs(a.x - b.x).max() < 1e-5 * scale
    assert a.n_rhs > 0 and b.n_rhs > 0 and a.n_steps > 0


def test_unstable_setting_reports_failure(arm2):
    # a negative stiffness gain makes the loop explode: the run must say so, not truncate silently
    ctrl = PDController(Kp=-5e3, Kd=0.0, reference=Reference.setpoint(target(arm2)))
    tr = simulate(arm2, 5.0, controller=ctrl, method="RK45")
    assert not tr.success
    assert "diverged" in tr.message or "non-finite" in tr.message or "failed" in tr.message
    assert tr.t[-1] < 5.0


@pytest.mark.parametrize("method", ["RK45", "BDF", "cvodes", "idas"])
def test_failed_run_keeps_the_trajectory_up_to_the_failure(arm2, method):
    # issue 17 item 7 / issue 10 defect 5: the last sample is the state reached at the failure,
    # the uniform samples before it are kept, and a CasADi failure is not reduced to x0
    ctrl = PDController(Kp=4.0, Kd=-1e4, reference=Reference.setpoint(target(arm2)))
    tr = simulate(arm2, 0.5, controller=ctrl, method=method, dt_out=0.01)
    assert not tr.success
    assert 0.0 < tr.t[-1] < 0.5 and len(tr.t) >= 2
    assert np.all(np.diff(tr.t) > 0) and np.all(np.isfinite(tr.x))
    assert np.abs(tr.x[-1]).max() > 1e3, "the state at the failure, far from x0 = 0"
    k = len(tr.t) - 2  # the uniform samples before the failure point
    assert np.allclose(tr.t[: k + 1], 0.01 * np.arange(k + 1), atol=1e-12)
    assert tr.summary()["q_final"] == tr.q[-1].tolist()


def test_divergence_is_a_terminal_event(arm2):
    ctrl = PDController(Kp=4.0, Kd=-1e4, reference=Reference.setpoint(target(arm2)))
    tr = simulate(arm2, 0.5, controller=ctrl, method="RK45", dt_out=0.01)
    assert "diverged" in tr.message
    # the event is located on the dense output: |x| crosses the threshold at the last sample
    assert np.abs(tr.x[-1]).max() == pytest.approx(DIVERGENCE, rel=1e-6)


def test_lqr_stabilizes_equilibrium(arm2):
    q_d = target(arm2)
    ctrl = lqr_controller(arm2, q_d)
    x0 = np.zeros(2 * arm2.n)
    tr = simulate(arm2, 4.0, x0=x0, controller=ctrl, method="BDF", dt_out=0.01)
    assert tr.success
    assert np.linalg.norm(tr.q[-1] - q_d) < 0.05 * np.linalg.norm(q_d)


def test_bad_inputs(arm2):
    with pytest.raises(ValueError, match="T: expected a positive"):
        simulate(arm2, -1.0)
    with pytest.raises(ValueError, match="method: expected one of"):
        simulate(arm2, 1.0, method="euler")
    with pytest.raises(ValueError, match="x0: expected shape"):
        simulate(arm2, 1.0, x0=np.zeros(3))
    with pytest.raises(ValueError, match="Kp: expected"):
        PDController(Kp=np.ones(4), Kd=1.0, reference=Reference.setpoint(target(arm2))).expressions(
            arm2, 0.0, arm2.q, arm2.dq, ca.SX(0, 1)
        )


def test_slotine_li_adaptive_control(arm2):
    # physical plant (K, V, gravity, tip load act); estimates start at half the true Θ
    q_d = target(arm2)
    ref = Reference.setpoint(q_d)
    adaptive = SlotineLiController.scaled(arm2, ref, 0.5 * arm2.theta_nominal, gamma=1.0)
    tr = simulate(arm2, 6.0, controller=adaptive, method="BDF", dt_out=0.01)
    assert tr.success, tr.message
    W = adaptive_lyapunov_function(arm2, adaptive).map(len(tr.t))(
        tr.t[None, :], tr.q.T, tr.dq.T, tr.z.T
    )
    W = np.asarray(W).ravel()
    # Ẇ = −sᵀ(K_D + D + V)s ≤ 0: the skew property and linearity in Θ at work
    assert np.all(np.diff(W) <= 1e-9 * W[0]) and W[-1] < 0.8 * W[0]
    frozen = SlotineLiController.scaled(arm2, ref, 0.5 * arm2.theta_nominal, gamma=0.0)
    tr_frozen = simulate(arm2, 6.0, controller=frozen, method="BDF", dt_out=0.01)
    err = np.linalg.norm(tr.q[-1] - q_d) / np.linalg.norm(q_d)
    err_frozen = np.linalg.norm(tr_frozen.q[-1] - q_d) / np.linalg.norm(q_d)
    assert err < 0.01 and err < 0.2 * err_frozen


# ---------------------------------------------------------------- the controller registry

#: A fully actuated planar rod, no gravity, base = world, a 0.5 N dead tip load along y.
DAMPED_ROD = {
    "rod": {"sections": 1, "strain_modes": "planar"},
    "environment": {"gravity": [0.0, 0.0, 0.0]},
    "base": {"rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]},
    "loads": [{"kind": "tip_wrench", "force": [0.0, 0.5, 0.0], "frame": "base"}],
    "actuators": [{"kind": "generalized"}],
}
DAMPED_ROD_TOML = """
[rod]
sections = 1
strain_modes = "planar"
[environment]
gravity = [0, 0, 0]
[base]
rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
[[loads]]
kind = "tip_wrench"
force = [0, 0.5, 0]
frame = "base"
[[actuators]]
kind = "generalized"
"""


@pytest.fixture
def damping_law(monkeypatch):
    """The example law of docs/extending-controllers.md, registered by running that block
    (on a copy of the registry, dropped after the test)."""
    import re
    from pathlib import Path

    from pcs_sym.control import registry

    monkeypatch.setattr(registry, "CONTROLLERS", dict(registry.CONTROLLERS))
    doc = Path(__file__).parent.parent / "docs" / "extending-controllers.md"
    (code,) = re.findall(r"```python\n(.*?)```", doc.read_text(), re.S)
    namespace: dict = {}
    exec(compile(code, str(doc), "exec"), namespace)
    return namespace["DampingController"]


def _energy(model, q, dq, tip, force):
    """E = ½ q̇ᵀ M q̇ + ½ qᵀ K q − fᵀ p_tip (a dead load in the world frame)."""
    return np.array(
        [
            0.5 * v @ np.asarray(model.M(x)) @ v + 0.5 * x @ model.K_matrix @ x - force @ p
            for x, v, p in zip(q, dq, tip, strict=True)
        ]
    )


def test_registered_damping_law(damping_law, capsys, tmp_path):
    """One file + one register line: the law runs through `pcs-sym simulate` and a sweep
    job. Independent expectations: dE/dt = −q̇ᵀ (K_d + V) q̇ ≤ 0, so E decreases at every
    sample (to 1e-9 J, the integrator's error), and the rest state is the undamped statics
    equilibrium (solve_statics, Newton on the static residual) to 1e-4 relative (BDF at its
    default tolerances, 8 s: 6e-6 reached)."""
    import json

    from pcs_sym.cli import main
    from pcs_sym.sweep.spec import TASK_OPTIONS
    from pcs_sym.sweep.tasks import run_job

    model = pcs_sym.build_model(pcs_sym.config_from_dict(DAMPED_ROD))
    q_eq = pcs_sym.solve_statics(model).q
    assert np.abs(q_eq).max() > 1e-2  # the load bends the rod: a non-trivial equilibrium
    toml = tmp_path / "rod.toml"
    toml.write_text(DAMPED_ROD_TOML)
    argv = ["simulate", "--config", str(toml), "--controller", "damping", "--time", "8"]
    assert main([*argv, "--method", "BDF", "--json"]) == 0  # the sweep task's default method
    cli = json.loads(capsys.readouterr().out)
    assert cli["success"] and "steady_state_error" not in cli  # the law has no reference
    np.testing.assert_allclose(cli["q_final"], q_eq, rtol=0, atol=1e-4 * np.abs(q_eq).max())

    opts = {**TASK_OPTIONS["simulate"], "controller": "damping", "time": 8.0}
    payload = {"id": "d", "index": 0, "values": {}, "task": "simulate"}
    job = run_job({**payload, "options": opts, "config": DAMPED_ROD})
    assert job["row"]["status"] == "done", job["row"]
    a = job["arrays"]
    np.testing.assert_allclose(a["q"][-1], cli["q_final"], rtol=0, atol=1e-12)
    E = _energy(model, a["q"], a["dq"], a["tip_position"], np.array([0.0, 0.5, 0.0]))
    assert E[0] == pytest.approx(0.0, abs=1e-15)  # straight at rest: the reference level
    assert np.all(np.diff(E) < 1e-9)
    assert E[-1] < -1e-3  # it did fall: the load's work is partly dissipated
    assert np.abs(a["u"] + 5.5 * a["dq"]).max() < 1e-12  # u = −K_d q̇ with the default kd


def test_registry_refuses_unknown_and_duplicate_names(damping_law):
    from pcs_sym.control.registry import CONTROLLERS, ControllerEntry, make_controller, register
    from pcs_sym.errors import UsageError

    with pytest.raises(UsageError, match="already registered"):
        register(ControllerEntry("damping", lambda m, o: None, "again"))
    with pytest.raises(UsageError, match="expected one of none, pd,"):
        make_controller("magic", None)
    assert list(CONTROLLERS)[-1] == "damping"


def test_compiled_loop_reports_flat_sx_fallback(damping_law, capsys, tmp_path):
    """A law that calls only F and G (pd-gravity) or nothing (damping) keeps the cheap
    Jacobians: ``loop_fallback`` is null; the adaptive law calls the regressor Y_r and a law
    calling M(q) calls M: both are named with their instruction counts."""
    import json

    from pcs_sym.cli import main
    from pcs_sym.control.registry import ControllerEntry, make_controller, register
    from pcs_sym.integrators import law_fallback

    model = pcs_sym.build_model(pcs_sym.config_from_dict(DAMPED_ROD))

    class MassLaw(damping_law):
        def expressions(self, model, t, q, dq, z):
            return -self.K_d * ca.mtimes(model.M(q), dq), ca.SX(0, 1)

    for name in ("pd-gravity", "damping"):
        assert law_fallback(closed_loop(model, make_controller(name, model))) is None
    adaptive = law_fallback(closed_loop(model, make_controller("adaptive", model)))
    assert adaptive.startswith("the law calls Y_r (") and "besides F and G" in adaptive
    mass = law_fallback(closed_loop(model, MassLaw(K_d=1.0)))
    assert mass.startswith("the law calls M (") and str(model.M.n_instructions()) in mass
    toml = tmp_path / "rod.toml"
    toml.write_text(DAMPED_ROD_TOML)
    argv = ["simulate", "--config", str(toml), "--time", "0.1", "--method", "adams", "--json"]
    register(ControllerEntry("mass-damping", lambda m, o: MassLaw(K_d=1.0), "u = −M q̇"))
    assert main([*argv, "--controller", "mass-damping"]) == 0  # one compiled run: the key
    assert json.loads(capsys.readouterr().out)["loop_fallback"] == mass
