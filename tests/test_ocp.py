"""ocp: transcriptions agree, the real-time iteration converges to the NLP optimum (also with
active strain bounds), MPC keeps the tension bounds and beats the paper's clipped PD and the
LQR with the same weights, infeasible problems are reported as infeasible, QP solvers that
cannot run are refused, and ``pcs-sym mpc --json`` prints the contract's keys and the
docs/mpc.md's numbers.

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
from pcs_sym.errors import UsageError

from .conftest import HORIZONTAL, TWO_CABLES, cable_planar2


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
    return cable_planar2()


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


@pytest.mark.parametrize("degree, elements", [(3, 4), (2, 1)])
def test_collocation_matches_an_adaptive_integration_on_the_planar_arm(planar2, degree, elements):
    """On the arm with stretch and shear (|λ| up to ≈ 1e3 s⁻¹): the collocation optimum's
    inputs, held on each interval and integrated by BDF (rtol 1e-11, ``ocp.Plant``), give
    the collocation's own node states and cost. Measured with 4 elements of degree 3:
    3.3e-5 in the states (7.8e-7 in the strains), 2.1e-6 in the cost; with one element of
    degree 2 (the MPC's): 0.22 in the states (the fast modes' velocities), 2.6 % in the cost."""
    model = planar2
    T_star = np.array([0.0, 40.0])
    x0, q_star = _setpoint(model, T_star)
    problem = ocp.declare_ocp(
        model, horizon=4, sample_time=0.05, u_max=100.0, Q_q=10.0, Q_dq=0.1, R=1e-4
    )
    problem = problem.with_terminal_cost(ocp.lqr_terminal_cost(problem, q_star, T_star))
    ref = problem.reference(q_star, u_ref=T_star)
    tr = ocp.transcribe(problem, "collocation", degree=degree, elements=elements)
    sol = ocp.OCPSolver(tr, "ipopt", tol=1e-11).solve(x0, ref, tr.initial_guess(x0, T_star))
    assert sol.success, sol.status
    plant = ocp.Plant(model, rtol=1e-11, atol=1e-13)
    X = [x0]
    for k in range(problem.horizon):
        _, Xs, ok, _ = plant.step(X[-1], sol.U[k], problem.sample_time)
        assert ok
        X.append(Xs[-1])
    X = np.array(X)
    r, h = problem.residual_function, problem.sample_time
    cost = sum(
        0.5 * h * float(np.sum(np.asarray(r(X[k], sol.U[k], ref)) ** 2))
        for k in range(problem.horizon)
    ) + float(problem.terminal_function(X[-1], ref))
    rel = abs(cost - sol.cost) / cost
    if elements == 4:
        assert np.max(np.abs(X - sol.X)) < 1e-4
        assert np.max(np.abs(X[:, : model.n] - sol.X[:, : model.n])) < 3e-6
        assert rel < 1e-5
    else:  # one element misjudges the fast modes: the refinement above is needed
        assert rel > 1e-2 and np.max(np.abs(X - sol.X)) > 1e-2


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


@pytest.fixture(scope="module")
def strain_bounded(planar2):
    """A setpoint beyond a strain bound: section 2's kz ≥ −0.06 /m, the target −0.117 /m."""
    model = planar2
    n = model.n
    T_star = np.array([0.0, 40.0])
    x0, q_star = _setpoint(model, T_star)
    q_min = np.full(n, -np.inf)
    q_min[3] = -0.06
    problem = ocp.declare_ocp(
        model, horizon=4, sample_time=0.05, u_max=100.0, Q_q=10.0, Q_dq=0.1, R=1e-4, q_min=q_min
    )
    problem = problem.with_terminal_cost(ocp.lqr_terminal_cost(problem, q_star, T_star))
    tr = ocp.transcribe(problem, "collocation", degree=2)
    ref = problem.reference(q_star, u_ref=T_star)
    sol = ocp.OCPSolver(tr, "ipopt", tol=1e-11).solve(x0, ref, tr.initial_guess(x0, T_star))
    assert sol.success, sol.status
    return tr, x0, ref, T_star, sol


@pytest.mark.parametrize("qpsol", ocp.RTI_QPSOLS)
def test_rti_reaches_the_ipopt_optimum_with_active_strain_bounds(strain_bounded, qpsol):
    """The QP bounds the strains where the NLP does (nodes and collocation points), so the
    Gauss-Newton iteration's fixed point is IPOPT's optimum: measured 1.3e-7 (IPOPT's own
    distance to the active bounds at tol 1e-11), asserted 1e-6. The bound is active at an
    interior collocation point of the last interval, which a node-only QP would not see."""
    tr, x0, ref, T_star, sol = strain_bounded
    nz, nx, nu = tr.nz, tr.problem.nx, tr.problem.nu
    q_of_point = nx + nu + 3  # kz of section 2 at the first collocation point
    assert abs(sol.w[3 * nz + q_of_point] - (-0.06)) < 1e-7, "the bound is active there"
    rti = ocp.OCPSolver(tr, "rti", qpsol=qpsol)
    w = tr.initial_guess(x0, T_star)
    for _ in range(12):
        step = rti.solve(x0, ref, w)
        assert step.success, step.status
        w = step.w
    assert np.max(np.abs(w - sol.w)) < 1e-6
    assert step.extras["step_norm"] < 1e-10
    assert tr.nlp_violation(w, tr.parameters(x0, ref)) < 1e-12


def test_qpoases_prints_nothing_on_stdout():
    """qpOASES's copyright notice would break `pcs-sym mpc --json`'s one line of stdout.

    In a subprocess: the notice goes to the C-level stdout, which pytest's capture cannot
    observe faithfully."""
    import os
    import subprocess
    import sys

    code = (
        "import pcs_sym, ocp\n"
        "cfg = pcs_sym.octopus_arm(rod={'sections': 1, 'strain_modes': ['kz']},\n"
        "    actuators=[{'kind': 'cable', 'offset': [0, 0.05, 0], 'until': 0.8}])\n"
        "problem = ocp.declare_ocp(pcs_sym.build_model(cfg), horizon=2, u_max=10.0, Q_q=1.0)\n"
        "ocp.OCPSolver(ocp.transcribe(problem), 'rti', qpsol='qpoases')\n"
        "print('done')\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert out.stdout == "done\n"


@pytest.mark.parametrize("qpsol", ["osqp", "hpipm", "qrqp", "nope"])
def test_qp_solvers_that_cannot_run_are_refused(bending_problem, qpsol, capsys):
    problem = bending_problem[0]
    tr = ocp.transcribe(problem, "collocation")
    with pytest.raises(UsageError, match="qpsol"):
        ocp.OCPSolver(tr, "rti", qpsol=qpsol)
    assert main(["mpc", "--qpsol", qpsol, "--time", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "qpsol" in err[0]


@pytest.mark.skipif("fatrop" not in ocp.available_solvers(), reason="no fatrop in this CasADi")
def test_fatrop_finds_the_ipopt_optimum(bending_problem):
    problem, x0, ref, T_star = bending_problem
    tr = ocp.transcribe(problem, "collocation", degree=2)
    guess = tr.initial_guess(x0, T_star)
    a = ocp.OCPSolver(tr, "ipopt").solve(x0, ref, guess)
    b = ocp.OCPSolver(tr, "fatrop").solve(x0, ref, guess)
    assert a.success and b.success, (a.status, b.status)
    assert np.max(np.abs(a.w - b.w)) < 1e-6


def _fd_tip_jacobian(model, q, eps=1e-6):
    """∂p_WT/∂q by central differences (independent of the symbolic Jacobian)."""
    cols = []
    for i in range(model.n):
        d = np.zeros(model.n)
        d[i] = eps
        p_plus = np.asarray(model.tip_pose(q + d))[:3, 3]
        p_minus = np.asarray(model.tip_pose(q - d))[:3, 3]
        cols.append((p_plus - p_minus) / (2 * eps))
    return np.column_stack(cols)


def test_tip_weight_enters_the_terminal_cost_and_the_lqr(planar2):
    """J_p is the tip Jacobian (finite differences), Q_x carries J_pᵀ W_tip J_p, P solves the
    discrete Riccati equation with it, and the LQR baseline gets the same weighting."""
    from pcs_sym.modal import linearize

    model = planar2
    n = model.n
    T_star = np.array([0.0, 40.0])
    q_star = pcs_sym.solve_statics(model, u=T_star).q
    problem = ocp.declare_ocp(
        model, horizon=4, sample_time=0.05, u_max=100.0, Q_q=1.0, Q_dq=0.1, W_tip=1e3, R=1e-4
    )
    Jp = _fd_tip_jacobian(model, q_star)
    assert np.max(np.abs(ocp.tip_jacobian(model, q_star) - Jp)) < 1e-7
    Qq = 1.0 * np.eye(n) + Jp.T @ (1e3 * np.eye(3)) @ Jp
    Qx = ocp.linearized_state_weight(problem, q_star)
    assert np.max(np.abs(Qx[:n, :n] - Qq)) < 1e-5 * np.max(np.abs(Qq))
    assert np.max(np.abs(Qx[n:, n:] - 0.1 * np.eye(n))) == 0 and not np.any(Qx[:n, n:])
    assert np.max(np.abs(Qq - np.eye(n))) > 1.0, "the tip term is not negligible here"
    P = ocp.lqr_terminal_cost(problem, q_star, T_star)
    A, B = linearize(model, q_star, T_star)
    h = problem.sample_time
    Ad, Bd = ocp.discretize(A, B, h)
    Q = h * np.block([[Qq, np.zeros((n, n))], [np.zeros((n, n)), 0.1 * np.eye(n)]])
    R = h * problem.R
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    residual = Ad.T @ P @ Ad - P - Ad.T @ P @ Bd @ K + Q
    assert np.max(np.abs(residual)) < 1e-8 * np.max(np.abs(P))
    assert np.max(np.abs(np.linalg.eigvals(Ad - Bd @ K))) < 1
    Q_lqr, R_lqr = tasks.lqr_weights(problem, q_star)
    assert np.max(np.abs(Q_lqr[:n, :n] - Qq)) < 1e-5 * np.max(np.abs(Qq))
    assert np.array_equal(R_lqr, problem.R)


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
    # The NLP solve reports infeasibility: its phase-1 problem finds no point with
    # Σ|g| below 1.0 — the least possible, as q_N's kz = 1.5 (terminal constraint) and
    # kz ≤ 1 (bound) conflict by 0.5 in each of the two sections.
    tr = ocp.transcribe(problem, "collocation")
    solver = ocp.OCPSolver(tr, "ipopt", max_iter=50)
    sol = solver.solve(x0, bad)
    assert not sol.success
    assert sol.status == "infeasible", sol.status
    assert sol.extras["min_violation"] >= 1.0 - 1e-6
    # A feasible problem stopped early is a solver failure, not infeasibility.
    short = ocp.OCPSolver(tr, "ipopt", max_iter=2).solve(x0, good)
    assert not short.success and short.status == "Maximum_Iterations_Exceeded"
    assert short.extras["min_violation"] < 1e-6


def _mpc_json(*argv):
    out = io.StringIO()
    with redirect_stdout(out):
        code = main(["mpc", "--json", *argv])
    assert code == 0
    lines = out.getvalue().strip().splitlines()
    assert len(lines) == 1, "exactly one JSON object on stdout"
    return json.loads(lines[0])


@pytest.fixture(scope="module")
def mpc_runs():
    """The four commands of docs/mpc.md: `pcs-sym mpc --json --task T [--delay]` (defaults)."""
    return {
        (task, delay): _mpc_json("--task", task, *(["--delay"] if delay else []))
        for task in ("setpoint", "tracking")
        for delay in (False, True)
    }


#: The MPC table of docs/mpc.md (`pcs-sym mpc --json --task T [--delay]`), asserted to 2 %:
#: tip error RMS and max (mm), effort RMS (N), requested violation (N), clipped fraction.
README_TABLE = {
    ("setpoint", False, "mpc"): {
        "tip_error_rms_m": 54.2,
        "tip_error_max_m": 250.0,
        "steady_state_error": 6.61e-05,
        "effort_rms_N": 125.0,
        "requested_violation_N": 0.0,
        "clipped_fraction": 0.0,
    },
    ("setpoint", False, "pd"): {
        "tip_error_rms_m": 94.8,
        "tip_error_max_m": 250.0,
        "steady_state_error": 0.0616,
        "effort_rms_N": 118.0,
        "requested_violation_N": 115.0,
        "clipped_fraction": 0.116,
    },
    ("setpoint", False, "pid"): {
        "tip_error_rms_m": 91.2,
        "tip_error_max_m": 250.0,
        "steady_state_error": 0.228,
        "effort_rms_N": 122.0,
        "requested_violation_N": 115.0,
        "clipped_fraction": 0.402,
    },
    ("setpoint", False, "lqr"): {
        "tip_error_rms_m": 57.5,
        "tip_error_max_m": 250.0,
        "steady_state_error": 0.000197,
        "effort_rms_N": 115.0,
        "requested_violation_N": 1010.0,
        "clipped_fraction": 0.649,
    },
    ("setpoint", True, "mpc"): {
        "tip_error_rms_m": 54.3,
        "tip_error_max_m": 250.0,
        "steady_state_error": 6.67e-05,
        "effort_rms_N": 125.0,
        "requested_violation_N": 0.0,
        "clipped_fraction": 0.0,
    },
    ("tracking", False, "mpc"): {
        "tip_error_rms_m": 3.12,
        "tip_error_max_m": 12.5,
        "steady_state_error": 0.052,
        "effort_rms_N": 80.1,
        "requested_violation_N": 0.0,
        "clipped_fraction": 0.0,
    },
    ("tracking", False, "pd"): {
        "tip_error_rms_m": 15.7,
        "tip_error_max_m": 31.4,
        "steady_state_error": 0.163,
        "effort_rms_N": 101.0,
        "requested_violation_N": 114.0,
        "clipped_fraction": 0.499,
    },
    ("tracking", False, "pid"): {
        "tip_error_rms_m": 15.4,
        "tip_error_max_m": 31.2,
        "steady_state_error": 0.168,
        "effort_rms_N": 98.5,
        "requested_violation_N": 114.0,
        "clipped_fraction": 0.576,
    },
    ("tracking", False, "lqr"): {
        "tip_error_rms_m": 6.12,
        "tip_error_max_m": 12.6,
        "steady_state_error": 0.0946,
        "effort_rms_N": 79.2,
        "requested_violation_N": 148.0,
        "clipped_fraction": 0.641,
    },
    ("tracking", True, "mpc"): {
        "tip_error_rms_m": 3.16,
        "tip_error_max_m": 12.5,
        "steady_state_error": 0.0461,
        "effort_rms_N": 80.3,
        "requested_violation_N": 0.0,
        "clipped_fraction": 0.0,
    },
}

LAWS = ("mpc", "pd", "pid", "lqr")


def test_every_key_mpc_prints_is_documented(mpc_runs):
    """Each top-level key of `pcs-sym mpc --json` has a row in docs/cli.md's mpc section."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "cli.md").read_text()
    section = text[text.index("## `mpc`") :]
    section = section[: section.index("\n## ", 1)]
    first = "\n".join(r.split("|")[1] for r in section.splitlines() if r.startswith("| `"))
    documented = set(re.findall(r"`([a-z_A-Z0-9]+)`", first))
    for run in mpc_runs.values():
        assert sorted(set(run) - documented) == []
        assert run["nlp_compiled"] is False and run["rti_compiled"] in (True, False)


def test_mpc_cli_prints_the_contract_keys(mpc_runs):
    data = mpc_runs[("setpoint", False)]
    for key in (
        "solve_time_ms",
        "sample_time_ms",
        "constraint_violation",
        "tracking_error",
        "pd_tracking_error",
        "laws",
    ):
        assert key in data, key
    assert set(data["solve_time_ms"]) >= {"median", "max"}
    assert data["solve_time_ms"]["median"] <= data["solve_time_ms"]["max"]
    assert data["task"]["n"] == 12 and data["task"]["n_u"] == 4
    assert data["failed_steps"] == 0 and data["success"]
    for run in mpc_runs.values():
        assert set(run["laws"]) == set(LAWS)
        for law in LAWS:
            entry = run["laws"][law]
            assert set(entry) >= set(tasks.LAW_KEYS)
            assert set(entry["compute_ms"]) == {"median", "max"}
            assert 0 <= entry["clipped_fraction"] <= 1
        # The old keys are the new entries.
        assert run["tracking_error"] == run["laws"]["mpc"]["tip_error_rms_m"]
        assert run["constraint_violation"] == run["laws"]["mpc"]["requested_violation_N"]
        assert run["laws"]["mpc"]["delay_s"] == (0.1 if run["delay"] else 0.0)


def test_mpc_keeps_the_bounds_it_asks_for_and_the_baselines_do_not(mpc_runs):
    """The tensions the MPC asks for stay in [0, T_max] to 1e-6 N (on runs where the bounds
    are active), with and without delay; the baselines' requests are clipped."""
    for (task, delay), run in mpc_runs.items():
        mpc = run["laws"]["mpc"]
        assert 0.0 <= mpc["requested_violation_N"] <= 1e-6, (task, delay)
        assert mpc["clipped_fraction"] == 0.0 and mpc["failed_steps"] == 0
        for law in ("pd", "pid", "lqr"):
            assert run["laws"][law]["requested_violation_N"] > 10.0, (task, law)
            assert run["laws"][law]["clipped_fraction"] > 0.05, (task, law)
    setpoint = mpc_runs[("setpoint", False)]
    assert setpoint["steps_at_bounds"]["T_max"] > 0 and setpoint["steps_at_bounds"]["zero"] > 0


def test_mpc_beats_the_lqr_with_the_same_weights_on_tracking(mpc_runs):
    """The tracking claims of docs/mpc.md: the MPC's tip error RMS is below the LQR's (the same
    weights, tip term included) by a factor ≥ 1.8, and below the PD's and PID's by ≥ 4."""
    for delay in (False, True):
        laws = mpc_runs[("tracking", delay)]["laws"]
        mpc = laws["mpc"]["tip_error_rms_m"]
        assert laws["lqr"]["tip_error_rms_m"] > 1.8 * mpc, delay
        assert min(laws["pd"]["tip_error_rms_m"], laws["pid"]["tip_error_rms_m"]) > 4 * mpc


def test_mpc_setpoint_claims(mpc_runs):
    """Setpoint: MPC below the PD, PID and LQR in tip error RMS and steady-state error."""
    for delay in (False, True):
        laws = mpc_runs[("setpoint", delay)]["laws"]
        for law in ("pd", "pid", "lqr"):
            assert laws["mpc"]["tip_error_rms_m"] < laws[law]["tip_error_rms_m"], (delay, law)
            assert laws["mpc"]["steady_state_error"] < laws[law]["steady_state_error"]


def test_mpc_table_matches_the_readme(mpc_runs):
    """Every number of docs/mpc.md's MPC table but the timings, to 2 %."""
    assert README_TABLE, "the README table is not recorded here"
    for (task, delay, law), row in README_TABLE.items():
        got = mpc_runs[(task, delay)]["laws"][law]
        for key, value in row.items():
            scale = 1e3 if key.startswith("tip_error") else 1.0
            if key == "requested_violation_N" and value < 1e-6:
                assert got[key] < 1e-6, (task, delay, law, key)
            else:
                assert scale * got[key] == pytest.approx(value, rel=0.02, abs=1e-12), (
                    task,
                    delay,
                    law,
                    key,
                )


def test_baselines_are_not_delayed(mpc_runs):
    """docs/mpc.md: the baselines' rows are the same with --delay (continuous-time laws)."""
    for task in ("setpoint", "tracking"):
        for law in ("pd", "pid", "lqr"):
            fresh = mpc_runs[(task, False)]["laws"][law]
            late = mpc_runs[(task, True)]["laws"][law]
            for key in tasks.LAW_KEYS:
                if key != "compute_ms":
                    assert late[key] == fresh[key], (task, law, key)
            assert late["delay_s"] == 0.0


def test_mpc_with_delay_keeps_its_performance(mpc_runs):
    """Applying each input one sample late, the delay-aware MPC stays within 10 % of its
    undelayed tip error RMS on both tasks."""
    for task in ("setpoint", "tracking"):
        fresh = mpc_runs[(task, False)]["laws"]["mpc"]["tip_error_rms_m"]
        late = mpc_runs[(task, True)]["laws"]["mpc"]["tip_error_rms_m"]
        assert late < 1.1 * fresh, task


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
        (["mpc", "--task", "nope"], "--task"),
        (["mpc", "--task", "tracking", "--tensions", "0", "1", "0", "1"], "--tensions"),
        (["mpc", "--solver", "ipopt", "--qpsol", "daqp"], "--qpsol"),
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


def test_compiled_rti_matches_the_vm(strain_bounded, tmp_path, monkeypatch):
    """The RTI with its linearization as generated C takes the VM's steps (to rounding).

    Same stage linearization (residuals, Jacobians, Gauss-Newton blocks) evaluated in C
    and in CasADi's VM: agreement to 1e-12 relative; twelve RTI steps from the same guess
    agree to 1e-10 and reach IPOPT's optimum as the VM's do (1e-6). A second solver finds
    the library in the cache.
    """
    from ocp.compiled import compiler_available

    if not compiler_available():
        pytest.skip("no C compiler")
    monkeypatch.setenv("PCS_SYM_CACHE", str(tmp_path))
    tr, x0, ref, T_star, sol = strain_bounded
    vm = ocp.OCPSolver(tr, "rti")
    cc = ocp.OCPSolver(tr, "rti", compiled=True)
    assert cc.compile_facts is not None and not cc.compile_facts["cached"]
    assert ocp.OCPSolver(tr, "rti", compiled=True).compile_facts["cached"]
    w = tr.initial_guess(x0, T_star)
    Z = w[: tr.N * tr.nz].reshape(tr.N, tr.nz)
    refs = tr.parameters(x0, ref)[tr.problem.nx :].reshape(tr.N + 1, -1)[: tr.N]
    for a, b in zip(cc.backend._lin_call(Z, refs), vm.backend._lin(Z.T, refs.T), strict=True):
        b = np.asarray(b)
        assert np.max(np.abs(a - b)) <= 1e-12 * (1.0 + np.max(np.abs(b)))
    w_vm, w_cc = w.copy(), w.copy()
    for _ in range(12):
        s_vm, s_cc = vm.solve(x0, ref, w_vm), cc.solve(x0, ref, w_cc)
        assert s_vm.success and s_cc.success
        w_vm, w_cc = s_vm.w, s_cc.w
        assert np.max(np.abs(w_cc - w_vm)) < 1e-10
    assert np.max(np.abs(w_cc - sol.w)) < 1e-6


def test_declaration_takes_the_actuator_bounds_of_the_config():
    """`[[actuators]]` min/max are the OCP's input bounds unless u_min/u_max are given."""
    cables = [
        {"kind": "cable", "offset": [0, 0.05, 0], "max": 120.0},
        {"kind": "cable", "offset": [0, -0.05, 0], "min": 5.0, "max": 80.0},
    ]
    cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"}, actuators=cables)
    model = pcs_sym.build_model(cfg)
    problem = ocp.declare_ocp(model, Q_q=1.0)
    np.testing.assert_array_equal(problem.u_min, [0.0, 5.0])
    np.testing.assert_array_equal(problem.u_max, [120.0, 80.0])
    np.testing.assert_array_equal(ocp.declare_ocp(model, u_max=50.0, Q_q=1.0).u_max, [50.0, 50.0])
    unbounded = pcs_sym.octopus_arm(
        rod={"sections": 1, "strain_modes": "planar"},
        actuators=[{**cables[0], "max": float("inf")}],
    )
    with pytest.raises(ValueError, match="cables need a maximum tension"):
        ocp.declare_ocp(pcs_sym.build_model(unbounded), Q_q=1.0)
