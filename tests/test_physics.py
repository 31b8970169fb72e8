"""Physics validation: pcs-sym against independent beam-theory references.

All references come from tests/reference.py (numpy/scipy only, checked on its own in
tests/test_reference.py). Two kinds of comparison:

* against the continuum (elastica, Euler-Bernoulli, circular arc): the error is the PCS
  discretization error, and the tests check its size and that it falls with N;
* against discretization-exact references (the closed-form small-load PCS deflection,
  an independent planar PCS equilibrium solver, a Rayleigh-Ritz model with the PCS trial
  space): these are what PCS with N sections must give, so the tolerances are tight.

Rod: L = 1 m, r = 0.01 m (r/L = 0.01, slender), E = 1e6 Pa, nu = 0.3, rho = 1000 kg/m^3,
planar strain modes (kz, ex, ey), base = world (identity), no damping.
"""

import functools
import sys
from pathlib import Path

import numpy as np
import pytest

import pcs_sym

sys.path.insert(0, str(Path(__file__).resolve().parent))
import reference as ref  # noqa: E402

LENGTH = 1.0
RADIUS = 0.01
YOUNG = 1e6
NU = 0.3
RHO = 1000.0
GRAVITY = 9.81
# Own-weight case: E chosen so that w L^3 / EI = rho A g L^3 / (E Iz) = 1.96 (large
# deflection: the tip drops by ~0.24 L and moves in by ~0.03 L).
YOUNG_OWN_WEIGHT = 2e8


def rod_properties(youngs_modulus=YOUNG):
    """(EI, EA, GA, rho A, rho Iz) of the circular section (docs/math.md), first principles."""
    A = np.pi * RADIUS**2
    Iz = np.pi * RADIUS**4 / 4
    G = youngs_modulus / (2 * (1 + NU))
    return youngs_modulus * Iz, youngs_modulus * A, G * A, RHO * A, RHO * Iz


EI, EA, GA, RHO_A, RHO_I = rod_properties()


def config(sections, *, loads=(), gravity=(0.0, 0.0, 0.0), youngs_modulus=YOUNG):
    return pcs_sym.config_from_dict(
        {
            "rod": {
                "sections": sections,
                "length": LENGTH,
                "radius": RADIUS,
                "youngs_modulus": youngs_modulus,
                "poisson_ratio": NU,
                "density": RHO,
                "shear_viscosity": 0.0,
                "strain_modes": "planar",
                "quadrature": "gauss",
                "quadrature_points": 3,
            },
            "base": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "position": [0, 0, 0]},
            "environment": {"gravity": list(gravity), "fluid_density": 0.0},
            "loads": [dict(load) for load in loads],
            "actuators": [],
        }
    )


def tip_load(force=(0.0, 0.0, 0.0), moment=(0.0, 0.0, 0.0), frame="base"):
    """A hashable tip-wrench description (so models can be cached)."""
    return (
        ("kind", "tip_wrench"),
        ("force", tuple(force)),
        ("moment", tuple(moment)),
        ("frame", frame),
    )


@functools.cache
def model(sections, loads=(), gravity=(0.0, 0.0, 0.0), youngs_modulus=YOUNG):
    cfg = config(sections, loads=loads, gravity=gravity, youngs_modulus=youngs_modulus)
    return pcs_sym.build_model(cfg)


@functools.cache
def statics(sections, loads=(), gravity=(0.0, 0.0, 0.0), youngs_modulus=YOUNG):
    st = pcs_sym.solve_statics(model(sections, loads, gravity, youngs_modulus))
    assert st.converged, f"N = {sections}: statics did not converge (residual {st.residual:.2e})"
    return st


def test_config_section_matches_reference_formulas():
    # The references use A = pi r^2, Iz = pi r^4 / 4, G = E / (2 (1 + nu)) (docs/math.md);
    # check pcs-sym derives the same, so both sides describe the same rod.
    rod = config(1).rod
    assert rod.area == pytest.approx(np.pi * RADIUS**2, rel=1e-14)
    assert rod.Iz == pytest.approx(np.pi * RADIUS**4 / 4, rel=1e-14)
    assert rod.Iy == pytest.approx(np.pi * RADIUS**4 / 4, rel=1e-14)
    assert rod.shear_modulus == pytest.approx(YOUNG / (2 * (1 + NU)), rel=1e-14)
    assert rod.youngs_modulus == YOUNG


# ---------------------------------------------------------------------------
# Small tip load: linear regime, delta / L ~ 1e-4
# ---------------------------------------------------------------------------

# P L^2 / EI = 3e-4, so delta / L = P L^2 / (3 EI) = 1e-4.
P_SMALL = 3e-4 * EI / LENGTH**2
SMALL_LOAD = (tip_load(force=(0.0, P_SMALL, 0.0)),)


@pytest.mark.parametrize("N", [1, 2, 4, 8])
def test_small_tip_load_is_the_exact_pcs_linear_deflection(N):
    # timoshenko_pcs_linear_tip_deflection is the exact small-load answer of PCS with N
    # sections (section strain = Sigma^-1 x section-average internal wrench); the rest is
    # geometric nonlinearity, O((P L^2/EI)^2) ~ 1e-7 relative (y is odd in P). Tolerance
    # docs/validation.md: "agrees to 1e-8"; measured 2.6e-9 for every N.
    st = statics(N, SMALL_LOAD)
    predicted = ref.timoshenko_pcs_linear_tip_deflection(P_SMALL, np.full(N, LENGTH / N), EI, GA)
    assert st.tip_position[1] == pytest.approx(predicted, rel=1e-8)
    # the tip stays on the x axis to first order (axial shortening is O(delta^2 / L))
    assert abs(st.tip_position[0] - LENGTH) < 1e-6 * LENGTH
    assert abs(st.tip_position[2]) < 1e-12 * LENGTH


@pytest.mark.parametrize("N", [2, 4, 8])
def test_small_tip_load_error_vs_euler_bernoulli_is_quarter_over_N_squared(N):
    # PCS bending deflection = midpoint rule on (P/EI) int (L - X)^2 dX, which misses
    # exactly 1/(4 N^2) of P L^3 / (3 EI) (see reference.timoshenko_pcs_linear_tip_deflection);
    # the shear term adds back 3 EI / (G A L^2) = 2e-4 (r/L = 0.01), small next to 1/(4 N^2)
    # >= 3.9e-3 for N <= 8. So the relative deficit must lie in [0.5, 1.5] x 1/(4 N^2).
    # Measured: 0.997, 0.988, 0.950 x 1/(4 N^2) for N = 2, 4, 8.
    eb = ref.euler_bernoulli_tip_deflection(P_SMALL, LENGTH, EI)
    deficit = (eb - statics(N, SMALL_LOAD).tip_position[1]) / eb
    expected = 1 / (4 * N**2)
    assert 0.5 * expected < deficit < 1.5 * expected


# ---------------------------------------------------------------------------
# Large tip load: P L^2 / EI = 1 (Bisshopp-Drucker elastica)
# ---------------------------------------------------------------------------

P_LARGE = 1.0 * EI / LENGTH**2
LARGE_LOAD = (tip_load(force=(0.0, P_LARGE, 0.0)),)


@functools.cache
def elastica_large_tip():
    return ref.elastica_tip_load(LENGTH, EI, P_LARGE).tip


def test_large_tip_load_acceptance_20_sections():
    # Acceptance criterion of the project: within 0.5 % of L of the elastica with N = 20.
    # Measured: 1.2e-4 L (discretization -1.7e-4 L in y, partly offset by shear +6.5e-5 L).
    tip = statics(20, LARGE_LOAD).tip_position
    err = np.linalg.norm(tip[:2] - elastica_large_tip())
    assert err < 5e-3 * LENGTH
    assert abs(tip[2]) < 1e-12


def test_large_tip_load_error_falls_with_N():
    # The error against the elastica must fall monotonically with N. It does not fall to 0:
    # PCS's continuum limit is the extensible, shearable rod, whose tip is offset from the
    # inextensible elastica by ~ P L / GA = 6.5e-5 L. Second-order convergence to that limit
    # shows in successive differences, |tip(5) - tip(10)| / |tip(10) - tip(20)| = 4
    # (midpoint structure, see the small-load test); accept [3, 5].
    exact = elastica_large_tip()
    tips = {N: statics(N, LARGE_LOAD).tip_position[:2] for N in (2, 5, 10, 20)}
    errs = [np.linalg.norm(tip - exact) for tip in tips.values()]
    assert all(a > b for a, b in zip(errs, errs[1:], strict=False)), errs
    ratio = np.linalg.norm(tips[5] - tips[10]) / np.linalg.norm(tips[10] - tips[20])
    assert 3.0 < ratio < 5.0, ratio  # measured 4.006


@pytest.mark.parametrize("N", [2, 20])
def test_large_tip_load_is_the_discrete_pcs_equilibrium(N):
    # reference.planar_pcs_statics solves the same discrete model (constant strain per
    # section, Sigma = diag(EI, EA, GA), dead tip force) with its own kinematics and
    # virtual-work equilibrium to ~1e-14. Tolerance 1e-8 L, docs/validation.md's "agrees to 1e-8"
    # (measured 1.6e-9 L for N = 2, 3.0e-9 L for N = 20: pcs-sym's Newton tolerance).
    expected = ref.planar_pcs_statics(np.full(N, LENGTH / N), EI, EA, GA, tip_force=(0.0, P_LARGE))
    st = statics(N, LARGE_LOAD)
    np.testing.assert_allclose(st.tip_position[:2], expected.tip, atol=1e-8 * LENGTH, rtol=0)
    # q is ordered section by section as (kz, ex, ey)
    q = st.q.reshape(N, 3)
    for j, name in enumerate(("kz", "ex", "ey")):
        scale = np.abs(expected.q[:, j]).max()
        np.testing.assert_allclose(q[:, j], expected.q[:, j], atol=1e-5 * scale, err_msg=name)


# ---------------------------------------------------------------------------
# Own weight: uniform dead load w = rho A g along -y
# ---------------------------------------------------------------------------

OWN_WEIGHT_GRAVITY = (0.0, -GRAVITY, 0.0)


def test_own_weight_large_deflection_matches_elastica():
    # w L^3 / EI = 1.96. The elastica is computed for a load along +y and mirrored (y -> -y).
    # Tolerance 1 % of L (brief); measured 1.3e-4 L for N = 20.
    ei, _, _, rho_a, _ = rod_properties(YOUNG_OWN_WEIGHT)
    w = rho_a * GRAVITY
    assert 1.0 < w * LENGTH**3 / ei < 3.0
    exact = ref.elastica_distributed_load(LENGTH, ei, w).tip * np.array([1.0, -1.0])
    tip = statics(20, (), OWN_WEIGHT_GRAVITY, YOUNG_OWN_WEIGHT).tip_position
    assert np.linalg.norm(tip[:2] - exact) < 1e-2 * LENGTH
    assert tip[1] < -0.2 * LENGTH  # it is a large deflection, and downwards


def test_own_weight_is_the_discrete_pcs_equilibrium():
    # Same discrete model solved by reference.planar_pcs_statics (gravity as a uniform
    # force per length; pcs-sym integrates it with 3 Gauss points per section, whose error
    # is ~ (kappa l)^6 ~ 1e-6 relative at most). Tolerance 1e-8 L, docs/validation.md's claim
    # (measured 7.4e-12 L).
    N = 20
    ei, ea, ga, rho_a, _ = rod_properties(YOUNG_OWN_WEIGHT)
    expected = ref.planar_pcs_statics(
        np.full(N, LENGTH / N), ei, ea, ga, distributed_force=(0.0, -rho_a * GRAVITY)
    )
    tip = statics(N, (), OWN_WEIGHT_GRAVITY, YOUNG_OWN_WEIGHT).tip_position
    np.testing.assert_allclose(tip[:2], expected.tip, atol=1e-8 * LENGTH, rtol=0)


# ---------------------------------------------------------------------------
# Pure tip moment: PCS is exact (constant internal moment -> constant curvature)
# ---------------------------------------------------------------------------

KAPPA_L = 1.5


@pytest.mark.parametrize(("N", "frame"), [(1, "body"), (3, "body"), (7, "body"), (3, "base")])
def test_pure_tip_moment_gives_the_circular_arc(N, frame):
    # A pure moment m_z is transported unchanged along the rod (no force), so every section
    # has kz = m_z / EI and no stretch or shear: PCS reproduces the arc exactly for every N.
    # Body (follower) and base (dead) moments about z coincide in planar bending.
    # Tolerance 1e-8 L: round-off and Newton tolerance only.
    kappa = KAPPA_L / LENGTH
    loads = (tip_load(moment=(0.0, 0.0, kappa * EI), frame=frame),)
    st = statics(N, loads)
    arc = ref.circular_arc_tip(LENGTH, kappa)
    np.testing.assert_allclose(st.tip_position, [arc[0], arc[1], 0.0], atol=1e-8 * LENGTH, rtol=0)
    q = st.q.reshape(N, 3)
    np.testing.assert_allclose(q[:, 0], kappa, rtol=1e-8)
    np.testing.assert_allclose(q[:, 1:], 0.0, atol=1e-10)


# ---------------------------------------------------------------------------
# Bending frequencies of the unloaded cantilever
# ---------------------------------------------------------------------------

F_EULER_BERNOULLI = ref.cantilever_bending_frequencies(LENGTH, EI, RHO_A, 2)


@functools.cache
def frequencies(N):
    md = pcs_sym.natural_modes(model(N), count=2)
    return np.asarray(md.frequencies_hz)


@pytest.mark.parametrize("N", [5, 10, 20])
def test_bending_frequencies_are_the_pcs_rayleigh_ritz_values(N):
    # reference.pcs_linear_bending_frequencies is the Rayleigh-Ritz model with exactly the
    # PCS trial space (constant kz and ey per section), rotary inertia rho Iz and shear
    # stiffness GA: the linearization of planar PCS about the straight rod (the axial mode
    # decouples and is far higher, ~7.9 Hz). The Timoshenko terms shift f1, f2 by
    # -2.1e-4, -1.5e-3, so a 1e-5 relative tolerance would already check they are modelled
    # right; docs/validation.md claims agreement to 1e-8 (measured 3.3e-11, 3.3e-11, 1.2e-10).
    expected = ref.pcs_linear_bending_frequencies(
        np.full(N, LENGTH / N), EI, RHO_A, 2, GA=GA, rho_I=RHO_I
    )
    np.testing.assert_allclose(frequencies(N), expected, rtol=1e-8)


def test_bending_frequencies_converge_to_euler_bernoulli():
    # Relative errors against Euler-Bernoulli, predicted by the Ritz reference (and
    # measured on pcs-sym, identical to 1e-10):
    #   N =  5: f1 +7.6e-3, f2 +5.6e-2
    #   N = 10: f1 +1.7e-3, f2 +1.2e-2
    #   N = 20: f1 +2.8e-4, f2 +1.9e-3
    # They are the sum of the Ritz (piecewise-constant curvature) excess, +0.19/N^2 and
    # +1.36/N^2, and the Timoshenko shift of r/L = 0.01 (shear with factor 1, rotary
    # inertia), -2.1e-4 and -1.5e-3. At N = 20 the bound |Ritz| + |Timoshenko| is
    # 6.9e-4 and 4.9e-3, hence the tolerances 1e-3 and 5e-3.
    errs = np.array([frequencies(N) / F_EULER_BERNOULLI - 1 for N in (5, 10, 20)])
    assert np.all(np.diff(np.abs(errs), axis=0) < 0), errs
    assert abs(errs[-1, 0]) < 1e-3
    assert abs(errs[-1, 1]) < 5e-3


# ---------------------------------------------------------------------------
# N: the generalized force of a uniform acceleration field
# ---------------------------------------------------------------------------


def _hat(p):
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def test_N_maps_a_uniform_field_to_the_gradient_of_its_potential():
    # N(q) Ad⁻¹_{g_r} 𝒢 is the generalized force of the uniform field 𝒢 = (0, 0, 0, a_W): it
    # must equal −∂U/∂q, U = −∫ρA a_W·p_W dX, for every direction of a_W (each world axis
    # in turn), with a tilted, offset base so that Ad⁻¹_{g_r} is not the identity. Ad⁻¹ is
    # written here from its definition; U is the model's potential energy, differenced
    # centrally (h = 1e-6: truncation ~1e-12, rounding ~1e-10 of |G|). Tolerance 1e-7 |G|.
    c, s = np.cos(0.4), np.sin(0.4)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.array(
        [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
    )
    p = np.array([0.1, -0.2, 0.3])
    Ad_inv = np.block([[R.T, np.zeros((3, 3))], [-R.T @ _hat(p), R.T]])
    rng = np.random.default_rng(5)
    q = None
    for axis in range(3):
        a_W = np.zeros(3)
        a_W[axis] = GRAVITY
        cfg = pcs_sym.octopus_arm(
            rod={"sections": 2},
            base={"rotation": R.tolist(), "position": p.tolist()},
            environment={"gravity": a_W.tolist()},
            loads=[],
        )
        model = pcs_sym.build_model(cfg)
        if q is None:
            q = 0.3 * rng.normal(size=model.n)
        N = np.asarray(model.N(q), dtype=float)
        assert N.shape == (model.n, 6)
        G = N @ Ad_inv @ np.concatenate([np.zeros(3), a_W])

        def U(qq, model=model):
            return float(model.energy(qq, np.zeros(model.n))[3])

        h = 1e-6
        grad = np.array([(U(q + h * e) - U(q - h * e)) / (2 * h) for e in np.eye(model.n)])
        scale = np.abs(G).max()
        assert scale > 1.0  # the field does work on these coordinates
        np.testing.assert_allclose(G, -grad, atol=1e-7 * scale, err_msg=f"axis {axis}")
        np.testing.assert_allclose(G, np.asarray(model.G(q)).ravel(), atol=1e-12 * scale)
