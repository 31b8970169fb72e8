"""Contact with obstacles on a tree with joints that have a degree of freedom.

Reference: the same arm with its revolute shoulder replaced by a fixed joint at the angle the
revolute one settled at (the contact path of fixed joints, checked against beam theory in
tests/test_contact.py). Locking a joint at an equilibrium angle keeps that equilibrium, so
both must give the same rods' strains and the same contact force.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

import pcs_sym
from pcs_sym import properties
from pcs_sym.config import config_from_dict, load_config
from pcs_sym.contact import contact_report

#: a wall left of examples/hybrid_arm.toml's forearm tip (at x = −0.200 m without it)
WALL = {"kind": "plane", "point": [-0.19, 0, 0], "normal": [1, 0, 0]}
#: the shoulder's coordinate in q (after the mount's two planar sections)
SHOULDER = 6


def _arm(obstacles):
    d = load_config("examples/hybrid_arm.toml").to_dict()
    d["obstacles"] = obstacles
    return d


@pytest.fixture(scope="module")
def pressed():
    d = _arm([WALL])
    model = pcs_sym.build_model(config_from_dict(d))
    st = pcs_sym.solve_statics(model)
    assert st.converged
    return d, model, st


def test_a_revolute_arm_against_a_wall_equals_the_arm_locked_at_its_angle(pressed):
    """Strains within 1e-8 (measured 8e-11) and the wall's force within 1e-7 relative
    (measured 2.4e-8: the stiff penalty, ~1e4 N/m here, magnifies the solves' tolerance)."""
    d, model, st = pressed
    report = contact_report(model, st.q)
    assert report["active_points"] >= 1 and report["total_normal_force"][0] > 0.1  # N
    theta = d["joints"][0]["rest"] + st.q[SHOULDER]
    locked = copy.deepcopy(d)
    c, s = np.cos(theta), np.sin(theta)
    shoulder = locked["joints"][0]
    for key in ("axis", "stiffness", "damping", "rest"):
        shoulder.pop(key)
    shoulder.update(kind="fixed", rotation=[[c, -s, 0], [s, c, 0], [0, 0, 1]])
    locked["actuators"] = [a for a in locked["actuators"] if a["kind"] != "joint"]
    m2 = pcs_sym.build_model(config_from_dict(locked))
    st2 = pcs_sym.solve_statics(m2)
    assert st2.converged and m2.n == model.n - 1
    assert np.max(np.abs(np.delete(st.q, SHOULDER) - st2.q)) < 1e-8
    f, f2 = report["total_normal_force"], contact_report(m2, st2.q)["total_normal_force"]
    assert np.max(np.abs(np.subtract(f, f2))) < 1e-7 * np.linalg.norm(f2)


def test_the_pressed_arm_keeps_its_regressor_and_energy_balance(pressed):
    """Y Θ = id + F + Q_c and dE/dt = q̇ᵀ (B u + F_nc − D q̇ − V q̇) at a moving state pressed
    into the wall (1e-10)."""
    _, model, st = pressed
    rng = np.random.default_rng(5)
    dq, ddq = rng.normal(size=model.n), rng.normal(size=model.n)
    assert np.max(np.abs(np.asarray(model.state_force(st.q, dq)))) > 0.01
    forms = properties.coriolis_forms(model)
    r = properties.evaluate_state(model, st.q, dq, ddq, np.zeros(model.n_u), forms)
    assert r["regressor"] <= 1e-10
    assert r["energy_balance"] <= 1e-10
