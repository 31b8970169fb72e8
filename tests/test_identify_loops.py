"""``identify`` on a closed chain: the equations projected onto the free motions.

On the parallel robot (examples/parallel_robot.toml: two rods welded at a platform) the
equations of motion carry the weld's unknown forces, Y Θ = τ + Aᵀλ. References: the
projector's own definition (P Aᵀ = 0, P² = P, to round-off), and the parameters of a
*different* robot, built from its config with a stiffer material (E = 6.5 MPa, not 5) and
a heavier platform (0.08 kg, not 0.05), whose motion under the cables' excitation (CVODES
on its Baumgarte ODE) is the data: identified with the nominal model as the prior, the
stiffnesses and the platform's mass come out as that robot's config says.
"""

from __future__ import annotations

import numpy as np
import pytest

import pcs_sym
from pcs_sym.config import config_from_dict, load_config
from pcs_sym.constraint_projection import constraint_projectors
from pcs_sym.identification import identify, simulate_excitation, validate

CONFIG = "examples/parallel_robot.toml"


@pytest.fixture(scope="module")
def robots():
    cfg = load_config(CONFIG)
    d = cfg.to_dict()
    d["rod"]["youngs_modulus"] = 6.5e6
    for body in d["bodies"]:
        if body.get("kind") == "rigid":
            body["mass"] = 0.08
    other = pcs_sym.build_model(config_from_dict(d))
    data = simulate_excitation(other, time=1.0, samples=1000)
    assert data.success
    return pcs_sym.build_model(cfg), other, data


def test_the_projector_removes_the_constraint_forces(robots):
    """P(q) = I − A⁺A at the data's states: P Aᵀ = 0 and P² = P (1e-12)."""
    model, _, data = robots
    Q = data.q[::200]
    P = constraint_projectors(model, Q)
    for q, Pk in zip(Q, P, strict=True):
        A = np.asarray(model.constraint_state(q, np.zeros(model.n))[2])
        assert A.shape[0] > 0
        assert np.abs(Pk @ A.T).max() < 1e-12
        assert np.abs(Pk @ Pk - Pk).max() < 1e-12


def test_identify_recovers_the_other_robots_stiffness_and_platform_mass(robots):
    """The stiffer, heavier robot's E I, E A, G A of every section within 2e-3 relative
    (measured ≤ 2.3e-4) and its platform's mass within 1e-3 (measured 2.3e-4), from the
    nominal model's prior 30 % and 60 % away; the held-out torque residual below 1e-3 of τ
    (measured 1e-4). The sections' rotary inertia ρ I is poorly determined on the loop
    (relative errors above 0.3, noise-free; measured 1.9–3.9): docs/identification.md says
    so, and this assertion makes it change when it improves."""
    model, other, data = robots
    r = identify(model, data.t, data.q, data.u, theta_true=other.theta_nominal)
    errors = dict(zip(r.theta_names, r.relative_errors, strict=True))
    stiff = [k for k in errors if k.split(".")[-1] in ("E_Iz", "E_A", "G_A_y")]
    assert len(stiff) == 12
    assert max(errors[k] for k in stiff) < 2e-3
    assert errors["platform.m"] < 1e-3
    assert max(errors[k] for k in errors if k.endswith(".rho_Iz")) > 0.3
    prior = dict(zip(r.theta_names, model.theta_nominal, strict=True))
    assert abs(prior["platform.m"] - 0.05) < 1e-12
    held = simulate_excitation(other, time=1.0, samples=1000, seed=3)
    v = validate(model, r, held.t, held.q, held.u, simulate=False)
    assert v["torque_nrmse"] < 1e-3


def test_the_cli_identifies_a_closed_chain(cli_json):
    """``identify --config`` the parallel robot (noise-free demo): exit 0, the base
    parameters, and the identified loop simulated on the held-out run (CVODES)."""
    code, out = cli_json(
        "identify",
        "--config",
        CONFIG,
        "--noise",
        "0",
        "--time",
        "0.5",
        "--samples",
        "500",
        "--json",
    )
    assert code == 0 and out["rank"] > 0
    assert out["validation"]["torque_nrmse"] < 1e-2
    assert out["validation"]["simulation_success"] is True
