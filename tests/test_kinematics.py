"""J(X) against finite differences of g(X); J̇ against finite differences of J."""

import numpy as np
import pytest

import pcs_sym
from pcs_sym import lie
from pcs_sym.model import quadrature_rule

CASES = {
    "all-unequal": {"rod": {"section_lengths": [0.2, 0.15, 0.25], "strain_modes": "all"}},
    "planar": {"rod": {"sections": 3, "length": 0.6, "strain_modes": "planar"}},
    "subset": {"rod": {"sections": 2, "length": 0.5, "strain_modes": ["kz", "ex", "kx"]}},
    "uniform": {
        "rod": {"sections": 2, "length": 0.4, "quadrature": "uniform", "quadrature_points": 7}
    },
}


def poses(kin, q, X_count):
    g = np.asarray(kin(q, np.zeros_like(q))[0])
    return [g[:, 4 * k : 4 * k + 4] for k in range(X_count)]


@pytest.mark.parametrize("case", list(CASES))
def test_jacobian_and_its_rate_against_finite_differences(case, rng):
    model = pcs_sym.build_model(pcs_sym.config_from_dict(CASES[case]))
    L = model.config.rod.length
    ends = np.cumsum(model.config.rod.section_lengths)
    X = sorted(
        {
            0.0,
            0.3 * ends[0],
            float(ends[0]),
            0.999 * L,
            L,
            *(0.5 * (a + b) for a, b in zip(ends, ends[1:], strict=False)),
        }
    )
    kin = model.kinematics(X)
    q = 0.3 * rng.normal(size=model.n)
    v = rng.normal(size=model.n)
    a = rng.normal(size=model.n)
    h = 1e-5
    _, J, Jdot = (np.asarray(o) for o in kin(q, v))
    n = model.n
    g_plus, g_minus = poses(kin, q + h * v, len(X)), poses(kin, q - h * v, len(X))
    g0 = poses(kin, q, len(X))
    for k in range(len(X)):
        # body twist from the pose: (g⁻¹ ġ)^∨, central differences, error O(h²)
        eta_fd = np.asarray(
            lie.vee(np.linalg.inv(g0[k]) @ (g_plus[k] - g_minus[k]) / (2 * h))
        ).ravel()
        np.testing.assert_allclose(J[:, k * n : (k + 1) * n] @ v, eta_fd, atol=1e-8)
    # J̇ is the time derivative of J along q(t) = q + t v
    J_plus = np.asarray(kin(q + h * v, v)[1])
    J_minus = np.asarray(kin(q - h * v, v)[1])
    np.testing.assert_allclose(Jdot, (J_plus - J_minus) / (2 * h), atol=1e-8)

    # η̇ = J q̈ + J̇ q̇ along q(t) = q + t v + t² a / 2
    def eta_at(t):
        J_t = np.asarray(kin(q + t * v + 0.5 * t * t * a, v)[1])
        return np.hstack([J_t[:, k * n : (k + 1) * n] @ (v + t * a) for k in range(len(X))])

    eta_dot_fd = (eta_at(h) - eta_at(-h)) / (2 * h)
    eta_dot = np.hstack(
        [J[:, k * n : (k + 1) * n] @ a + Jdot[:, k * n : (k + 1) * n] @ v for k in range(len(X))]
    )
    np.testing.assert_allclose(eta_dot, eta_dot_fd, atol=1e-7)


def test_straight_rod_pose_and_jacobian_structure(rod3):
    # q = 0: the straight unstretched rod along base x; J is block lower-triangular
    L = rod3.config.rod.length
    X = [0.1, 0.3, L]
    g, J, _ = (np.asarray(o) for o in rod3.kinematics(X)(rod3.zeros(), rod3.zeros()))
    for k, x in enumerate(X):
        expected = np.eye(4)
        expected[0, 3] = x
        np.testing.assert_allclose(g[:, 4 * k : 4 * k + 4], expected, atol=1e-15)
    n = rod3.n
    J_first = J[:, :n]
    assert np.all(J_first[:, 6:] == 0), "a point in section 1 does not move with later sections"


@pytest.mark.parametrize(
    "kind,points", [("gauss", 1), ("gauss", 5), ("uniform", 2), ("uniform", 41)]
)
def test_quadrature_rules(kind, points):
    x, w = quadrature_rule(kind, points)
    assert abs(w.sum() - 1) < 1e-14
    exact_degree = 2 * points - 1 if kind == "gauss" else 1
    for p in range(exact_degree + 1):
        assert abs(w @ x**p - 1 / (p + 1)) < 1e-14
