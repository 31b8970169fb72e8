"""Batched rollouts equal single runs: ``simulate(method="rk4")`` for many initial states,
a plain NumPy RK4 loop on ``model.fd`` for input sequences (to 1e-12), on any thread count."""

import numpy as np
import pytest

import pcs_sym
from pcs_sym import rollouts
from pcs_sym.simulate import simulate

T, DT_OUT, DT = 0.2, 1e-2, 2.5e-3  # 4 steps per output interval


@pytest.fixture(scope="module")
def section():
    model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"}))
    rng = np.random.default_rng(20261222)
    X0 = np.zeros((5, 2 * model.n))
    X0[:, : model.n] = rng.normal(size=(5, model.n)) * [1.0, 0.02, 0.02]
    X0[:, model.n :] = rng.normal(size=(5, model.n)) * [1.0, 0.01, 0.01]
    return model, X0, rng


def _close(a, b):
    return np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b)))


def test_initial_states_equal_single_rk4_runs(section):
    model, X0, _ = section
    r = rollouts(model, X0, None, T, dt_out=DT_OUT, dt=DT)
    assert r.success.all() and r.steps_per_sample == 4 and r.dt == pytest.approx(DT)
    assert r.q.shape == (5, 21, model.n) and np.array_equal(r.t, np.linspace(0, T, 21))
    for b in range(len(X0)):
        tr = simulate(model, T, X0[b], method="rk4", dt=DT, dt_out=DT_OUT)
        assert tr.extras["dt"] == r.dt and np.array_equal(tr.t, r.t)
        assert _close(r.x[b], tr.x) and _close(r.tip_position[b], tr.tip_position)
    assert np.max(np.abs(r.q[:, -1] - r.q[:, 0])) > 0.1, "the rollouts must move"


def _rk4_numpy(model, x0, U, h, S):
    """Classical RK4 of ẋ = (q̇, fd(q, q̇, u)), u held over each output interval."""
    n = model.n

    def f(x, u):
        return np.concatenate([x[n:], np.asarray(model.fd(x[:n], x[n:], u)).ravel()])

    xs, x = [x0], x0.copy()
    for u in U:
        for _ in range(S):
            k1 = f(x, u)
            k2 = f(x + 0.5 * h * k1, u)
            k3 = f(x + 0.5 * h * k2, u)
            k4 = f(x + h * k3, u)
            x = x + h * (k1 / 6 + k2 / 3 + k3 / 3 + k4 / 6)
        xs.append(x)
    return np.asarray(xs)


def test_input_sequences_equal_single_runs_on_any_thread_count(section):
    model, X0, rng = section
    K = 20
    U = rng.normal(size=(len(X0), K, model.n_u)) * 0.05
    r1 = rollouts(model, X0, U, T, dt_out=DT_OUT, dt=DT)
    r2 = rollouts(model, X0, U, T, dt_out=DT_OUT, dt=DT, threads=2)
    assert np.array_equal(r1.u, U) and _close(r2.x, r1.x)
    for b in range(len(X0)):
        assert _close(r1.x[b], _rk4_numpy(model, X0[b], U[b], r1.dt, r1.steps_per_sample))
    held = rollouts(model, X0, U[:, 0], T, dt_out=DT_OUT, dt=DT)  # (B, n_u): one u each
    assert _close(held.x[0], _rk4_numpy(model, X0[0], np.repeat(U[:1, 0], K, 0), DT, 4))


def test_a_diverging_rollout_is_flagged_and_bad_shapes_refused(section):
    model, X0, _ = section
    r = rollouts(model, X0[:2], [[0.0] * model.n_u, [1e9] * model.n_u], T, dt_out=DT_OUT, dt=DT)
    assert r.success.tolist() == [True, False]
    with pytest.raises(pcs_sym.ShapeError, match=r"^x0s: expected shape \(B, 6\)"):
        rollouts(model, X0[:, :3], None, T)
    with pytest.raises(pcs_sym.ShapeError, match=r"^inputs: expected shape"):
        rollouts(model, X0, np.zeros((5, 3, model.n_u)), T)
    with pytest.raises(pcs_sym.UsageError, match="^threads: expected a positive integer"):
        rollouts(model, X0, None, T, threads=0)


def test_compiled_intervals_equal_the_vm(section):
    model, X0, rng = section
    U = rng.normal(size=(len(X0), 20, model.n_u)) * 0.05
    vm = rollouts(model, X0, U, T, dt_out=DT_OUT, dt=DT)
    c = rollouts(model, X0, U, T, dt_out=DT_OUT, dt=DT, compiled=True, threads=2)
    assert c.success.all() and _close(c.x, vm.x)


def test_parameter_sets_equal_single_runs_and_the_models_built_with_them(section, tmp_path):
    """Θ per rollout: the batch equals each rollout run alone (1e-12); Θ of a rod built with
    another material (E × 2, ρ × 1.5, μ × 0.5) equals a NumPy RK4 on that model's own fd
    (1e-10: two expression graphs of the same dynamics); nominal Θ equals ``params=None``."""
    model, X0, rng = section
    U = rng.normal(size=(len(X0), 20, model.n_u)) * 0.05
    nominal = model.theta_nominal
    P = nominal * rng.uniform(0.6, 1.5, size=(len(X0), len(nominal)))
    r = rollouts(model, X0, U, T, dt_out=DT_OUT, dt=DT, params=P, threads=2)
    assert r.success.all() and np.array_equal(r.params, P)
    for b in range(len(X0)):
        one = rollouts(model, X0[b : b + 1], U[b : b + 1], T, dt_out=DT_OUT, dt=DT, params=P[b])
        assert _close(r.x[b], one.x[0]) and _close(r.tip_position[b], one.tip_position[0])
    assert np.max(np.abs(r.q - rollouts(model, X0, U, T, dt_out=DT_OUT, dt=DT).q)) > 1e-3
    same = rollouts(model, X0, U, T, dt_out=DT_OUT, dt=DT, params=nominal)
    assert _close(same.x, rollouts(model, X0, U, T, dt_out=DT_OUT, dt=DT).x)
    rod = {"sections": 1, "strain_modes": "planar"}
    E, rho, mu = (
        model.config.rod.youngs_modulus,
        model.config.rod.density,
        model.config.rod.shear_viscosity,
    )
    other = pcs_sym.build_model(
        pcs_sym.octopus_arm(
            rod={**rod, "youngs_modulus": 2 * E, "density": 1.5 * rho, "shear_viscosity": mu / 2}
        )
    )
    theta = other.theta_nominal
    k = model.theta_names.index("s1.E_Iz")
    assert theta[k] == pytest.approx(2 * nominal[k], rel=1e-12)
    c = rollouts(model, X0, U, T, dt_out=DT_OUT, dt=DT, params=theta, compiled=True)
    for b in range(len(X0)):
        ref = _rk4_numpy(other, X0[b], U[b], DT, 4)
        assert np.max(np.abs(c.x[b] - ref)) <= 1e-10 * max(1.0, np.max(np.abs(ref)))
    with pytest.raises(pcs_sym.ShapeError, match=r"^params: expected shape \(21,\) or \(5, 21\)"):
        rollouts(model, X0, None, T, params=P[:, :3])
