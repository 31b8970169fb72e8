"""Joints with a degree of freedom ([[joints]] kind revolute, prismatic; docs/bodies.md).

References written here, independent of pcs_sym.algorithms: the textbook equations of a
compound double pendulum (Lagrange, absolute angles; tests/double_pendulum.py, shared with
the joint-motor tests) integrated by scipy's solve_ivp, the
exact cosine of a mass on a spring, the same rod on a fixed joint turned by the joint's
angle, energy conservation and finite differences.
"""

import pathlib

import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.simulate import simulate

from .conftest import check_properties, cli_error, rotation, run_example
from .double_pendulum import (
    C1,
    C2,
    DOWN,
    HANGING_ROD,
    L1,
    M1,
    M2,
    G,
    inertia,
    pendulum,
    robot,
    swing,
    textbook_mass,
)


@pytest.fixture(scope="module")
def double_pendulum():
    return pcs_sym.build_model(pendulum())


def test_double_pendulum_mass_matrix_is_the_textbook_one(double_pendulum, rng):
    """q = (κ_rod, θ1, φ2) with θ2 = θ1 + φ2: M's joint block is Tᵀ A(θ) T."""
    m = double_pendulum
    assert m.n == 3
    assert m.model.length == 0.1 and m.model.rod_sections == 1  # the [rod] alone
    T = np.array([[1.0, 0.0], [1.0, 1.0]])
    for _ in range(3):
        q = np.concatenate([[0.0], rng.uniform(-2, 2, 2)])
        M = np.asarray(m.M(q))
        ref = T.T @ textbook_mass(q[1], q[1] + q[2]) @ T
        np.testing.assert_allclose(M[1:, 1:], ref, rtol=0, atol=1e-13)
        assert np.abs(M[0, 1:]).max() == 0.0  # the rod and the pendulum: other branches


def test_double_pendulum_motion_matches_solve_ivp(double_pendulum):
    """5 s of free swing from (θ1, φ2) = (0.6, −0.4) rad: the joint angles equal the
    textbook equations' within 1e-8 rad (both DOP853, rtol 1e-12)."""
    traj, th1, th2 = swing(double_pendulum, 5.0, "DOP853", 1e-12, 1e-14)
    assert np.abs(traj.q[:, 0]).max() == 0.0  # the hanging rod stays at rest
    assert np.ptp(th2) > 0.5  # a real swing
    assert np.abs(traj.q[:, 1] - th1).max() <= 1e-8
    assert np.abs(traj.q[:, 1] + traj.q[:, 2] - th2).max() <= 1e-8


@pytest.mark.parametrize("method", ["dopri5", "bdf"])
def test_compiled_methods_on_the_double_pendulum_match_the_textbook(double_pendulum, method):
    """The generated-C loops (dopri5's embedded pair, CVODES BDF) on the joints' sections:
    2 s of free swing equal the textbook equations' solve_ivp within 1e-6 rad (rtol 1e-10)."""
    traj, th1, th2 = swing(double_pendulum, 2.0, method, 1e-10, 1e-12)
    assert traj.summary()["method"] == method  # the compiled loop ran
    assert np.abs(traj.q[:, 1] - th1).max() <= 1e-6
    assert np.abs(traj.q[:, 1] + traj.q[:, 2] - th2).max() <= 1e-6


def test_prismatic_spring_is_an_exact_cosine():
    """A mass m on a prismatic joint along gravity with spring k about ``rest``: from
    rest, d(t) − rest = (m g / k)(1 − cos √(k/m) t) (q is d − rest)."""
    m_, k, rest = 0.2, 50.0, 0.05
    cfg = robot(
        [{"name": "bob", "kind": "rigid", "mass": m_, "inertia": inertia(1e-5)}],
        [
            {
                "parent": "world",
                "child": "bob",
                "kind": "prismatic",
                "rotation": rotation(2, 0.3).tolist(),
                "axis": [0, -1, 0],  # joint y turned by 0.3 rad about z: a tilted axis
                "stiffness": k,
                "rest": rest,
            }
        ],
    )
    model = pcs_sym.build_model(cfg)
    traj = simulate(model, 1.0, None, method="DOP853", rtol=1e-12, atol=1e-14, dt_out=0.01)
    assert traj.success
    a = np.array([np.sin(0.3), -np.cos(0.3), 0.0])  # the axis in the world
    amp = m_ * G * (-a[1]) / k
    ref = amp * (1.0 - np.cos(np.sqrt(k / m_) * traj.t))
    assert np.abs(traj.q[:, 1] - ref).max() <= 1e-9 * amp


def hybrid(kind="revolute", angle=None):
    """A planar rod with a revolute joint on its tip carrying a link, a prismatic joint on
    the link carrying a box, and a rod body on a revolute joint on the world."""
    rod = HANGING_ROD | {"sections": 2, "strain_modes": "planar", "length": 0.2}
    arm = {"name": "arm", "kind": "rod", "sections": 2, "length": 0.15, "radius": 0.004}
    if kind == "fixed":
        root = {"parent": "world", "child": "arm", "kind": "fixed", "rotation": angle}
    elif kind == "spherical":
        root = {"parent": "world", "child": "arm", "kind": "spherical", "stiffness": 0.3}
    elif kind == "universal":  # two tilted axes, not perpendicular
        root = {
            "parent": "world",
            "child": "arm",
            "kind": "universal",
            "axes": [[0.0, 0.6, 0.8], [0.8, 0.0, 0.6]],
            "stiffness": [0.3, 0.4],
            "damping": 0.01,
            "rest": [0.1, -0.2],
        }
    else:
        root = {
            "parent": "world",
            "child": "arm",
            "kind": "revolute",
            "axis": [0.0, 0.6, 0.8],
            "stiffness": 0.3,
            "damping": 0.01,
        }
    return robot(
        [
            {
                "name": "link",
                "kind": "rigid",
                "mass": 0.05,
                "com": [0.03, 0.01, 0.0],
                "inertia": [[2e-5, 1e-6, 0], [1e-6, 3e-5, 0], [0, 0, 4e-5]],
            },
            {
                "name": "box",
                "kind": "rigid",
                "mass": 0.02,
                "com": [0.0, 0.0, 0.01],
                "inertia": inertia(1e-6),
            },
            arm,
        ],
        [
            {
                "parent": "rod",
                "child": "link",
                "kind": "revolute",
                "stiffness": 0.2,
                "damping": 0.003,
                "rest": 0.1,
                "rotation": rotation(0, 0.4).tolist(),
                "axis": [0.0, 0.0, 1.0],
            },
            {
                "parent": "link",
                "child": "box",
                "kind": "prismatic",
                "position": [0.06, 0, 0],
                "axis": [0.6, 0.0, 0.8],
                "stiffness": 5.0,
                "damping": 0.02,
            },
            root,
        ],
        rod=rod,
    )


@pytest.fixture(scope="module")
def hybrid_model():
    return pcs_sym.build_model(hybrid())


@pytest.mark.parametrize("root", ["revolute", "spherical"])
def test_properties_with_joints(hybrid_model, root, rng):
    """M SPD; Ṁ (finite differences along q̇) − 2C̄ skew; C q̇ = Christoffel; Y Θ = τ and
    Y_r Θ with the joints' stiffness and damping among Θ's entries (the arm on a revolute
    or a spherical joint)."""
    model = hybrid_model if root == "revolute" else pcs_sym.build_model(hybrid(root))
    # rod (2 × 3), the link's and the box's joints, the arm's joint (1 or 3), arm (2 × 3)
    assert model.n == 6 + 2 + (1 if root == "revolute" else 3) + 6
    for M in check_properties(model, rng, samples=2, atol_christoffel=1e-13):
        assert np.linalg.eigvalsh(0.5 * (M + M.T)).min() > 0


def test_joint_stiffness_and_damping_are_their_entries(hybrid_model):
    """The joints' K and D entries are their stiffness and damping, nothing else couples."""
    tree = hybrid_model
    names = list(tree.model.basis.names)
    i, j, k = (
        names.index(f"joint:{c}.{m}") for c, m in (("link", "kz"), ("box", "ez"), ("arm", "kz"))
    )
    K = np.asarray(tree.K_matrix)
    assert (K[i, i], K[j, j], K[k, k]) == (0.2, 5.0, 0.3)
    for r in (i, j, k):
        assert np.count_nonzero(K[r]) == 1


def test_a_rod_on_a_revolute_joint_is_the_rod_turned_by_its_angle(hybrid_model, rng):
    """At joint angle θ (axis a) the arm's M block and gravity equal those of the arm on a
    fixed joint whose rotation is exp(θ â) (Rodrigues, written here)."""
    a = np.array([0.0, 0.6, 0.8])
    theta = 0.7
    A = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    R = np.eye(3) + np.sin(theta) * A + (1 - np.cos(theta)) * A @ A
    fixed = pcs_sym.build_model(hybrid("fixed", R.tolist()))
    names = list(hybrid_model.model.basis.names)
    # the arm's sections are s6, s7 after the joints; on the fixed joint s3, s4 after [rod]
    rename = {"s3": "s6", "s4": "s7"}
    fixed_names = [
        rename.get(x.split(".")[0], x.split(".")[0]) + x[2:] if x[0] == "s" else x
        for x in fixed.model.basis.names
    ]
    keep = [names.index(x) for x in fixed_names]
    arm = [names.index(x) for x in fixed_names if x[:3] in ("s6.", "s7.")]
    fixed_arm = [fixed_names.index(names[c]) for c in arm]
    q_f = rng.standard_normal(fixed.n)
    q = np.zeros(hybrid_model.n)
    q[keep] = q_f
    q[names.index("joint:arm.kz")] = theta
    Mj, Mf = np.asarray(hybrid_model.M(q)), np.asarray(fixed.M(q_f))
    np.testing.assert_allclose(Mj[np.ix_(arm, arm)], Mf[np.ix_(fixed_arm, fixed_arm)], atol=1e-14)
    Gj, Gf = np.asarray(hybrid_model.G(q)).ravel(), np.asarray(fixed.G(q_f)).ravel()
    np.testing.assert_allclose(Gj[arm], Gf[fixed_arm], rtol=0, atol=1e-12 * np.abs(Gf).max())


def test_energy_is_conserved_without_damping():
    """The double pendulum with a spring at its elbow, released at (θ1, φ2) = (0.8, 0.5):
    E(t) constant to 1e-7 of its kinetic swing (DOP853, rtol 1e-12)."""
    model = pcs_sym.build_model(pendulum(stiffness=0.5))
    x0 = np.array([0.0, 0.8, 0.5, 0.0, 0.0, 0.0])
    traj = simulate(model, 1.0, x0, method="DOP853", rtol=1e-12, atol=1e-14, dt_out=0.01)
    assert traj.success
    E = np.array(
        [np.asarray(model.energy(q, dq)[:2]).ravel() for q, dq in zip(traj.q, traj.dq, strict=True)]
    )
    swing = np.ptp(E[:, 1])
    assert swing > 0.1  # J: a real swing
    assert np.abs(E[:, 0] - E[0, 0]).max() <= 1e-7 * swing
    # the energy is the textbook one: T + V of the links plus ½ k φ2²
    th1, th2 = traj.q[-1, 1], traj.q[-1, 1] + traj.q[-1, 2]
    w = np.array([traj.dq[-1, 1], traj.dq[-1, 1] + traj.dq[-1, 2]])
    T = 0.5 * w @ textbook_mass(th1, th2) @ w
    V = -M1 * G * C1 * np.cos(th1) - M2 * G * (L1 * np.cos(th1) + C2 * np.cos(th2))
    V += 0.25 * traj.q[-1, 2] ** 2
    # the hanging rod's own energy: the model's at θ = 0 minus the links' V there
    E_0 = float(np.asarray(model.energy(traj.q[-1] * [1, 0, 0], 0 * traj.dq[-1])[0]).ravel()[0])
    E_rod = E_0 + M1 * G * C1 + M2 * G * (L1 + C2)
    assert abs(E[-1, 0] - E_rod - (T + V)) <= 1e-9 * swing


BAD = """
[rod]
sections = 2
length = 0.2
[[bodies]]
name = "p"
kind = "rigid"
mass = 0.05
inertia = [[1e-6, 0, 0], [0, 1e-6, 0], [0, 0, 1e-6]]
[[joints]]
parent = "{parent}"
child = "p"
{extra}
"""


@pytest.mark.parametrize(
    "parent, extra, word",
    [
        ("rod", 'kind = "spherical"\naxis = [0, 0, 1]', "axis"),
        ("rod", 'kind = "revolute"\naxis = [0, 0, 2]', "axis"),
        ("rod", 'kind = "prismatic"\nstiffness = -1.0', "stiffness"),
        ("rod", 'kind = "revolute"\nat = 0.05', "at"),
        ("rod", 'kind = "fixed"\naxis = [0, 0, 1]', "axis"),
    ],
)
def test_bad_joints_exit_2(tmp_path, capsys, parent, extra, word):
    """What is not built or not valid: exit 2 and one line naming the key."""
    code, err = cli_error(main, tmp_path, capsys, BAD.format(parent=parent, extra=extra))
    assert code == 2
    assert len(err.splitlines()) == 1 and word in err


EXAMPLE = pathlib.Path(__file__).resolve().parent.parent / "examples" / "hybrid_arm.toml"


def test_the_hybrid_arm_runs_through_the_cli(tmp_path, capsys):
    """`statics`, `simulate`, `check` and `render` on examples/hybrid_arm.toml, exit 0; at the
    equilibrium the shoulder's spring torque k (θ − θ*) balances the weights beyond it:
    K q = G on the shoulder's coordinate (the rows of a joint hold k and its own G only)."""
    ex = str(EXAMPLE)
    out = run_example(main, EXAMPLE, tmp_path, capsys)
    model = pcs_sym.build_model(pcs_sym.load_config(ex))
    q = np.asarray(out["q"])
    j = list(model.model.basis.names).index("joint:upper.kz")
    G = np.asarray(model.G(q)).ravel()
    assert abs(0.6 * q[j] - G[j]) <= 1e-9 * abs(G[j])
    assert abs(q[j]) > 1e-2  # the weights turn the shoulder off its rest angle


def rodrigues(psi):
    """exp(ψ̂) and the right Jacobian J_r(ψ) of SO(3) (ω_body = J_r ψ̇)."""
    th = float(np.linalg.norm(psi))
    A = np.array([[0, -psi[2], psi[1]], [psi[2], 0, -psi[0]], [-psi[1], psi[0], 0]])
    R = np.eye(3) + np.sin(th) / th * A + (1 - np.cos(th)) / th**2 * A @ A
    J = np.eye(3) - (1 - np.cos(th)) / th**2 * A + (th - np.sin(th)) / th**3 * A @ A
    return R, J


def test_spherical_joint_holds_a_conical_pendulum():
    """A rigid body (axisymmetric about its link) on a spherical joint, started on the cone
    of half-angle α at the precession rate Ω² = m g l / ((I_⊥ + m l² − I_x) cos α) (Euler's
    equations about the pivot, steady precession): over 2 s its link keeps the angle α to
    the vertical and turns at Ω, both within 1e-8 rad."""
    m_, l, Ix, Ip = 0.3, 0.25, 2e-4, 6e-4
    cfg = robot(
        [
            {
                "name": "bob",
                "kind": "rigid",
                "mass": m_,
                "com": [l, 0, 0],
                "inertia": [[Ix, 0, 0], [0, Ip, 0], [0, 0, Ip]],
            }
        ],
        [{"parent": "world", "child": "bob", "kind": "spherical", "rotation": DOWN}],
    )
    model = pcs_sym.build_model(cfg)
    assert model.n == 4 and model.model.basis.names[1:] == tuple(
        f"joint:bob.{k}" for k in ("kx", "ky", "kz")
    )
    alpha = 0.5
    Omega = np.sqrt(m_ * G * l / ((Ip + m_ * l**2 - Ix) * np.cos(alpha)))
    psi0 = np.array([0.0, 0.0, alpha])  # x_J (down) tilted towards world +x
    R0, Jr = rodrigues(psi0)
    R_J = np.array(DOWN, dtype=float)
    w_body = R0.T @ R_J.T @ np.array([0.0, Omega, 0.0])  # Ω about the world's vertical
    x0 = np.concatenate([[0.0], psi0, [0.0], np.linalg.solve(Jr, w_body)])
    traj = simulate(model, 2.0, x0, method="DOP853", rtol=1e-12, atol=1e-14, dt_out=0.05)
    assert traj.success
    links = np.array([R_J @ rodrigues(q[1:])[0] @ [1.0, 0, 0] for q in traj.q])
    cone = np.arccos(-links[:, 1])  # the angle to the downward vertical
    assert np.abs(cone - alpha).max() <= 1e-8
    azimuth = np.unwrap(np.arctan2(-links[:, 2], links[:, 0]))
    assert np.abs(azimuth - Omega * traj.t).max() <= 1e-8
    assert Omega * traj.t[-1] > 2 * np.pi  # more than a turn
