"""The OCP and ``pcs-sym mpc`` on closed chains (``[[constraints]]``) and on trees of bodies.

References written here, independent of the code under test:

- the prediction: one collocation interval at a held input, its equations solved by
  Newton's method (CasADi's rootfinder), against the plant (CVODES on the Baumgarte ODE,
  rtol 1e-10); the unconstrained inverse-dynamics residual, which ignores Aᵀλ, misses it;
- the shooting sensitivities of a closed chain against the SX Jacobian of the unrolled RK4
  (a second way to differentiate the same map);
- the setpoint: the static KKT system K q − F − G − B u + Aᵀλ = 0, Φ(q) = 0 written out
  here and solved by scipy's ``fsolve`` (not :func:`pcs_sym.solve_statics`);
- the default tensions: the rule of docs/mpc.md (a quarter of each cable's max; the planar
  task's four values where they fit), written out.
"""

from __future__ import annotations

import json
import pathlib

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import fsolve

import ocp
import pcs_sym
from ocp import tasks
from ocp.mpc import Plant
from ocp.transcription import _shooting_sensitivities, collocation_residuals
from pcs_sym.cli import main
from pcs_sym.config import load_config

from .conftest import IDENTITY_BASE

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"
PARALLEL = EXAMPLES / "parallel_robot.toml"
GRIPPER = EXAMPLES / "gripper.toml"


def pinned_cable_arm():
    """2 planar sections of 0.2 m (n = 6) whose tip is pinned where it rests unloaded (two
    live rows: a propped cantilever), one cable along the +y side, no gravity in the plane."""
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2, "length": 0.2, "radius": 0.01, "youngs_modulus": 2e5,
             "density": 1000.0, "shear_viscosity": 100.0, "strain_modes": "planar"},
        loads=[],
        base=IDENTITY_BASE,
        environment={"gravity": [0.0, 0.0, -9.81]},
        actuators=[{"kind": "cable", "offset": [0, 0.005, 0], "until": 0.2, "max": 2.0}],
        constraints=[{"kind": "pin", "a": "rod", "b": {"frame": "world", "position": [0.2, 0, 0]}}],
    )  # fmt: skip
    return pcs_sym.build_model(cfg)


@pytest.fixture(scope="module")
def pinned():
    return pinned_cable_arm()


@pytest.fixture(scope="module")
def parallel():
    return pcs_sym.build_model(load_config(PARALLEL))


def _interval_end(problem, z0, u, degree, elements, dynamics=None):
    """x at the end of one collocation interval from x0 with u held: c(z) = 0 for the points."""
    ns = problem.nx * degree * elements
    s = ca.SX.sym("s", ns)
    z = ca.vertcat(ca.DM(z0), ca.DM(u / problem.u_scale), s)
    c, xend = collocation_residuals(problem, degree, elements, z, dynamics)
    solve = ca.rootfinder(
        "points", "newton", ca.Function("c", [s], [c]), {"abstol": 1e-9, "max_iter": 100}
    )
    s_val = solve(np.tile(z0, degree * elements))
    return np.asarray(ca.Function("end", [s], [xend])(s_val)).ravel()


def test_collocation_predicts_the_constrained_plant(pinned):
    """One interval of 0.02 s from rest at the pinned arm's equilibrium, 0.2 N held: the
    collocation prediction (degree 3, a − fd with the Baumgarte fd) converges to the plant
    (CVODES, rtol 1e-11) at Radau IIA's order 2d − 1 = 5: from 4 to 16 elements its error
    falls by more than 4⁵ / 2 (measured 1178×) to below 1e-6 of the motion (measured 3e-7),
    and keeps the pin to 1e-9 m; the inverse-dynamics residual without the constraint forces
    misses by more than the motion itself (measured 3.6 times)."""
    model = pinned
    h, u = 0.02, np.array([0.2])
    problem = ocp.declare_ocp(model, horizon=1, sample_time=h, Q_q=1.0)
    q0 = pcs_sym.solve_statics(model).q
    x0 = np.concatenate([q0, np.zeros(model.n)])
    _, X, ok, _ = Plant(model, rtol=1e-11, atol=1e-13).step(x0, u, h)
    assert ok and Plant(model).method == "cvodes"
    motion = np.max(np.abs(X[-1] - x0))
    coarse, fine = (np.max(np.abs(_interval_end(problem, x0, u, 3, e) - X[-1])) for e in (4, 16))
    assert coarse / fine > 4**5 / 2 and fine < 1e-6 * motion
    x_col = _interval_end(problem, x0, u, 3, 16)
    phi = np.asarray(model.constraint_state(x_col[: model.n], x_col[model.n :])[0])
    assert np.max(np.abs(phi)) < 1e-9

    def unconstrained(q, dq, a, u):
        return model.id(q, dq, a) - ca.mtimes(model.B(q), u)

    x_free = _interval_end(problem, x0, u, 3, 16, unconstrained)
    assert np.max(np.abs(x_free - X[-1])) > motion


def test_shooting_sensitivities_carry_the_constraints(pinned):
    """F(z) and ∂F/∂z of the RK4 sensitivity recursion on a closed chain (the model's fd)
    equal the SX stage's unrolled RK4 of fd and its SX Jacobian to 1e-9 relative
    (measured 1e-15)."""
    model = pinned
    problem = ocp.declare_ocp(model, horizon=1, sample_time=0.01, Q_q=1.0)
    tr = ocp.transcribe(problem, "multiple_shooting", rk4_steps=4)
    rng = np.random.default_rng(3)
    q0 = pcs_sym.solve_statics(model).q
    z = np.concatenate([q0, 0.1 * rng.standard_normal(model.n), [0.4]])
    F, J = (np.asarray(v) for v in _shooting_sensitivities(problem, 4)(z))
    zs = ca.SX.sym("z", tr.nz)
    xend = tr.stage(zs, ca.DM.zeros(problem.n_ref))[1]
    ref = ca.Function("ref", [zs], [xend, ca.jacobian(xend, zs)])
    F_ref, J_ref = (np.asarray(v) for v in ref(z))
    assert np.max(np.abs(F.ravel() - F_ref.ravel())) < 1e-9 * np.max(np.abs(F_ref))
    assert np.max(np.abs(J - J_ref)) < 1e-9 * np.max(np.abs(J_ref))


def test_the_solvers_agree_on_a_closed_chain(pinned):
    """The pinned arm from rest to the equilibrium of 0.5 N (horizon 4, 0.02 s, collocation
    of degree 2): fatrop finds IPOPT's optimum to 1e-6, and 25 real-time iterations from a
    cold guess converge to it (1e-6, step below 1e-8); multiple shooting
    (RK4 substeps from ``ocp.rk4_steps_for``) and collocation of degree 3 with 4 elements
    discretize the same problem: their optimal inputs agree to 2 % of their size (measured
    0.9 %)."""
    model = pinned
    T = np.array([0.5])
    q0, q_star = pcs_sym.solve_statics(model).q, pcs_sym.solve_statics(model, u=T).q
    x0 = np.concatenate([q0, np.zeros(model.n)])
    problem = ocp.declare_ocp(model, horizon=4, sample_time=0.02, Q_q=10.0, Q_dq=0.1, R=1e-3)
    problem = problem.with_terminal_cost(ocp.lqr_terminal_cost(problem, q_star, T))
    ref = problem.reference(q_star, u_ref=T)
    tr = ocp.transcribe(problem, "collocation", degree=2)
    guess = tr.initial_guess(x0, T)
    a = ocp.OCPSolver(tr, "ipopt", tol=1e-11).solve(x0, ref, guess)
    assert a.success, a.status
    if "fatrop" in ocp.available_solvers():
        b = ocp.OCPSolver(tr, "fatrop").solve(x0, ref, guess)
        assert b.success and np.max(np.abs(a.w - b.w)) < 1e-6, b.status
    rti, w = ocp.OCPSolver(tr, "rti"), guess
    for _ in range(25):
        step = rti.solve(x0, ref, w)
        assert step.success, step.status
        w = step.w
    assert np.max(np.abs(w - a.w)) < 1e-6 and step.extras["step_norm"] < 1e-8
    fine = ocp.transcribe(problem, "collocation", degree=3, elements=4)
    d = ocp.OCPSolver(fine, "ipopt", tol=1e-11).solve(x0, ref, fine.initial_guess(x0, T))
    ms = ocp.transcribe(problem, "multiple_shooting")  # RK4 inside its stability region
    c = ocp.OCPSolver(ms, "ipopt", tol=1e-11).solve(x0, ref, ms.initial_guess(x0, T))
    assert c.success and d.success, (c.status, d.status)
    assert np.max(np.abs(c.U - d.U)) < 0.02 * np.max(np.abs(d.U))


def _kkt_statics(model, u, q_guess):
    """(q, λ) of K q − F − G − B u + Aᵀλ = 0, Φ(q) = 0 (the kept rows), by ``fsolve``."""
    keep = model.constraint_terms.keep
    n = model.n

    def residual(y):
        q, lam = y[:n], y[n:]
        phi, _, A = (np.asarray(v, dtype=float) for v in model.constraint_state(q, np.zeros(n)))
        force = model.K_matrix @ q - np.ravel(model.F(q)) - np.ravel(model.G(q))
        force = force - np.asarray(model.B(q)) @ u + A.T @ lam
        return np.concatenate([force, phi.ravel()[keep]])

    y, info, ok, msg = fsolve(residual, np.r_[q_guess, np.zeros(len(keep))], xtol=1e-13,
                              full_output=True)  # fmt: skip
    assert ok == 1, msg
    return y[:n], y[n:]


def test_equilibrium_input_and_setpoint_check_on_a_closed_chain(parallel):
    """At the parallel robot's KKT equilibrium under T* = (5, 0) N, the constrained
    equilibrium_input gives back T* to 1e-6 N (residual below 1e-8 N), check_setpoint finds it
    feasible, and a setpoint 1 mm off the constraint manifold infeasible."""
    model = parallel
    T = np.array([5.0, 0.0])
    q_star, _ = _kkt_statics(model, T, np.zeros(model.n))
    u, residual = ocp.equilibrium_input(model, q_star, np.zeros(2), np.full(2, 10.0))
    assert np.max(np.abs(u - T)) < 1e-6 and residual < 1e-8
    problem = ocp.declare_ocp(model, u_max=10.0, Q_q=1.0)
    assert ocp.check_setpoint(problem, q_star) == (True, "feasible")
    off = q_star.copy()
    off[0] += 0.005  # the left rod bends: its tip leaves the weld
    ok, status = ocp.check_setpoint(problem, off)
    assert not ok and "closed chains' equations" in status


def test_mpc_drives_the_parallel_robot_to_its_constrained_statics(parallel):
    """The setpoint of T* = (5, 0) N (left cable at half its max): the task's equilibrium is
    the KKT solution to 1e-9 (strains); the closed loop (RTI in the VM, horizon 10, 0.1 s,
    the plant CVODES on the Baumgarte ODE) ends 3 s later within 5 % of the tip's travel of
    the KKT tip (measured 1.3 %) and 5 % of its strains (relative, measured 2.7 %), with the
    weld held to 1e-6 (m, rad) at every plant sample (measured 1.1e-10), no failed step."""
    model = parallel
    T = np.array([5.0, 0.0])
    task = tasks.setpoint_task(model, T, u_max=tasks.cable_limits(model), duration=3.0)
    q_kkt, lam = _kkt_statics(model, T, task.q_lin)
    assert np.max(np.abs(task.q_lin - q_kkt)) < 1e-9
    assert np.max(np.abs(task.extras["lambda_star"][model.constraint_terms.keep] - lam)) < 1e-6
    p_kkt = np.asarray(model.tip_pose(q_kkt))[:3, 3]
    p0 = np.asarray(model.tip_pose(task.x0[: model.n]))[:3, 3]
    travel = np.linalg.norm(p_kkt - p0)
    assert travel > 5e-4  # the platform moves
    problem = tasks.setpoint_ocp(task)
    ctrl = ocp.MPCController(problem, reference=tasks.mpc_reference(task, problem))
    run = ocp.run_mpc(ctrl, Plant(model, rtol=1e-6, atol=1e-8), task.x0, task.duration)
    assert run.success and run.failed_steps == 0 and not run.extras["compiled"]
    assert run.extras["compile_facts"] is None  # compiled=False asked: nothing skipped
    assert np.linalg.norm(run.tip_position[-1] - p_kkt) < 0.05 * travel
    assert np.linalg.norm(run.q[-1] - q_kkt) < 0.05 * np.linalg.norm(q_kkt)
    assert run.extras["constraint_violation_max"] < 1e-6


def test_default_tensions_rule():
    """Four cables under 200 N: the planar task's (0, 100, 0, 50) N as before; the gripper's
    three cables of max 5 N: 1.25 N each; four cables of max 10 N (the planar values do not
    fit): 2.5 N each. The limits: the config's max, else 200 N, or --t-max for all."""
    assert tasks.default_tensions(np.full(4, 200.0)).tolist() == [0.0, 100.0, 0.0, 50.0]
    assert tasks.default_tensions(np.full(3, 5.0)).tolist() == [1.25, 1.25, 1.25]
    assert tasks.default_tensions(np.full(4, 10.0)).tolist() == [2.5] * 4
    gripper = pcs_sym.build_model(load_config(GRIPPER))
    assert tasks.cable_limits(gripper).tolist() == [5.0, 5.0, 5.0]
    assert tasks.cable_limits(gripper, 3.0).tolist() == [3.0, 3.0, 3.0]
    planar = pcs_sym.build_model(tasks.default_config())
    assert tasks.cable_limits(planar).tolist() == [200.0] * 4


def _mpc_json(capsys, args):
    code = main(["mpc", *args, "--json"])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if code == 0 else None), err


def test_cli_mpc_on_the_parallel_robot(capsys):
    """``pcs-sym mpc --config examples/parallel_robot.toml --time 3 --json``: exit 0 with the
    defaults (T* a quarter of each cable's 10 N), the RTI in the VM with the reason in
    ``compile.skipped``, the final tip error below 5 % of the tip's travel (measured 2.4e-9 m
    of 0.37 mm), the weld held to 1e-6 over the closed loop of every law (measured 1.4e-11)."""
    code, out, err = _mpc_json(capsys, ["--config", str(PARALLEL), "--time", "3"])
    assert code == 0, err
    assert out["success"] and out["failed_steps"] == 0 and not out["rti_compiled"]
    assert "closed chains" in out["compile"]["skipped"]
    assert out["task"]["T_max_per_cable_N"] == [10.0, 10.0]
    assert "T* = [2.5, 2.5] N" in out["task"]["description"]
    model = pcs_sym.build_model(load_config(PARALLEL))
    p0 = pcs_sym.solve_statics(model).tip_position
    p_star = pcs_sym.solve_statics(model, u=np.array([2.5, 2.5])).tip_position
    travel = float(np.linalg.norm(p_star - p0))
    assert out["final_tip_error_m"] < 0.05 * travel
    for law in out["laws"].values():
        assert law["constraint_violation_max"] < 1e-6


def test_cli_mpc_on_the_gripper(capsys):
    """``pcs-sym mpc --config examples/gripper.toml --time 0.5 --no-codegen --json``: exit 0
    with the default tensions (1.25 N in each finger's cable, a quarter of its 5 N, where the
    old default refused three cables), T_max from the config, every RTI step a success, no
    closed chain so no violation reported. The setpoint is not reached in this run (a known
    gap, docs/mpc.md: the planar task's weights on a 5 N gripper)."""
    code, out, err = _mpc_json(capsys, ["--config", str(GRIPPER), "--time", "0.5", "--no-codegen"])
    assert code == 0, err
    assert out["success"] and out["failed_steps"] == 0 and out["steps"] == 5
    assert "T* = [1.25, 1.25, 1.25] N" in out["task"]["description"]
    assert out["task"]["T_max_per_cable_N"] == [5.0, 5.0, 5.0]
    assert out["constraint_violation"] < 1e-9  # tensions asked for within [0, 5] N
    assert out["constraint_violation_max"] is None


def test_cli_mpc_refuses_what_it_cannot_run(capsys):
    """Exit 2 with one line: a tension above the parallel robot's cables' 10 N, and the
    tracking task's four swept cables on the parallel robot's two."""
    for args, words in (
        (["--config", str(PARALLEL), "--tensions", "20", "0"], "expected values in [0, 10]"),
        (["--config", str(PARALLEL), "--task", "tracking"], "4 cables"),
    ):
        code, _, err = _mpc_json(capsys, [*args, "--time", "0.1"])
        assert code == 2 and len(err.strip().splitlines()) == 1 and words in err, err
