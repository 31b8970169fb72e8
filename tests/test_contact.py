"""Contact with obstacles: statics against beam theory, energy in dynamics, friction.

References written here, independent of pcs-sym: the propped cantilever of Euler–Bernoulli
(+ shear) theory for the support force, the energy balance of a conservative contact, and
Coulomb's stick/slip threshold μ = tan θ on an inclined plane.
"""

import json

import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.contact import contact_report, default_stiffness, penalty, penalty_potential
from pcs_sym.simulate import simulate

R, L, RHO, E, NU = 0.01, 0.5, 1000.0, 1e9, 0.45
I = np.pi * R**4 / 4
A = np.pi * R**2
G = E / (2 * (1 + NU))
W = RHO * A * 9.81  # weight per length, N/m
X_UP_Z = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # base x → world x, base y → world z


def rod(**over):
    base = {
        "sections": 10,
        "length": L,
        "radius": R,
        "youngs_modulus": E,
        "poisson_ratio": NU,
        "density": RHO,
        "strain_modes": "planar",
        "quadrature_points": 3,
    }
    return {**base, **over}


def model(obstacles, rod_over=None, rotation=X_UP_Z):
    cfg = pcs_sym.octopus_arm(
        rod=rod(**(rod_over or {})),
        base={"rotation": rotation},
        environment={"gravity": [0, 0, -9.81]},
        loads=[],
        actuators=[],
        obstacles=obstacles,
    )
    return pcs_sym.build_model(cfg)


def test_penalty_is_c1_and_its_potential_integrates_it():
    eps = 1e-3
    d = np.linspace(-2e-3, 5e-3, 701)
    s = np.array([float(penalty(x, eps)) for x in d])
    U = np.array([float(penalty_potential(x, eps)) for x in d])
    np.testing.assert_allclose(np.gradient(U, d)[1:-1], s[1:-1], atol=2e-6)  # U' = s
    assert float(penalty(eps, eps)) == pytest.approx(eps / 2)  # both branches meet
    ds = np.gradient(s, d)
    assert np.max(np.abs(np.diff(ds))) < 0.05  # no jump in s' (C¹)


def test_cantilever_sagging_onto_a_plane_matches_the_propped_cantilever():
    """Own weight onto a plane half the free sag below the tip: support force vs beam theory.

    Free sag δ₀ = wL⁴/(8EI) + wL²/(2GA); with a tip force P up, δ = δ₀ − P(L³/(3EI) + L/(GA)),
    so the measured tip deflection δ gives the reference P = (δ₀ − δ)/(L³/(3EI) + L/(GA)).
    """
    free = W * L**4 / (8 * E * I) + W * L**2 / (2 * G * A)
    h = 0.5 * free
    m = model([{"kind": "plane", "point": [0, 0, -h - R], "normal": [0, 0, 1]}])
    st = pcs_sym.solve_statics(m)
    assert st.converged
    rep = contact_report(m, st.q)
    delta = -st.tip_position[2]
    P_ref = (free - delta) / (L**3 / (3 * E * I) + L / (G * A))
    fx, fy, fz = rep["total_normal_force"]
    assert fz == pytest.approx(P_ref, rel=1e-2)  # PCS with 10 sections: 1/(4N²) ≈ 0.25 %
    assert abs(fx) < 1e-12 and abs(fy) < 1e-12
    assert rep["active_points"] >= 1
    assert 0 < rep["max_penetration"] <= 0.01 * R  # the default stiffness: ≤ 1 % of r
    assert abs(st.tip_position[2] + h) <= 0.01 * R  # the tip lies on the plane


def test_default_stiffness_is_per_unit_length_from_the_weight_and_the_local_thickness():
    """k = F / (0.005 t²) with F = ρ A L g, the tip's end cap a contact length t = r."""
    floor = {"kind": "plane", "point": [0, 0, -1.0], "normal": [0, 0, 1]}
    m = model([floor]).model
    np.testing.assert_allclose(m.contact_stiffness, W * L / (5e-3 * R**2), rtol=1e-12)
    assert default_stiffness(W * L, R) == pytest.approx(W * L / (5e-3 * R**2), rel=1e-12)
    assert m.contact_w.sum() == pytest.approx(L + R, rel=1e-12)  # the quadrature + the cap


def test_tip_resting_on_a_sphere_matches_the_prescribed_support():
    """A sphere under the tip holds it up: the support force is that of a cantilever whose
    tip is prescribed at the height reached (the propped-cantilever reference above)."""
    free = W * L**4 / (8 * E * I) + W * L**2 / (2 * G * A)
    radius = 0.05
    top = -0.4 * free  # the sphere's top, 40 % of the free sag below the base
    sphere = {"kind": "sphere", "center": [L, 0, top - R - radius], "radius": radius}
    m = model([sphere])
    st = pcs_sym.solve_statics(m)
    rep = contact_report(m, st.q)
    assert st.converged and rep["active_points"] >= 1
    assert 0 < rep["max_penetration"] <= 0.01 * R
    delta = -st.tip_position[2]
    P_ref = (free - delta) / (L**3 / (3 * E * I) + L / (G * A))
    assert np.linalg.norm(rep["total_normal_force"]) == pytest.approx(P_ref, rel=1e-2)
    assert delta == pytest.approx(0.4 * free, rel=0.02)  # resting on the top


def _energy(m, tr):
    return np.array([float(m.energy(q, dq)[0]) for q, dq in zip(tr.q, tr.dq, strict=True)])


def test_dropped_rod_hits_the_floor_energy_conserved_then_dissipated():
    """Bending-only rod swinging down onto a floor: conservative contact keeps E (incl. the
    penalty energy); Hunt–Crossley damping and viscosity only decrease it, and it rests on
    the floor."""
    over = {"sections": 3, "strain_modes": ["kz"], "youngs_modulus": 1e7}
    floor = {"kind": "plane", "point": [0, 0, -0.05], "normal": [0, 0, 1], "damping": 0.0}
    m = model([floor], {**over, "shear_viscosity": 0.0})
    tr = simulate(m, 0.6, method="BDF", dt_out=2e-3, rtol=1e-8, atol=1e-10)
    assert tr.success
    E = _energy(m, tr)
    kinetic = np.array([float(m.energy(q, dq)[1]) for q, dq in zip(tr.q, tr.dq, strict=True)])
    touched = max(contact_report(m, q)["max_penetration"] for q in tr.q)
    assert touched > 0  # it did hit the floor
    assert np.max(np.abs(E - E[0])) <= 1e-4 * np.ptp(kinetic)
    m2 = model([{**floor, "damping": 1.0}], {**over, "shear_viscosity": 30.0})
    tr2 = simulate(m2, 0.6, method="BDF", dt_out=2e-3, rtol=1e-8, atol=1e-10)
    E2 = _energy(m2, tr2)
    assert np.max(np.diff(E2)) <= 1e-6 * np.ptp(E2)  # never increases
    # it loses more than half the largest kinetic energy of the undamped swing, and ends
    # resting on the floor (the very soft rod keeps rocking on it: no settled-phase check)
    assert E2[0] - E2[-1] >= 0.5 * np.max(kinetic)
    assert any(contact_report(m2, q)["active_points"] >= 1 for q in tr2.q[-50:])


@pytest.mark.parametrize(("mu", "slides"), [(0.6, False), (0.1, True)])
def test_rod_on_an_incline_sticks_above_tan_theta_and_slides_below(mu, slides):
    """Plane through the rod's underside, tilted 20° about the rod: tan θ = 0.364."""
    th = np.deg2rad(20.0)
    n = np.array([0.0, -np.sin(th), np.cos(th)])
    plane = {"kind": "plane", "point": (-R * n).tolist(), "normal": n.tolist(), "friction": mu}
    over = {"sections": 2, "strain_modes": ["ky", "kz"], "youngs_modulus": 1e8}
    m = model([plane], {**over, "shear_viscosity": 0.0}, rotation=np.eye(3).tolist())
    tr = simulate(m, 0.25, method="BDF", dt_out=5e-2)
    assert tr.success
    down = np.array([0.0, -np.cos(th), -np.sin(th)])  # downslope, in the plane
    lateral = float(np.dot(tr.tip_position[-1] - [L, 0, 0], down))
    free = W * np.sin(th) * L**4 / (8 * 1e8 * I)  # frictionless static sideways deflection
    if slides:
        assert lateral > 0.3 * free
    else:
        assert abs(lateral) < 0.05 * free


def test_cli_statics_reports_contact(tmp_path, capsys):
    path = tmp_path / "floor.toml"
    free = W * L**4 / (8 * E * I) + W * L**2 / (2 * G * A)
    path.write_text(
        "loads = []\nactuators = []\n[rod]\nsections = 4\nlength = 0.5\nradius = 0.01\n"
        'youngs_modulus = 1e9\ndensity = 1000.0\nstrain_modes = "planar"\n'
        "[base]\nrotation = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]\n"
        "[environment]\ngravity = [0, 0, -9.81]\n"
        f'[[obstacles]]\nkind = "plane"\npoint = [0, 0, {-0.5 * free - R}]\nnormal = [0, 0, 1]\n'
    )
    assert main(["statics", "--config", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["contact"]) == {"active_points", "max_penetration", "total_normal_force"}
    assert out["contact"]["active_points"] >= 1 and out["contact"]["total_normal_force"][2] > 0
