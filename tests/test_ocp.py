"""ocp: transcriptions agree, the real-time iteration converges to the NLP optimum, MPC keeps
the tension bounds and beats the paper's clipped PD on the default task, infeasible setpoints
are reported, and ``pcs-sym mpc --json`` prints the contract's keys.

References are independent of the code under test where it matters: the two transcriptions
discretize the same OCP differently (Radau collocation with implicit inverse dynamics vs
explicit RK4 on forward dynamics), and both are refined until their own discretization
error is below the tolerance asserted between them.
"""

import io
import json
from contextlib import redirect_stdout

import numpy as np
import pytest

import ocp
import pcs_sym
from ocp import tasks
from pcs_sym.cli import main

HORIZONTAL = {"gravity": [0.0, 0.0, -9.81]}
TWO_CABLES = [
    {"kind": "cable", "offset": [0, 0.05, 0], "until": 0.4},
    {"kind": "cable", "offset": [0, -0.05, 0], "until": 0.4},
]


@pytest.fixture(scope="module")
def bending2():
    """2 sections × 0.2 m bending in the plane only (kz), two cables, 10 N tip load."""
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2, "length": 0.4, "strain_modes": ["kz"]},
        environment=HORIZONTAL,
        actuators=TWO_CABLES,
    )
    return pcs_sym.build_model(cfg)


@pytest.fixture(scope="module")
def planar2():
    """2 sections, planar strains (kz, ex, ey), two cables, 10 N tip load."""
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2, "length": 0.4, "strain_modes": "planar"},
        environment=HORIZONTAL,
        actuators=TWO_CABLES,
    )
    return pcs_sym.build_model(cfg)


def _setpoint(model, tensions):
    q_free = pcs_sym.solve_statics(model).q
    q_star = pcs_sym.solve_statics(model, u=np.asarray(tensions, float)).q
    return np.concatenate([q_free, np.zeros(model.n)]), q_star


@pytest.fixture(scope="module")
def bending_problem(bending2):
    T_star = np.array([0.0, 40.0])
    x0, q_star = _setpoint(bending2, T_star)
    problem = ocp.declare_ocp(
        bending2, horizon=4, sample_time=0.05, u_max=100.0, Q_q=10.0, Q_dq=0.1, R=1e-4
    )
    problem = problem.with_terminal_cost(ocp.lqr_terminal_cost(problem, q_star, T_star))
    return problem, x0, problem.reference(q_star, u_ref=T_star), T_star


@pytest.fixture(scope="module")
def collocation_solution(bending_problem):
    problem, x0, ref, T_star = bending_problem
    tr = ocp.transcribe(problem, "collocation", degree=3, elements=4)
    # A tight tolerance: an interior point stops short of active bounds by ~tol.
    sol = ocp.OCPSolver(tr, "ipopt", tol=1e-11).solve(x0, ref, tr.initial_guess(x0, T_star))
    assert sol.success, sol.status
    return tr, sol


def test_two_transcriptions_agree(bending_problem, collocation_solution):
    """Radau collocation (implicit, id form) and RK4 multiple shooting (explicit, fd form).

    Each is refined past the tolerance: collocation with 4 elements of degree 3 per
    interval, RK4 with 12 substeps (|h λ_max| ≈ 1.2 per substep, λ_max ≈ 300 s⁻¹). Measured:
    2e-7 in cost, 2e-5 N in tension, 9e-7 in state; with one element per interval the cost
    differs by 2 % and with two by 5e-4, so the assertions have teeth.
    """
    problem, x0, ref, T_star = bending_problem
    tr_c, sol_c = collocation_solution
    tr_s = ocp.transcribe(problem, "multiple_shooting", rk4_steps=12)
    sol_s = ocp.OCPSolver(tr_s, "ipopt", tol=1e-11).solve(x0, ref, tr_s.initial_guess(x0, T_star))
    assert sol_s.success, sol_s.status
    assert abs(sol_c.cost - sol_s.cost) / sol_s.cost < 1e-5
    assert np.max(np.abs(sol_c.U - sol_s.U)) < 1e-3  # N
    assert np.max(np.abs(sol_c.X - sol_s.X)) < 1e-5
    # Both plans keep the cable tensions in [0, T_max].
    for sol in (sol_c, sol_s):
        assert np.all(sol.U >= -1e-6) and np.all(sol.U <= problem.u_max + 1e-6)


def test_real_time_iteration_converges_to_the_nlp_optimum(bending_problem, collocation_solution):
    """Gauss-Newton SQP steps (condensed QP) have the NLP's KKT point as their fixed point."""
    problem, x0, ref, T_star = bending_problem
    tr, sol = collocation_solution
    rti = ocp.OCPSolver(tr, "rti")
    w = tr.initial_guess(x0, T_star)
    for _ in range(25):
        step = rti.solve(x0, ref, w)
        assert step.success, step.status
        w = step.w
    assert np.max(np.abs(w - sol.w)) < 1e-6
    assert step.extras["step_norm"] < 1e-8


@pytest.mark.skipif("fatrop" not in ocp.available_solvers(), reason="no fatrop in this CasADi")
def test_fatrop_finds_the_ipopt_optimum(bending_problem):
    problem, x0, ref, T_star = bending_problem
    tr = ocp.transcribe(problem, "collocation", degree=2)
    guess = tr.initial_guess(x0, T_star)
    a = ocp.OCPSolver(tr, "ipopt").solve(x0, ref, guess)
    b = ocp.OCPSolver(tr, "fatrop").solve(x0, ref, guess)
    assert a.success and b.success, (a.status, b.status)
    assert np.max(np.abs(a.w - b.w)) < 1e-6


def test_lqr_terminal_cost_is_the_dlqr_cost_to_go(bending_problem):
    """P solves the discrete Riccati equation of the ZOH linearization (residual check)."""
    from pcs_sym.modal import linearize

    problem, _, ref, T_star = bending_problem
    n = problem.n
    A, B = linearize(problem.model, ref[:n], T_star)
    Ad, Bd = ocp.discretize(A, B, problem.sample_time)
    h = problem.sample_time
    Q = h * np.block([[problem.Q_q, np.zeros((n, n))], [np.zeros((n, n)), problem.Q_dq]])
    R = h * problem.R
    P = problem.P
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    residual = Ad.T @ P @ Ad - P - Ad.T @ P @ Bd @ K + Q
    assert np.max(np.abs(residual)) < 1e-8 * np.max(np.abs(P))
    assert np.max(np.abs(np.linalg.eigvals(Ad - Bd @ K))) < 1


def test_infeasible_setpoint_is_reported_and_the_previous_plan_kept(planar2):
    """A setpoint beyond the strain bounds, with a terminal constraint: every solve after
    the switch reports failure, and the loop falls back to the last successful plan."""
    model = planar2
    n = model.n
    T_ok = np.array([0.0, 40.0])
    q_ok = pcs_sym.solve_statics(model, u=T_ok).q
    q_max = np.full(n, np.inf)
    q_max[0::3] = 1.0  # |kz| ≤ 1 /m
    problem = ocp.declare_ocp(
        model,
        horizon=5,
        sample_time=0.1,
        u_max=100.0,
        Q_q=10.0,
        Q_dq=0.1,
        R=1e-4,
        q_min=-q_max,
        q_max=q_max,
        terminal_constraint=True,
    )
    problem = problem.with_terminal_cost(ocp.lqr_terminal_cost(problem, q_ok, T_ok))
    q_bad = q_ok.copy()
    q_bad[0::3] = 1.5
    ok, status = ocp.check_setpoint(problem, q_bad)
    assert not ok and "bounds" in status
    assert ocp.check_setpoint(problem, q_ok) == (True, "feasible")
    pushing = np.zeros(n)
    pushing[1] = 0.05  # stretch: cables would have to push
    ok, status = ocp.check_setpoint(problem, pushing)
    assert not ok and "no input" in status

    good, bad = problem.reference(q_ok, u_ref=T_ok), problem.reference(q_bad)
    x0 = np.concatenate([q_ok, np.zeros(n)])
    # The operator asks for q_bad from t = 0.75 s; with the 0.5 s preview the terminal
    # constraint meets it from the step at t = 0.3 s on.
    for solver in ("rti", "ipopt"):
        mpc = ocp.MPCController(
            problem, solver=solver, reference=lambda t: good if t < 0.75 else bad, max_iter=30
        )
        init = mpc.reset(x0)
        assert init.success, init.status
        run = ocp.run_sampled(
            mpc,
            ocp.Plant(model, rtol=1e-6, atol=1e-8),
            x0,
            0.6,
            0.1,
            u_min=problem.u_min,
            u_max=problem.u_max,
        )
        assert run.success
        before, after = run.steps[:3], run.steps[3:]
        assert all(s.success and not s.fallback for s in before)
        assert after and all((not s.success) and s.fallback for s in after)
        assert all(s.status and "previous plan" in s.message for s in after)
        assert run.failed_steps == len(after)
        # The fallback applies the last successful plan, shifted to the current time.
        plan = mpc.plan
        for age, s in enumerate(after, start=1):
            assert np.allclose(s.u, np.clip(plan.U[min(age, 4)], 0, 100))
    # IPOPT says it in words.
    tr = ocp.transcribe(problem, "collocation")
    sol = ocp.OCPSolver(tr, "ipopt", max_iter=50).solve(x0, bad)
    assert not sol.success
    assert sol.status in ("Infeasible_Problem_Detected", "Maximum_Iterations_Exceeded")


@pytest.fixture(scope="module")
def mpc_cli():
    """`pcs-sym mpc --json` on the default task (planar 4-section arm, 4 cables): one run."""
    out = io.StringIO()
    with redirect_stdout(out):
        code = main(["mpc", "--json"])
    assert code == 0
    lines = out.getvalue().strip().splitlines()
    assert len(lines) == 1, "exactly one JSON object on stdout"
    return json.loads(lines[0])


def test_mpc_cli_prints_the_contract_keys(mpc_cli):
    data = mpc_cli
    for key in (
        "solve_time_ms",
        "sample_time_ms",
        "constraint_violation",
        "tracking_error",
        "pd_tracking_error",
    ):
        assert key in data, key
    assert set(data["solve_time_ms"]) >= {"median", "max"}
    assert data["solve_time_ms"]["median"] <= data["solve_time_ms"]["max"]
    assert data["task"]["n"] == 12 and data["task"]["n_u"] == 4
    assert data["failed_steps"] == 0 and data["success"]


def test_mpc_respects_tension_bounds(mpc_cli):
    """The tensions the MPC asks for (before any projection) stay in [0, T_max] to 1e-6 N,
    on a run where the bounds are active (T_max at the start, slack cables at the end)."""
    assert 0.0 <= mpc_cli["constraint_violation"] <= 1e-6
    assert mpc_cli["steps_at_bounds"]["T_max"] > 0 and mpc_cli["steps_at_bounds"]["zero"] > 0


def test_mpc_tracks_better_than_the_clipped_pd(mpc_cli):
    assert mpc_cli["tracking_error"] < mpc_cli["pd_tracking_error"]
    assert mpc_cli["steady_state_error"] < mpc_cli["pd_steady_state_error"]


def test_mpc_bounds_are_active_and_kept_in_a_direct_run(planar2):
    """A tight T_max that the setpoint transient saturates: planned tensions stay in bounds."""
    model = planar2
    task = tasks.setpoint_task(model, (0.0, 40.0), u_max=45.0, duration=1.0)
    problem = tasks.setpoint_ocp(task, horizon=6, sample_time=0.1)
    mpc = ocp.MPCController(problem, reference=tasks.mpc_reference(task, problem))
    run = ocp.run_mpc(mpc, ocp.Plant(model, rtol=1e-6, atol=1e-8), task.x0, task.duration)
    U = np.array([s.u_planned for s in run.steps])
    assert run.failed_steps == 0
    assert np.max(U) > 45.0 - 1e-6, "the upper bound should be active in this transient"
    assert np.min(U) >= -1e-6 and np.max(U) <= 45.0 + 1e-6


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["mpc", "--solver", "nope"], "--solver"),
        (["mpc", "--horizon", "0"], "--horizon"),
        (["mpc", "--tensions", "1", "2"], "--tensions"),
        (["mpc", "--time", "-1"], "--time"),
    ],
)
def test_mpc_cli_bad_input_exits_2(argv, fragment, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]


def test_chamber_and_generalized_inputs():
    """The same machinery with chamber pressures (bounded) and generalized forces (free)."""
    chambers = [
        {"kind": "chamber", "offset": [0, s * 0.05, 0], "until": 0.8, "area": 1e-3} for s in (1, -1)
    ]
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 1, "strain_modes": "planar"},
        environment={"gravity": [0, 0, 0]},
        loads=[],
        actuators=chambers,
    )
    model = pcs_sym.build_model(cfg)
    problem = ocp.declare_ocp(
        model, horizon=5, sample_time=0.1, u_min=0.0, u_max=5e4, Q_q=1.0, R=1e-10
    )
    assert problem.input_kind == "chamber"
    q_ref = pcs_sym.solve_statics(model, u=np.array([2e4, 0.0])).q
    assert ocp.check_setpoint(problem, q_ref) == (True, "feasible")
    tr = ocp.transcribe(problem)
    sol = ocp.OCPSolver(tr, "ipopt").solve(np.zeros(2 * model.n), problem.reference(q_ref))
    assert sol.success and np.all(sol.U >= -1e-6) and np.all(sol.U <= 5e4 + 1e-6)

    free = pcs_sym.octopus_arm(
        rod={"sections": 1, "strain_modes": "planar"}, actuators=[{"kind": "generalized"}]
    )
    problem = ocp.declare_ocp(pcs_sym.build_model(free), horizon=3, Q_q=1.0)
    assert problem.input_kind == "generalized" and np.all(np.isinf(problem.u_min))
    step = ocp.OCPSolver(ocp.transcribe(problem), "rti").solve(
        np.zeros(6), problem.reference(np.array([0.5, 0.0, 0.0]))
    )
    assert step.success, step.status
    cable = pcs_sym.octopus_arm(rod={"sections": 1}, actuators=TWO_CABLES[:1])
    with pytest.raises(ValueError, match="T_max"):
        ocp.declare_ocp(pcs_sym.build_model(cable))
