"""identify with obstacles: the contact force is a known force of the state (not in Y Θ).

A one-section planar rod sagging onto a floor touches it at every sample, with a contact
force as large as its weight; noise-free data must give Θ back (reference: the nominal Θ
the data were simulated with).
"""

import numpy as np

import pcs_sym
from pcs_sym.contact import contact_report
from pcs_sym.identification import identify, simulate_excitation


def test_identify_on_a_rod_lying_on_a_floor_recovers_theta():
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 1, "strain_modes": "planar"},
        base={"rotation": [[1, 0, 0], [0, 0, -1], [0, 1, 0]]},
        environment={"gravity": [0, 0, -9.81]},
        obstacles=[{"kind": "plane", "point": [0, 0, -0.3], "normal": [0, 0, 1]}],
    )
    m = pcs_sym.build_model(cfg)
    data = simulate_excitation(m, time=0.5, samples=500, noise=0.0)
    assert data.success
    assert all(contact_report(m, q)["active_points"] >= 1 for q in data.q)  # contact-rich
    Q_c = np.array([np.asarray(m.contact(q, np.zeros(m.n))).ravel() for q in data.q])
    G = np.array([np.asarray(m.G(q)).ravel() for q in data.q])
    assert np.max(np.abs(Q_c)) >= 0.5 * np.max(np.abs(G))  # as large as the weight's
    r = identify(m, data.t, data.q, data.u, theta_true=m.theta_nominal)
    assert r.relative_error <= 1e-4
