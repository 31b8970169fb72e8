"""Batched rollouts on closed chains (``pcs_sym.rollouts``, ``simulate --batch``).

On a closed chain fd is the Baumgarte-stabilized q̈ of the KKT solve (docs/constraints.md),
so each rollout integrates the ODE ``simulate`` does. References: classical RK4 written in
the test with the same step on that fd (equal to round-off), CasADi's CVODES at rtol 1e-10
on that ODE (rk4's error falls at its order 4 under halving the step), and the constraint
itself: the platform stays welded to every rod's tip (max |Φ| on the output grid).
"""

from __future__ import annotations

import numpy as np
import pytest

import pcs_sym
from pcs_sym.batch_rollouts import rollouts
from pcs_sym.config import load_config
from pcs_sym.simulate import closed_loop, simulate
from pcs_sym.validation_suite import ConstantInput

CONFIG = "examples/parallel_robot.toml"
T, DT_OUT, DT = 0.05, 0.01, 1e-4
#: unequal cable tensions (N) per rollout: the platform moves sideways, each its own way
TENSIONS = np.array([[6.0, 1.0], [1.0, 6.0], [3.0, 3.0]])
#: the drift max |Φ| (m, rad) on the output grid (CVODES at rtol 1e-10 reaches ≤ 6e-13)
DRIFT_TOL = 1e-8


@pytest.fixture(scope="module")
def parallel():
    model = pcs_sym.build_model(load_config(CONFIG))
    B = len(TENSIONS)
    X0 = np.zeros((B, 2 * model.n))
    r = rollouts(model, X0, TENSIONS, T, dt_out=DT_OUT, dt=DT, threads=2)
    return model, X0, r


def test_each_rollout_is_classical_rk4_on_the_constrained_fd(parallel):
    """Same scheme, step and held input: each rollout is the classical RK4 written here on
    ẋ = (q̇, fd(q, q̇, u)) with the model's constrained fd (1e-12 in q, and in the tip
    through ``tip_pose``)."""
    model, X0, r = parallel
    S = round(DT_OUT / DT)
    assert r.success.all() and r.steps_per_sample == S
    n = model.n

    def f(x, u):
        return np.concatenate([x[n:], np.asarray(model.fd(x[:n], x[n:], u)).ravel()])

    for b, u in enumerate(TENSIONS):
        x = X0[b].copy()
        for k in range(1, len(r.t)):
            for _ in range(S):
                k1 = f(x, u)
                k2 = f(x + 0.5 * DT * k1, u)
                k3 = f(x + 0.5 * DT * k2, u)
                k4 = f(x + DT * k3, u)
                x = x + DT / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            assert np.max(np.abs(r.q[b, k] - x[:n])) < 1e-12
        tip = np.asarray(model.tip_pose(x[:n]))[:3, 3]
        assert np.max(np.abs(r.tip_position[b, -1] - tip)) < 1e-12


def test_rollouts_hold_the_welds_and_converge_to_cvodes(parallel):
    """Every rollout keeps the platform on the rods' tips (drift ≤ 1e-8); against CVODES at
    rtol 1e-10 the strains' error (1/m) falls by 2⁴ within a factor 1.4 when the step is
    halved (measured 1.3e-6 → 7.6e-8); the tensions move the platform differently."""
    model, X0, r = parallel
    assert r.constraint_drift is not None and r.constraint_drift.shape == (len(TENSIONS),)
    assert np.all(r.constraint_drift < DRIFT_TOL)
    ref = simulate(
        closed_loop(model, ConstantInput(tuple(TENSIONS[0]))),
        T,
        x0=X0[0],
        method="cvodes",
        rtol=1e-10,
        atol=1e-12,
        dt_out=DT_OUT,
    )
    half = rollouts(model, X0[:1], TENSIONS[:1], T, dt_out=DT_OUT, dt=DT / 2)
    err, err_half = (np.max(np.abs(x.q[0] - ref.q)) for x in (r, half))
    assert err_half < 2e-7 and 16 / 1.4 < err / err_half < 16 * 1.4
    sideways = r.tip_position[:, -1, 0]
    assert abs(sideways[0] - sideways[1]) > 1e-5


def test_simulate_batch_on_a_closed_chain(tmp_path, cli_json):
    """``simulate --batch`` on the parallel robot: exit 0, the drift per rollout in the file
    and the worst in the JSON."""
    model = pcs_sym.build_model(load_config(CONFIG))
    batch, out = tmp_path / "in.npz", tmp_path / "out.npz"
    np.savez(batch, x0=np.zeros((2, 2 * model.n)), u=TENSIONS[:2])
    args = ["--batch", str(batch), "--out", str(out), "--time", "0.05", "--controller", "none"]
    code, printed = cli_json("simulate", "--config", CONFIG, *args, "--json")
    assert code == 0 and printed["success"] and printed["batch"] == 2
    with np.load(out) as f:
        drift = f["constraint_drift"]
    # rk4 at its default step (0.9 of the stability limit) drifts more (measured 2.0e-7)
    assert drift.shape == (2,) and np.all(drift < 1e-6)
    assert printed["constraint_drift"] == float(drift.max())


def test_simulate_batch_refuses_the_dae_route(tmp_path, capsys):
    """``--batch`` integrates the Baumgarte ODE: ``--constraints dae`` (or any other value)
    is one line and exit 2, before anything runs."""
    from pcs_sym.cli import main

    batch = tmp_path / "in.npz"
    np.savez(batch, x0=np.zeros((1, 24)), u=TENSIONS[:1])
    for value in ("dae", "bogus"):
        args = ["simulate", "--config", CONFIG, "--batch", str(batch), "--out"]
        code = main(
            [*args, str(tmp_path / "o.npz"), "--controller", "none", "--constraints", value]
        )
        err = capsys.readouterr().err.strip()
        assert code == 2 and len(err.splitlines()) == 1 and "--constraints" in err
        assert not (tmp_path / "o.npz").exists()
