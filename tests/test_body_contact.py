"""Contact of moving rigid bodies' shapes with obstacles (docs/bodies.md, docs/contact.md).

References written here: the balance of a slider's spring, its weight and the C¹ penalty
of docs/contact.md (s(δ) = δ − ε/2 in its linear branch) solved by brentq, for a sphere (one
point, k = k_L r) and a box resting flat (four corners, each k = k_L · half its smallest side);
the energy of an undamped bounce; the energy-balance and regressor identities at a pressed
moving state.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

import pcs_sym
from pcs_sym import properties
from pcs_sym.contact import contact_report
from pcs_sym.simulate import simulate

from .double_pendulum import DOWN, G, inertia, robot

M_BOB, K_SPRING, REST = 0.2, 1.0, 0.26
#: the floor (normal +y) below the slider's joint at the world origin; the [rod] hangs at
#: x = 0.5 m down to y = −0.1 m, clear of it
Y_FLOOR, K_LENGTH, SMOOTHING = -0.3, 2e5, 1e-3
SHAPES = {"sphere": {"kind": "sphere", "radius": 0.02}, "box": {"kind": "box", "size": [0.04] * 3}}


def slider(shape, spring=K_SPRING, damping=0.5, stiffness=K_LENGTH):
    """A bob on a prismatic joint sliding down (−y) from the world, a spring about REST."""
    bob = {"name": "bob", "kind": "rigid", "mass": M_BOB, "inertia": inertia(1e-5)}
    joint = {"parent": "world", "child": "bob", "kind": "prismatic", "axis": [0, -1, 0]}
    joint.update(stiffness=spring, rest=REST)
    cfg = robot([{**bob, "shape": SHAPES[shape]}], [joint]).to_dict()
    floor = {"kind": "plane", "point": [0, Y_FLOOR, 0], "normal": [0, 1, 0]}
    cfg["obstacles"] = [{**floor, "smoothing": SMOOTHING}]
    if stiffness is not None:
        cfg["obstacles"][0]["stiffness"] = stiffness
    cfg["obstacles"][0]["damping"] = damping
    return pcs_sym.build_model(pcs_sym.config.config_from_dict(cfg))


def _penalty(delta, eps):
    return 0.0 if delta <= 0 else (delta**2 / (2 * eps) if delta < eps else delta - eps / 2)


@pytest.mark.parametrize(("shape", "points"), [("sphere", 1), ("box", 4)])
def test_a_slider_rests_on_the_floor(shape, points):
    """k_s (d − rest) + n k s(δ) = m g with δ = h − (y_floor − y_c)… solved for the slide d
    (1e-9 m); ``contact_report`` counts the n points and the floor's force m g − k_s (d − rest)."""
    model = slider(shape)
    st = pcs_sym.solve_statics(model)
    assert st.converged
    h = 0.02  # the sphere's radius; the box's half side (its corners are its surface)
    k = K_LENGTH * 0.02  # N/m per point: the per-length k times the point's contact length
    eps = SMOOTHING * 0.02

    def balance(d):
        delta = h - (-d - Y_FLOOR)  # the bob's centre at y = −d
        return K_SPRING * (d - REST) + points * k * _penalty(delta, eps) - M_BOB * G

    d_ref = scipy.optimize.brentq(balance, REST, -Y_FLOOR, xtol=1e-14)
    assert abs(REST + st.q[1] - d_ref) <= 1e-9
    assert h - (-d_ref - Y_FLOOR) > 2 * eps  # the linear branch: a real contact
    report = contact_report(model, st.q)
    assert report["active_points"] == points
    floor_force = M_BOB * G - K_SPRING * (d_ref - REST)
    assert report["total_normal_force"][1] == pytest.approx(floor_force, rel=1e-8)


def test_the_default_stiffness_holds_the_weight_within_half_a_percent():
    """Without ``stiffness``: a point carrying the whole weight F (the rods', the moving
    bodies' and the loads') penetrates 0.5 % of its contact length (+ ε/2): the sphere,
    carrying its weight less the spring's share, sinks by more than 0 and at most that."""
    model = slider("sphere", stiffness=None)
    st = pcs_sym.solve_statics(model)
    assert st.converged
    depth = contact_report(model, st.q)["max_penetration"]
    assert 0.0 < depth <= 0.005 * 0.02 + SMOOTHING * 0.02 / 2


def test_an_undamped_bounce_keeps_its_energy():
    """Dropped from rest 5 cm above the floor, no spring, no damping: the sphere bounces
    (it leaves the floor again) and E = T + V_g + V_contact stays within 1e-6 of the fall."""
    model = slider("sphere", spring=0.0, damping=0.0)
    d0 = -Y_FLOOR - 0.02 - 0.05
    x0 = np.zeros(2 * model.n)
    x0[1] = d0 - REST
    tr = simulate(model, 0.4, x0, method="DOP853", rtol=1e-11, atol=1e-13, dt_out=1e-3)
    assert tr.success
    gap = -(REST + tr.q[:, 1]) - Y_FLOOR - 0.02  # the sphere's clearance (m)
    hit = np.flatnonzero(gap < 0)
    assert hit.size and gap[hit[-1] :].max() > 0.01  # it hit and flew off again
    E = np.array([float(model.energy(q, v)[0]) for q, v in zip(tr.q, tr.dq, strict=True)])
    assert np.abs(E - E[0]).max() <= 1e-6 * M_BOB * G * 0.05


@pytest.mark.parametrize("shape", ["sphere", "box"])
def test_pressed_and_moving_the_identities_hold(shape):
    """A pendulum (a revolute joint, the shape 0.2 m down its link) swinging across a floor
    with damping and friction: Y Θ = id + F + Q_c and dE/dt = q̇ᵀ (B u + F_nc − D q̇ − V q̇)
    at pressed, moving states (1e-10)."""
    bob = {"name": "bob", "kind": "rigid", "mass": M_BOB, "com": [0.2, 0, 0]}
    bob.update(inertia=inertia(1e-4), shape=SHAPES[shape])
    joint = {"parent": "world", "child": "bob", "kind": "revolute", "rotation": DOWN}
    cfg = robot([bob], [joint]).to_dict()
    floor = {"kind": "plane", "point": [0, -0.215, 0], "normal": [0, 1, 0]}
    cfg["obstacles"] = [{**floor, "damping": 0.5, "friction": 0.5}]
    model = pcs_sym.build_model(pcs_sym.config.config_from_dict(cfg))
    forms = properties.coriolis_forms(model)
    rng = np.random.default_rng(6)
    for theta in (0.0, 0.05):
        q = np.array([0.0, theta])
        dq, ddq = rng.normal(size=model.n), rng.normal(size=model.n)
        assert contact_report(model, q)["active_points"] >= 1
        assert abs(float(np.asarray(model.state_force(q, dq))[1, 0])) > 0.01  # N m
        r = properties.evaluate_state(model, q, dq, ddq, np.zeros(model.n_u), forms)
        assert r["regressor"] <= 1e-10
        assert r["energy_balance"] <= 1e-10
