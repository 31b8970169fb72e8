"""The Magnus (Zanna) rod kinematics: 4th-order convergence to an ODE reference, the exact
Jacobian of the discrete map (CasADi AD and finite differences), and PCS exactness."""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pcs_sym import lie
from pcs_sym.bases import StrainBasis, strain_basis
from pcs_sym.magnus import (
    GAUSS_NODES,
    integrate,
    integrate_rates,
    omega,
    omega_jacobian,
    section_strain,
    step,
)

RNG = np.random.default_rng(20261216)
LENGTH = 0.8
ALL_MODES = [0, 1, 2, 3, 4, 5]
XI_REST = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
SUBINTERVALS = (4, 8, 16, 32)


def hat3(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def reference_pose(xi_of_X: Any, length: float) -> np.ndarray:
    """g(L) of dg/dX = g ξ̂(X), g(0) = I: R' = R k̂, p' = R e (scipy DOP853, rtol 1e-13)."""

    def rhs(X: float, y: np.ndarray) -> np.ndarray:
        R = y[:9].reshape(3, 3)
        xi = xi_of_X(X)
        return np.concatenate([(R @ hat3(xi[:3])).ravel(), R @ xi[3:]])

    y0 = np.concatenate([np.eye(3).ravel(), np.zeros(3)])
    sol = solve_ivp(rhs, (0.0, length), y0, method="DOP853", rtol=1e-13, atol=1e-15)
    assert sol.success
    g = np.eye(4)
    g[:3, :3] = sol.y[:9, -1].reshape(3, 3)
    g[:3, 3] = sol.y[9:, -1]
    return g


def random_q(basis: StrainBasis, scale: float = 1.5, seed: int | None = None) -> np.ndarray:
    # curvatures of a few rad/m over 0.8 m (total bending > 1 rad), strains ~ 0.2
    rng = RNG if seed is None else np.random.default_rng(seed)
    q = rng.uniform(-1.0, 1.0, basis.dof(6))
    weights = np.repeat([scale, scale, scale, 0.2, 0.2, 0.2], basis.size)
    return q * weights


def magnus_pose(basis: StrainBasis, q: np.ndarray, K: int, sign: float = 1.0) -> np.ndarray:
    field = section_strain(basis, ALL_MODES, q, LENGTH, xi_rest=XI_REST)
    if sign == 1.0:
        gs, _ = integrate(field, 0.0, LENGTH, K)
        return np.asarray(gs[-1])
    # the opposite commutator sign (the left-multiplied Y' = A Y version), for contrast
    h, g = LENGTH / K, ca.DM.eye(4)
    for i in range(K):
        xi1 = field(i * h + GAUSS_NODES[0] * h)[0]
        xi2 = field(i * h + GAUSS_NODES[1] * h)[0]
        Om = 0.5 * h * (xi1 + xi2) - (math.sqrt(3) * h * h / 12) * ca.mtimes(lie.ad(xi1), xi2)
        g = ca.mtimes(g, lie.exp(Om))
    return np.asarray(g)


def convergence(basis: StrainBasis, sign: float = 1.0) -> tuple[list[float], list[float]]:
    q = random_q(basis, seed=7)

    def xi_of_X(X: float) -> np.ndarray:
        return XI_REST + basis.strain_matrix(X / LENGTH, ALL_MODES) @ q

    g_ref = reference_pose(xi_of_X, LENGTH)
    errors = [float(np.abs(magnus_pose(basis, q, K, sign) - g_ref).max()) for K in SUBINTERVALS]
    ratios = [errors[i] / errors[i + 1] for i in range(len(errors) - 1)]
    return errors, ratios


# the table of docs/rods.md (2 significant digits)
DOCS_TABLE = {
    ("legendre", 1, 1.0): (8.6e-5, 5.4e-6, 3.4e-7, 2.1e-8),
    ("chebyshev", 2, 1.0): (7.8e-4, 4.9e-5, 3.1e-6, 1.9e-7),
    ("legendre", 1, -1.0): (1.9e-2, 4.7e-3, 1.2e-3, 2.9e-4),
}


@pytest.mark.parametrize(("kind", "degree"), [("legendre", 1), ("chebyshev", 2)])
def test_magnus_product_converges_at_fourth_order(kind: str, degree: int) -> None:
    errors, ratios = convergence(strain_basis(kind, degree))
    assert errors == pytest.approx(DOCS_TABLE[kind, degree, 1.0], rel=0.05)
    orders = [math.log2(r) for r in ratios]
    # measured (docs/rods.md): error ratio per halving of the sub-interval 15.9–16.04
    assert all(3.9 < p < 4.1 for p in orders), (errors, orders)
    assert errors[-1] < 1e-6


def test_opposite_commutator_sign_is_only_second_order() -> None:
    # the sign of (M1) matters: with the left-multiplication sign the product converges
    # at second order only, so the test above distinguishes them
    errors, ratios = convergence(strain_basis("legendre", 1), sign=-1.0)
    assert errors == pytest.approx(DOCS_TABLE["legendre", 1, -1.0], rel=0.05)
    orders = [math.log2(r) for r in ratios]
    assert all(1.9 < p < 2.1 for p in orders), orders


def test_jacobian_recursion_is_the_derivative_of_the_pose() -> None:
    basis = strain_basis("legendre", 2)
    n = basis.dof(6)
    q = ca.SX.sym("q", n)
    field = section_strain(basis, ALL_MODES, q, LENGTH, xi_rest=XI_REST)
    gs, Js = integrate(field, 0.0, LENGTH, 3)
    g, J = gs[-1], Js[-1]
    dg = ca.jacobian(ca.vec(g), q)  # column j: vec(∂g/∂q_j)
    f = ca.Function("f", [q], [g, J, dg])
    q0 = random_q(basis)
    g0, J0, dg0 = (np.asarray(x) for x in f(q0))
    g_inv = np.linalg.inv(g0)
    J_ad = np.column_stack(
        [np.asarray(lie.vee(g_inv @ dg0[:, j].reshape(4, 4, order="F"))).ravel() for j in range(n)]
    )
    # exact (AD) derivative of the discrete Magnus map: agreement to rounding
    np.testing.assert_allclose(J0, J_ad, rtol=0, atol=1e-12)
    # and central finite differences of the numeric map (δ = 1e-6: error ≈ δ² |g'''|)
    pose = ca.Function("g", [q], [g])
    delta = 1e-6
    for j in RNG.choice(n, 5, replace=False):
        e = np.zeros(n)
        e[j] = delta
        d = (np.asarray(pose(q0 + e)) - np.asarray(pose(q0 - e))) / (2 * delta)
        col = np.asarray(lie.vee(g_inv @ d)).ravel()
        np.testing.assert_allclose(col, J0[:, j], rtol=0, atol=1e-8)


@pytest.mark.parametrize(("kind", "degree", "modes"), [("legendre", 2, ALL_MODES),
                                                      ("chebyshev", 1, [2, 3, 4])])  # fmt: skip
def test_jdot_recursion_is_the_time_derivative_of_j(kind: str, degree: int, modes: list) -> None:
    basis = strain_basis(kind, degree)
    n = basis.dof(len(modes)) + 3  # the section's columns sit inside a larger q
    q, dq = ca.SX.sym("q", n), ca.SX.sym("dq", n)
    field = section_strain(basis, modes, q, LENGTH, xi_rest=XI_REST, offset=2)
    gs, Js, Jdots = integrate_rates(field, 0.0, LENGTH, 3, dq)
    g_plain, J_plain = integrate(field, 0.0, LENGTH, 3)
    J = Js[-1]
    # J̇ = d/dt J(q(t)) = ∂J/∂q q̇, by CasADi AD of the J the recursion built
    Jdot_ad = ca.reshape(ca.jtimes(ca.vec(J), q, dq), 6, n)
    f = ca.Function("f", [q, dq], [Jdots[-1], Jdot_ad, J - J_plain[-1], gs[-1] - g_plain[-1]])
    rng = np.random.default_rng(3)
    q0 = 0.8 * rng.uniform(-1, 1, n)
    dq0 = rng.normal(size=n)
    ours, auto, dJ, dg = (np.asarray(x) for x in f(q0, dq0))
    assert np.abs(auto).max() > 1e-2  # a non-trivial J̇
    np.testing.assert_allclose(ours, auto, rtol=0, atol=1e-12)
    assert np.abs(dJ).max() == 0 and np.abs(dg).max() == 0
    assert not ours[:, :2].any() and not ours[:, -1:].any()  # other sections' columns


def test_omega_jacobian_matches_ad_of_omega() -> None:
    xi1, xi2 = ca.SX.sym("a", 6), ca.SX.sym("b", 6)
    h = 0.13
    Om = omega(xi1, xi2, h)
    # with Φ₁ = [I 0], Φ₂ = [0 I] and q = (ξ₁, ξ₂), (M2) is ∂Ω/∂(ξ₁, ξ₂)
    Phi1 = ca.horzcat(ca.DM.eye(6), ca.DM.zeros(6, 6))
    Phi2 = ca.horzcat(ca.DM.zeros(6, 6), ca.DM.eye(6))
    f = ca.Function(
        "f",
        [xi1, xi2],
        [ca.jacobian(Om, ca.vertcat(xi1, xi2)), omega_jacobian(xi1, xi2, Phi1, Phi2, h)],
    )
    a, b = RNG.normal(size=6), RNG.normal(size=6)
    auto, ours = f(a, b)
    np.testing.assert_allclose(np.asarray(ours), np.asarray(auto), rtol=0, atol=1e-15)


def test_pcs_is_exact() -> None:
    xi = RNG.normal(size=6)
    h = 0.37
    Om = omega(xi, xi, h)
    np.testing.assert_allclose(np.asarray(Om).ravel(), h * xi, rtol=0, atol=1e-15)
    g_exact = np.asarray(lie.exp(h * xi))
    np.testing.assert_allclose(np.asarray(lie.exp(Om)), g_exact, rtol=0, atol=1e-15)
    # a constant basis over K sub-intervals: the product of K exponentials of ξ h/K is
    # exp(ξ L) exactly (one-parameter subgroup), and J is today's PCS recursion
    basis = strain_basis()
    q = xi - XI_REST
    field = section_strain(basis, ALL_MODES, q, LENGTH, xi_rest=XI_REST)
    gs, Js = integrate(field, 0.0, LENGTH, 5)
    np.testing.assert_allclose(np.asarray(gs[-1]), np.asarray(lie.exp(LENGTH * xi)), atol=1e-14)
    J_pcs = LENGTH * np.asarray(lie.tangent(LENGTH * xi))  # Renda 2018 eq. 20, one section
    np.testing.assert_allclose(np.asarray(Js[-1]), J_pcs, rtol=0, atol=1e-14)


def test_step_works_on_sx_mx_and_numbers() -> None:
    xi_num = RNG.normal(size=6)
    Phi = np.eye(6)
    for make in (ca.SX.sym, ca.MX.sym):
        x: Any = make("x", 6)
        g, J = step(ca.DM.eye(4), ca.DM.zeros(6, 6), omega(x, x, 0.2), 0.2 * ca.DM(Phi))
        f = ca.Function("f", [x], [g, J])
        g_val, J_val = f(xi_num)
        np.testing.assert_allclose(np.asarray(g_val), np.asarray(lie.exp(0.2 * xi_num)), atol=1e-15)
        np.testing.assert_allclose(
            np.asarray(J_val), 0.2 * np.asarray(lie.tangent(0.2 * xi_num)), atol=1e-15
        )
    g_n, J_n = step(np.eye(4), np.zeros((6, 6)), omega(xi_num, xi_num, 0.2), 0.2 * Phi)
    assert isinstance(g_n, ca.DM) and isinstance(J_n, ca.DM)
    np.testing.assert_allclose(np.asarray(g_n), np.asarray(lie.exp(0.2 * xi_num)), atol=1e-15)


def test_section_strain_places_columns_and_validates() -> None:
    basis = strain_basis("legendre", 1)
    q = np.arange(8.0)
    field = section_strain(basis, [2, 3], q, 0.5, X0=1.0, offset=4)
    xi, Phi = field(1.25)  # s = 0.5: P0 = 1, P1 = 0
    np.testing.assert_allclose(np.asarray(xi).ravel(), [0, 0, 4.0, 1.0 + 6.0, 0, 0])
    assert np.asarray(Phi)[:, :4].sum() == 0 and np.asarray(Phi)[2, 4] == 1.0
    with pytest.raises(ValueError, match="offset"):
        section_strain(basis, [2, 3], q, 0.5, offset=6)


@pytest.mark.parametrize("K", [1, 3, 8])
def test_unloaded_precurved_rod_is_the_exact_arc_and_helix(K: int) -> None:
    # q = 0 with a rest strain ξ*: a quarter circle (κ L = π/2) and a helix, for any K
    kappa = math.pi / 2 / LENGTH
    arc = np.array([0.0, 0.0, kappa, 1.0, 0.0, 0.0])
    basis = strain_basis("legendre", 2)
    zero = np.zeros(basis.dof(6))
    gs, _ = integrate(section_strain(basis, ALL_MODES, zero, LENGTH, xi_rest=arc), 0, LENGTH, K)
    p = np.asarray(gs[-1])[:3, 3]
    np.testing.assert_allclose(p, [1 / kappa, 1 / kappa, 0.0], rtol=0, atol=1e-12 * LENGTH)
    # helix: curvature κ, torsion τ; its axis is the constant world direction R k/|k|, the
    # centerline stays at distance κ/(κ²+τ²) from it and advances τ/|k| per unit length
    tau = 3.0
    helix = np.array([tau, 0.0, kappa, 1.0, 0.0, 0.0])
    gs, _ = integrate(section_strain(basis, ALL_MODES, zero, LENGTH, xi_rest=helix), 0, LENGTH, K)
    g = np.asarray(gs[-1])
    norm_k = math.hypot(tau, kappa)
    axis = helix[:3] / norm_k  # R(0) = I
    radius = kappa / norm_k**2
    # the principal normal at X = 0 is +y (k × e_x = κ e_y) and meets the axis at distance
    # radius (the helix radius, not the radius of curvature 1/κ)
    centre = np.array([0.0, radius, 0.0])
    rel = g[:3, 3] - centre
    along = rel @ axis
    assert along == pytest.approx(LENGTH * tau / norm_k, abs=1e-12)
    assert np.linalg.norm(rel - along * axis) == pytest.approx(radius, abs=1e-12)
    np.testing.assert_allclose(g, reference_pose(lambda X: helix, LENGTH), atol=1e-11)


def test_our_jacobian_step_equals_rendas_left_tangent_form() -> None:
    # docs/rods.md: Ad⁻¹ J_a + T(Ω) S = Ad⁻¹ (J_a + T_L(Ω) S), T_L = Σ ad_Ωᵏ/(k+1)! (series)
    rng = np.random.default_rng(11)
    Om = rng.normal(size=6)
    ad = np.asarray(lie.ad(Om))
    T_L, term = np.zeros((6, 6)), np.eye(6)
    for k in range(40):
        T_L += term / math.factorial(k + 1)
        term = term @ ad
    E = lie.exp(Om)
    J_a, S = rng.normal(size=(6, 5)), rng.normal(size=(6, 5))
    _, ours = step(ca.DM.eye(4), J_a, Om, S)
    renda = np.asarray(lie.Ad_inv(E)) @ (J_a + T_L @ S)
    np.testing.assert_allclose(np.asarray(ours), renda, rtol=0, atol=1e-13)


if __name__ == "__main__":
    # the convergence table of docs/rods.md: PYTHONPATH=. python tests/test_magnus.py
    for kind, degree, sign in [("legendre", 1, 1.0), ("chebyshev", 2, 1.0), ("legendre", 1, -1.0)]:
        errs, rats = convergence(strain_basis(kind, degree), sign)
        label = f"{kind} p={degree}" + (" (opposite sign)" if sign < 0 else "")
        print(label, "K =", SUBINTERVALS)
        print("  max |g_K(L) - g_ref(L)|:", ", ".join(f"{e:.3e}" for e in errs))
        print("  ratios:", ", ".join(f"{r:.2f}" for r in rats),
              " orders:", ", ".join(f"{math.log2(r):.3f}" for r in rats))  # fmt: skip
