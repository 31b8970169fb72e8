"""``pcs-sym simulate --batch FILE.npz``: the batched rollouts equal single ``simulate`` runs
(rk4, same step) to 1e-12, the inputs reach them, and bad input exits 2 with one line."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.simulate import simulate

T, DT = 0.2, 2.5e-3
TOML = '[rod]\nsections = 1\nstrain_modes = "planar"\n'


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("batch")
    cfg = root / "rod.toml"
    cfg.write_text(TOML)
    model = pcs_sym.build_model(pcs_sym.load_config(cfg))
    rng = np.random.default_rng(26)
    X0 = np.zeros((3, 2 * model.n))
    X0[:, : model.n] = rng.normal(size=(3, model.n)) * [1.0, 0.02, 0.02]
    return root, cfg, model, X0, rng


def _run(capsys, cfg, batch, out, *extra):
    argv = ["simulate", "--config", str(cfg), "--controller", "none", "--time", str(T), "--json"]
    code = main([*argv, "--dt", str(DT), "--batch", str(batch), "--out", str(out), *extra])
    return code, capsys.readouterr()


def test_batch_equals_single_runs(setup, capsys):
    root, cfg, model, X0, _ = setup
    batch, out = root / "x0s.npz", root / "out.npz"
    np.savez(batch, x0=X0)
    code, cap = _run(capsys, cfg, batch, out, "--threads", "2")
    assert code == 0, cap.err
    res = json.loads(cap.out)
    assert res["batch"] == 3 and res["success"] and res["method_chosen"] == "rk4"
    with np.load(out) as data:
        assert data["q"].shape == (3, 21, model.n) and data["success"].all()
        for b in range(3):
            tr = simulate(model, T, X0[b], method="rk4", dt=DT, dt_out=1e-2)
            scale = max(1.0, np.max(np.abs(tr.x)))
            x = np.concatenate([data["q"][b], data["dq"][b]], axis=1)
            assert np.max(np.abs(x - tr.x)) <= 1e-12 * scale
            assert np.max(np.abs(data["tip_position"][b] - tr.tip_position)) <= 1e-12
        assert np.array_equal(res["q_final"], data["q"][:, -1])
        assert list(data["names"]) == list(model.basis.names)


def test_batch_inputs_reach_the_rollouts(setup, capsys):
    root, cfg, model, X0, rng = setup
    K = int(round(T / 1e-2))
    U = 0.05 * rng.normal(size=(3, K, model.n_u))
    batch, out = root / "xu.npz", root / "out_u.npz"
    np.savez(batch, x0=X0, u=U)
    code, cap = _run(capsys, cfg, batch, out)
    assert code == 0, cap.err
    ref = pcs_sym.rollouts(model, X0, U, T, dt=DT)
    with np.load(out) as data:
        assert np.array_equal(data["u"], U) and np.array_equal(data["q"], ref.q)
    free = pcs_sym.rollouts(model, X0, None, T, dt=DT)
    assert np.max(np.abs(ref.q - free.q)) > 1e-6  # the inputs changed the motion


def test_batch_parameter_sets_equal_single_runs(setup, capsys):
    """``theta`` (B × p) in the file: each rollout equals ``pcs_sym.rollouts`` of that x0
    alone with its Θ (1e-12), and the output file carries Θ with its names."""
    root, cfg, model, X0, rng = setup
    P = model.theta_nominal * rng.uniform(0.5, 2.0, size=(3, len(model.theta_names)))
    batch, out = root / "xtheta.npz", root / "out_theta.npz"
    np.savez(batch, x0=X0, theta=P)
    code, cap = _run(capsys, cfg, batch, out, "--threads", "2")
    assert code == 0, cap.err
    assert json.loads(cap.out)["parameter_sets"] is True
    with np.load(out) as data:
        assert np.array_equal(data["theta"], P)
        assert list(data["theta_names"]) == list(model.theta_names)
        for b in range(3):
            one = pcs_sym.rollouts(model, X0[b : b + 1], None, T, dt=DT, params=P[b])
            scale = max(1.0, np.max(np.abs(one.q)))
            assert np.max(np.abs(data["q"][b] - one.q[0])) <= 1e-12 * scale
        nominal = pcs_sym.rollouts(model, X0, None, T, dt=DT)
        assert np.max(np.abs(data["q"] - nominal.q)) > 1e-6  # Θ changed the motion


@pytest.mark.parametrize(
    "arrays,extra,needle",
    [
        ({"q0": np.zeros((2, 6))}, (), "unknown array"),
        ({"u": np.zeros(3)}, (), "'x0'"),
        ({"x0": np.zeros((2, 5))}, (), "shape (B, 6)"),
        ({"x0": np.zeros((2, 6)), "u": np.zeros((2, 7))}, (), "inputs"),
        ({"x0": np.zeros((2, 6)), "theta": np.ones((2, 3))}, (), "theta: expected shape (21,)"),
        ({"x0": np.full((1, 6), np.nan)}, (), "finite"),
        ({"x0": np.zeros((1, 6))}, ("--method", "bdf"), "--batch runs"),
        ({"x0": np.zeros((1, 6))}, ("--rtol", "1e-6"), "--rtol"),
    ],
)
def test_bad_batches_exit_2(setup, capsys, arrays, extra, needle):
    root, cfg, *_ = setup
    batch = root / "bad.npz"
    np.savez(batch, **arrays)
    code, cap = _run(capsys, cfg, batch, root / "never.npz", *extra)
    assert code == 2 and needle in cap.err and cap.err.count("\n") == 1, cap.err
    assert not (root / "never.npz").exists()


def test_batch_needs_an_open_loop_and_an_npz(setup, capsys, tmp_path):
    root, cfg, *_ = setup
    batch = root / "ok.npz"
    np.savez(batch, x0=np.zeros((1, 6)))
    argv = ["simulate", "--config", str(cfg), "--time", "0.1", "--batch", str(batch)]
    assert main([*argv, "--out", str(tmp_path / "o.npz")]) == 2  # default pd-gravity law
    assert "--controller none" in capsys.readouterr().err
    argv += ["--controller", "none"]
    assert main([*argv, "--out", str(tmp_path / "o.csv")]) == 2
    assert main(argv) == 2 and "--out" in capsys.readouterr().err
    (tmp_path / "junk.npz").write_text("not a zip")
    argv[argv.index(str(batch))] = str(tmp_path / "junk.npz")
    assert main([*argv, "--out", str(tmp_path / "o.npz")]) == 2
    assert "not a readable" in capsys.readouterr().err
