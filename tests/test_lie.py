"""se(3)/SE(3) kernels against independent references (scipy expm, series, finite differences)."""

import math

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from pcs_sym import lie

RNG = np.random.default_rng(1234)
SCALES = [2.0, 0.7, 0.09, 1e-4, 1e-9, 0.0]


def arr(x):
    return np.asarray(x, dtype=float)


def random_xi(scale):
    return RNG.normal(size=6) * scale


def series_tangent(xi, terms=40):
    A = arr(lie.ad(xi))
    return sum(
        ((-1) ** k) * np.linalg.matrix_power(A, k) / math.factorial(k + 1) for k in range(terms)
    )


@pytest.mark.parametrize("scale", SCALES)
def test_exp_matches_matrix_exponential(scale):
    xi = random_xi(scale)
    np.testing.assert_allclose(arr(lie.exp(xi)), scipy.linalg.expm(arr(lie.hat(xi))), atol=1e-14)


@pytest.mark.parametrize("theta", [3.0, 1.0, 0.09, 1e-4, 0.0])
def test_log_inverts_exp(theta):
    # log is the inverse of exp for rotation angles θ in [0, π)
    xi = random_xi(1.0)
    xi[:3] *= theta / np.linalg.norm(xi[:3])
    np.testing.assert_allclose(arr(lie.log(lie.exp(xi))).ravel(), xi, atol=1e-13)


@pytest.mark.parametrize("scale", SCALES)
def test_tangent_matches_series(scale):
    xi = random_xi(scale)
    np.testing.assert_allclose(arr(lie.tangent(xi)), series_tangent(xi), atol=1e-14)


def test_tangent_is_body_velocity_of_exp():
    # (exp(ξ)⁻¹ d/dt exp(ξ + t d))^∨ at t = 0, by central differences (error O(h²) ≈ 1e-10)
    xi, d, h = random_xi(1.0), RNG.normal(size=6), 1e-5
    G = arr(lie.exp(xi))
    dG = (arr(lie.exp(xi + h * d)) - arr(lie.exp(xi - h * d))) / (2 * h)
    eta = arr(lie.vee(np.linalg.inv(G) @ dG)).ravel()
    np.testing.assert_allclose(eta, arr(lie.tangent(xi) @ d).ravel(), atol=1e-9)


def test_hat_vee_ad_coad_identities():
    a, b = random_xi(1.0), random_xi(1.0)
    # ad_a b = (â b̂ − b̂ â)^∨ (the Lie bracket)
    bracket = arr(lie.vee(lie.hat(a) @ lie.hat(b) - lie.hat(b) @ lie.hat(a))).ravel()
    np.testing.assert_allclose(arr(lie.ad(a) @ b).ravel(), bracket, atol=1e-13)
    np.testing.assert_allclose(arr(lie.ad(a) @ a).ravel(), 0, atol=1e-14)
    np.testing.assert_allclose(arr(lie.coad(a)), -arr(lie.ad(a)).T, atol=0)
    # ⟨ad*_a w, b⟩ = −⟨w, ad_a b⟩
    w = RNG.normal(size=6)
    lhs = (arr(lie.coad(a)) @ w) @ b
    rhs = -w @ (arr(lie.ad(a)) @ b)
    assert abs(lhs - rhs) < 1e-13
    np.testing.assert_allclose(arr(lie.vee(lie.hat(a))).ravel(), a, atol=0)


def test_Ad_of_product_and_inverse():
    g1, g2 = arr(lie.exp(random_xi(1.0))), arr(lie.exp(random_xi(1.0)))
    np.testing.assert_allclose(arr(lie.Ad(g1 @ g2)), arr(lie.Ad(g1)) @ arr(lie.Ad(g2)), atol=1e-13)
    np.testing.assert_allclose(arr(lie.Ad_inv(g1)), np.linalg.inv(arr(lie.Ad(g1))), atol=1e-13)
    np.testing.assert_allclose(arr(lie.inverse(g1)), np.linalg.inv(g1), atol=1e-14)
    # Ad_g ξ = (g ξ̂ g⁻¹)^∨
    xi = random_xi(1.0)
    conj = arr(lie.vee(g1 @ arr(lie.hat(xi)) @ np.linalg.inv(g1))).ravel()
    np.testing.assert_allclose(arr(lie.Ad(g1) @ xi).ravel(), conj, atol=1e-13)


@pytest.mark.parametrize("theta", [0.9 * lie.THETA_TAYLOR, 1.1 * lie.THETA_TAYLOR, 1e-4])
def test_taylor_and_closed_branches_agree_with_derivatives(theta):
    # first and second derivatives of both branches against the 40-term series, which is exact here
    x = ca.SX.sym("x", 6)
    direction = ca.DM([0.3, -0.2, 0.5, 1.0, 0.2, -0.1])
    out = ca.vertcat(ca.vec(lie.exp(x)), ca.vec(lie.tangent(x) @ direction))
    f = ca.Function("f", [x], [out, ca.jacobian(out, x), ca.hessian(ca.sum1(out), x)[0]])
    k = RNG.normal(size=3)
    xi = np.concatenate([theta * k / np.linalg.norm(k), RNG.normal(size=3)])
    value, jac, hess = (arr(v) for v in f(xi))
    h = 1e-4

    def ref(v):
        return np.concatenate(
            [
                scipy.linalg.expm(arr(lie.hat(v))).ravel(order="F"),
                series_tangent(v) @ arr(direction).ravel(),
            ]
        )

    np.testing.assert_allclose(value.ravel(), ref(xi), atol=1e-14)
    jac_fd = np.column_stack([(ref(xi + h * e) - ref(xi - h * e)) / (2 * h) for e in np.eye(6)])
    np.testing.assert_allclose(jac, jac_fd, atol=1e-8)
    s = lambda v: ref(v).sum()  # noqa: E731
    hess_fd = np.array(
        [
            [
                (
                    s(xi + h * a + h * b)
                    - s(xi + h * a - h * b)
                    - s(xi - h * a + h * b)
                    + s(xi - h * a - h * b)
                )
                / (4 * h * h)
                for b in np.eye(6)
            ]
            for a in np.eye(6)
        ]
    )
    np.testing.assert_allclose(hess, hess_fd, atol=2e-6)


def test_hessians_finite_at_zero_rotation():
    x = ca.SX.sym("x", 6)
    out = ca.sum1(ca.vec(lie.exp(x))) + ca.sum1(ca.vec(lie.tangent(x)))
    H = arr(ca.Function("H", [x], [ca.hessian(out, x)[0]])(np.zeros(6)))
    assert np.all(np.isfinite(H))
    # against the series at θ = 0 by central differences of the gradient
    g = ca.Function("g", [x], [ca.gradient(out, x)])
    h = 1e-5
    H_fd = np.column_stack([(arr(g(h * e)) - arr(g(-h * e))).ravel() / (2 * h) for e in np.eye(6)])
    np.testing.assert_allclose(H, H_fd, atol=1e-8)


def test_works_on_sx_mx_and_numbers():
    for sym in (ca.SX, ca.MX):
        x = sym.sym("x", 6)
        f = ca.Function("f", [x], [lie.exp(x), lie.tangent(x), lie.Ad(lie.exp(x))])
        xi = random_xi(0.5)
        for got, want in zip(
            f(xi), (lie.exp(xi), lie.tangent(xi), lie.Ad(lie.exp(xi))), strict=True
        ):
            np.testing.assert_allclose(arr(got), arr(want), atol=1e-14)
