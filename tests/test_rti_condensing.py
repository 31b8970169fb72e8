"""The RTI step's condensed QP against an independent solve of the same linearized problem.

The real-time iteration eliminates the collocation states and the node states and solves a
dense QP in the N·n_u scaled inputs (:meth:`ocp.rti.RTIBackend.condense`). Here the same
Gauss–Newton QP is posed in the full NLP variables w, from the NLP's own Functions
(``jac_g``, ``hess_gn`` and the gradient of f), and solved by NumPy as one dense KKT system

    [[H, Jᵀ, Eᵀ], [J, 0, 0], [E, 0, 0]] [δw; λ; μ] = [−∇f; −g; b]

with E the input bounds the RTI's step holds active and H including the RTI's
Levenberg–Marquardt shift on the inputs. The condensed Hessian and gradient must equal the
reference's (the states eliminated by a dense solve of the NLP's dynamics rows) to 1e-9,
the step δw the RTI's to 1e-8 (relative to its size), and the KKT multipliers must
certify the active set (μ ≥ 0 on upper, ≤ 0 on lower bounds; the free inputs strictly
inside theirs), so the RTI's point is the QP's unique minimizer and not only a point of
the same active set.
"""

import casadi as ca
import numpy as np
import pytest

import ocp
import pcs_sym
from ocp import tasks
from pcs_sym.functions import build_model

from .conftest import cable_planar2


def _reference_qp(tr, p, guess):
    """The Gauss–Newton QP at ``guess`` from the NLP's Functions, and its condensed form by
    dense linear algebra: with v the scaled inputs and y the other variables, the
    dynamics rows J_y δy = −(g + J_v δv) (J_y square; the terminal rows, if any, stay
    QP rows) give δw = δw_0 + Z δv, so H_c = Zᵀ H Z and g_c = Zᵀ (H δw_0 + ∇f)."""
    pr = tr.problem
    w_sym = tr.nlp["x"]
    grad = ca.Function("grad_f", [w_sym, tr.nlp["p"]], [ca.gradient(tr.nlp["f"], w_sym)])
    g, J = (np.asarray(v) for v in tr.function("jac_g")(guess, p))
    g = g.ravel()
    H = np.asarray(tr.function("hess_gn")(guess, p, 1.0, np.zeros(tr.n_g)))
    gf = np.asarray(grad(guess, p)).ravel()
    N, nz, nx, nu = tr.N, tr.nz, pr.nx, pr.nu
    v_idx = (np.arange(N)[:, None] * nz + nx + np.arange(nu)[None, :]).ravel()
    y_idx = np.setdiff1d(np.arange(tr.n_w), v_idx)
    dyn = np.arange(len(g) - (pr.n if pr.terminal_constraint else 0))  # the terminal rows last
    assert len(y_idx) == len(dyn)  # J_y square: the states follow from the inputs
    Z = np.zeros((tr.n_w, len(v_idx)))
    Z[v_idx, np.arange(len(v_idx))] = 1.0
    dw0 = np.zeros(tr.n_w)
    Jd = J[dyn]
    sol = np.linalg.solve(Jd[:, y_idx], -np.column_stack([g[dyn], Jd[:, v_idx]]))
    dw0[y_idx], Z[y_idx] = sol[:, 0], sol[:, 1:]
    return {"H": H, "grad": gf, "g": g, "J": J, "v_idx": v_idx, "Hc": Z.T @ H @ Z,
            "gc": Z.T @ (H @ dw0 + gf)}  # fmt: skip


def _check_step(tr, p, guess, sol, qp, min_active=1):
    """The RTI's condensed QP ``qp`` and step ``sol`` against the references (module
    docstring); returns the number of active input bounds."""
    pr = tr.problem
    ref = _reference_qp(tr, p, guess)
    # The condensed QP: H_c (with the RTI's Levenberg–Marquardt shift 1e-10 (1 + max H_ii))
    # and g_c to 1e-9 of their sizes.
    Hc = ref["Hc"]
    shift = 1e-10 * (1.0 + np.max(np.abs(np.diag(Hc))))
    Hc_shifted = Hc + shift * np.eye(len(Hc))
    assert np.max(np.abs(qp.H - Hc_shifted)) <= 1e-9 * np.max(np.abs(Hc))
    assert np.max(np.abs(qp.g - ref["gc"])) <= 1e-9 * np.max(np.abs(ref["gc"]))
    N, v_idx = tr.N, ref["v_idx"]
    dw_rti = sol.w - guess
    lo = np.tile(pr.u_min / pr.u_scale, N)
    hi = np.tile(pr.u_max / pr.u_scale, N)
    v_new = sol.w[v_idx]
    at_lo = np.abs(v_new - lo) <= 1e-9 * (1.0 + np.abs(lo))
    at_hi = np.abs(v_new - hi) <= 1e-9 * (1.0 + np.abs(hi))
    active = np.nonzero(at_lo | at_hi)[0]
    assert len(active) >= min_active  # the case exercises the bounds
    n_w, n_g, n_a = tr.n_w, len(ref["g"]), len(active)
    E = np.zeros((n_a, n_w))
    E[np.arange(n_a), v_idx[active]] = 1.0
    b = np.where(at_hi[active], hi[active], lo[active]) - guess[v_idx[active]]
    H = ref["H"].copy()
    H[v_idx, v_idx] += shift  # the same QP: the shift is on the inputs
    K = np.zeros((n_w + n_g + n_a, n_w + n_g + n_a))
    K[:n_w, :n_w] = H
    K[:n_w, n_w : n_w + n_g] = ref["J"].T
    K[n_w : n_w + n_g, :n_w] = ref["J"]
    K[:n_w, n_w + n_g :] = E.T
    K[n_w + n_g :, :n_w] = E
    x = np.linalg.solve(K, np.concatenate([-ref["grad"], -ref["g"], b]))
    dw, mu = x[:n_w], x[n_w + n_g :]
    scale = np.max(np.abs(dw))
    assert np.max(np.abs(dw_rti - dw)) <= 1e-8 * scale, np.max(np.abs(dw_rti - dw)) / scale
    # Optimality of the active set: stationarity ∇q + Eᵀμ = 0 with μ ≥ 0 at an upper
    # bound and μ ≤ 0 at a lower one; the free inputs strictly inside their bounds.
    sign = np.where(at_hi[active], 1.0, -1.0)
    mu_tol = 1e-8 * (1.0 + np.max(np.abs(mu), initial=0.0))
    assert np.all(sign * mu >= -mu_tol), (sign * mu).min()
    free = np.setdiff1d(np.arange(len(v_idx)), active)
    inside = np.minimum(v_new[free] - lo[free], hi[free] - v_new[free])
    assert np.all(inside > 1e-9)
    return n_a


def _step(solver, tr, x0, refs, guess):
    """One RTI step and the condensed QP it solved."""
    sol = solver.solve(x0, refs, guess)
    assert sol.success, sol.status
    p = tr.parameters(x0, refs)
    backend = solver.backend
    L, _ = backend.linearize(p, guess)
    qp, _, _ = backend.condense(L, p, guess, None)
    return sol, qp


@pytest.fixture(scope="module")
def bench_scenario():
    """The bench case's problem (``mpc/rti-step``: the planar arm's setpoint task, horizon
    10, degree 2) and its references at t = 0."""
    model = build_model(tasks.default_config())
    task = tasks.setpoint_task(model, duration=1.0)
    problem = tasks.setpoint_ocp(task)
    ref = tasks.mpc_reference(task, problem)
    refs = np.vstack([ref(k * problem.sample_time) for k in range(problem.horizon + 1)])
    return task, problem, refs


def test_rti_step_is_the_kkt_solution_on_the_bench_scenario(bench_scenario):
    """From rest with every input at zero (the bench's start), and again from the shifted
    plan at a perturbed state: the condensed QP equals the dense reference to 1e-9 and the
    step the dense KKT solution to 1e-8 of its size, with input bounds active (measured:
    16 and 9 of 40 inputs at a bound; H_c 5e-15 and 1e-14, g_c 1e-14 and 8e-14, the step
    7e-14 and 1e-13)."""
    task, problem, refs = bench_scenario
    tr = ocp.transcribe(problem, "collocation", degree=2)
    solver = ocp.OCPSolver(tr, "rti")
    x0 = task.x0
    guess = tr.initial_guess(x0, np.zeros(problem.nu))
    sol, qp = _step(solver, tr, x0, refs, guess)
    _check_step(tr, tr.parameters(x0, refs), guess, sol, qp, min_active=1)
    # A second step from the first one's shifted plan, from a state off the plan.
    x1 = sol.X[1] + 1e-3 * np.linspace(-1.0, 1.0, problem.nx)
    guess2 = tr.shift(sol.w)
    sol2, qp2 = _step(solver, tr, x1, refs, guess2)
    _check_step(tr, tr.parameters(x1, refs), guess2, sol2, qp2, min_active=1)


def test_rti_step_is_the_kkt_solution_with_a_terminal_constraint():
    """With the terminal equality q_N = q_ref among the QP's rows (two sections, six
    intervals of 0.1 s, from the unloaded arm at rest), the condensed QP equals the dense
    reference to 1e-9 (measured 2e-15, 6e-15) and the step the dense KKT solution to 1e-8
    of its size (measured 2e-9: daqp's tolerance on the equality rows, 1e-10)."""
    model = cable_planar2()
    T_star = np.array([0.0, 40.0])
    q_free = pcs_sym.solve_statics(model).q
    q_star = pcs_sym.solve_statics(model, u=T_star).q
    problem = ocp.declare_ocp(
        model,
        horizon=6,
        sample_time=0.1,
        u_max=100.0,
        Q_q=10.0,
        Q_dq=0.1,
        R=1e-4,
        terminal_constraint=True,
    )
    tr = ocp.transcribe(problem, "collocation", degree=2)
    x0 = np.concatenate([q_free, np.zeros(model.n)])
    refs = np.tile(problem.reference(q_star, u_ref=T_star), (problem.horizon + 1, 1))
    guess = tr.initial_guess(x0, T_star)
    sol, qp = _step(ocp.OCPSolver(tr, "rti"), tr, x0, refs, guess)
    assert qp.A.shape[0] == model.n  # the terminal rows
    _check_step(tr, tr.parameters(x0, refs), guess, sol, qp, min_active=0)


def test_docs_quote_the_loaded_run_after_the_gathered_end_rows():
    """docs/mpc.md's step times at a load average of 8.7 are those of the stored run
    ``benchmarks/results/issue26/mpc-rti-load9.json`` (to the text's rounding), whose steps
    all succeeded with the generated C."""
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = " ".join((root / "docs/mpc.md").read_text(encoding="utf-8").split())
    stored = json.loads((root / "benchmarks/results/issue26/mpc-rti-load9.json").read_text())
    assert f"{stored['machine']['load_average'][0]:.2g}" == "8.7"
    assert "At a load average of 8.7 (`benchmarks/results/issue26/mpc-rti-load9.json`" in text
    cases = {c["id"]: c for c in stored["cases"]}
    assert all(c["rti_compiled"] and c["failed_steps"] == 0 for c in cases.values())
    for key, arm in (("mpc/rti-step", "the planar arm's step measured"),
                     ("mpc/rti-step/arm24", "the 24-strain arm's")):  # fmt: skip
        wall, cpu = cases[key]["compute_ms"], cases[key]["cpu_ms"]
        quoted = (
            f"{arm} {wall['median']:.3g} / {wall['max']:.3g} ms wall and "
            f"{cpu['median']:.3g} / {cpu['max']:.3g} ms CPU"
        )
        assert quoted in text, quoted
    jac = cases["mpc/rti-step"]["breakdown_ms"]["jacobians"]
    assert f"the linearization alone takes {jac:.2f} ms of a step" in text
    assert cases["mpc/rti-step"]["compute_ms"]["median"] > 2.0  # "missed by more than 2×"
