"""identify with obstacles: the contact force is a known force of the state (not in Y Θ).

A one-section planar rod sagging onto a floor touches it at every sample, with a contact
force as large as its weight; noise-free data must give Θ back (reference: the nominal Θ
the data were simulated with).
"""

import numpy as np

import pcs_sym
from pcs_sym import properties
from pcs_sym.contact import contact_report
from pcs_sym.identification import identify, simulate_excitation


def on_floor(**over):
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 1, "strain_modes": "planar"},
        base={"rotation": [[1, 0, 0], [0, 0, -1], [0, 1, 0]]},
        environment={"gravity": [0, 0, -9.81]},
        obstacles=[{"kind": "plane", "point": [0, 0, -0.3], "normal": [0, 0, 1], **over}],
    )
    return pcs_sym.build_model(cfg)


def test_regressor_and_energy_balance_hold_in_contact():
    """Y Θ = id + F + Q_c and dE/dt = q̇ᵀ(B u + F_nc − D q̇ − V q̇) with F_nc carrying the
    contact's damping and friction, at a state pressed into the floor and sliding on it."""
    m = on_floor(friction=0.5, damping=2.0)
    q = pcs_sym.solve_statics(m).q
    rng = np.random.default_rng(3)
    dq, ddq, u = 0.1 * rng.normal(size=m.n), rng.normal(size=m.n), rng.uniform(0, 1, m.n_u)
    assert contact_report(m, q, dq)["active_points"] >= 1
    r = properties.evaluate_state(m, q, dq, ddq, u, properties.coriolis_forms(m))
    assert r["regressor"] <= 1e-10
    assert r["energy_balance"] <= 1e-10


def test_identify_on_a_rod_lying_on_a_floor_recovers_theta():
    m = on_floor()
    data = simulate_excitation(m, time=0.5, samples=500, noise=0.0)
    assert data.success
    assert all(contact_report(m, q)["active_points"] >= 1 for q in data.q)  # contact-rich
    Q_c = np.array([np.asarray(m.contact(q, np.zeros(m.n))).ravel() for q in data.q])
    G = np.array([np.asarray(m.G(q)).ravel() for q in data.q])
    assert np.max(np.abs(Q_c)) >= 0.5 * np.max(np.abs(G))  # as large as the weight's
    r = identify(m, data.t, data.q, data.u, theta_true=m.theta_nominal)
    assert r.relative_error <= 1e-4
