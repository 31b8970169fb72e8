"""Identification from sampled (t, q, u): derivatives estimated, both sides filtered, WLS."""

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pcs_sym
from pcs_sym import identification as ident
from pcs_sym import regressor
from pcs_sym.cli import main
from pcs_sym.errors import UsageError

PLANAR2 = '[rod]\nsections = 2\nstrain_modes = "planar"\n'


@pytest.fixture(scope="module")
def model():
    return pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 2, "strain_modes": "planar"}))


@pytest.fixture(scope="module")
def runs(model):
    # 1 s at 1 kHz from the loaded equilibrium; identification and held-out runs differ in phases
    return [ident.simulate_excitation(model, time=1.0, samples=1000, seed=s) for s in (0, 1)]


def test_noise_free_trajectory_gives_the_base_parameters(model, runs):
    d = runs[0]
    assert d.success and d.q.shape == (1001, model.n) and d.u.shape == (1001, model.n_u)
    assert np.ptp(d.q, axis=0).max() > 0.05  # it moves
    r = pcs_sym.identify(model, d.t, d.q, d.u, theta_true=model.theta_nominal)
    # q̇, q̈ come from Savitzky–Golay on q alone: 1e-4 (the brief), measured 2.9e-5
    assert r.base_error <= 1e-4
    assert r.base.rank == 20 and r.condition_number < 1e4
    assert np.all(np.isfinite(r.standard_errors)) and np.all(r.standard_errors > 0)
    # the standard errors are consistent with the error actually made (within 100x)
    base_true = r.base.values(model.theta_nominal)
    assert np.max(np.abs(r.base_estimate - base_true) / r.standard_errors) < 100


def test_noisy_q_predicts_held_out_torques(model, runs):
    rng = np.random.default_rng(3)
    d, v = runs
    noisy = [x.q + 1e-4 * rng.standard_normal(x.q.shape) for x in runs]
    r = pcs_sym.identify(model, d.t, noisy[0], d.u, theta_true=model.theta_nominal)
    val = ident.validate(model, r, v.t, noisy[1], v.u)
    # brief: torque NRMSE <= 5e-2 at noise 1e-4 on q (measured 0.018; simulation 0.017)
    assert val["torque_nrmse"] <= 5e-2
    assert val["simulation_success"] and val["simulation_nrmse"] <= 5e-2
    assert np.median(r.relative_errors[r.base.identifiable]) < 0.05


def test_identified_dynamics_at_the_true_parameters_is_fd(model):
    fd_hat = ident.identified_dynamics(model, model.theta_nominal)
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, dq, u = 0.3 * rng.normal(size=(3, model.n))
        expected = np.asarray(model.fd(q, dq, u)).ravel()
        np.testing.assert_allclose(
            np.asarray(fd_hat(q, dq, u)).ravel(),
            expected,
            rtol=1e-9,
            atol=1e-9 * np.abs(expected).max(),
        )


def test_identified_jacobian_is_the_finite_difference_of_fd(model):
    # validate's integrator uses d(q̈)/d(q, q̇) = −M̂⁻¹ ∂r/∂(q, q̇); check it against central
    # differences of the model's own fd (Θ̂ = Θ). Tolerance 1e-6 of the largest entry.
    terms, rjac = ident._identified_terms(model, model.theta_nominal)
    rng = np.random.default_rng(1)
    q, dq, u = 0.3 * rng.normal(size=(3, model.n))
    M, rhs = (np.asarray(a, dtype=float) for a in terms(q, dq, u))
    ddq = np.linalg.solve(M, rhs.ravel())
    np.testing.assert_allclose(ddq, np.asarray(model.fd(q, dq, u)).ravel(), rtol=1e-9, atol=1e-9)
    r_q, r_dq = (np.asarray(a, dtype=float) for a in rjac(q, dq, ddq, u))
    analytic = -np.linalg.solve(M, np.hstack([r_q, r_dq]))
    h = 1e-6
    x = np.concatenate([q, dq])
    fd_cols = []
    for e in np.eye(2 * model.n):
        xp, xm = x + h * e, x - h * e
        fp = np.asarray(model.fd(xp[: model.n], xp[model.n :], u)).ravel()
        fm = np.asarray(model.fd(xm[: model.n], xm[model.n :], u)).ravel()
        fd_cols.append((fp - fm) / (2 * h))
    numeric = np.column_stack(fd_cols)
    np.testing.assert_allclose(analytic, numeric, atol=1e-6 * np.abs(numeric).max())


def test_constant_or_short_trajectory_is_rank_deficient(model, runs):
    d = runs[0]
    q_const = np.tile(d.q[0], (d.t.size, 1))
    u_const = np.zeros_like(d.u)
    with pytest.raises(UsageError, match="rank-deficient") as exc:
        pcs_sym.identify(model, d.t, q_const, u_const)
    assert "\n" not in str(exc.value)
    with pytest.raises(UsageError, match="rank-deficient"):
        pcs_sym.identify(model, d.t[:30], d.q[:30], d.u[:30])


def test_bad_input(model, runs):
    d = runs[0]
    with pytest.raises(UsageError, match=r"^q: expected shape \(1001, 6\)"):
        pcs_sym.identify(model, d.t, d.q[:, :3], d.u)
    with pytest.raises(UsageError, match="^t: expected uniformly sampled"):
        pcs_sym.identify(model, d.t**2, d.q, d.u)
    with pytest.raises(UsageError, match="^time: expected a positive number"):
        ident.simulate_excitation(model, time=0.0)
    with pytest.raises(ValueError, match="^samples: expected a positive integer"):
        regressor.random_states(model, 0)


def _outside_trajectory(model, seed, path):
    """A trajectory pcs-sym did not generate: scipy LSODA on fd under its own multisine."""
    rng = np.random.default_rng(seed)
    n = model.n
    freqs = np.array([0.5, 1.3, 2.9, 4.4, 7.1])
    amp = 0.6 * np.diag(model.K_matrix) * np.where(np.arange(n) % 3 == 0, 0.5, 0.03)
    phase = rng.uniform(0, 2 * np.pi, (n, freqs.size))

    def u(t):
        return amp * np.sin(2 * np.pi * freqs * t + phase).sum(axis=1) / np.sqrt(freqs.size)

    q0 = pcs_sym.solve_statics(model).q

    def rhs(t, x):
        return np.concatenate([x[n:], np.asarray(model.fd(x[:n], x[n:], u(t))).ravel()])

    t = np.linspace(0.0, 1.0, 1001)
    sol = solve_ivp(rhs, (0, 1), np.r_[q0, np.zeros(n)], "LSODA", t_eval=t, rtol=1e-10, atol=1e-12)
    assert sol.success
    q = sol.y[:n].T + 1e-5 * rng.standard_normal((t.size, n))
    np.savez(path, t=t, q=q, u=np.array([u(tk) for tk in t]))


def test_cli_identifies_a_file_and_validates_on_another(model, tmp_path, capsys):
    config = tmp_path / "arm.toml"
    config.write_text(PLANAR2)
    data, held = tmp_path / "data.npz", tmp_path / "held.npz"
    _outside_trajectory(model, 0, data)
    _outside_trajectory(model, 1, held)
    args = ["identify", "--json", "--config", str(config), "--data", str(data)]
    assert main(args + ["--validate", str(held)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("theta_estimate", "standard_errors", "condition_number", "validation"):
        assert key in out, key
    assert len(out["standard_errors"]) == out["rank"] == 20
    assert out["validation"]["torque_nrmse"] < 5e-2
    assert out["validation"]["simulation_nrmse"] < 5e-2
    base_true = ident.base_parameters(model).values(model.theta_nominal)
    rel = np.abs(np.array(out["base_estimate"]) - base_true) / np.abs(base_true)
    assert np.median(rel) < 0.05
    # a file without u, and --validate without --data: one line, exit 2
    np.savez(tmp_path / "bad.npz", t=np.arange(3.0), q=np.zeros((3, 6)))
    assert main(["identify", "--config", str(config), "--data", str(tmp_path / "bad.npz")]) == 2
    assert main(["identify", "--config", str(config), "--validate", str(held)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "lacks array(s) u" in err


def test_cli_demo_keeps_the_contract_keys(tmp_path, capsys):
    config = tmp_path / "arm.toml"
    config.write_text(PLANAR2)
    args = ["identify", "--json", "--config", str(config), "--time", "0.6", "--samples", "600"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("theta_true", "theta_estimate", "relative_error", "standard_errors"):
        assert key in out, key
    assert len(out["theta_estimate"]) == len(out["theta_true"]) == 2 * 19 + 2
    assert out["validation"]["torque_nrmse"] < 5e-2
    assert main(args + ["--noise", "-1"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
