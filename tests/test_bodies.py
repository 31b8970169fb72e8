"""Rigid bodies on the rod by fixed joints ([[bodies]], [[joints]]; docs/bodies.md).

References written here, independent of pcs_sym.algorithms.bodies: the matching point
load (statics), the rod-only model's kinematics with a spatial inertia built in this file
(M, the static wrench of an offset centre of mass), the exact frequency equation of a
cantilever with a tip mass (Euler–Bernoulli), energy conservation and finite differences.
"""

import dataclasses
import json
import pathlib

import numpy as np
import pytest
import scipy.optimize

import pcs_sym
import pcs_sym.model
from pcs_sym import config_hash
from pcs_sym.cli import main
from pcs_sym.config import config_from_dict
from pcs_sym.errors import ConfigError

from .conftest import check_properties, energy_drift, rotation

L = 0.2
G_WORLD = np.array([0.0, 0.0, -9.81])
ROD = {
    "sections": 4,
    "length": L,
    "radius": 0.01,
    "youngs_modulus": 1e6,
    "poisson_ratio": 0.45,
    "density": 1100.0,
    "shear_viscosity": 0.0,
    "strain_modes": "all",
}
BASE = {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "position": [0, 0, 0]}
INERTIA = [[2e-6, 1e-7, 0.0], [1e-7, 3e-6, 0.0], [0.0, 0.0, 1.5e-6]]
ROTATION = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]


def robot(bodies=(), joints=(), loads=(), gravity=G_WORLD, rod=None):
    data = {
        "rod": rod or ROD,
        "base": BASE,
        "environment": {"gravity": list(gravity)},
        "loads": list(loads),
        "actuators": [],
    }
    if bodies:
        data |= {"bodies": list(bodies), "joints": list(joints)}
    return config_from_dict(data)


def body(name, mass, com=(0.0, 0.0, 0.0), inertia=INERTIA):
    return {"name": name, "kind": "rigid", "mass": mass, "com": list(com), "inertia": inertia}


def hat(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def spatial_inertia(mass, com, inertia_com):
    """[[I_c − m ĉĉ, m ĉ], [−m ĉ, m 1]] (ω, v order): ½ ηᵀ 𝕄 η = ½ m |v + ω × c|² + ½ ωᵀ I_c ω."""
    c = hat(np.asarray(com, dtype=float))
    return np.block(
        [[np.asarray(inertia_com) - mass * c @ c, mass * c], [-mass * c, mass * np.eye(3)]]
    )


def ad_inverse(R, p):
    out = np.zeros((6, 6))
    out[:3, :3] = out[3:, 3:] = R.T
    out[3:, :3] = -R.T @ hat(p)
    return out


@pytest.fixture(scope="module")
def rod_only():
    return pcs_sym.build_model(robot())


#: a body on section 3 with a rotated, offset joint frame and a second body on it
TREE = (
    [
        body("a", 0.05, com=(0.01, 0.02, -0.005)),
        body("b", 0.02, com=(0.0, 0.01, 0.0), inertia=[[1e-6, 0, 0], [0, 2e-6, 0], [0, 0, 1e-6]]),
    ],
    [
        {"parent": "rod", "child": "a", "kind": "fixed", "at": 0.13, "position": [0, 0.01, 0]}
        | {"rotation": ROTATION},
        {"parent": "a", "child": "b", "kind": "fixed", "position": [0.02, 0.0, 0.01]},
    ],
)


@pytest.fixture(scope="module")
def tree():
    return pcs_sym.build_model(robot(*TREE))


def test_no_bodies_keeps_hash_and_model():
    cfg = robot()
    assert "bodies" not in cfg.to_dict() and cfg.bodies == ()
    data = {k: v for k, v in cfg.to_dict().items()}
    assert config_hash(config_from_dict(data)) == config_hash(cfg)
    cfg_b = robot(*TREE)
    assert config_from_dict(cfg_b.to_dict()) == cfg_b
    assert config_hash(cfg_b) != config_hash(cfg)


def test_mass_matrix_adds_the_bodies_inertia(tree, rod_only, rng):
    """M − M_rod = J_Xᵀ (Σ Ad⁻ᵀ 𝕄_B Ad⁻¹) J_X with J_X from the rod-only kinematics."""
    X = 0.13
    R_a, p_a = np.array(ROTATION, dtype=float), np.array([0.0, 0.01, 0.0])
    # b's frame in the rod frame at X: g_XA g_AB
    R_b, p_b = R_a, p_a + R_a @ np.array([0.02, 0.0, 0.01])
    Ma = spatial_inertia(0.05, (0.01, 0.02, -0.005), INERTIA)
    Mb = spatial_inertia(0.02, (0.0, 0.01, 0.0), np.diag([1e-6, 2e-6, 1e-6]))
    A_a, A_b = ad_inverse(R_a, p_a), ad_inverse(R_b, p_b)
    M_X = A_a.T @ Ma @ A_a + A_b.T @ Mb @ A_b
    kin = rod_only.kinematics([X])
    for _ in range(3):
        q = 0.5 * rng.standard_normal(tree.n)
        J = np.asarray(kin(q, np.zeros(tree.n))[1])
        M = np.asarray(tree.M(q))
        dM = M - np.asarray(rod_only.M(q))
        np.testing.assert_allclose(dM, J.T @ M_X @ J, rtol=0, atol=1e-12 * np.abs(dM).max())
        assert np.linalg.eigvalsh(0.5 * (M + M.T)).min() > 0


def test_properties_with_bodies(tree, rng):
    """M SPD; Ṁ (finite differences along q̇) − 2C̄ skew; C q̇ = Christoffel; Y Θ = τ."""
    for _ in check_properties(tree, rng):
        pass


def test_regressor_columns_are_the_bodies_parameters(tree, rng):
    """Θ ends with each body's (m, m c, I_O) in its frame; its columns equal ∂τ/∂π of the
    difference of two models whose body masses differ (τ linear in π)."""
    names = tree.theta_names
    assert names[-20:-10] == tuple(f"a.{p}" for p in pcs_sym.model.BODY_PARAMETERS)
    c = np.array([0.01, 0.02, -0.005])
    I_O = np.array(INERTIA) + 0.05 * (c @ c * np.eye(3) - np.outer(c, c))
    expect = [0.05, *(0.05 * c), I_O[0, 0], I_O[1, 1], I_O[2, 2], I_O[0, 1], I_O[0, 2], I_O[1, 2]]
    np.testing.assert_allclose(tree.theta_nominal[-20:-10], expect, rtol=1e-15)
    heavier = TREE[0][0] | {"mass": 0.08}
    other = pcs_sym.build_model(robot([heavier, TREE[0][1]], TREE[1]))
    q, dq, ddq = (rng.standard_normal(tree.n) for _ in range(3))
    d_tau = np.asarray(other.id(q, dq, ddq)).ravel() - np.asarray(tree.id(q, dq, ddq)).ravel()
    d_theta = other.theta_nominal - tree.theta_nominal
    Y = np.asarray(tree.Y(q, dq, ddq))
    np.testing.assert_allclose(Y @ d_theta, d_tau, rtol=0, atol=1e-12 * np.abs(d_tau).max())


@pytest.mark.parametrize("at", [L, 0.13])
def test_payload_equals_point_load_at_equilibrium(at):
    """A payload with its centre at the joint weighs as the dead force m g there."""
    m = 0.03
    payload = robot([body("p", m)], [{"parent": "rod", "child": "p", "kind": "fixed", "at": at}])
    load = {"kind": "point_wrench", "at": at, "force": list(m * G_WORLD), "frame": "world"}
    loaded = robot(loads=[load])
    tips = []
    for cfg in (payload, loaded):
        st = pcs_sym.solve_statics(pcs_sym.build_model(cfg), tol=1e-13)
        assert st.converged
        tips.append(np.asarray(st.tip_position))
    assert np.linalg.norm(tips[0] - tips[1]) <= 1e-10 * L
    assert np.linalg.norm(tips[0]) > 0  # it bends: a real load


def test_offset_payload_equilibrium_is_the_wrench_of_its_weight(rod_only):
    """At the payload's equilibrium, K q = G_rod + J_Xᵀ (c_X × f_X, f_X): the weight m g at
    its centre of mass, in the rod frame at X (rod-only model's kinematics and gravity)."""
    m, com = 0.04, np.array([0.015, -0.01, 0.005])
    joint = {"parent": "rod", "child": "p", "kind": "fixed", "at": L, "position": [0.01, 0, 0]}
    cfg = robot([body("p", m, com=com)], [joint | {"rotation": ROTATION}])
    st = pcs_sym.solve_statics(pcs_sym.build_model(cfg), tol=1e-13)
    assert st.converged
    q = np.asarray(st.q)
    g, J = (np.asarray(x) for x in rod_only.kinematics([L])(q, np.zeros(q.size))[:2])
    R = g[:3, :3]  # base = world here
    c_X = np.array([0.01, 0, 0]) + np.array(ROTATION) @ com
    f_X = R.T @ (m * G_WORLD)
    wrench = np.concatenate([np.cross(c_X, f_X), f_X])
    r = rod_only.K_matrix @ q - np.asarray(rod_only.G(q)).ravel() - J.T @ wrench
    assert np.abs(r).max() <= 1e-10 * np.abs(J.T @ wrench).max()


def test_energy_is_conserved_without_damping():
    """Undamped rod + offset payload under gravity: E(t) constant to 1e-7 of its swing."""
    cfg = robot(
        [body("p", 0.03, com=(0.01, 0.005, 0.0))],
        [{"parent": "rod", "child": "p", "kind": "fixed", "at": L, "rotation": ROTATION}],
        gravity=(0.0, -9.81, 0.0),  # in the plane of the planar strains
        rod=ROD | {"sections": 2, "strain_modes": "planar", "youngs_modulus": 2e5},
    )
    drift, swing = energy_drift(pcs_sym.build_model(cfg), 0.1, 0.005)
    assert swing > 1e-2  # J: the payload swings down through the plane
    assert drift <= 1e-7 * swing


def test_tip_mass_cantilever_frequency():
    """First bending frequency of a cantilever with a tip mass (mass ratio μ = m_t/m_rod)
    against the root of 1 + cos β cosh β + μ β (cos β sinh β − sin β cosh β) = 0
    (Euler–Bernoulli, point mass; e.g. Blevins, Formulas for natural frequency, table 8-8)."""
    rod = ROD | {
        "sections": 16,
        "length": 0.5,
        "radius": 0.002,
        "youngs_modulus": 2e9,
        "strain_modes": ["kz"],
        "quadrature_points": 3,
    }
    cfg0 = robot(gravity=(0, 0, 0), rod=rod)
    m_rod = cfg0.rod.mass
    mu = 1.0
    tiny = [[1e-14, 0, 0], [0, 1e-14, 0], [0, 0, 1e-14]]
    cfg = robot(
        [body("tip", mu * m_rod, inertia=tiny)],
        [{"parent": "rod", "child": "tip", "kind": "fixed"}],
        gravity=(0, 0, 0),
        rod=rod,
    )
    f = pcs_sym.natural_modes(pcs_sym.build_model(cfg), count=1).frequencies_hz[0]

    def char(b):
        return (
            1 + np.cos(b) * np.cosh(b) + mu * b * (np.cos(b) * np.sinh(b) - np.sin(b) * np.cosh(b))
        )

    beta = scipy.optimize.brentq(char, 0.5, 1.8)  # βL
    EI = 2e9 * np.pi * 0.002**4 / 4
    f_ref = beta**2 * np.sqrt(EI / (m_rod / 0.5 * 0.5**4)) / (2 * np.pi)
    assert abs(f - f_ref) <= 1e-3 * f_ref  # measured 5.2e-4 (16 PCS sections)
    # the classical estimate ω² = 3EI/(L³ (m_t + 0.2357 m_rod)) (Rayleigh, static shape)
    f_rayleigh = np.sqrt(3 * EI / (0.5**3 * (mu + 0.2357) * m_rod)) / (2 * np.pi)
    assert abs(f - f_rayleigh) <= 1e-3 * f_rayleigh


def _cli_error(tmp_path, capsys, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = main(["info", "--config", str(path), "--json"])
    return code, capsys.readouterr().err.strip()


PAYLOAD = """
[[bodies]]
name = "p"
kind = "rigid"
mass = 0.05
inertia = {inertia}
[[joints]]
parent = "{parent}"
child = "p"
kind = "{kind}"
"""


@pytest.mark.parametrize(
    ("inertia", "parent", "kind", "message"),
    [
        ("[[1e-6, 0, 0], [0, -1e-6, 0], [0, 0, 1e-6]]", "rod", "fixed", "positive definite"),
        ("[[1e-6, 2e-7, 0], [0, 1e-6, 0], [0, 0, 1e-6]]", "rod", "fixed", "symmetric"),
        ("[[1e-6, 0, 0], [0, 1e-6, 0], [0, 0, 1e-6]]", "arm", "fixed", "joints[0].parent"),
        ("[[1e-6, 0, 0], [0, 1e-6, 0], [0, 0, 1e-6]]", "rod", "gimbal", "joints[0].kind"),
        ("[[1e-6, 0, 0], [0, 1e-6, 0], [0, 0, 3e-6]]", "rod", "fixed", "J3 <= J1 + J2"),
    ],
)
def test_bad_bodies_exit_2_with_one_line(tmp_path, capsys, inertia, parent, kind, message):
    code, err = _cli_error(
        tmp_path, capsys, PAYLOAD.format(inertia=inertia, parent=parent, kind=kind)
    )
    assert code == 2
    assert len(err.splitlines()) == 1 and message in err


def test_unsupported_topology_is_refused():
    for data, message in (
        ({"constraints": [{}]}, "constraints[0].kind"),  # parsed now (test_constraints.py)
        ({"bodies": [{"name": "r", "kind": "rod"}], "joints": []}, "attached by no joint"),
        ({"bodies": [body("p", 0.1)], "joints": []}, "attached by no joint"),
        (
            {
                "bodies": [body("p", 0.1)],
                "joints": [{"parent": "rod", "child": "p", "kind": "fixed", "at": 2.0}],
            },
            "joints[0].at",
        ),
    ):
        with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
            config_from_dict(data)


def test_identification_finds_the_payloads_planar_parameters():
    """Noise-free planar run of an arm with a tip payload: the base parameters to 1e-4, and
    exactly the payload's planar parameters (m, m c_x, m c_y, I_zz) identifiable."""
    from pcs_sym import identification as ident

    payload = body(
        "p", 2.0, com=(0.05, 0.02, 0.0), inertia=[[0.01, 0, 0], [0, 0.02, 0], [0, 0, 0.03]]
    )
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2, "strain_modes": "planar"},
        bodies=[payload],
        joints=[{"parent": "rod", "child": "p", "kind": "fixed"}],
    )
    model = pcs_sym.build_model(cfg)
    d = ident.simulate_excitation(model, time=1.0, samples=1000, seed=0)
    assert d.success
    r = pcs_sym.identify(model, d.t, d.q, d.u, theta_true=model.theta_nominal)
    assert r.base_error <= 1e-4  # measured 3.4e-5
    hidden = {name for name in r.base.unidentifiable if name.startswith("p.")}
    assert hidden == {"p.mcz", "p.Ixx", "p.Iyy", "p.Ixy", "p.Ixz", "p.Iyz"}
    assert r.base.rank == 20 + 4  # the rod's 20 (tests/test_identification.py) + 4


EXAMPLE = str(pathlib.Path(__file__).resolve().parent.parent / "examples" / "tip_payload.toml")


def test_the_example_checks_and_renders_with_its_payload(tmp_path, capsys):
    """`check` passes on examples/tip_payload.toml; `render` draws the payload at g_WT g_TB."""
    from pcs_sym.render.adapter import body_poses
    from pcs_sym.render.scene import render

    assert main(["check", "--samples", "2", "--config", EXAMPLE, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["passed"] is True
    model = pcs_sym.build_model(pcs_sym.load_config(EXAMPLE))
    q = np.linspace(-1.0, 1.0, model.n)
    (g_WB,) = body_poses(model, q)
    np.testing.assert_allclose(g_WB, np.asarray(model.tip_pose(q)), atol=1e-14)  # no offset
    cfg = pcs_sym.load_config(EXAMPLE)
    bare = pcs_sym.build_model(dataclasses.replace(cfg, bodies=(), joints=()))
    with_body = len(render(model, q).axes[0].collections)
    assert with_body > len(render(bare, q).axes[0].collections)


def test_info_lists_the_bodies_and_docs_say_so(capsys):
    assert main(["info", "--config", EXAMPLE, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["bodies"] == ["payload: rigid, 0.05 kg at 0.2 m"]
    cli = (pathlib.Path(EXAMPLE).parent.parent / "docs" / "cli.md").read_text(encoding="utf-8")
    info = cli.split("## `info`")[1].split("\n## ")[0]
    assert "| `bodies` |" in info


def test_reserved_body_names_are_refused_in_python_too():
    """ "rod" and "world" name the parents: a body of that name is a ConfigError also when
    built in Python (not only from TOML)."""
    from pcs_sym.config_bodies import RigidBodyConfig

    for name in ("rod", "world"):
        with pytest.raises(ConfigError, match="a name other than"):
            RigidBodyConfig(name, 0.01, (0.0, 0.0, 0.0), tuple(map(tuple, INERTIA)))


def test_configs_without_bodies_keep_their_hash():
    """The hashes of configs without bodies are those of the code before bodies existed
    (main 4ccf367, computed there): ``octopus_arm()`` and two examples."""
    root = pathlib.Path(__file__).parents[1] / "examples"
    assert config_hash(pcs_sym.octopus_arm())[:16] == "91ea757cf5203767"
    assert config_hash(pcs_sym.load_config(root / "euler_column.toml"))[:16] == "c5e240e0a264a6d1"
    legendre = pcs_sym.load_config(root / "legendre_octopus_arm.toml")
    assert config_hash(legendre)[:16] == "732b7f4d2008adc5"


@pytest.mark.parametrize("basis", ["constant", "legendre"])
def test_inverse_dynamics_is_euler_lagrange_of_an_energy_built_here(basis):
    """3-D check of ``id``, ``Y Θ`` and M, C, G against the Euler–Lagrange equations of a
    Lagrangian written in this test: the rod-only model's energy plus, per body,
    ½ m |v_X + ω_X × c_X|² + ½ ω_Bᵀ I_c ω_B − m 𝒢·p_c (frames composed by hand, g_XA g_AB),
    differentiated exactly by CasADi. Two chained bodies with rotated, offset joints,
    offset centres and non-diagonal inertias, inside a section, a rotated base, 3-D
    gravity, all six strains; constant and Legendre strains. Tolerance 1e-11 relative
    (measured ≤ 5e-16); the body's Y columns times its parameters computed here (inertia
    about the joint frame by the parallel-axis theorem) give τ − τ_rod to 1e-10."""
    import casadi as ca

    g_world = np.array([0.3, -2.0, -9.81])
    rod = dict(ROD, sections=3)
    if basis != "constant":
        rod["strain_basis"] = {"kind": basis, "degree": 1}
    R1, R2 = rotation(2, 0.7) @ rotation(0, 0.4), rotation(0, -1.1) @ rotation(2, 0.3)
    I1 = np.array([[2e-6, 3e-7, -2e-7], [3e-7, 3e-6, 4e-7], [-2e-7, 4e-7, 1.5e-6]])
    I2 = np.array([[1e-6, -1e-7, 2e-7], [-1e-7, 2e-6, 0.0], [2e-7, 0.0, 1.2e-6]])
    specs = [(0.05, [0.01, 0.02, -0.005], I1), (0.02, [-0.004, 0.01, 0.003], I2)]
    bodies = [body(nm, m, c, I.tolist()) for nm, (m, c, I) in zip("ab", specs, strict=True)]
    p1, p2, X = [0.003, 0.01, -0.002], [0.02, -0.005, 0.01], 0.11
    joints = [
        {"parent": "rod", "child": "a", "kind": "fixed", "at": X, "position": p1},
        {"parent": "a", "child": "b", "kind": "fixed", "position": p2},
    ]
    joints[0]["rotation"], joints[1]["rotation"] = R1.tolist(), R2.tolist()
    base_R = rotation(2, 0.2) @ rotation(0, 0.5)
    d = {"rod": rod, "base": {"rotation": base_R.tolist(), "position": [0.0, 0, 0]}}
    d |= {"environment": {"gravity": list(g_world)}, "loads": [], "actuators": []}
    tree = pcs_sym.build_model(config_from_dict(d | {"bodies": bodies, "joints": joints}))
    plain = pcs_sym.build_model(config_from_dict(d))
    n = tree.n
    g_XA, g_AB = np.eye(4), np.eye(4)
    g_XA[:3, :3], g_XA[:3, 3], g_AB[:3, :3], g_AB[:3, 3] = R1, p1, R2, p2
    q, dq, ddq = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("ddq", n)
    g, J, _ = plain.kinematics([X])(q, dq)
    eta = ca.mtimes(J, dq)
    w_X, v_X, R_X, p_X = eta[0:3], eta[3:6], g[:3, :3], g[:3, 3]
    E = plain.energy(q, dq)
    T, U = E[1], E[2] + E[3]
    for (m, c, Ic), gXB in zip(specs, [g_XA, g_XA @ g_AB], strict=True):
        c_X = ca.DM(gXB[:3, 3] + gXB[:3, :3] @ np.array(c))
        v_c, w_B = v_X + ca.cross(w_X, c_X), ca.mtimes(ca.DM(gXB[:3, :3].T), w_X)
        T += 0.5 * m * ca.dot(v_c, v_c) + 0.5 * ca.dot(w_B, ca.mtimes(ca.DM(Ic), w_B))
        U -= m * ca.dot(ca.DM(g_world), ca.mtimes(ca.DM(base_R), p_X + ca.mtimes(R_X, c_X)))
    dL = ca.gradient(T - U, dq)
    tau = ca.jtimes(dL, q, dq) + ca.jtimes(dL, dq, ddq) - ca.gradient(T - U, q)
    ref = ca.Function("ref", [q, dq, ddq], [tau])
    rng = np.random.default_rng(1)
    for _ in range(3):
        qn, dqn, ddqn = (0.8 * rng.standard_normal(n) for _ in range(3))
        t_ref = np.asarray(ref(qn, dqn, ddqn)).ravel()
        scale = np.abs(t_ref).max()
        M, C, G = np.asarray(tree.M(qn)), np.asarray(tree.C(qn, dqn)), np.asarray(tree.G(qn))
        for tau_code in (
            np.asarray(tree.id(qn, dqn, ddqn)).ravel(),
            np.asarray(tree.Y(qn, dqn, ddqn)) @ tree.theta_nominal,
            M @ ddqn + C @ dqn + tree.K_matrix @ qn - G.ravel(),
        ):
            assert np.abs(tau_code - t_ref).max() <= 1e-11 * scale
    pis = []
    for m, c, Ic in specs:
        c = np.array(c)
        I_O = Ic + m * (c @ c * np.eye(3) - np.outer(c, c))
        pis += [m, *(m * c), I_O[0, 0], I_O[1, 1], I_O[2, 2], I_O[0, 1], I_O[0, 2], I_O[1, 2]]
    body_part = np.asarray(tree.Y(qn, dqn, ddqn))[:, -20:] @ np.array(pis)
    t_rod = np.asarray(plain.id(qn, dqn, ddqn)).ravel()
    assert np.abs(body_part - (t_ref - t_rod)).max() <= 1e-10 * np.abs(t_ref - t_rod).max()
