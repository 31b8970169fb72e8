"""Rods as users build them, through the model: tapered, hollow and rectangular sections,
segments of different materials, pre-curved rods (issue 12).

References are written here, independently of the model: Timoshenko's cantilever by the
unit-load method, δ = ∫ P (L − X)² / (E I(X)) dX + ∫ P / (G A(X)) dX (scipy ``quad``;
P L³/(3EI) + P L/(GA) for a uniform rod), the exact arc and helix of a constant rest strain
(``scipy.linalg.expm``), and the shooting solution of the loaded pre-curved planar rod of
``tests/test_rods_statics.py``. Structural identities (M SPD, skew Ṁ − 2C̄, Y Θ = τ, the
energy balance) on a tapered, a pre-curved and a two-material rod.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import expm

import pcs_sym
from pcs_sym.config import config_from_dict, config_hash
from pcs_sym.errors import ConfigError
from pcs_sym.geometry import Circle, Rectangle, Section, Taper, shear_modulus
from pcs_sym.statics import solve_statics

from .test_rods_statics import precurved_reference

E, NU, L = 1.0e6, 0.45, 0.5


def rod_config(rod: dict, **env) -> pcs_sym.RobotConfig:
    """A planar cantilever along base x (identity base), no gravity, no loads or inputs."""
    base = {
        "youngs_modulus": E,
        "poisson_ratio": NU,
        "density": 1000.0,
        "shear_viscosity": 0.0,
        "strain_modes": "planar",
        "quadrature": "gauss",
        "quadrature_points": 3,
    }
    return config_from_dict(
        {
            "name": "rod",
            "rod": base | rod,
            "base": {"rotation": np.eye(3).tolist(), "position": [0, 0, 0]},
            "environment": {"gravity": [0, 0, 0], "fluid_density": 0.0} | env,
            "loads": [],
            "actuators": [],
        }
    )


def timoshenko(section_at, P: float, E_at=lambda X: E) -> float:
    """∫ P (L − X)²/(E I_z) dX + ∫ P/(G A) dX for a tip load P along y (unit-load method)."""

    def bend(X: float) -> float:
        return P * (L - X) ** 2 / (E_at(X) * section_at(X).Iz)

    def shear(X: float) -> float:
        return P / (shear_modulus(E_at(X), NU) * section_at(X).area)

    opts = {"epsabs": 0, "epsrel": 1e-12, "points": [L / 2]}
    return quad(bend, 0, L, **opts)[0] + quad(shear, 0, L, **opts)[0]


def tip_deflection(cfg: pcs_sym.RobotConfig, P: float) -> float:
    model = pcs_sym.build_model(cfg)
    st = solve_statics(model, tip_force=[0.0, P, 0.0])
    assert st.converged
    return float(st.tip_position[1])


def small_load(section_at, E_at=lambda X: E) -> float:
    """A tip force deflecting the tip by 1e-3 L (geometric nonlinearity ≈ 1e-6)."""
    return 1e-3 * L / timoshenko(section_at, 1.0, E_at)


# ----------------------------------------------------------------------------- config


def test_old_configs_keep_their_hash_and_new_keys_round_trip():
    cfg = pcs_sym.octopus_arm()
    d = cfg.to_dict()
    assert "segments" not in d["rod"] and "rest_strain" not in d["rod"]
    # the same configuration spelled with explicit defaults hashes the same
    same = config_from_dict(d | {"rod": d["rod"] | {"rest_strain": [0, 0, 0, 1, 0, 0]}})
    assert config_hash(same) == config_hash(cfg)
    seg = rod_config(
        {
            "radius": [0.03, 0.012],
            "inner_radius": 0.005,
            "segments": [
                {"length": 0.2, "sections": 2, "youngs_modulus": 4 * E},
                {"length": 0.3, "sections": 3, "rest_strain": [0, 0, 2.0, 1, 0, 0]},
            ],
        }
    )
    assert seg.rod.sections == 5 and seg.rod.length == pytest.approx(L, rel=1e-15)
    back = config_from_dict(seg.to_dict())
    assert back == seg and config_hash(back) == config_hash(seg)
    assert config_hash(seg) != config_hash(rod_config({"radius": [0.03, 0.012]}))


@pytest.mark.parametrize(
    ("rod", "message"),
    [
        ({"inner_radius": 0.03, "radius": 0.02}, "rod.inner_radius: expected a number below"),
        ({"cross_section": "rectangle", "height": 0.01}, "rod.width: missing"),
        ({"cross_section": "rectangle", "width": 0.0, "height": 0.01}, "rod.width: expected"),
        ({"cross_section": "hexagon"}, "rod.cross_section: expected one of"),
        ({"cross_section": "ellipse", "semi_axes": [0.01]}, "rod.semi_axes: expected"),
        ({"radius": [0.02, -0.01]}, "rod.radius: expected a positive number or [base, tip]"),
        ({"rest_strain": [0, 0, 1, 1]}, "rod.rest_strain: expected 6 numbers"),
        ({"sections": 2, "rest_strain": [[0] * 6] * 3}, "rod.rest_strain: expected one rest"),
        ({"shear_factor": "exact"}, "rod.shear_factor: expected one of"),
        (
            {"sections": 2, "segments": [{"length": 0.5, "sections": 2}]},
            "rod.sections: not allowed together with rod.segments",
        ),
        ({"segments": [{"length": 0.5}]}, "rod.segments[0].sections: missing"),
        ({"segments": [{"length": 0.5, "sections": 1, "color": 1}]}, "rod.segments[0].color"),
        (
            {"segments": [{"length": 0.5, "sections": 1, "youngs_modulus": -1.0}]},
            "rod.segments[0].youngs_modulus: expected a positive number",
        ),
        ({"segments": []}, "rod.segments: expected a non-empty array of tables"),
    ],
)
def test_invalid_rod_keys_are_one_line_config_errors(rod, message):
    with pytest.raises(ConfigError) as err:
        rod_config(rod)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_rod_split_into_equal_segments_is_the_same_model():
    """Two segments of the same material and section = the unsegmented rod (M, K, G, τ)."""
    one = pcs_sym.build_model(rod_config({"length": L, "sections": 4, "radius": 0.02}))
    two = pcs_sym.build_model(
        rod_config({"radius": 0.02, "segments": [{"length": L / 2, "sections": 2}] * 2})
    )
    rng = np.random.default_rng(3)
    q, dq, ddq = (rng.normal(size=one.n) * 0.3 for _ in range(3))
    for name, args in (("M", (q,)), ("K", ()), ("id", (q, dq, ddq))):
        a = np.asarray(one.function(name)(*args))
        b = np.asarray(two.function(name)(*args))
        np.testing.assert_allclose(b, a, rtol=1e-13, atol=1e-13 * np.max(np.abs(a)))


# ----------------------------------------------------------------------------- statics


def test_tapered_rod_follows_the_unit_load_integral():
    taper = Taper(Circle(0.03), Circle(0.012))

    def section_at(X: float) -> Section:
        return taper.at(X / L)

    P = small_load(section_at)
    exact = timoshenko(section_at, P)
    pcs = tip_deflection(rod_config({"length": L, "sections": 20, "radius": [0.03, 0.012]}), P)
    # docs/rods.md: PCS with 20 sections −8.3e-4 relative (O(N⁻²))
    assert abs(pcs - exact) < 2e-3 * abs(exact)
    assert pcs / exact - 1 == pytest.approx(-8.28e-4, rel=0.05)
    coarse = tip_deflection(rod_config({"length": L, "sections": 5, "radius": [0.03, 0.012]}), P)
    assert coarse / exact - 1 == pytest.approx(-1.07e-2, rel=0.05)


@pytest.mark.parametrize(
    ("rod", "section"),
    [
        ({"radius": 0.02, "inner_radius": 0.015}, Circle(0.02, 0.015)),
        ({"cross_section": "rectangle", "width": 0.03, "height": 0.01}, Rectangle(0.03, 0.01)),
        ({"cross_section": "rectangle", "width": 0.01, "height": 0.03}, Rectangle(0.01, 0.03)),
    ],
)
def test_hollow_and_rectangular_sections_bend_with_their_I_and_A(rod, section):
    EI, GA = E * section.Iz, shear_modulus(E, NU) * section.area
    P = 1e-3 * L / (L**3 / (3 * EI) + L / GA)
    exact = P * L**3 / (3 * EI) + P * L / GA
    pcs = tip_deflection(rod_config({"length": L, "sections": 20} | rod), P)
    assert abs(pcs - exact) < 2e-3 * exact


def test_two_materials_base_half_four_times_stiffer():
    section = Circle(0.02)

    def E_at(X: float) -> float:
        return 4 * E if X < L / 2 else E

    P = small_load(lambda X: section, E_at)
    exact = timoshenko(lambda X: section, P, E_at)
    cfg = rod_config(
        {
            "radius": 0.02,
            "segments": [
                {"length": L / 2, "sections": 10, "youngs_modulus": 4 * E},
                {"length": L / 2, "sections": 10},
            ],
        }
    )
    assert abs(tip_deflection(cfg, P) - exact) < 2e-3 * exact


@pytest.mark.parametrize("sections", [1, 3, 8])
@pytest.mark.parametrize(
    "rest", [[0, 0, math.pi / 2 / L, 1, 0, 0], [4.0, 0, 6.0, 1.0, 0, 0]], ids=["arc", "helix"]
)
def test_unloaded_precurved_rod_rests_on_its_exact_arc_or_helix(sections, rest):
    cfg = rod_config({"length": L, "sections": sections, "radius": 0.02, "rest_strain": rest})
    model = pcs_sym.build_model(cfg)
    st = solve_statics(model)
    assert st.converged and np.max(np.abs(st.q)) == 0.0
    xi = np.asarray(rest, dtype=float)
    twist = np.zeros((4, 4))
    twist[:3, :3] = [[0, -xi[2], xi[1]], [xi[2], 0, -xi[0]], [-xi[1], xi[0], 0]]
    twist[:3, 3] = xi[3:]
    exact = expm(L * twist)
    assert np.max(np.abs(st.tip_position - exact[:3, 3])) < 1e-9 * L
    if rest[0] == 0:  # the quarter circle of radius 2L/π ends at (R, R)
        R = 2 * L / math.pi
        assert np.max(np.abs(st.tip_position[:2] - [R, R])) < 1e-9 * L


def test_loaded_quarter_circle_matches_a_shooting_solution():
    kappa0 = math.pi / 2 / L
    section = Circle(0.02)
    F = np.array([0.0, -1.0, 0.0]) * E * section.Iz / L**2  # opens it by 0.23 L
    cfg = rod_config(
        {"length": L, "sections": 20, "radius": 0.02, "rest_strain": [0, 0, kappa0, 1, 0, 0]}
    )
    st = solve_statics(pcs_sym.build_model(cfg), tip_force=F)
    assert st.converged
    reference = precurved_reference(kappa0, F, section)
    # tests/test_rods_statics.py: PCS with 20 sections 1.9e-4 L
    assert np.linalg.norm(st.tip_position[:2] - reference) < 3e-4 * L


# ----------------------------------------------------------------------------- identities


FEATURES = {
    "tapered": {"length": L, "sections": 3, "radius": [0.03, 0.012], "inner_radius": [0, 0.005]},
    "precurved": {
        "length": L,
        "sections": 3,
        "radius": 0.02,
        "rest_strain": [[0.5, 0, 3.0, 1.0, 0, 0], [0, 0.2, -2.0, 1.1, 0, 0], [0, 0, 1, 1, 0, 0]],
    },
    "legendre": {
        "length": L,
        "sections": 2,
        "radius": [0.03, 0.02],
        "rest_strain": [0.3, 0, 1.0, 1, 0, 0],
        "strain_basis": {"kind": "legendre", "degree": 1},
    },
    "two_materials": {
        "radius": 0.02,
        "segments": [
            {"length": 0.2, "sections": 1, "youngs_modulus": 4 * E, "density": 1500.0},
            {
                "length": 0.3,
                "sections": 2,
                "cross_section": "ellipse",
                "semi_axes": [[0.02, 0.01], [0.01, 0.008]],
            },
        ],
    },
}


def feature_model(name: str, **env) -> pcs_sym.PCSModel:
    rod = FEATURES[name] | {"strain_modes": "all", "shear_viscosity": 50.0}
    env = {"gravity": [0.0, -9.81, 0.0], "fluid_density": 400.0} | env
    return pcs_sym.build_model(rod_config(rod, **env))


@pytest.fixture(scope="module", params=sorted(FEATURES))
def feature(request):
    return request.param, feature_model(request.param)


def state(n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return 0.5 * rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)


def test_mass_matrix_is_spd_and_the_skew_property_holds(feature):
    _, model = feature
    q, dq, _ = state(model.n)
    M = np.asarray(model.function("M")(q))
    np.testing.assert_allclose(M, M.T, atol=1e-14 * np.max(np.abs(M)))
    assert np.min(np.linalg.eigvalsh(M)) > 0
    h = 1e-6  # Ṁ by central differences along q̇ (independent of the model's M_dot)
    M_of = model.function("M")
    Mdot = (np.asarray(M_of(q + h * dq)) - np.asarray(M_of(q - h * dq))) / (2 * h)
    C = np.asarray(model.function("C_bar")(q, dq))
    S = Mdot - 2 * C
    assert np.max(np.abs(S + S.T)) < 1e-7 * np.max(np.abs(Mdot))


def test_regressor_times_theta_is_the_inverse_dynamics(feature):
    _, model = feature
    q, dq, ddq = state(model.n, 2)
    Y = np.asarray(model.function("Y")(q, dq, ddq))
    tau = np.asarray(model.function("id")(q, dq, ddq)).ravel()
    theta = model.model.theta.nominal
    assert np.max(np.abs(Y @ theta - tau)) < 1e-10 * np.max(np.abs(tau))


def test_energy_is_conserved_without_damping(feature):
    """dE/dt = ∇_q E · q̇ + ∇_q̇ E · q̈ = 0 with q̈ = fd (no viscosity, drag or inputs; ∇E by AD
    of the energy function, which the recursion of fd does not use)."""
    name, _ = feature
    rod = FEATURES[name] | {"strain_modes": "all", "shear_viscosity": 0.0}
    model = pcs_sym.build_model(rod_config(rod, gravity=[0.0, -9.81, 0.0]))
    q, dq, _ = state(model.n, 3)
    ddq = np.asarray(model.function("fd")(q, dq, np.zeros(model.n_u))).ravel()
    energy = model.function("energy")
    qs, dqs = ca.SX.sym("q", model.n), ca.SX.sym("dq", model.n)
    grad = ca.Function("g", [qs, dqs], [ca.gradient(energy(qs, dqs)[0], ca.vertcat(qs, dqs))])
    rate = float(np.asarray(grad(q, dq)).ravel() @ np.concatenate([dq, ddq]))
    K = np.asarray(model.function("K")())
    elastic_power = abs(float(dq @ K @ q))  # the size of the terms that cancel
    assert abs(rate) < 1e-11 * elastic_power, (rate, elastic_power)


def test_tapered_inertia_and_weight_follow_the_section():
    """M of a rigid-body motion: the mass of a tapered rod is ρ ∫ A dX (closed form)."""
    cfg = rod_config({"length": L, "sections": 2, "radius": [0.03, 0.012]}, gravity=[0, -1.0, 0])
    model = pcs_sym.build_model(cfg)
    r0, r1 = 0.03, 0.012
    mass = 1000.0 * math.pi * L * (r0**2 + r0 * r1 + r1**2) / 3
    m = model.model
    assert float(np.sum(m.w * m.weight)) == pytest.approx(mass, rel=1e-12)
    # the shear ey of section 1 at q = 0 moves X ≤ ℓ₁ along y with speed X and the rest
    # with ℓ₁ (no rotation): M_jj = ∫ ρA lever² dX, G_j = −g ∫ ρA lever dX
    j = model.basis.names.index("s1.ey")

    def rho_A(X: float) -> float:
        return 1000.0 * math.pi * (r0 + (r1 - r0) * X / L) ** 2

    def lever(X: float) -> float:
        return min(X, L / 2)

    opts = {"epsabs": 0, "epsrel": 1e-13, "points": [L / 2]}
    M_jj = quad(lambda X: rho_A(X) * lever(X) ** 2, 0, L, **opts)[0]
    G_j = -quad(lambda X: rho_A(X) * lever(X), 0, L, **opts)[0]
    M = np.asarray(model.function("M")(np.zeros(model.n)))
    G = np.asarray(model.function("G")(np.zeros(model.n))).ravel()
    assert M[j, j] == pytest.approx(M_jj, rel=1e-12)
    assert G[j] == pytest.approx(G_j, rel=1e-12)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_compiled_fd_of_a_tapered_precurved_rod_matches_the_symbolic_one(tmp_path):
    from pcs_sym.codegen import compile_model, verify

    rod = {
        "radius": [0.03, 0.012],
        "segments": [
            {"length": 0.2, "sections": 1, "youngs_modulus": 4 * E},
            {"length": 0.3, "sections": 1, "rest_strain": [0, 0, 2.0, 1, 0, 0]},
        ],
    }
    model = pcs_sym.build_model(rod_config(rod, gravity=[0.0, -9.81, 0.0]))
    cm = compile_model(model, cache=tmp_path)
    report = verify(cm, samples=2, seed=4)
    assert report["functions"]["fd"]["max_rel_error"] <= 1e-12
    q, dq, _ = state(model.n, 5)
    u = np.zeros(model.n_u)
    a, b = np.asarray(cm.fd(q, dq, u)), np.asarray(model.fd(q, dq, u))
    assert np.linalg.norm(a - b) <= 1e-12 * np.linalg.norm(b)


# ----------------------------------------------------------------------------- examples, info

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ROD_EXAMPLES = (
    "tapered_octopus_arm",
    "precurved_gripper_finger",
    "two_material_arm",
    "legendre_octopus_arm",
)


@pytest.mark.parametrize("name", ROD_EXAMPLES)
def test_rod_examples_load_and_reach_a_static_equilibrium(name):
    cfg = pcs_sym.load_config(EXAMPLES / f"{name}.toml")
    st = solve_statics(pcs_sym.build_model(cfg))
    assert st.converged and st.residual < 1e-8


def test_the_gripper_finger_rests_on_its_quarter_circle():
    cfg = pcs_sym.load_config(EXAMPLES / "precurved_gripper_finger.toml")
    d = cfg.to_dict()
    unloaded = config_from_dict(d | {"environment": d["environment"] | {"gravity": [0, 0, 0]}})
    st = solve_statics(pcs_sym.build_model(unloaded))
    R = 2 * cfg.rod.length / math.pi  # kz = π/(2L)
    assert st.converged and np.max(np.abs(st.q)) == 0.0
    assert np.max(np.abs(st.tip_position - [R, R, 0.0])) < 1e-9 * cfg.rod.length


def test_info_reports_basis_dof_and_sections(capsys):
    from pcs_sym import cli

    code = cli.main(["info", "--config", str(EXAMPLES / "tapered_octopus_arm.toml"), "--json"])
    assert code in (0, None)
    out = json.loads(capsys.readouterr().out)
    assert out["basis"] == "constant" and out["dof_per_section"] == [6] * 6
    assert out["cross_section"] == [
        "0.8 m in 6 sections: circle r 0.1→0.04 m; E 110000 Pa, rho 1080 kg/m^3"
    ]
    r0, r1 = 0.1, 0.04  # a truncated cone: ρ π L (r0² + r0 r1 + r1²)/3
    assert out["mass"] == pytest.approx(1080 * math.pi * 0.8 * (r0**2 + r0 * r1 + r1**2) / 3)
    code = cli.main(["info", "--config", str(EXAMPLES / "legendre_octopus_arm.toml"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["basis"] == "legendre (degree 2)" and out["dof_per_section"] == [18] * 4
    assert out["n"] == 72


# ----------------------------------------------------------------------------- strain bases

LINEAR = {"kind": "legendre", "degree": 1}
QUADRATIC = {"kind": "legendre", "degree": 2}


@pytest.mark.parametrize(
    ("basis", "message"),
    [
        ({"kind": "fourier", "degree": 1}, "rod.strain_basis.kind: expected one of"),
        ({"kind": "legendre", "degree": -1}, "rod.strain_basis.degree: expected an integer >= 0"),
        ({"kind": "constant", "degree": 2}, "rod.strain_basis.degree: the constant basis"),
        ({"degree": 2}, "rod.strain_basis.kind: missing"),
        ("linear", "rod.strain_basis: expected 'constant' or a table"),
    ],
)
def test_invalid_strain_bases_are_one_line_config_errors(basis, message):
    with pytest.raises(ConfigError) as err:
        rod_config({"strain_basis": basis})
    assert message in str(err.value) and "\n" not in str(err.value)


def test_strain_basis_sizes_the_model_and_round_trips():
    cfg = rod_config({"sections": 2, "strain_basis": QUADRATIC})
    assert config_from_dict(cfg.to_dict()) == cfg
    model = pcs_sym.build_model(cfg)
    assert model.n == 2 * 3 * 3  # sections × (p + 1) × modes
    assert model.basis.names[:3] == ("s1.kz.0", "s1.kz.1", "s1.kz.2")
    same = rod_config({"sections": 2, "strain_basis": "constant"})
    assert config_hash(same) == config_hash(rod_config({"sections": 2}))


@pytest.mark.parametrize(("kind", "tol"), [("legendre", 1e-4), ("chebyshev", 1e-4)])
def test_one_linear_element_captures_the_tip_load_that_pcs_misses_by_25_percent(kind, tol):
    section = Circle(0.02)
    P = small_load(lambda X: section)
    exact = timoshenko(lambda X: section, P)
    one = {"length": L, "sections": 1, "radius": 0.02}
    pcs = tip_deflection(rod_config(one), P)
    bending = P * L**3 / (3 * E * section.Iz)
    assert (exact - pcs) / bending == pytest.approx(0.25, abs=2e-3)  # PL³/(4EI): 25 % short
    linear = tip_deflection(rod_config(one | {"strain_basis": {"kind": kind, "degree": 1}}), P)
    assert abs(linear - exact) < tol * exact


def test_one_quadratic_element_captures_the_own_weight():
    section = Circle(0.02)
    rho = 1000.0
    EI, GA = E * section.Iz, shear_modulus(E, NU) * section.area
    unit = L**4 / (8 * EI) + L**2 / (2 * GA)  # deflection per unit weight per length
    g = 1e-3 * L / (unit * rho * section.area)
    exact = rho * section.area * g * unit
    one = {"length": L, "sections": 1, "radius": 0.02, "density": rho}
    for basis, tol in ((LINEAR, 1e-2), (QUADRATIC, 1e-2)):
        cfg = rod_config(one | {"strain_basis": basis}, gravity=[0.0, g, 0.0])
        st = solve_statics(pcs_sym.build_model(cfg))
        assert st.converged
        assert abs(st.tip_position[1] - exact) < tol * exact, basis


def test_the_quadratic_element_captures_the_curvature_of_the_own_weight():
    """κ(X) = w (L − X)²/(2EI) is quadratic: p = 2 has it at every point, p = 1 does not."""
    section = Circle(0.02)
    rho, g = 1000.0, 0.05
    EI = E * section.Iz
    w = rho * section.area * g
    one = {"length": L, "sections": 1, "radius": 0.02, "density": rho}
    X = np.linspace(0.0, L, 11)
    kappa = w * (L - X) ** 2 / (2 * EI)
    from pcs_sym.bases import strain_basis

    errors = {}
    for basis in (LINEAR, QUADRATIC):
        cfg = rod_config(one | {"strain_basis": basis}, gravity=[0.0, g, 0.0])
        model = pcs_sym.build_model(cfg)
        q = solve_statics(model).q
        phi = strain_basis(basis["kind"], basis["degree"])
        kz = np.array(
            [float(phi.values(np.array([x / L]))[0] @ q[: basis["degree"] + 1]) for x in X]
        )
        errors[basis["degree"]] = np.max(np.abs(kz - kappa)) / np.max(kappa)
    assert errors[2] < 1e-3 and errors[1] > 5e-2


def test_tapered_arm_one_element_converges_with_the_degree():
    """docs/rods.md: one Legendre element, relative tip error −1.33e-2 (p = 1) … −7.4e-4 (p = 4)."""
    taper = Taper(Circle(0.03), Circle(0.012))

    def section_at(X: float) -> Section:
        return taper.at(X / L)

    P = small_load(section_at)
    exact = timoshenko(section_at, P)
    expected = {1: -1.33e-2, 2: -1.12e-2, 3: -3.66e-3, 4: -7.37e-4}
    for p, value in expected.items():
        rod = {"length": L, "sections": 1, "radius": [0.03, 0.012]}
        rod["strain_basis"] = {"kind": "legendre", "degree": p}
        err = tip_deflection(rod_config(rod), P) / exact - 1
        assert err == pytest.approx(value, rel=0.02), (p, err)


def test_loaded_quarter_circle_with_one_quadratic_element():
    kappa0 = math.pi / 2 / L
    section = Circle(0.02)
    F = np.array([0.0, -1.0, 0.0]) * E * section.Iz / L**2
    rod = {"length": L, "sections": 1, "radius": 0.02, "rest_strain": [0, 0, kappa0, 1, 0, 0]}
    cfg = rod_config(rod | {"strain_basis": QUADRATIC})
    st = solve_statics(pcs_sym.build_model(cfg), tip_force=F)
    assert st.converged
    # tests/test_rods_statics.py: one Legendre p = 2 element 2.4e-5 L
    assert np.linalg.norm(st.tip_position[:2] - precurved_reference(kappa0, F, section)) < 5e-5 * L


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_compiled_fd_of_a_legendre_rod_matches_the_symbolic_one(tmp_path):
    from pcs_sym.codegen import compile_model, instruction_counts, verify

    rod = {"length": L, "sections": 1, "radius": [0.03, 0.02], "strain_basis": LINEAR}
    model = pcs_sym.build_model(rod_config(rod, gravity=[0.0, -9.81, 0.0]))
    cm = compile_model(model, cache=tmp_path)
    report = verify(cm, samples=2, seed=6)
    for name in ("fd", "M", "id"):
        assert report["functions"][name]["max_rel_error"] <= 1e-12, name
    assert instruction_counts(model, {})["kernels"]


def test_the_ocp_declaration_accepts_a_tapered_precurved_legendre_rod():
    ocp = pytest.importorskip("ocp")
    rod = {
        "length": L,
        "sections": 1,
        "radius": [0.03, 0.02],
        "rest_strain": [0, 0, 1.0, 1, 0, 0],
        "strain_basis": LINEAR,
    }
    cfg = rod_config(rod, gravity=[0.0, -9.81, 0.0])
    cfg = config_from_dict(
        cfg.to_dict() | {"actuators": [{"kind": "cable", "offset": [0, 0.01, 0], "until": L}]}
    )
    model = pcs_sym.build_model(cfg)
    B = np.asarray(model.function("B")(np.zeros(model.n)))
    # a cable at offset d along y: ℓ_c = ∫ (1 − d kz) dX near rest, so B = −∂ℓ_c/∂q has
    # d ℓ ∫ φ_k ds on the kz coefficients: d ℓ for P₀, 0 for P₁ (∫ P₁ = 0)
    assert B[0, 0] == pytest.approx(0.01 * L, rel=1e-12) and abs(B[1, 0]) < 1e-15
    problem = ocp.declare_ocp(model, horizon=2, u_max=10.0, Q_q=1.0)
    assert ocp.transcribe(problem) is not None
