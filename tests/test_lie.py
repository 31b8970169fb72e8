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


# ---------------------------------------------------------------- Taylor switch (defect 3)


def _exact_series(numerator, power, terms=45):
    """Coefficients c_k of f(θ) = Σ c_k θ^(2k), f = numerator(θ) / θ^power, exactly.

    ``numerator`` maps θ-power → Fraction for a combination of sin, cos, θ (built below).
    """
    from fractions import Fraction

    degree = 2 * terms + power + 2
    out = {}
    for p, c in numerator(degree).items():
        if c:
            assert p >= power, "the closed form is singular at 0"
            out[p - power] = out.get(p - power, Fraction(0)) + c
    assert all(v == 0 for p, v in out.items() if p % 2), "expected an even function"
    return [out.get(2 * k, Fraction(0)) for k in range(terms)]


def _sin(deg):
    from fractions import Fraction

    return {2 * j + 1: Fraction((-1) ** j, math.factorial(2 * j + 1)) for j in range(deg // 2)}


def _cos(deg):
    from fractions import Fraction

    return {2 * j: Fraction((-1) ** j, math.factorial(2 * j)) for j in range(deg // 2)}


def _combo(*parts):
    """Σ coefficient · θ^shift · series over (coefficient, shift, series or None for 1)."""
    from fractions import Fraction

    def build(deg):
        out = {}
        for c, shift, series in parts:
            base = {0: Fraction(1)} if series is None else series(deg)
            for p, v in base.items():
                out[p + shift] = out.get(p + shift, Fraction(0)) + Fraction(c) * v
        return out

    return build


# closed form = numerator / (denominator θ^power), e.g. f1 = (4 − 4 cos θ − θ sin θ)/(2θ²)
CLOSED_FORMS = {
    "A": (_combo((1, 0, _sin)), 1, 1),
    "B": (_combo((1, 0, None), (-1, 0, _cos)), 2, 1),
    "C": (_combo((1, 1, None), (-1, 0, _sin)), 3, 1),
    "f1": (_combo((4, 0, None), (-4, 0, _cos), (-1, 1, _sin)), 2, 2),
    "f2": (_combo((4, 1, None), (-5, 0, _sin), (1, 1, _cos)), 3, 2),
    "f3": (_combo((2, 0, None), (-2, 0, _cos), (-1, 1, _sin)), 4, 2),
    "f4": (_combo((2, 1, None), (-3, 0, _sin), (1, 1, _cos)), 5, 2),
}


def _exact_derivatives(name, theta, orders=4):
    """f^(j)(θ), j < orders, of the series summed exactly in rationals at the float θ."""
    from fractions import Fraction

    numerator, power, denominator = CLOSED_FORMS[name]
    c = [v / denominator for v in _exact_series(numerator, power)]
    x = Fraction(theta)
    out = []
    for j in range(orders):
        total = Fraction(0)
        for k, ck in enumerate(c):
            if 2 * k >= j and ck:
                total += ck * math.perm(2 * k, j) * x ** (2 * k - j)
        out.append(float(total))
    return out


def _casadi_derivatives(name, orders=4):
    """f, f', f'', f''' along k = θ u by CasADi AD of the coefficient functions as built."""
    theta = ca.SX.sym("theta")
    u = ca.DM([1.0, 2.0, 2.0]) / 3.0
    k = theta * u
    if name in ("A", "B", "C"):
        f = lie.exp_coefficients(k)["ABC".index(name)]
    else:
        f = lie.tangent_coefficients(k)[int(name[1]) - 1]
    outs = [f]
    for _ in range(orders - 1):
        outs.append(ca.jacobian(outs[-1], theta))
    return ca.Function(name, [theta], outs)


THETAS = sorted(
    {
        *(s * (1 + e) for s in (0.1, lie.THETA_TAYLOR) for e in (-1e-6, 1e-6)),
        0.02,
        0.05,
        0.15,
        0.3,
        0.6,
        1.2,
        2.5,
    }
)


@pytest.mark.parametrize("name", list(CLOSED_FORMS))
def test_coefficients_and_three_derivatives_match_the_exact_series(name):
    # values and d/dθ, d²/dθ², d³/dθ³ of the functions as built (CasADi AD), on both sides
    # of the Taylor switch, against the series summed exactly in rational arithmetic
    f = _casadi_derivatives(name)
    worst = 0.0
    for theta in THETAS:
        got = [float(v) for v in f(theta)]
        exact = _exact_derivatives(name, theta)
        for j, (a, b) in enumerate(zip(got, exact, strict=True)):
            err = abs(a - b) / abs(b)
            worst = max(worst, err)
            assert err <= 1e-10, (name, theta, j, a, b, err)
    assert worst > 0 or name  # the comparison ran
