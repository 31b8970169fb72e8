"""Compiled closed loops and integrators (pcs_sym.integrators) against the symbolic paths.

One planar section (3 strains, 6 states; 2 compiles of a few seconds, cached under
$PCS_SYM_CACHE/loops): the compiled RHS and Jacobian equal the symbolic ones, RK4 and the
3/8 rule converge at fourth order, CVODES Adams/BDF on the compiled loop agree with the
symbolic CVODES run to the tolerance, ``auto`` reads the spectrum, a dt above the
stability limit is refused with the estimate.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import pcs_sym
from pcs_sym.control import PDController, Reference
from pcs_sym.errors import UsageError
from pcs_sym.integrators import (
    choose_method,
    compile_embedded,
    compile_loop,
    embedded_cached,
    loop_cached,
    stability_limit,
)
from pcs_sym.simulate import closed_loop, simulate

from .conftest import unstable_run

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs a C compiler")


def _model(viscosity: float | None = None):
    rod: dict = {"sections": 1, "strain_modes": "planar"}
    if viscosity is not None:
        rod["shear_viscosity"] = viscosity
    return pcs_sym.build_model(pcs_sym.octopus_arm(rod=rod))


@pytest.fixture(scope="module")
def pd_loop():
    """One damped section under PD with gravity compensation (paper reading)."""
    model = _model()
    q_d = np.array([2.0, 0.05, 0.0])[: model.n]
    ctrl = PDController(Kp=5.0, Kd=0.5, reference=Reference.setpoint(q_d), compensate_gravity=True)
    return closed_loop(model, ctrl)


@pytest.fixture(scope="module")
def free_loop():
    """One undamped section (shear_viscosity = 0), no controller: swings under gravity."""
    return closed_loop(_model(0.0))


def test_compiled_rhs_and_jacobian_equal_the_symbolic_ones(pd_loop):
    cl = compile_loop(pd_loop)
    rng = np.random.default_rng(1)
    for _ in range(3):
        t, x = float(rng.uniform(0, 1)), 0.3 * rng.standard_normal(pd_loop.nx)
        f_s = np.asarray(pd_loop.f(t, x)).ravel()
        assert np.allclose(np.asarray(cl.f(t, x)).ravel(), f_s, rtol=1e-12, atol=1e-9)
        J_s = np.asarray(pd_loop.jac(t, x))
        assert np.max(np.abs(cl.jacobian(t, x) - J_s)) <= 1e-10 * np.max(np.abs(J_s))
        # and against central differences of the compiled RHS
        eps = 1e-6
        J_fd = np.column_stack(
            [
                (np.asarray(cl.f(t, x + eps * e)) - np.asarray(cl.f(t, x - eps * e))).ravel()
                / (2 * eps)
                for e in np.eye(pd_loop.nx)
            ]
        )
        assert np.max(np.abs(cl.jacobian(t, x) - J_fd)) <= 1e-6 * np.max(np.abs(J_s))


def test_stability_limit_of_rk4_on_the_axes():
    # |R(z)| = 1 at z = -2.7853 (real axis) and z = ±i 2√2 (imaginary axis)
    assert stability_limit(np.array([-1000.0]))["dt_limit_s"] == pytest.approx(2.7853e-3, 1e-4)
    imag = stability_limit(np.array([500j, -500j]))["dt_limit_s"]
    assert imag == pytest.approx(2 * np.sqrt(2) / 500, rel=1e-4)


@pytest.mark.parametrize("scheme", ["rk4", "rk38"])
def test_rk_converges_at_fourth_order(pd_loop, scheme):
    T = 0.2
    ref = simulate(pd_loop, T, method="cvodes", rtol=1e-12, atol=1e-14, dt_out=0.05)
    errors = []
    for dt in (0.01, 0.005):
        tr = simulate(pd_loop, T, method=scheme, dt=dt, dt_out=0.05)
        assert tr.success and tr.extras["dt"] == pytest.approx(dt)
        errors.append(np.max(np.abs(tr.x[-1] - ref.x[-1])))
    order = np.log2(errors[0] / errors[1])
    assert 3.6 < order < 4.4, (errors, order)


def test_cvodes_compiled_agrees_with_symbolic(pd_loop):
    T = 0.5
    sym = simulate(pd_loop, T, method="cvodes", rtol=1e-10, atol=1e-12, dt_out=0.01)
    for method in ("adams", "bdf"):
        tr = simulate(pd_loop, T, method=method, rtol=1e-8, atol=1e-10, dt_out=0.01)
        assert tr.success, tr.message
        assert tr.q.shape == sym.q.shape
        err = np.max(np.abs(tr.x - sym.x))
        assert err < 1e-5 * max(1.0, np.max(np.abs(sym.x))), (method, err)
        assert np.allclose(tr.tip_position, sym.tip_position, atol=1e-6)


def test_rk4_agrees_with_symbolic_on_the_undamped_rod(free_loop):
    T = 0.1
    sym = simulate(free_loop, T, method="cvodes", rtol=1e-11, atol=1e-13, dt_out=0.01)
    scale = np.max(np.abs(sym.x))
    # the default step: min(0.9 × the stability limit, dt_out), here dt_out = 10 ms
    tr = simulate(free_loop, T, method="rk4", dt_out=0.01)
    assert tr.success
    dt = tr.extras["dt"]
    assert dt <= min(0.9 * tr.extras["stability"]["dt_limit_s"], 0.01) + 1e-15
    assert np.max(np.abs(tr.x - sym.x)) < 1e-3 * scale
    # a quarter of the step: 4⁻⁴ ≈ 4e-3 of that error
    fine = simulate(free_loop, T, method="rk4", dt=dt / 4, dt_out=0.01)
    assert fine.extras["dt"] == pytest.approx(dt / 4)
    assert np.max(np.abs(fine.x - sym.x)) < 1e-5 * scale


def test_auto_picks_explicit_for_the_undamped_rod(free_loop):
    compile_loop(free_loop)  # cached: auto weighs the runs only
    compile_embedded(free_loop)  # and dopri5's library (without it: adams, test_method_cost)
    # a fresh loop of the same plant finds the compiled entries through the cache's index
    fresh = closed_loop(free_loop.model)
    assert loop_cached(fresh) and embedded_cached(fresh)
    tr = simulate(free_loop, 0.05, method="auto", dt_out=0.01)
    assert tr.success
    assert tr.extras["method_chosen"] == "dopri5"
    why = tr.extras["method_reason"]
    assert "ζ" in why and "compiled loop cached" in why and "dopri5 cached" in why
    assert tr.summary()["method_chosen"] == "dopri5"
    ref = simulate(free_loop, 0.05, method="dopri5", dt_out=0.01)
    assert np.array_equal(tr.x, ref.x)


def test_choose_method_picks_implicit_for_a_damped_fast_mode():
    # a damped fast mode: ζ = 1 (real eigenvalue), |λ| T = 1e4
    assert choose_method(np.array([-1e4, -1.0 + 3j, -1.0 - 3j]), 1.0)[0] == "bdf"
    # undamped: eigenvalues on the imaginary axis
    assert choose_method(np.array([5000j, -5000j, 30j, -30j]), 1.0)[0] == "adams"


def test_choose_method_picks_implicit_for_the_paper_arm():
    """The paper's b2 closed loop (4 sections, 24 strains): stiff by its spectrum.

    The classification needs only its symbolic Jacobian at x0 (no compile here); ``auto``
    inside ``simulate`` estimates costs instead (:mod:`pcs_sym.method_cost`).
    """
    from pcs_sym.paper import EXPERIMENTS, controller_for, experiment_config

    exp = EXPERIMENTS["b2"]
    model = pcs_sym.build_model(experiment_config(exp, None))
    loop = closed_loop(model, controller_for(exp, model, "paper"))
    lam = np.linalg.eigvals(np.asarray(loop.jac(0.0, np.zeros(loop.nx))))
    method, why = choose_method(lam, 10.0)
    assert method == "bdf", why


def test_dt_above_the_limit_is_refused_with_the_estimate(free_loop):
    limit = simulate(free_loop, 0.01, method="rk4", dt_out=0.01).extras["stability"]
    with pytest.raises(UsageError, match="stability limit") as info:
        simulate(free_loop, 0.01, method="rk4", dt=2 * limit["dt_limit_s"], dt_out=0.01)
    assert f"{limit['dt_limit_s']:.4g}" in str(info.value)
    with pytest.raises(UsageError, match="fixed step"):
        simulate(free_loop, 0.01, method="bdf", dt=1e-4)


SMALL = """
[rod]
sections = 1
strain_modes = "planar"
"""


def test_cli_method_auto_reports_the_choice_and_refuses_a_large_dt(tmp_path, capsys):
    import json

    from pcs_sym.cli import main

    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    argv = ["simulate", "--config", str(path), "--controller", "none", "--time", "0.2"]
    assert main([*argv, "--method", "auto", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["success"] and out["method"] == "auto"
    assert out["method_chosen"] in out["method_estimates_s"] and "ζ" in out["method_reason"]
    assert out["method_chosen"] == min(out["method_estimates_s"], key=out["method_estimates_s"].get)
    assert main([*argv, "--method", "rk4", "--json"]) == 0
    rk = json.loads(capsys.readouterr().out)
    limit = rk["stability"]["dt_limit_s"]
    assert rk["dt"] <= limit
    assert np.allclose(rk["tip_position"], out["tip_position"], atol=1e-4)
    assert main([*argv, "--method", "rk4", "--dt", str(3 * limit)]) == 2
    err = capsys.readouterr().err
    assert "stability limit" in err and err.count("\n") == 1


@pytest.mark.parametrize("law", ["pid-gravity", "lqr"])
def test_compiled_laws_with_integral_states_and_lqr(law):
    """PID (integrator states z = ∫q̃) and LQR compiled with the plant equal the symbolic loop."""
    from pcs_sym.control import lqr_controller

    model = _model()
    q_d = np.array([2.0, 0.05, 0.0])
    if law == "lqr":
        ctrl = lqr_controller(model, q_d)
    else:
        ctrl = PDController(
            Kp=5.0, Kd=0.5, Ki=1.0, reference=Reference.setpoint(q_d), compensate_gravity=True
        )
    loop = closed_loop(model, ctrl)
    assert loop.nx == 2 * model.n + (model.n if law != "lqr" else 0)
    cl = compile_loop(loop)
    rng = np.random.default_rng(2)
    t, x = 0.3, 0.2 * rng.standard_normal(loop.nx)
    assert np.allclose(np.asarray(cl.f(t, x)), np.asarray(loop.f(t, x)), rtol=1e-12, atol=1e-9)
    J_s = np.asarray(loop.jac(t, x))
    assert np.max(np.abs(cl.jacobian(t, x) - J_s)) <= 1e-10 * np.max(np.abs(J_s))
    sym = simulate(loop, 0.3, method="cvodes", rtol=1e-10, atol=1e-12, dt_out=0.01)
    tr = simulate(loop, 0.3, method="bdf", rtol=1e-8, atol=1e-10, dt_out=0.01)
    assert tr.success and np.max(np.abs(tr.x - sym.x)) < 1e-5 * max(1.0, np.max(np.abs(sym.x)))


def test_a_failing_compiled_run_keeps_the_samples_up_to_the_failure():
    """An unstable loop (negative stiffness gain) blows up: success False, samples kept."""
    tr = unstable_run("bdf")
    assert np.max(np.abs(tr.x[-1])) > 1e3  # the last sample is the blow-up, not x0
