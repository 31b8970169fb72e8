"""The line contact on the section's surface: shape, per unit length, the spin of the section.

References written here, independent of pcs-sym: a rectangle lies on its face (its centreline
half the height above the floor), a rod resting along a floor carries its weight ρ A L g, and
the Coulomb moment of a spinning rod, μ q r per unit length, has the generalized force
−μ q r (L²/2 + r L) on the twist of a one-section rod (ω(X) = X κ̇, the end cap a length r).
"""

import numpy as np
import pytest

import pcs_sym
from pcs_sym.simulate import simulate

X_UP_Z = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # base x → world x, base y → world z


def build(rod, obstacles, P=5):
    cfg = pcs_sym.octopus_arm(
        rod={"strain_modes": "planar", "quadrature_points": P, "shear_viscosity": 0.0, **rod},
        base={"rotation": X_UP_Z},
        environment={"gravity": [0, 0, -9.81]},
        loads=[],
        actuators=[],
        obstacles=obstacles,
    )
    return pcs_sym.build_model(cfg)


def floor(z, **over):
    return {"kind": "plane", "point": [0, 0, z], "normal": [0, 0, 1], **over}


def relative_penetration(m, q):
    """δ_k / t_k at every contact point (t the local half-thickness)."""
    pen = np.asarray(m.contact_state(q, np.zeros(m.n))[0])[:, 0]
    return pen / m.model.contact_radius


RECTANGLE = {"cross_section": "rectangle", "width": 0.03, "height": 0.01, "sections": 4}


def test_rectangular_rod_rests_on_its_face_penetration_local_and_quadrature_independent():
    """3 × 1 cm (0.8 m, 2000 kg/m³, E = 10 MPa) sagging onto a floor 5 cm below the base:
    the tip lies flat, its centreline half the height (5 mm) above the floor."""
    peaks = []
    for P in (5, 9):
        m = build({**RECTANGLE, "youngs_modulus": 1e7}, [floor(-0.05)], P)
        st = pcs_sym.solve_statics(m)
        assert st.converged
        assert abs(st.tip_position[2] - (-0.05 + 0.005)) <= 0.05e-3
        rel = relative_penetration(m, st.q)
        assert 0 < rel.max() <= 0.01
        peaks.append(rel.max())
    assert abs(peaks[1] - peaks[0]) <= 0.2 * peaks[0]


def test_tapered_rod_penetration_is_within_one_percent_of_the_local_radius():
    """r = 0.1 → 0.01 m (0.8 m, E = 110 kPa) clamped with its base on a floor: it lies down
    along it; the tip, 10× thinner than the base, rests at its own radius above the floor."""
    peaks = []
    for P in (5, 9):
        m = build({"radius": [0.1, 0.01], "sections": 4}, [floor(-0.1)], P)
        st = pcs_sym.solve_statics(m)
        assert st.converged
        rel = relative_penetration(m, st.q)
        assert 0 < rel.max() <= 0.01
        assert abs(st.tip_position[2] - (-0.1 + 0.01)) <= 0.01 * 0.01  # 1 % of the tip's r
        peaks.append(rel.max())
    assert abs(peaks[1] - peaks[0]) <= 0.2 * peaks[0]


R, L, RHO = 0.01, 0.5, 1000.0
WEIGHT = RHO * np.pi * R**2 * L * 9.81  # N


def lying_floor(**over):
    """The floor the straight rod sinks into by δ*, where the default k = W / (0.005 R²)
    per unit length carries the weight per length W/L: s(δ*) = 0.005 R² / L (docs)."""
    eps = 1e-3 * R
    s_star = 5e-3 * R**2 / L
    delta = np.sqrt(2 * eps * s_star) if s_star < eps / 2 else s_star + eps / 2
    return floor(-R + delta, **over)


def test_support_of_a_rod_lying_on_a_floor_is_its_weight_for_any_quadrature():
    rod = {"sections": 4, "length": L, "radius": R, "density": RHO, "youngs_modulus": 1e9}
    totals = []
    for P in (5, 9):
        m = build(rod, [lying_floor()], P)
        st = pcs_sym.solve_statics(m)
        assert st.converged
        totals.append(float(np.sum(np.asarray(m.contact_state(st.q, np.zeros(m.n))[2])[2])))
    assert totals[0] == pytest.approx(WEIGHT, rel=1e-2)  # the weight: the clamp carries ~0
    assert abs(totals[1] - totals[0]) <= 1e-2 * totals[0]


def spinning_rod(mu):
    """One section, twist only (rigid in bending), lying on a floor that carries its weight."""
    rod = {"sections": 1, "length": L, "radius": R, "density": RHO, "youngs_modulus": 1e7}
    return build({**rod, "strain_modes": ["kx"]}, [lying_floor(friction=mu, damping=0.0)])


def test_friction_moment_of_a_spinning_rod_opposes_its_spin():
    """At twist rate κ̇ (slip X κ̇ r ≫ v_s), Q_kx = −μ q r (L²/2 + r L), q = W/L."""
    mu, rate = 0.4, 50.0
    m = spinning_rod(mu)
    Q = float(m.contact([0.0], [rate])[0])
    q_line = WEIGHT / L
    assert Q == pytest.approx(-mu * q_line * R * (L**2 / 2 + R * L), rel=2e-3)
    assert float(m.contact([0.0], [-rate])[0]) == pytest.approx(-Q, rel=1e-12)
    assert float(spinning_rod(0.0).contact([0.0], [rate])[0]) == 0.0  # frictionless: no moment


def test_spinning_rod_on_a_plane_with_friction_slows_its_spin():
    """Torsional oscillation (no internal damping) on the floor: kept without friction,
    brought to rest with μ = 0.4 (the friction moment only removes energy)."""
    x0 = [0.0, 50.0]  # untwisted, spinning at κ̇ = 50 rad/s/m (tip: 25 rad/s)
    energies = {}
    for mu in (0.0, 0.4):
        m = spinning_rod(mu)
        tr = simulate(m, 0.1, x0, method="BDF", dt_out=1e-3, rtol=1e-8, atol=1e-10)
        assert tr.success
        E = np.array([float(m.energy(q, dq)[0]) for q, dq in zip(tr.q, tr.dq, strict=True)])
        energies[mu] = E - E[0] + float(m.energy(tr.q[0], tr.dq[0])[1])  # kinetic at t = 0
    E0 = energies[0.0][0]
    assert np.max(np.abs(energies[0.0] - E0)) <= 1e-3 * E0
    assert np.max(np.diff(energies[0.4])) <= 1e-9 * E0  # never gains energy
    assert energies[0.4][-1] <= 0.05 * E0


@pytest.mark.parametrize(
    "section",
    [
        pcs_sym.geometry.Circle(0.02, 0.01),
        pcs_sym.geometry.Rectangle(width=0.03, height=0.01),
        pcs_sym.geometry.Ellipse(0.03, 0.01),
    ],
    ids=["tube", "rectangle", "ellipse"],
)
def test_support_point_is_the_outlines_farthest_point(section):
    """h(u) = max over the outline of u · p (brute force on 4000 outline points), at p*."""
    outline = section.outline(4000)[0]
    rng = np.random.default_rng(0)
    for u in rng.normal(size=(20, 2)):
        u = u / np.linalg.norm(u)
        h, y, z = section.support(u)
        dots = outline @ u
        assert h == pytest.approx(dots.max(), rel=1e-5)
        assert np.hypot(*(outline[np.argmax(dots)] - [y, z])) <= 0.02 * section.outer_radius
