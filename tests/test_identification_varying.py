"""Identification of rods whose sections vary: the documented limit, and the perturbed plant.

Θ of a tapered section holds its means with the config's taper profile fixed: noise-free
data of that rod give Θ back exactly (Y Θ = τ holds), and identify says in one line that
another taper would only be fitted approximately. The plant mismatch of the MPC studies
scales every segment's modulus, so every stiffness (reference: K is linear in E).
"""

import numpy as np
import pytest

import pcs_sym
from ocp.tasks import perturbed_config
from pcs_sym.identification import identify, simulate_excitation


def test_tapered_rod_is_identified_and_the_limit_is_stated():
    cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar", "radius": [0.1, 0.04]})
    m = pcs_sym.build_model(cfg)
    data = simulate_excitation(m, time=0.5, samples=500, noise=0.0)
    r = identify(m, data.t, data.q, data.u, theta_true=m.theta_nominal)
    assert r.relative_error <= 1e-4
    (warning,) = r.as_dict()["warnings"]
    assert warning.startswith("sections s1 vary along their length")
    planar = {"sections": 1, "strain_modes": "planar"}
    uniform = pcs_sym.build_model(pcs_sym.octopus_arm(rod=planar))
    d2 = simulate_excitation(uniform, time=0.5, samples=500, noise=0.0)
    assert identify(uniform, d2.t, d2.q, d2.u).warnings == []


def test_perturbed_config_scales_every_segment():
    segments = [
        {"length": 0.3, "sections": 2, "youngs_modulus": 4.4e5},
        {"length": 0.2, "sections": 1, "radius": [0.05, 0.02]},  # the rod's modulus
    ]
    cfg = pcs_sym.octopus_arm(rod={"segments": segments, "strain_modes": "planar"})
    out = perturbed_config(cfg, 0.1)
    assert [s.youngs_modulus for s in out.rod.segment_configs] == pytest.approx([4.84e5, 1.21e5])
    K0 = pcs_sym.build_model(cfg).K_matrix
    K1 = pcs_sym.build_model(out).K_matrix
    np.testing.assert_allclose(K1, 1.1 * K0, rtol=1e-12)
