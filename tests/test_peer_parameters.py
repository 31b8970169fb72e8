"""Parameters as peers give them (issue 25): shear modulus, generalized and Rayleigh damping.

Every reference is derived by hand here: D = ℓ diag(d) on the active strains, the modal
mass ρAℓ⁵/20 + ρIℓ³/3 of a one-DoF bending rod, ζ = (α/ω + βω)/2 of Rayleigh damping.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import pcs_sym
from pcs_sym.config import config_from_dict
from pcs_sym.errors import ConfigError
from pcs_sym.modal import linearize, natural_modes

ROOT = Path(__file__).resolve().parents[1]
D6 = [0.03, 0.04, 0.05, 7.0, 11.0, 13.0]  # d_kx … d_ez (N m² s, N s)
PLANAR = [2, 3, 4]  # kz, ex, ey in STRAIN_NAMES order
OLDER_EXAMPLES = [p for p in ROOT.glob("examples/*.toml") if not p.stem.startswith("soromox")]


def _rod(**rod):
    base = {"gravity": [0, 0, 0]}
    return config_from_dict({"rod": rod, "environment": base, "loads": [], "actuators": []})


def _error(rod):
    with pytest.raises(ConfigError) as exc:
        config_from_dict({"rod": rod})
    return str(exc.value)


# ---------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "rod,needle",
    [
        ({"shear_modulus": 4e4, "poisson_ratio": 0.3}, "rod: give shear_modulus or poisson_ratio"),
        ({"shear_modulus": -1.0}, "rod.shear_modulus: expected a positive number (Pa)"),
        ({"shear_modulus": 0.0}, "rod.shear_modulus: expected a positive number (Pa)"),
        ({"shear_modulus": float("nan")}, "rod.shear_modulus: expected a finite positive"),
        ({"shear_modulus": "1e5"}, "rod.shear_modulus: expected a positive number"),
        ({"poisson_ratio": 0.51}, "rod.poisson_ratio: expected a number in (-1, 0.5]"),
        ({"damping": [1.0, 2.0]}, "rod.damping: expected 6 non-negative numbers"),
        ({"damping": [0, 0, 0, -1, 0, 0]}, "rod.damping[3]: expected a non-negative number"),
        ({"damping": [0, 0, float("nan"), 0, 0, 0]}, "rod.damping[2]: expected a finite"),
        ({"damping": [[0] * 6] * 3}, "rod.damping: expected one damping per section (4), got 3"),
        (
            {"damping": [[0] * 6, [0] * 5, [0] * 6, [0] * 6]},
            "rod.damping[1]: expected 6 non-negative numbers",
        ),
        ({"rayleigh": {"alpha": -1.0}}, "rod.rayleigh.alpha: expected a non-negative number"),
        ({"rayleigh": {"beta": float("inf")}}, "rod.rayleigh.beta: expected a finite"),
        ({"rayleigh": {"gamma": 1.0}}, "rod.rayleigh.gamma: unknown key"),
        ({"rayleigh": 0.1}, "rod.rayleigh: expected a table { alpha = 1/s, beta = s }"),
        (
            {
                "segments": [
                    {"length": 0.4, "sections": 2, "shear_modulus": 1e4, "poisson_ratio": 0.2}
                ]
            },
            "rod.segments[0]: give shear_modulus or poisson_ratio, not both",
        ),
        (
            {"segments": [{"length": 0.4, "sections": 2, "damping": [[0] * 6] * 3}]},
            "rod.segments[0].damping: expected one damping per section (2), got 3",
        ),
    ],
)
def test_bad_peer_parameters_are_one_line_config_errors(rod, needle):
    message = _error(rod)
    assert needle in message and "\n" not in message


def test_existing_configs_keep_their_keys_and_round_trip_with_the_new_ones():
    """Defaults add no key to ``to_dict`` (so config hashes of older configs are unchanged)."""
    for cfg in (pcs_sym.octopus_arm(), *map(pcs_sym.load_config, OLDER_EXAMPLES)):
        rod = cfg.to_dict()["rod"]
        assert not {"damping", "rayleigh", "shear_modulus"} & set(rod)
        assert all("damping" not in seg for seg in rod.get("segments", []))
    cfg = _rod(
        sections=2,
        shear_modulus=3.333333e5,
        youngs_modulus=1e6,
        damping=[D6, [0.0] * 6],
        rayleigh={"alpha": 0.5, "beta": 1e-3},
    )
    again = config_from_dict(cfg.to_dict())
    assert again == cfg and pcs_sym.config_hash(again) == pcs_sym.config_hash(cfg)
    assert cfg.to_dict()["rod"]["shear_modulus"] == 3.333333e5
    assert "poisson_ratio" not in cfg.to_dict()["rod"]


# ---------------------------------------------------------------- shear modulus


def test_shear_modulus_e_over_3_is_incompressible_and_sets_sigma():
    """G = E/3 (ν = 0.5, refused before issue 25): K of one section = ℓ diag(G J, E I, E I,
    E A, G A, G A) with J = π r⁴/2, I = π r⁴/4, A = π r²."""
    E, r, ell = 1e6, 0.03, 0.3
    cfg = _rod(section_lengths=[ell], radius=r, youngs_modulus=E, shear_modulus=E / 3)
    assert cfg.rod.poisson_ratio == pytest.approx(0.5, rel=1e-15)
    assert config_from_dict({"rod": {"poisson_ratio": 0.5}}).rod.poisson_ratio == 0.5
    G, A, I = E / 3, math.pi * r**2, math.pi * r**4 / 4  # noqa: E741
    K = pcs_sym.build_model(cfg).K_matrix
    expected = ell * np.diag([G * 2 * I, E * I, E * I, E * A, G * A, G * A])
    np.testing.assert_allclose(K, expected, rtol=1e-13)


def test_segment_inherits_the_rods_shear_modulus_not_its_poisson_ratio():
    """A segment with its own E keeps the rod's G (its ν = E_seg/(2G) − 1)."""
    r, ell, G = 0.03, 0.2, 4e4
    cfg = _rod(
        radius=r,
        shear_modulus=G,
        segments=[
            {"length": ell, "sections": 1, "youngs_modulus": 1e5},
            {"length": ell, "sections": 1, "youngs_modulus": 3e5},
            {"length": ell, "sections": 1, "poisson_ratio": 0.25, "youngs_modulus": 2e5},
        ],
    )
    K = np.diag(pcs_sym.build_model(cfg).K_matrix)
    A = math.pi * r**2
    G_ey = [K[6 * i + 4] / (ell * A) for i in range(3)]
    np.testing.assert_allclose(G_ey, [G, G, 2e5 / 2.5], rtol=1e-13)


# ---------------------------------------------------------------- generalized damping


def test_one_section_damping_is_length_times_diag_d_on_the_active_strains():
    ell = 0.25
    cfg = _rod(section_lengths=[ell], strain_modes="planar", shear_viscosity=0.0, damping=D6)
    V = pcs_sym.build_model(cfg).V_matrix
    np.testing.assert_allclose(V, ell * np.diag(np.array(D6)[PLANAR]), rtol=1e-14, atol=0)


def test_damping_adds_to_the_kelvin_voigt_viscosity():
    """Υ = μ diag(J, 3I, 3I, 3A, A, A) + diag(d), both on the same diagonal."""
    ell, r, mu = 0.25, 0.05, 40.0
    cfg = _rod(section_lengths=[ell], radius=r, shear_viscosity=mu, damping=D6)
    A, I = math.pi * r**2, math.pi * r**4 / 4  # noqa: E741
    kv = mu * np.array([2 * I, 3 * I, 3 * I, 3 * A, A, A])
    V = pcs_sym.build_model(cfg).V_matrix
    np.testing.assert_allclose(V, ell * np.diag(kv + np.array(D6)), rtol=1e-13, atol=0)


def test_damping_per_section_and_per_segment_is_block_diagonal():
    d2 = [0.0, 0.0, 0.2, 30.0, 50.0, 0.0]
    cfg = _rod(section_lengths=[0.1, 0.3], strain_modes="planar", shear_viscosity=0.0,
               damping=[D6, d2])  # fmt: skip
    V = pcs_sym.build_model(cfg).V_matrix
    blocks = [0.1 * np.array(D6)[PLANAR], 0.3 * np.array(d2)[PLANAR]]
    np.testing.assert_allclose(V, np.diag(np.concatenate(blocks)), rtol=1e-14, atol=0)
    seg = _rod(
        strain_modes="planar",
        shear_viscosity=0.0,
        segments=[
            {"length": 0.2, "sections": 2, "damping": D6},
            {"length": 0.3, "sections": 1},
        ],
    )
    V = pcs_sym.build_model(seg).V_matrix
    diag = np.concatenate([0.1 * np.array(D6)[PLANAR]] * 2 + [np.zeros(3)])
    np.testing.assert_allclose(V, np.diag(diag), rtol=1e-14, atol=0)


def test_variable_basis_damping_is_the_gram_matrix_of_d():
    """Legendre degree 2 on a tapered rod with μ > 0: the damping adds exactly
    ℓ ∫₀¹ (BΦ)ᵀ diag(d) (BΦ) ds (24-point Gauss here, independent of the model's rule)."""
    ell = 0.3
    common = {
        "section_lengths": [ell],
        "radius": [0.05, 0.02],
        "shear_viscosity": 30.0,
        "strain_basis": {"kind": "legendre", "degree": 2},
        "strain_modes": "planar",
    }
    without = pcs_sym.build_model(_rod(**common))
    model = pcs_sym.build_model(_rod(damping=D6, **common))
    x, w = np.polynomial.legendre.leggauss(24)
    s, w = 0.5 * (x + 1.0), 0.5 * w
    poly, modes = model.model.basis.polynomial, PLANAR
    gram = sum(
        wk * poly.strain_matrix(sk, modes).T @ np.diag(D6) @ poly.strain_matrix(sk, modes)
        for sk, wk in zip(s, w, strict=True)
    )
    np.testing.assert_allclose(model.V_matrix - without.V_matrix, ell * gram, rtol=1e-10,
                               atol=1e-12 * np.abs(ell * gram).max())  # fmt: skip


def test_one_dof_bending_decay_rate_matches_the_modal_damping_ratio():
    """Only κ_z on one section, no gravity: m = ρAℓ⁵/20 + ρIℓ³/3 (y = κX²/2, θ = κX),
    k = EIℓ, c = d_kz ℓ; the linearization's eigenvalues are −ζω ± iω√(1 − ζ²)."""
    E, rho, r, ell, d = 2e5, 1100.0, 0.02, 0.3, 0.001
    cfg = _rod(section_lengths=[ell], radius=r, youngs_modulus=E, density=rho,
               shear_viscosity=0.0, strain_modes=["kz"], damping=[0, 0, d, 0, 0, 0])  # fmt: skip
    A, I = math.pi * r**2, math.pi * r**4 / 4  # noqa: E741
    m, k, c = rho * A * ell**5 / 20 + rho * I * ell**3 / 3, E * I * ell, d * ell
    omega, zeta = math.sqrt(k / m), c / (2 * math.sqrt(k * m))
    assert 0.05 < zeta < 0.5  # a visibly damped, underdamped oscillation
    lam = np.linalg.eigvals(linearize(pcs_sym.build_model(cfg), np.zeros(1))[0])
    expected = -zeta * omega + 1j * omega * math.sqrt(1 - zeta**2)
    lam_up = lam[np.argmax(lam.imag)]
    assert lam_up.real == pytest.approx(expected.real, rel=1e-10)
    assert lam_up.imag == pytest.approx(expected.imag, rel=1e-10)


# ---------------------------------------------------------------- Rayleigh damping


def test_rayleigh_damping_gives_each_mode_zeta_alpha_over_omega_plus_beta_omega():
    """α M + β K is proportional damping: mode k (ω_k from ``natural_modes``) has the
    eigenvalues of λ² + (α + β ω_k²) λ + ω_k² = 0, i.e. ζ_k = (α/ω_k + β ω_k)/2."""
    alpha, beta = 1.0, 2.5e-2
    common = {"sections": 2, "length": 0.4, "strain_modes": "planar", "shear_viscosity": 0.0}
    plain = pcs_sym.build_model(_rod(**common))
    damped = pcs_sym.build_model(_rod(rayleigh={"alpha": alpha, "beta": beta}, **common))
    q0 = np.zeros(plain.n)
    omega = 2 * np.pi * natural_modes(plain, q0).frequencies_hz
    zeta = (alpha / omega + beta * omega) / 2
    assert zeta.min() < 0.2 and zeta.max() > 1.0  # light and overdamped modes both checked
    expected = np.concatenate(
        [np.roots([1.0, 2 * z * w, w * w]) for z, w in zip(zeta, omega, strict=True)]
    )
    lam = np.linalg.eigvals(linearize(damped, q0)[0])
    for e in expected:
        assert np.min(np.abs(lam - e)) <= 1e-7 * abs(e), (e, lam)


def test_regressor_and_id_hold_with_damping_and_rayleigh(rng):
    """Y Θ = id + F and id(q, q̇, fd(q, q̇, u)) = B u with d, G, α and β all given; d and β K
    sit in Θ's viscosity entries, α M q̇ in the inertia columns at q̈ + α q̇."""
    common = {
        "section_lengths": [0.2, 0.3],
        "shear_modulus": 4e4,
        "damping": [D6, [0.1, 0.0, 0.2, 0.0, 3.0, 1.0]],
    }
    alpha, beta = 0.8, 5e-3
    model = pcs_sym.build_model(_rod(rayleigh={"alpha": alpha, "beta": beta}, **common))
    beta_only = pcs_sym.build_model(_rod(rayleigh={"alpha": 0.0, "beta": beta}, **common))
    plain = pcs_sym.build_model(_rod(section_lengths=[0.2, 0.3], shear_modulus=4e4))
    d = np.concatenate([0.2 * np.array(D6), 0.3 * np.array([0.1, 0, 0.2, 0, 3, 1])])
    np.testing.assert_allclose(
        model.V_matrix, plain.V_matrix + beta * plain.K_matrix + np.diag(d), rtol=1e-13
    )
    for _ in range(3):
        q, dq, ddq = (0.2 * rng.standard_normal(model.n) for _ in range(3))
        tau = np.asarray(model.id(q, dq, ddq)).ravel() + np.asarray(model.F(q)).ravel()
        Y = np.asarray(model.Y(q, dq, ddq))
        np.testing.assert_allclose(Y @ model.theta_nominal, tau, rtol=1e-11, atol=1e-11)
        M = np.asarray(model.M(q))
        extra = np.asarray(model.id(q, dq, ddq)).ravel()
        extra = extra - np.asarray(beta_only.id(q, dq, ddq)).ravel()
        np.testing.assert_allclose(extra, alpha * M @ dq, rtol=1e-10, atol=1e-12)
        acc = np.asarray(model.fd(q, dq, np.zeros(0))).ravel()
        acc_b = np.asarray(beta_only.fd(q, dq, np.zeros(0))).ravel()
        np.testing.assert_allclose(acc, acc_b - alpha * dq, rtol=1e-10, atol=1e-10)


# ---------------------------------------------------------------- SoRoMoX planar case


def test_soromox_planar_pcs_parameters_are_expressible():
    """examples/soromox_planar_pcs.toml: D_i = 10⁻² diag(2, 10³, 10³) ℓ_i on (κ, σ_ax, σ_sh)
    = (kz, ex, ey), G = 3.333333e5 Pa with E = 1 MPa, r = 3 cm, ℓ = 0.3 m."""
    cfg = pcs_sym.load_config(ROOT / "examples" / "soromox_planar_pcs.toml")
    model = pcs_sym.build_model(cfg)
    ell, r = 0.3, 0.03
    D_i = 1e-2 * np.diag([2.0, 1e3, 1e3]) * ell
    np.testing.assert_allclose(model.V_matrix, np.kron(np.eye(2), D_i), rtol=1e-14, atol=0)
    K = np.diag(model.K_matrix)
    A, I = math.pi * r**2, math.pi * r**4 / 4  # noqa: E741
    np.testing.assert_allclose(K[:3], ell * np.array([1e6 * I, 1e6 * A, 3.333333e5 * A]),
                               rtol=1e-13)  # fmt: skip
    assert cfg.rod.mass == pytest.approx(1000 * A * 0.6, rel=1e-14)


@pytest.mark.parametrize("jacobian", ["sweep", "adjoint"])
def test_generated_functions_carry_rayleigh_alpha(jacobian, rng):
    """codegen's fd, id, jac_fd, jac_id (before compiling) with α M q̇: equal to the model's
    fd and id, and their Jacobians to central differences of them."""
    from pcs_sym.codegen import BuildOptions, library_functions

    cfg = _rod(sections=1, length=0.3, strain_modes="planar", rayleigh={"alpha": 2.0})
    model = pcs_sym.build_model(cfg)
    lib = library_functions(model, BuildOptions(jacobian=jacobian))
    n, u = model.n, np.zeros(0)
    q, dq, ddq = (0.3 * rng.standard_normal(n) for _ in range(3))
    acc = np.asarray(model.fd(q, dq, u)).ravel()
    np.testing.assert_allclose(np.asarray(lib["fd"](q, dq, u)).ravel(), acc, rtol=1e-10)
    tau = np.asarray(model.id(q, dq, ddq)).ravel()
    np.testing.assert_allclose(np.asarray(lib["id"](q, dq, ddq)).ravel(), tau, rtol=1e-10)
    h, eye = 1e-6, np.eye(n)

    def fd(v):
        return np.asarray(model.fd(q, v, u)).ravel()

    def id_(v):
        return np.asarray(model.id(q, v, ddq)).ravel()

    fd_dq = np.column_stack([(fd(dq + h * e) - fd(dq - h * e)) / (2 * h) for e in eye])
    jac = lib["jac_fd"](q, dq, u, acc)
    np.testing.assert_allclose(np.asarray(jac[1]), fd_dq, rtol=1e-6, atol=1e-6 * abs(fd_dq).max())
    if jacobian == "sweep":
        id_dq = np.column_stack([(id_(dq + h * e) - id_(dq - h * e)) / (2 * h) for e in eye])
        jac_id = lib["jac_id"](q, dq, ddq, tau)
        np.testing.assert_allclose(np.asarray(jac_id[1]), id_dq, rtol=1e-6,
                                   atol=1e-6 * abs(id_dq).max())  # fmt: skip


def test_energy_balance_and_slotine_li_hold_with_rayleigh_and_damping():
    """dE/dt = q̇ᵀ (B u − V q̇ − D q̇) − α q̇ᵀ M q̇ (AD of the energy against the power terms)
    and Y_r Θ = M (q̈_r + α q̇_r) + C̄ q̇_r + D q̇_r + K q + V q̇_r − G, on random states."""
    from pcs_sym.properties import check_properties

    cfg = _rod(sections=2, length=0.4, strain_modes="planar", damping=[0.01, 0, 0.01, 3, 3, 0],
               rayleigh={"alpha": 2.0, "beta": 1e-3})  # fmt: skip
    report = check_properties(pcs_sym.build_model(cfg), samples=4, equilibrium=False)
    assert report.energy_balance < 1e-12
    assert report.slotine_li_residual < 1e-12 and report.regressor_residual < 1e-12


# ---------------------------------------------------------------- routed cables


def _routed(routing, **rod):
    data = {
        "rod": {"shear_viscosity": 0.0, **rod},
        "environment": {"gravity": [0, 0, 0]},
        "loads": [],
        "actuators": [{"kind": "cable", "routing": routing}],
    }
    return pcs_sym.build_model(config_from_dict(data))


def test_routed_cable_column_on_a_straight_rod_by_hand():
    """d_y = a + bX on [0, ℓ]: t = (1, b, 0)/√(1 + b²), so B = −ℓ_c' has kz entry
    (aℓ + bℓ²/2)/√(1 + b²), ex −ℓ/√(1 + b²), ey −bℓ/√(1 + b²) (a cable pulls)."""
    ell, a, b = 0.4, 0.02, -0.03
    model = _routed([[0.0, a, 0.0], [ell, a + b * ell, 0.0]], section_lengths=[ell],
                    strain_modes="planar")  # fmt: skip
    col = np.asarray(model.B(np.zeros(3))).ravel()
    root = math.sqrt(1 + b * b)
    expected = [(a * ell + b * ell**2 / 2) / root, -ell / root, -b * ell / root]
    np.testing.assert_allclose(col, expected, rtol=1e-13)


def _hat(xi):
    k, nu = xi[:3], xi[3:]
    hat = np.zeros((4, 4))
    hat[:3, :3] = [[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]]
    hat[:3, 3] = nu
    return hat


def _cable_length(xi, routing, points=3001):
    """Length of the polyline p(X) + R(X) d(X): g(X) = exp(X ξ̂) for a constant strain ξ, or
    for a strain ξ(X) (a callable) g(X_j+1) = g(X_j) exp(ΔX ξ̂(midpoint)) (second order)."""
    from scipy.linalg import expm

    X = np.linspace(0.0, routing[-1][0], points)
    pts = np.array(routing)
    d = np.column_stack([np.zeros(points), *(np.interp(X, pts[:, 0], pts[:, c]) for c in (1, 2))])
    h = X[1] - X[0]
    steps = (
        expm(h * np.array([_hat(xi(x)) for x in X[:-1] + h / 2]))  # batched
        if callable(xi)
        else [expm(h * _hat(xi))] * (points - 1)
    )
    g, path = np.eye(4), []
    for j, dj in enumerate(d):
        path.append(g[:3, 3] + g[:3, :3] @ dj)
        if j < points - 1:
            g = g @ steps[j]
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def test_routed_cable_column_is_minus_the_gradient_of_the_cable_length(rng):
    """At a curved, twisted, sheared state: B = −∂ℓ_c/∂q with ℓ_c the length of the cable's
    path from the exponential of the constant strain (central differences), 3 routing pieces."""
    ell = 0.3
    routing = [[0.0, 0.01, 0.0], [0.1, 0.004, 0.006], [0.22, -0.003, 0.008], [ell, 0.0, 0.012]]
    model = _routed(routing, section_lengths=[ell])
    q = np.array([0.8, -1.1, 1.5, 0.05, -0.04, 0.03])
    col = np.asarray(model.B(q)).ravel()
    rest = np.array([0, 0, 0, 1, 0, 0], dtype=float)
    h = 1e-5
    grad = np.array(
        [
            (_cable_length(rest + q + h * e, routing) - _cable_length(rest + q - h * e, routing))
            / (2 * h)
            for e in np.eye(6)
        ]
    )
    np.testing.assert_allclose(col, -grad, rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize(
    "cable,needle",
    [
        ({"routing": [[0.0, 0.01, 0.0]]}, "actuators[0].routing: expected an array of"),
        ({"routing": [[0.1, 0.01, 0.0], [0.5, 0.0, 0.0]]}, "(the first X = 0)"),
        ({"routing": [[0.0, 0.01, 0.0], [0.0, 0.0, 0.0]]}, "(the first X = 0)"),
        ({"routing": [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]]}, "a non-zero offset at some point"),
        ({"routing": [[0.0, 0.01], [0.5, 0.0, 0.0]]}, "actuators[0].routing[0]: expected [X,"),
        ({"routing": [[0.0, 0.01, 0.0], [0.9, 0.0, 0.0]]}, "routing[-1][0]: expected an end X"),
        ({"routing": [[0.0, 0.01, 0.0], [0.5, 0.0, 0.0]], "until": 0.5}, ".until: not used"),
        ({"routing": [[0.0, 0.01, 0.0], [0.5, 0.0, 0.0]], "offset": [0, 1, 0]}, ".offset: not"),
        ({"routing": [[0.0, 0.01, float("nan")], [0.5, 0, 0]]}, "routing[0][2]: expected a finite"),
    ],
)
def test_bad_routing_is_a_one_line_config_error(cable, needle):
    with pytest.raises(ConfigError) as exc:
        config_from_dict({"rod": {"length": 0.8}, "actuators": [{"kind": "cable", **cable}]})
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_routed_cable_round_trips_and_a_constant_routing_is_a_constant_offset():
    routing = [[0.0, 0.0, 0.02], [0.5, 0.0, 0.02]]
    data = {"rod": {"section_lengths": [0.2, 0.3]}, "loads": []}
    cfg = config_from_dict({**data, "actuators": [{"kind": "cable", "routing": routing}]})
    assert config_from_dict(cfg.to_dict()) == cfg
    plain = config_from_dict({**data, "actuators": [{"kind": "cable", "offset": [0, 0, 0.02]}]})
    q = 0.3 * np.arange(12) / 12
    B1 = np.asarray(pcs_sym.build_model(cfg).B(q))
    B2 = np.asarray(pcs_sym.build_model(plain).B(q))
    np.testing.assert_allclose(B1, B2, rtol=1e-13, atol=1e-15)


def test_soromox_spatial_pcs_parameters_are_expressible():
    """examples/soromox_spatial_pcs.toml: D_i = 10⁻² diag(2, 2, 2, 10³, 10³, 10³) ℓ_i, the
    base quaternion (w, x, y, z) = (0.5, 0.5, −0.5, 0.5) as a rotation taking body x to world z."""
    cfg = pcs_sym.load_config(ROOT / "examples" / "soromox_spatial_pcs.toml")
    model = pcs_sym.build_model(cfg)
    D_i = 1e-2 * np.diag([2.0, 2.0, 2.0, 1e3, 1e3, 1e3]) * 0.3
    np.testing.assert_allclose(model.V_matrix, np.kron(np.eye(2), D_i), rtol=1e-14, atol=0)
    np.testing.assert_allclose(
        cfg.base.rotation, _quaternion_matrix(0.5, 0.5, -0.5, 0.5), atol=1e-15
    )


def _quaternion_matrix(w, x, y, z):
    """The rotation matrix of a unit quaternion (Hamilton, scalar first), by hand."""
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _soromox_euler(phi, theta, psi):
    """SoRoMoX's base rotation before its quaternion poses (mid-2026):
    R_z(ψ) R_x(θ) R_z(φ), multiplied in this order in floating point as SoRoMoX did."""

    def rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    c, s = math.cos(theta), math.sin(theta)
    return rz(psi) @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]]) @ rz(phi)


def test_soromox_base_poses_follow_one_rule():
    """docs/validation.md, Frames: [base] rotation is the matrix of the base quaternion the
    published run was made with (the spatial and complex scripts' (½, ½, −½, ½); for the
    tendon rod R_y(−90°) = (√½, 0, −√½, 0), SoRoMoX's old pose (π/2, π/2, −π/2), where the
    script's quaternion is the old default pose (π/2, π/2, 0)); the tendons' offsets are the
    script's material-frame intercept rows."""
    h = math.sqrt(0.5)
    quaternions = {"spatial_pcs": (0.5, 0.5, -0.5, 0.5), "complex_gvs": (0.5, 0.5, -0.5, 0.5),
                   "tendon_gvs": (h, 0.0, -h, 0.0)}  # fmt: skip
    rotation = {}
    for case, q in quaternions.items():
        cfg = pcs_sym.load_config(ROOT / "examples" / f"soromox_{case}.toml")
        rotation[case] = np.asarray(cfg.base.rotation)
        np.testing.assert_allclose(rotation[case], _quaternion_matrix(*q), atol=1e-15)
        np.testing.assert_allclose(rotation[case][:, 0], [0, 0, 1], atol=1e-15)  # the rod up z
    half = math.pi / 2
    np.testing.assert_allclose(
        _soromox_euler(half, half, -half), rotation["tendon_gvs"], atol=1e-15
    )
    scripts = _quaternion_matrix(0.5, 0.5, -0.5, 0.5)
    np.testing.assert_allclose(_soromox_euler(half, half, 0.0), scripts, atol=1e-15)
    # the two differ by a quarter turn about the rod's axis: body y to world +y, not to -x
    quarter_roll = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # R_x(90°)
    np.testing.assert_allclose(rotation["tendon_gvs"].T @ scripts, quarter_roll, atol=1e-15)
    cfg = pcs_sym.load_config(ROOT / "examples" / "soromox_tendon_gvs.toml")
    assert [a.offset for a in cfg.actuators] == [(0.0, 0.0, 0.02), (0.0, 0.02, 0.0)]


def test_soromox_first_rows_show_the_base_each_run_was_made_with():
    """A SoRoMoX run's first row is 0.6 R e_x as SoRoMoX computed R. The quaternion
    (½, ½, −½, ½) has exact entries: the spatial and complex runs start at exactly
    (0, 0, 0.6). The tendon run starts at 0.6 (cos π/2, −cos π/2, 1) (cos π/2 = 6.1e-17 in
    floating point): the old Euler pose's rounding, not the script's quaternion."""
    from pcs_sym.validation_suite import peer_trajectories

    for fixture in ("spatial_pcs.npz", "complex_gvs.npz"):
        assert tuple(peer_trajectories(fixture)["soromox"][1][0]) == (0.0, 0.0, 0.6)
    assert tuple(0.6 * _quaternion_matrix(0.5, 0.5, -0.5, 0.5)[:, 0]) == (0.0, 0.0, 0.6)
    first = peer_trajectories("tendon_gvs.npz")["soromox"][1][0]
    half = math.pi / 2
    np.testing.assert_allclose(
        first, 0.6 * _soromox_euler(half, half, -half)[:, 0], rtol=1e-12, atol=0
    )
    assert first[0] > 0.0 > first[1]  # not the old default pose (π/2, π/2, 0): (+, +)
    assert np.all(_soromox_euler(half, half, 0.0)[:2, 0] > 0.0)


def test_routed_cable_on_a_variable_strain_section(rng):
    """Legendre degree 1 (ξ linear along the section): B = −∂ℓ_c/∂q against the length of the
    path integrated from ξ(X) = ξ* + BΦ(X/ℓ) q; a constant routing gives the offset's column."""
    ell = 0.3
    basis = {"strain_basis": {"kind": "legendre", "degree": 1}, "section_lengths": [ell]}
    routing = [[0.0, 0.012, 0.0], [0.17, 0.004, 0.007], [ell, -0.002, 0.01]]
    model = _routed(routing, **basis)
    poly, modes = model.model.basis.polynomial, list(range(6))
    q = 0.3 * rng.standard_normal(model.n)
    rest = np.array([0, 0, 0, 1, 0, 0], dtype=float)

    def length(qq):
        xi = lambda x: rest + poly.strain_matrix(x / ell, modes) @ qq  # noqa: E731
        return _cable_length(xi, routing, points=1501)

    h = 1e-5
    grad = [(length(q + h * e) - length(q - h * e)) / (2 * h) for e in np.eye(model.n)]
    col = np.asarray(model.B(q)).ravel()
    np.testing.assert_allclose(col, -np.array(grad), rtol=1e-5, atol=2e-8)
    flat = _routed([[0.0, 0.0, 0.02], [ell, 0.0, 0.02]], **basis)
    data = {"rod": {"shear_viscosity": 0.0, **basis}, "loads": []}
    plain = config_from_dict({**data, "actuators": [{"kind": "cable", "offset": [0, 0, 0.02]}]})
    B_plain = np.asarray(pcs_sym.build_model(plain).B(q))
    np.testing.assert_allclose(np.asarray(flat.B(q)), B_plain, rtol=1e-12, atol=1e-15)


def test_a_roll_about_the_axis_leaves_the_complex_rods_tip_path_unchanged():
    """docs/validation.md, Frames: SoRoSim's R_y(−90°) and SoRoMoX's quaternion (½, ½, −½, ½)
    differ by a quarter turn about the rod's axis, immaterial for an isotropic section whose
    basis treats κ_y and κ_z alike under gravity alone: the same tip path over 0.5 s."""
    import dataclasses

    from pcs_sym.simulate import simulate

    cfg = pcs_sym.load_config(ROOT / "examples" / "soromox_complex_gvs.toml")
    rolled = ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0))  # R_y(−90°)
    tips = []
    for c in (cfg, dataclasses.replace(cfg, base=dataclasses.replace(cfg.base, rotation=rolled))):
        traj = simulate(pcs_sym.build_model(c), 0.5, method="cvodes", rtol=1e-9, atol=1e-11)
        tips.append(np.asarray(traj.tip_position))
    assert np.linalg.norm(tips[0][-1] - [0, 0, 0.6]) > 0.01  # the rod has moved
    np.testing.assert_allclose(tips[1], tips[0], rtol=0, atol=1e-9)
