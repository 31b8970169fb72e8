"""Identification on trees of rods and on joints (docs/identification.md, docs/bodies.md).

The data come from an independent path: the model's forward dynamics ``fd`` (CRBA and
RNEA) integrated by CVODES under a known Θ (the config's), never from the regressor Y
(the recursion of pcs_sym.algorithms.regressor) that the identification inverts.
"""

import pathlib

import numpy as np
import pytest

import pcs_sym
from pcs_sym import identification as ident
from pcs_sym.cli import main
from pcs_sym.config import config_from_dict, load_config
from pcs_sym.errors import UsageError
from pcs_sym.simulate import simulate

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"


def excited(example):
    """The example with generalized-force actuation (B = I): the demo's excitation."""
    data = load_config(EXAMPLES / f"{example}.toml").to_dict()
    return pcs_sym.build_model(config_from_dict(data | {"actuators": [{"kind": "generalized"}]}))


@pytest.fixture(scope="module")
def trees():
    return {name: excited(name) for name in ("y_branch", "hybrid_arm")}


def simulated_states(model, time, samples, seed=0):
    """(q, q̇, q̈, u) along a CVODES run of fd under the demo's sum of sines."""
    u_fn = ident.sum_of_sines(model, seed)
    q0 = pcs_sym.solve_statics(model).q
    x0 = np.concatenate([q0, np.zeros(model.n)])
    traj = simulate(
        model,
        time,
        x0,
        controller=ident._OpenLoop(u_fn),
        method="cvodes",
        rtol=1e-10,
        atol=1e-12,
        dt_out=time / samples,
    )
    assert traj.success
    u = np.array([u_fn(t) for t in traj.t])
    ddq = np.array(
        [
            np.asarray(model.fd(q, dq, uk)).ravel()
            for q, dq, uk in zip(traj.q, traj.dq, u, strict=True)
        ]
    )
    return traj.q, traj.dq, ddq, u


def test_a_joint_section_is_fixed_not_identified(trees):
    model = trees["hybrid_arm"]
    bp = ident.base_parameters(model)
    (joint,) = model.model.joints  # the shoulder: section 3 (after the mount's two)
    assert joint.section == 2 and joint.modes == (2,)
    p = "s3."
    expected = {p + k for k in ("rho_Ix", "rho_Iy", "rho_Iz", "rho_A_x", "rho_A_y", "rho_A_z")}
    expected |= {p + k for k in ("G_Ix", "E_Iy", "E_A", "G_A_y", "G_A_z", "w")}
    expected |= {p + k for k in ("mu_Ix", "mu_3Iy", "mu_3A", "mu_A_y", "mu_A_z")}
    assert set(bp.fixed_names) == expected
    assert not set(bp.unidentifiable) & expected
    # the joint's k and c (κ_z's Σ and Υ) are base parameters on their own; the link's
    # mass no longer pairs with a phantom mass on the joint
    for name in ("s3.E_Iz", "s3.mu_3Iz", "upper.mcx", "hand.m"):
        assert name in bp.names
    # a tree of rods without joints fixes nothing
    assert ident.base_parameters(trees["y_branch"]).fixed_names == []


@pytest.mark.parametrize("example", ["y_branch", "hybrid_arm"])
def test_tree_regressor_on_simulated_runs_gives_the_base_parameters(trees, example):
    # Y(q, q̇, q̈) θ_b = B u + F on the states of a CVODES run of fd: the stacked least
    # squares recover the base parameters θ_b = θ_I + β θ_D of the true Θ to 1e-8 (and
    # those that are zero, the links' m c_y, to 1e-14 kg m)
    model = trees[example]
    q, dq, ddq, u = simulated_states(model, 0.2, 200)
    bp = ident.base_parameters(model)
    Y = np.array([np.asarray(model.Y(*x)) for x in zip(q, dq, ddq, strict=True)])
    tau = np.array(
        [
            np.asarray(model.B(qk)).dot(uk) + np.asarray(model.F(qk)).ravel()
            for qk, uk in zip(q, u, strict=True)
        ]
    )
    A = Y[:, :, bp.independent].reshape(-1, bp.rank)
    scale = np.linalg.norm(A, axis=0)
    z = np.linalg.lstsq(A / scale, tau.reshape(-1), rcond=None)[0] / scale
    truth = bp.values(model.theta_nominal)
    np.testing.assert_allclose(z, truth, rtol=1e-8, atol=1e-14)


@pytest.mark.slow
def test_identify_on_a_tree_predicts_held_out_dynamics(trees):
    # the whole pipeline (q only, Savitzky–Golay derivatives, filtering, WLS) on the
    # Y-branch: no SVD failure, the structural rank, and Θ̂ predicts the generalized forces
    # of a held-out run (exact states: CVODES and fd, another input; after the start's
    # transient, as identify trims 2 / cutoff = 0.1 s) to 1e-2 of their RMS (measured 7.4e-3)
    model = trees["y_branch"]
    d = ident.simulate_excitation(model, time=0.5, samples=500, seed=0)
    r = pcs_sym.identify(model, d.t, d.q, d.u, theta_true=model.theta_nominal)
    assert r.base.rank == 60 and np.all(np.isfinite(r.base_estimate))
    assert r.condition_number < 1e4
    q, dq, ddq, u = simulated_states(model, 0.4, 200, seed=1)
    error, force = [], []
    for qk, dqk, ddqk in zip(q[50:], dq[50:], ddq[50:], strict=True):
        Y = np.asarray(model.Y(qk, dqk, ddqk))
        error.append(Y @ (r.theta_estimate - model.theta_nominal))
        force.append(Y @ model.theta_nominal)
    nrmse = np.sqrt(np.mean(np.square(error))) / np.sqrt(np.mean(np.square(force)))
    assert nrmse <= 1e-2


def unactuated(example, tmp_path):
    """The example without its actuators, written as a TOML file (the CLI's input)."""
    text = (EXAMPLES / f"{example}.toml").read_text()
    head, rest = text.split("[[actuators]]", 1)
    rest = rest[rest.index("\n[rod]") :]  # the examples list their actuators before [rod]
    path = tmp_path / f"{example}_bare.toml"
    path.write_text(head.replace("loads = []", "loads = []\nactuators = []") + rest)
    return path


def test_identify_without_excitation_is_a_usage_error(trees, tmp_path, capsys):
    # no actuators and no loads: B u + F = 0, Y Θ = 0 fixes Θ only up to a factor
    model = pcs_sym.build_model(load_config(unactuated("y_branch", tmp_path)))
    t = np.linspace(0.0, 0.3, 301)
    q = np.tile(pcs_sym.solve_statics(model).q, (t.size, 1))
    q = q + 1e-3 * np.sin(2 * np.pi * 3 * t)[:, None]
    with pytest.raises(UsageError, match="only up to a common factor"):
        pcs_sym.identify(model, t, q, np.zeros((t.size, 0)))
    with pytest.raises(UsageError, match="it has none"):
        ident.simulate_excitation(model, time=0.1, samples=100)
    for example in ("y_branch", "hybrid_arm"):
        assert main(["identify", "--config", str(unactuated(example, tmp_path))]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "[[actuators]]" in err
