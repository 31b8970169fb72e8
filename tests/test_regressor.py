"""Linearity in the parameters: Y Θ = τ, the Slotine–Li form, base parameters, identification."""

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym import identification, regressor

RHO_F = 997.0


def arr(x):
    return np.asarray(x, dtype=float)


def wet_config(**rod):
    """Two sections under water: drag (normal and axial), buoyancy and added mass all active."""
    return pcs_sym.octopus_arm(
        rod={"sections": 2, **rod},
        environment={
            "fluid_density": RHO_F,
            "added_mass": True,
            "drag_coefficient": 0.82,
            "axial_drag_coefficient": 0.3,
        },
    )


@pytest.fixture(scope="module")
def rod1():
    return pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))


@pytest.fixture(scope="module")
def wet():
    return pcs_sym.build_model(wet_config())


def tau_of(model, q, dq, ddq):
    # model.id = M q̈ + C q̇ + D q̇ + K q + V q̇ − F − G, so Y Θ = id + F
    return arr(model.id(q, dq, ddq)).ravel() + arr(model.F(q)).ravel()


@pytest.mark.parametrize("name", ["arm", "planar2", "rod1", "wet"])
def test_regressor_times_theta_is_the_dynamics(name, request):
    model = request.getfixturevalue(name)
    rng = np.random.default_rng(3)
    for _ in range(4):
        q = rng.uniform(-1, 1, model.n)
        dq, ddq = rng.uniform(-2, 2, model.n), rng.uniform(-20, 20, model.n)
        tau = tau_of(model, q, dq, ddq)
        Y = arr(model.Y(q, dq, ddq))
        assert Y.shape == (model.n, len(model.theta_names))
        assert np.linalg.norm(Y @ model.theta_nominal - tau) <= 1e-10 * np.linalg.norm(tau)


def test_regressor_does_not_depend_on_theta(wet):
    Y = wet.Y
    assert Y.name() == "Y" and Y.name_in() == ["q", "dq", "ddq"]
    assert not Y.has_free()  # no Θ symbol left anywhere in the expression graph
    # and the depends_on guard really fires on a nonlinear dependence
    theta = ca.SX.sym("theta", 2)
    with pytest.raises(RuntimeError, match="not linear"):
        regressor._jacobian_in_theta(theta[0] ** 2 + theta[1], theta, "test")


def test_drag_buoyancy_and_added_mass_columns_act_under_water(wet):
    rng = np.random.default_rng(4)
    q, dq, ddq = rng.uniform(-1, 1, (3, wet.n))
    Y = arr(wet.Y(q, dq, ddq))
    names = wet.theta_names
    for name in ("C_d", "C_ax", "s1.w", "s2.w"):
        assert np.linalg.norm(Y[:, names.index(name)]) > 1e-3, name
    # the drag columns are the drag force per unit coefficient: Σ coefficient × column = D q̇
    drag = Y[:, names.index("C_d")] * 0.82 + Y[:, names.index("C_ax")] * 0.3
    np.testing.assert_allclose(drag, arr(wet.D(q, dq)) @ dq, rtol=1e-12, atol=1e-14)


def hand_theta(cfg):
    """Θ of a config by hand from the geometry (A = πr², Iy = Iz = πr⁴/4, Ix = 2Iy).

    Independent of theta_layout and cross_section_matrices.

    Added mass ρ_f diag(0, Iy, Iz, 0, A, A) when enabled; w = (ρ − ρ_f) A.
    """
    rod, env = cfg.rod, cfg.environment
    r, rho, E, nu = rod.radius, rod.density, rod.youngs_modulus, rod.poisson_ratio
    mu = rod.shear_viscosity
    A, I = np.pi * r**2, np.pi * r**4 / 4
    G = E / (2 * (1 + nu))
    rf = env.fluid_density if env.added_mass else 0.0
    inertia = [rho * 2 * I, (rho + rf) * I, (rho + rf) * I, rho * A, (rho + rf) * A, (rho + rf) * A]
    stiffness = [G * 2 * I, E * I, E * I, E * A, G * A, G * A]
    viscosity = [mu * 2 * I, 3 * mu * I, 3 * mu * I, 3 * mu * A, mu * A, mu * A]
    weight = (rho - env.fluid_density) * A
    per_section = inertia + stiffness + viscosity + [weight]
    tail = [env.drag_coefficient, env.axial_drag_coefficient]
    return np.array(per_section * rod.sections + tail)


def test_theta_enters_where_its_name_says(wet):
    # Y of the nominal model times Θ of a physically different rod (density ×2, E ×1.5,
    # viscosity ×0.5, drag ×2) = the dynamics of a model built from that rod's config
    np.testing.assert_allclose(hand_theta(wet.config), wet.theta_nominal, rtol=1e-14)
    cfg2 = pcs_sym.octopus_arm(
        rod={"sections": 2, "density": 4000.0, "youngs_modulus": 165e3, "shear_viscosity": 1.5e3},
        environment={
            "fluid_density": RHO_F,
            "added_mass": True,
            "drag_coefficient": 1.64,
            "axial_drag_coefficient": 0.3,
        },
    )
    other = pcs_sym.build_model(cfg2)
    theta2 = hand_theta(cfg2)
    names = wet.theta_names
    # spot-check by name: the doubled density doubles ρA_x (no added mass along the axis)
    i = names.index("s2.rho_A_x")
    assert theta2[i] == pytest.approx(2 * wet.theta_nominal[i], rel=1e-14)
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = rng.uniform(-1, 1, wet.n)
        dq, ddq = rng.uniform(-2, 2, wet.n), rng.uniform(-20, 20, wet.n)
        tau2 = tau_of(other, q, dq, ddq)
        Y = arr(wet.Y(q, dq, ddq))
        assert np.linalg.norm(Y @ theta2 - tau2) <= 1e-10 * np.linalg.norm(tau2)
        # and it is a different torque from the nominal one (the check can fail)
        assert np.linalg.norm(Y @ wet.theta_nominal - tau2) > 1e-2 * np.linalg.norm(tau2)


@pytest.mark.parametrize("name", ["planar2", "wet"])
def test_slotine_li_regressor(name, request):
    model = request.getfixturevalue(name)
    Yr = regressor.slotine_li_regressor(model)
    assert regressor.slotine_li_regressor(model) is Yr  # cached on the model
    rng = np.random.default_rng(6)
    q, dq, dq_r = rng.uniform(-1, 1, (3, model.n))
    ddq_r = rng.uniform(-10, 10, model.n)
    theta = model.theta_nominal
    expected = (
        arr(model.M(q)) @ ddq_r
        + arr(model.C(q, dq)) @ dq_r
        + arr(model.D(q, dq)) @ dq_r
        + model.K_matrix @ q
        + model.V_matrix @ dq_r
        - arr(model.G(q)).ravel()
    )
    got = arr(Yr(q, dq, dq_r, ddq_r)) @ theta
    assert np.linalg.norm(got - expected) <= 1e-10 * np.linalg.norm(expected)
    # with q̇_r = q̇, q̈_r = q̈ it is the regressor Y
    np.testing.assert_allclose(arr(Yr(q, dq, dq, ddq_r)), arr(model.Y(q, dq, ddq_r)), atol=1e-12)


def out_of_plane(names):
    """Parameters a planar (kz, ex, ey) motion cannot see: ωx = ωy = v_z = 0 everywhere."""
    hidden = ("rho_Ix", "rho_Iy", "rho_A_z", "G_Ix", "E_Iy", "G_A_z", "mu_Ix", "mu_3Iy", "mu_A_z")
    return [n for n in names if n.split(".")[-1] in hidden]


def test_base_parameters_rank(arm, planar2, rod1, wet):
    # in air the drag coefficients do nothing; everything else is identifiable on its own
    bp = identification.base_parameters(arm)
    assert bp.rank == 4 * 19 and bp.unidentifiable == ["C_d", "C_ax"]
    assert identification.base_parameters(rod1).rank == 19
    bp = identification.base_parameters(wet)
    assert bp.rank == 2 * 19 + 2 and bp.unidentifiable == []
    bp = identification.base_parameters(planar2)
    assert bp.unidentifiable == out_of_plane(planar2.theta_names) + ["C_d", "C_ax"]
    assert bp.rank == 2 * 10
    assert bp.condition < 1e4


def test_base_parameters_of_dependent_columns():
    # columns: a, b = 2a + c, c, d = 0, e: b is a combination, d never acts
    rng = np.random.default_rng(7)
    a, c, e = rng.normal(size=(3, 40))
    A = np.column_stack([a, 2 * a + c, c, np.zeros(40), e])
    bp = identification.base_parameters_from_matrix(A, ["a", "b", "c", "d", "e"])
    assert bp.rank == 3
    assert bp.unidentifiable == ["a", "b", "c", "d"] and list(bp.identifiable) == [0, 0, 0, 0, 1]
    theta = rng.normal(size=5)
    # the base parameters reproduce A θ exactly with the independent columns only
    np.testing.assert_allclose(A[:, bp.independent] @ bp.values(theta), A @ theta, atol=1e-12)
    assert any("+" in name for name in bp.names)
    with pytest.raises(ValueError, match="expected shape"):
        identification.base_parameters_from_matrix(A, ["a", "b"])
