"""Checks of the independent reference solutions (pcs_sym.references, via tests/reference.py).

The references use numpy/scipy only (nothing else of pcs_sym). Each is checked against a
classical value or a second, independent method, so that the physics tests and the
PyElastica benchmark compare pcs-sym with something known to be right.
"""

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).resolve().parent))
import reference as ref  # noqa: E402

L, EI = 1.0, 1.0


def test_bisshopp_drucker_tip_load():
    # Bisshopp & Drucker (1945), P L^2/EI = 1: y/L = 0.30172, (L - x)/L = 0.05643,
    # tabulated to 5 digits, so the tolerance is half a unit of the last digit.
    tip = ref.elastica_tip_load(L, EI, 1.0).tip
    assert tip[1] / L == pytest.approx(0.30172, abs=5e-6)
    assert (L - tip[0]) / L == pytest.approx(0.05643, abs=5e-6)


@pytest.mark.parametrize("load", [0.1, 1.0, 3.0, 10.0])
def test_elastica_three_methods_agree(load):
    # solve_bvp, shooting (solve_ivp + brentq) and the elliptic-integral closed form are
    # independent; all run at ~1e-12 tolerances, 1e-9 L leaves room for solve_bvp's mesh.
    P = load * EI / L**2
    bvp = ref.elastica_tip_load(L, EI, P).tip
    shoot = ref.elastica_tip_load_shooting(L, EI, P)
    ellip = ref.elastica_tip_load_elliptic(L, EI, P)
    np.testing.assert_allclose(bvp, shoot, atol=1e-9 * L, rtol=0)
    np.testing.assert_allclose(bvp, ellip, atol=1e-9 * L, rtol=0)


def test_elastica_shape_is_consistent():
    # The returned curve satisfies the kinematics and the boundary conditions.
    sol = ref.elastica_tip_load(L, EI, 2.0)
    assert sol.s[0] == 0.0 and sol.s[-1] == pytest.approx(L)
    np.testing.assert_allclose([sol.x[0], sol.y[0], sol.theta[0]], 0.0, atol=1e-12)
    np.testing.assert_allclose(sol.tip, [sol.x[-1], sol.y[-1]])
    # arc length of the polyline equals L up to the chord error O(h^2 * curvature^2)
    length = np.sum(np.hypot(np.diff(sol.x), np.diff(sol.y)))
    assert length == pytest.approx(L, rel=1e-5)


def test_small_tip_load_elastica_is_euler_bernoulli():
    # Geometric nonlinearity is O((P L^2/EI)^2) relative: 1e-8 at P L^2/EI = 1e-4.
    P = 1e-4 * EI / L**2
    tip = ref.elastica_tip_load(L, EI, P).tip
    assert tip[1] == pytest.approx(ref.euler_bernoulli_tip_deflection(P, L, EI), rel=1e-4)


def test_small_distributed_load_elastica_is_euler_bernoulli():
    # Classical own-weight deflection w L^4 / (8 EI).
    w = 1e-4 * EI / L**3
    tip = ref.elastica_distributed_load(L, EI, w).tip
    assert tip[1] == pytest.approx(w * L**4 / (8 * EI), rel=1e-4)


def test_large_distributed_load_against_shooting():
    # Independent shooting on theta'(0) for EI theta'' = -w (L - s) cos(theta).
    w = 2.0 * EI / L**3

    def end(k0):
        def rhs(s, z):
            return [z[1], -w * (L - s) * np.cos(z[0]) / EI, np.cos(z[0]), np.sin(z[0])]

        return solve_ivp(rhs, (0, L), [0, k0, 0, 0], rtol=1e-12, atol=1e-14).y[:, -1]

    k0 = brentq(lambda k: end(k)[1], 1e-3, w * L**2 / (2 * EI), xtol=1e-15)
    np.testing.assert_allclose(
        ref.elastica_distributed_load(L, EI, w).tip, end(k0)[2:], atol=1e-9 * L, rtol=0
    )


def test_circular_arc_tip():
    np.testing.assert_allclose(ref.circular_arc_tip(2.0, 0.0), [2.0, 0.0])
    # half circle: kappa L = pi ends at (0, 2/kappa)
    np.testing.assert_allclose(ref.circular_arc_tip(np.pi, 1.0), [0.0, 2.0], atol=1e-15)
    # small curvature: y -> kappa L^2 / 2
    assert ref.circular_arc_tip(1.0, 1e-6)[1] == pytest.approx(0.5e-6, rel=1e-6)


def test_cantilever_beta_roots():
    # Classical values (e.g. Blevins, Formulas for Natural Frequency and Mode Shape, tab. 8-1)
    # to the 4 decimals quoted; higher roots approach (2k - 1) pi / 2.
    beta = ref.cantilever_beta_L(6)
    np.testing.assert_allclose(beta[:4], [1.8751, 4.6941, 7.8548, 10.9955], atol=5e-5)
    assert np.all(np.abs(np.cos(beta) * np.cosh(beta) + 1) < 1e-9 * np.cosh(beta))
    np.testing.assert_allclose(beta[4:], (2 * np.arange(5, 7) - 1) * np.pi / 2, atol=1e-5)


def test_cantilever_frequency_formula():
    f = ref.cantilever_bending_frequencies(2.0, 3.0, 0.5, 2)
    beta = ref.cantilever_beta_L(2)
    np.testing.assert_allclose(f, beta**2 / (2 * np.pi * 4.0) * np.sqrt(6.0))
    assert f[0] < f[1]


@pytest.mark.parametrize("N", [1, 2, 4, 8, 20])
def test_pcs_linear_bending_deficit_is_exactly_quarter_over_N_squared(N):
    # Midpoint rule on int (L - X)^2: relative deficit 1/(4 N^2) exactly (no shear: GA = inf).
    P = 1e-3
    delta = ref.timoshenko_pcs_linear_tip_deflection(P, np.full(N, L / N), EI, np.inf)
    eb = ref.euler_bernoulli_tip_deflection(P, L, EI)
    assert (eb - delta) / eb == pytest.approx(1 / (4 * N**2), rel=1e-12)


def test_pcs_linear_shear_term():
    delta0 = ref.timoshenko_pcs_linear_tip_deflection(1.0, [0.3, 0.7], EI, np.inf)
    assert ref.timoshenko_pcs_linear_tip_deflection(1.0, [0.3, 0.7], EI, 50.0) == pytest.approx(
        delta0 + 1.0 * L / 50.0
    )


@pytest.mark.parametrize("sections", [[1.0], [0.25] * 4, [0.1, 0.3, 0.6]])
def test_planar_pcs_statics_small_load_matches_linear_prediction(sections):
    # Two independent derivations of the same discretization; they differ by O(load^2).
    P, EA, GA = 1e-4, 1e3, 20.0
    st = ref.planar_pcs_statics(sections, EI, EA, GA, tip_force=(0.0, P), steps=1)
    lin = ref.timoshenko_pcs_linear_tip_deflection(P, sections, EI, GA)
    assert st.tip[1] == pytest.approx(lin, rel=1e-6)


def test_planar_pcs_statics_tip_moment_is_exact_arc():
    kappa = 1.5 / L
    st = ref.planar_pcs_statics([0.2, 0.5, 0.3], EI, 10.0, 10.0, tip_moment=kappa * EI)
    np.testing.assert_allclose(st.tip, ref.circular_arc_tip(L, kappa), atol=1e-12)
    np.testing.assert_allclose(st.q[:, 0], kappa, atol=1e-12)
    np.testing.assert_allclose(st.q[:, 1:], 0.0, atol=1e-12)


def test_planar_pcs_statics_converges_to_elastica_second_order():
    # Stiff in stretch and shear so the limit is the inextensible elastica.
    exact = ref.elastica_tip_load(L, EI, 1.0).tip
    err = [
        np.linalg.norm(
            ref.planar_pcs_statics(np.full(N, L / N), EI, 1e9, 1e9, tip_force=(0.0, 1.0)).tip
            - exact
        )
        for N in (5, 10, 20)
    ]
    assert err[0] > err[1] > err[2]
    assert err[0] / err[1] == pytest.approx(4.0, rel=0.05)
    assert err[1] / err[2] == pytest.approx(4.0, rel=0.05)


def test_planar_pcs_statics_distributed_load_converges():
    w = 2.0
    exact = ref.elastica_distributed_load(L, EI, w).tip
    err = [
        np.linalg.norm(
            ref.planar_pcs_statics(np.full(N, L / N), EI, 1e9, 1e9, distributed_force=(0.0, w)).tip
            - exact
        )
        for N in (10, 20)
    ]
    assert err[0] / err[1] == pytest.approx(4.0, rel=0.05)
    assert err[1] < 2e-4 * L


def test_ritz_bending_frequencies_converge_to_euler_bernoulli():
    rho_A = 1.0
    f_eb = ref.cantilever_bending_frequencies(L, EI, rho_A, 2)
    err = [
        np.abs(ref.pcs_linear_bending_frequencies(np.full(N, L / N), EI, rho_A, 2) / f_eb - 1)
        for N in (10, 20, 40)
    ]
    # Rayleigh-Ritz: an upper bound, converging at O(1/N^2)
    assert np.all(ref.pcs_linear_bending_frequencies(np.full(10, 0.1), EI, rho_A, 2) > f_eb)
    np.testing.assert_allclose(err[0] / err[1], 4.0, rtol=0.02)
    np.testing.assert_allclose(err[1] / err[2], 4.0, rtol=0.02)


def _timoshenko_cantilever_frequency(L, EI, GA, rho_A, rho_I, f_guess):
    """Timoshenko clamped-free frequency (shear factor 1) by shooting on the 2x2 end matrix."""

    def det(omega):
        def rhs(_s, z):
            w, wp, psi, psip = z
            return [
                wp,
                psip - rho_A * omega**2 * w / GA,
                psip,
                -(GA * (wp - psi) + rho_I * omega**2 * psi) / EI,
            ]

        cols = []
        for z0 in ([0, 1, 0, 0], [0, 0, 0, 1]):  # w(0) = psi(0) = 0
            z = solve_ivp(rhs, (0, L), z0, rtol=1e-12, atol=1e-14).y[:, -1]
            cols.append([z[3], z[1] - z[2]])  # free end: psi' = 0, w' - psi = 0
        return np.linalg.det(np.array(cols))

    w0 = 2 * np.pi * f_guess
    return brentq(det, 0.99 * w0, 1.0001 * w0, xtol=1e-14) / (2 * np.pi)


def test_ritz_with_shear_and_rotary_inertia_tends_to_timoshenko():
    # r/L = 0.01 rod of docs/math.md's circular section; PCS has shear factor 1.
    r, E, nu, rho = 0.01, 1e6, 0.3, 1000.0
    A, Iz = np.pi * r**2, np.pi * r**4 / 4
    GA = E / (2 * (1 + nu)) * A
    f_eb = ref.cantilever_bending_frequencies(L, E * Iz, rho * A, 1)[0]
    f_timo = _timoshenko_cantilever_frequency(L, E * Iz, GA, rho * A, rho * Iz, f_eb)
    assert f_timo / f_eb - 1 == pytest.approx(-2.09e-4, rel=0.01)  # the Timoshenko shift
    # Ritz error at N = 80 is ~0.19/N^2 = 3e-5 above the continuum value
    f80 = ref.pcs_linear_bending_frequencies(
        np.full(80, L / 80), E * Iz, rho * A, 1, GA=GA, rho_I=rho * Iz
    )[0]
    assert 0 < f80 / f_timo - 1 < 4e-5


def test_reissner_small_tip_load_is_timoshenko():
    # extensible, shearable rod under a small tip load: P L^3/(3 EI) + P L/(GA); the
    # geometric nonlinearity is O((P L^2/EI)^2) = 1e-6 relative
    GA, P = 50.0, 1e-3
    tip = ref.reissner_cantilever(L, EI, P=P, EA=1e9, GA=GA).tip
    assert tip[1] == pytest.approx(P * L**3 / (3 * EI) + P * L / GA, rel=1e-5)


def test_reissner_small_combined_load_is_superposition():
    # both loads at once, linear regime: P L^3/(3 EI) + w L^4/(8 EI)
    P, w = 1e-4, 2e-4
    tip = ref.reissner_cantilever(L, EI, P=P, w=w).tip
    assert tip[1] == pytest.approx(P * L**3 / (3 * EI) + w * L**4 / (8 * EI), rel=1e-4)


@pytest.mark.parametrize("EA,GA", [(np.inf, np.inf), (20.0, 10.0)])
def test_reissner_large_combined_load_against_shooting(EA, GA):
    # tip force and own weight together, large deflection, with and without stretch and
    # shear: solve_bvp against shooting on theta'(0) (solve_ivp at rtol 1e-12 + brentq)
    P, w = 0.7, 1.3

    def end(kappa0):
        def rhs(s, z):
            V = P + w * (L - s)
            c, sn = np.cos(z[0]), np.sin(z[0])
            eps, gam = V * sn / EA, V * c / GA
            dx = (1 + eps) * c - gam * sn
            return [z[1], -V * dx / EI, dx, (1 + eps) * sn + gam * c]

        return solve_ivp(rhs, (0, L), [0, kappa0, 0, 0], rtol=1e-12, atol=1e-14).y[:, -1]

    linear = (P * L + w * L**2 / 2) / EI
    kappa0 = brentq(lambda k: end(k)[1], 1e-6, 2 * linear, xtol=1e-15)
    tip = ref.reissner_cantilever(L, EI, P=P, w=w, EA=EA, GA=GA).tip
    np.testing.assert_allclose(tip, end(kappa0)[2:], atol=1e-9 * L, rtol=0)
    assert tip[1] > 0.3 * L  # large: far from the linear regime
