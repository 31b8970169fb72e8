"""IDAS on the implicit form with the compiled residual and Jacobian (``method="idas-dae"``).

The residual r = (q̇, a, ż, id(q, q̇, a) − B u) vanishes at a = fd (the inverse-dynamics
identity), its compiled Jacobian (``jac_id`` by the sweep, the law by the chain rule)
equals central differences of the compiled residual, and the trajectories equal CVODES
BDF's on the compiled loop to the integrator tolerance: on the paper's b2 closed loop
(gravity-compensated PD, paper reading, 10 N tip load) on a 2-section planar arm.
"""

from __future__ import annotations

import shutil

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.integrators import compile_dae
from pcs_sym.simulate import closed_loop, simulate

from .conftest import section_pd_loop, unstable_run

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs a C compiler")


@pytest.fixture(scope="module")
def pid_loop():
    """One damped section under PID with gravity compensation (integral states z)."""
    return section_pd_loop(Ki=1.0)


@pytest.fixture(scope="module")
def b2_loop():
    """The paper's b2 closed loop on a 2-section planar arm (6 strains, 12 states)."""
    from pcs_sym.paper import EXPERIMENTS, controller_for, experiment_config

    exp = EXPERIMENTS["b2"]
    base = pcs_sym.octopus_arm(rod={"sections": 2, "strain_modes": "planar"})
    model = pcs_sym.build_model(experiment_config(exp, base))
    return closed_loop(model, controller_for(exp, model, "paper"))


def test_residual_vanishes_at_fd_and_its_jacobian_is_exact(pid_loop):
    f, _, _ = compile_dae(pid_loop)
    n, nx = pid_loop.model.n, pid_loop.nx
    rng = np.random.default_rng(4)
    for _ in range(3):
        t, x = float(rng.uniform(0, 1)), 0.3 * rng.standard_normal(nx)
        xdot = np.asarray(pid_loop.f(t, x)).ravel()
        r = np.asarray(f(t, x, xdot[n : 2 * n])).ravel()
        assert np.allclose(r[:nx], xdot, rtol=1e-12, atol=1e-12)  # (q̇, q̈, ż)
        tau_scale = np.max(np.abs(np.asarray(pid_loop.model.M(x[:n])) @ xdot[n : 2 * n]))
        assert np.max(np.abs(r[nx:])) <= 1e-10 * max(1.0, tau_scale)  # id(fd) = B u
        # the compiled Jacobian (CasADi calls jac_dae_f for it) against central differences
        a = xdot[n : 2 * n] + 0.1 * rng.standard_normal(n)
        v = np.concatenate([[t], x, a])
        ts, xs, as_ = ca.MX.sym("t"), ca.MX.sym("x", nx), ca.MX.sym("a", n)
        v_s = ca.vertcat(ts, xs, as_)
        jac = ca.Function("J", [ts, xs, as_], [ca.jacobian(f(ts, xs, as_), v_s)])
        J = np.asarray(jac(t, x, a))
        eps = 1e-6
        cols = []
        for e in np.eye(len(v)):
            vp, vm = v + eps * e, v - eps * e
            rp = np.asarray(f(vp[0], vp[1 : nx + 1], vp[nx + 1 :])).ravel()
            rm = np.asarray(f(vm[0], vm[1 : nx + 1], vm[nx + 1 :])).ravel()
            cols.append((rp - rm) / (2 * eps))
        J_fd = np.column_stack(cols)
        assert np.max(np.abs(J - J_fd)) <= 1e-6 * np.max(np.abs(J))


def test_idas_equals_bdf_with_integral_states(pid_loop):
    T, rtol, atol = 1.0, 1e-8, 1e-10
    a = simulate(pid_loop, T, method="idas-dae", rtol=rtol, atol=atol, dt_out=0.01)
    b = simulate(pid_loop, T, method="bdf", rtol=rtol, atol=atol, dt_out=0.01)
    assert a.success and b.success, (a.message, b.message)
    assert a.extras["method_chosen"] == "idas-dae" and a.q.shape == b.q.shape
    scale = np.max(np.abs(b.x))
    assert np.max(np.abs(a.x - b.x)) < 1e-5 * scale


def test_idas_equals_bdf_on_the_b2_closed_loop(b2_loop):
    """10 s of b2 at rtol 1e-7 / atol 1e-9 (the paper's): states within 1e-5 of their scale
    (measured 1.1e-7), tips within 1e-6 m (measured 1.8e-8 m), and both reach the same
    steady state (error to q_d equal to 1e-6)."""
    T, rtol, atol = 10.0, 1e-7, 1e-9
    a = simulate(b2_loop, T, method="idas-dae", rtol=rtol, atol=atol, dt_out=0.01)
    b = simulate(b2_loop, T, method="bdf", rtol=rtol, atol=atol, dt_out=0.01)
    assert a.success and b.success, (a.message, b.message)
    scale = np.max(np.abs(b.x))
    assert np.max(np.abs(a.x - b.x)) < 1e-5 * scale
    assert np.allclose(a.tip_position, b.tip_position, atol=1e-6)
    q_d = b2_loop.controller.reference.q_d
    assert abs(np.linalg.norm(a.q[-1] - q_d) - np.linalg.norm(b.q[-1] - q_d)) < 1e-6


def test_a_failing_idas_run_keeps_the_samples_up_to_the_failure():
    """An unstable loop (negative stiffness gain) blows up: success False, samples kept."""
    tr = unstable_run("idas-dae")
    assert np.max(np.abs(tr.x[-1])) > 1e3
