"""Universal joints ([[joints]] kind universal, docs/bodies.md).

References written here, independent of pcs_sym.algorithms: the Lagrangian T − V of a rigid
body hung on the joint, R = exp(θ₁ â₁) exp(θ₂ â₂) written as two elementary rotations and
differentiated by CasADi here into the Euler–Lagrange equations (integrated by scipy's
solve_ivp), and the moment balance of the weight about the pivot.
"""

import json

import casadi as ca
import numpy as np
import pytest
import scipy.integrate

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.simulate import simulate

from .conftest import check_properties, cli_error
from .test_joints import BAD, G, hybrid, robot

M_B = 0.3
COM = np.array([0.03, -0.2, 0.02])  # hanging down (world −y) from the pivot
I_C = np.array([[2e-4, 3e-5, -2e-5], [3e-5, 3e-4, 1e-5], [-2e-5, 1e-5, 2.5e-4]])
PIVOT = [0.2, 0.0, 0.1]


def elementary(axis, th):
    """The rotation by ``th`` about the coordinate axis 0, 1 or 2 (CasADi or numbers)."""
    c, s = ca.cos(th), ca.sin(th)
    rows = {
        0: [[1, 0, 0], [0, c, -s], [0, s, c]],
        1: [[c, 0, s], [0, 1, 0], [-s, 0, c]],
        2: [[c, -s, 0], [s, c, 0], [0, 0, 1]],
    }[axis]
    return ca.vertcat(*[ca.horzcat(*r) for r in rows])


def hung(axes=((1, 0, 0), (0, 1, 0)), stiffness=(0.0, 0.0), damping=(0.0, 0.0), rest=(0.0, 0.0)):
    """The rigid body on a universal joint on the world (joint frame: the world's axes;
    ``axes`` None: the default ones)."""
    joint = {
        "parent": "world",
        "child": "bob",
        "kind": "universal",
        "position": PIVOT,
        "stiffness": list(stiffness),
        "damping": list(damping),
        "rest": list(rest),
    }
    if axes is not None:
        joint["axes"] = [list(a) for a in axes]
    body = {"name": "bob", "kind": "rigid", "mass": M_B, "com": COM.tolist()}
    return robot([{**body, "inertia": I_C.tolist()}], [joint])


def lagrange(axes, stiffness, damping, rest):
    """(M(θ), θ̈(θ, θ̇)) of L = ½ ωᵀ I_c ω + ½ m |v_c|² − m G p_c,y − ½ Σ k (θ − θ*)²
    with R = R_a1(θ₁) R_a2(θ₂) (coordinate axes a1, a2), ω̂ = Rᵀ Ṙ, p_c = R c, and the
    dampers −c θ̇: Euler–Lagrange by CasADi's derivatives."""
    th, w = ca.SX.sym("th", 2), ca.SX.sym("w", 2)
    R = ca.mtimes(elementary(axes[0], th[0]), elementary(axes[1], th[1]))
    R_dot = ca.reshape(ca.jtimes(ca.vec(R), th, w), 3, 3)
    W = ca.mtimes(R.T, R_dot)
    omega = ca.vertcat(W[2, 1], W[0, 2], W[1, 0])
    p_c = ca.mtimes(R, ca.DM(COM))
    v_c = ca.jtimes(p_c, th, w)
    T = 0.5 * ca.dot(omega, ca.mtimes(ca.DM(I_C), omega)) + 0.5 * M_B * ca.dot(v_c, v_c)
    k, c, r = (ca.DM(list(v)) for v in (stiffness, damping, rest))
    V = M_B * G * p_c[1] + 0.5 * ca.dot(k * (th - r), th - r)
    L = T - V
    M = ca.hessian(T, w)[0]
    rhs = ca.gradient(L, th) - ca.mtimes(ca.jacobian(ca.gradient(L, w), th), w) - c * w
    return (
        ca.Function("M", [th], [M]),
        ca.Function("acc", [th, w], [ca.solve(M, rhs)]),
        ca.Function("E", [th, w], [T + V, T]),
    )


@pytest.mark.parametrize("axes", [(0, 1), (1, 2)], ids=["x-then-y", "default-y-then-z"])
def test_mass_matrix_is_the_lagrangian_one(axes, rng):
    """M's joint block equals ∂²T/∂θ̇² of the Lagrangian (1e-13), for axes x then y and for
    the default axes (the joint frame's y, then z)."""
    cfg = hung(axes=None if axes == (1, 2) else [np.eye(3)[a] for a in axes])
    if axes == (1, 2):
        assert cfg.joints[0].axes == ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    model = pcs_sym.build_model(cfg)
    assert model.model.basis.names[1:] == ("joint:bob.1.kz", "joint:bob.2.kz")
    M_ref = lagrange(axes, (0, 0), (0, 0), (0, 0))[0]
    for _ in range(3):
        q = np.concatenate([[0.0], rng.uniform(-1.5, 1.5, 2)])
        M = np.asarray(model.M(q))
        np.testing.assert_allclose(M[1:, 1:], np.asarray(M_ref(q[1:])), rtol=0, atol=1e-13)
        assert np.abs(M[0, 1:]).max() == 0.0  # the [rod] beside it: another branch


PARAMS = {"stiffness": (0.05, 0.02), "damping": (2e-3, 1e-3), "rest": (0.1, -0.2)}
#: the swing's start: θ (rad) and θ̇ (rad/s)
TH0, W0 = np.array([0.5, -0.4]), np.array([0.3, 1.0])


def test_motion_matches_the_euler_lagrange_equations():
    """2 s of swing with per-axis springs, dampers and rest angles from θ = (0.5, −0.4) rad,
    θ̇ = (0.3, 1.0) rad/s: the joint angles θ = θ* + q equal solve_ivp of the Lagrangian's
    equations within 1e-8 rad (both DOP853, rtol 1e-12)."""
    model = pcs_sym.build_model(hung(**PARAMS))
    rest = np.array(PARAMS["rest"])
    x0 = np.concatenate([[0.0], TH0 - rest, [0.0], W0])
    traj = simulate(model, 2.0, x0, method="DOP853", rtol=1e-12, atol=1e-14, dt_out=0.02)
    assert traj.success
    theta = traj.q[:, 1:] + rest
    assert np.ptp(theta[:, 0]) > 0.3 and np.ptp(theta[:, 1]) > 0.3  # both axes swing
    assert np.abs(traj.q[:, 0]).max() == 0.0  # the hanging [rod] stays at rest
    assert np.abs(theta - reference_swing(traj.t)).max() <= 1e-8


def reference_swing(t_eval):
    """solve_ivp (DOP853, rtol 1e-12) of the Lagrangian's equations from the start below."""
    acc = lagrange((0, 1), **PARAMS)[1]
    return (
        scipy.integrate.solve_ivp(
            lambda t, x: np.concatenate([x[2:], np.asarray(acc(x[:2], x[2:])).ravel()]),
            (0.0, float(t_eval[-1])),
            np.concatenate([TH0, W0]),
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
            t_eval=t_eval,
        )
        .y[:2]
        .T
    )


def test_the_compiled_dopri5_matches_the_euler_lagrange_equations():
    """The generated-C dopri5 loop on the two sections: 2 s of the same swing equal the
    Lagrangian's within 1e-8 rad (rtol 1e-10)."""
    model = pcs_sym.build_model(hung(**PARAMS))
    rest = np.array(PARAMS["rest"])
    x0 = np.concatenate([[0.0], TH0 - rest, [0.0], W0])
    traj = simulate(model, 2.0, x0, method="dopri5", rtol=1e-10, atol=1e-12, dt_out=0.05)
    assert traj.success and traj.summary()["method"] == "dopri5"
    assert np.abs(traj.q[:, 1:] + rest - reference_swing(traj.t)).max() <= 1e-8


def test_energy_is_conserved_without_damping():
    """Springs, no dampers: E(t) constant to 1e-8 of the largest kinetic energy over 2 s
    (DOP853, rtol 1e-12); E − (T + V) of the Lagrangian is a constant (the [rod]'s own
    energy; 1e-9) and the kinetic energies are equal (1e-12)."""
    params = {**PARAMS, "damping": (0.0, 0.0)}
    model = pcs_sym.build_model(hung(**params))
    rest = np.array(params["rest"])
    x0 = np.array([0.0, 0.9, -0.6, 0.0, 0.5, 2.0])
    traj = simulate(model, 2.0, x0, method="DOP853", rtol=1e-12, atol=1e-14, dt_out=0.01)
    assert traj.success
    pairs = zip(traj.q, traj.dq, strict=True)
    E = np.array([[float(v) for v in model.energy(q, dq)[:2]] for q, dq in pairs])
    scale = E[:, 1].max()
    assert scale > 0.01  # J: a real swing
    assert np.abs(E[:, 0] - E[0, 0]).max() <= 1e-8 * scale
    # the model's energy minus the Lagrangian's is the constant offset of the pivot's height
    E_ref = lagrange((0, 1), **params)[2]
    diff = [E[i, 0] - float(E_ref(traj.q[i, 1:] + rest, traj.dq[i, 1:])[0]) for i in (0, -1)]
    assert abs(diff[1] - diff[0]) <= 1e-9 * scale
    kinetic_ref = float(E_ref(traj.q[-1, 1:] + rest, traj.dq[-1, 1:])[1])
    assert abs(E[-1, 1] - kinetic_ref) <= 1e-12 * scale


def test_statics_is_the_moment_balance_of_the_weight():
    """With springs k = (0.5, 0.3) N m/rad about rest (0.2, −0.3) rad, the weight m g at the
    centre of mass p_c = R c turns the joint until k_i (θ_i − θ*_i) = a_i · (p_c × m g),
    a₁ = x and a₂ = R_x(θ₁) y the two axes in the world (1e-9 of the moment)."""
    k, rest = np.array([0.5, 0.3]), np.array([0.2, -0.3])
    model = pcs_sym.build_model(hung(stiffness=k, rest=rest))
    st = pcs_sym.solve_statics(model)
    assert st.converged
    th = st.q[1:] + rest
    R1 = np.asarray(elementary(0, th[0]))
    R = R1 @ np.asarray(elementary(1, th[1]))
    moment = np.cross(R @ COM, M_B * np.array([0.0, -G, 0.0]))
    tau = np.array([moment[0], (R1 @ [0.0, 1.0, 0.0]) @ moment])
    assert np.abs(tau).min() > 1e-2  # N m: both axes loaded
    np.testing.assert_allclose(k * st.q[1:], tau, rtol=0, atol=1e-9 * np.abs(tau).max())


def test_properties_with_a_universal_joint(rng):
    """The tree of tests/test_joints.py with the arm on a universal joint (axes tilted, not
    perpendicular): M SPD, Ṁ − 2C̄ skew, C q̇ = Christoffel, Y Θ = τ and Y_r Θ, and K's
    joint entries are the per-axis stiffnesses alone."""
    model = pcs_sym.build_model(hybrid("universal"))
    assert model.n == 6 + 2 + 2 + 6
    for M in check_properties(model, rng, samples=2, atol_christoffel=1e-13):
        assert np.linalg.eigvalsh(0.5 * (M + M.T)).min() > 0
    names = list(model.model.basis.names)
    K = np.asarray(model.K_matrix)
    for name, k in (("joint:arm.1.kz", 0.3), ("joint:arm.2.kz", 0.4)):
        i = names.index(name)
        assert K[i, i] == k and np.count_nonzero(K[i]) == 1


UNIVERSAL_TOML = """
[rod]
sections = 1
length = 0.1
radius = 0.005
youngs_modulus = 1e6
density = 1000.0
strain_modes = ["kz"]
[environment]
gravity = [0, 0, -9.81]
[[bodies]]
name = "bob"
kind = "rigid"
mass = 0.2
com = [0.15, 0.0, 0.0]
inertia = [[1e-5, 0, 0], [0, 2e-4, 0], [0, 0, 2e-4]]
shape = {kind = "sphere", radius = 0.02}
[[joints]]
parent = "rod"
child = "bob"
kind = "universal"
stiffness = [0.2, 0.1]
damping = 0.01
rest = [0.0, 0.3]
limits = [[-0.2, 0.2], [-0.5, 0.5]]
"""


def test_a_universal_joint_runs_through_the_cli(tmp_path, capsys):
    """`info`, `statics` (with `joint_limits`), `modes`, `check`, `simulate` and `render` on a
    body on a universal joint at the [rod]'s tip, each exiting 0."""
    cfg = tmp_path / "u.toml"
    cfg.write_text(UNIVERSAL_TOML)
    run = lambda *a: (main([*a, "--config", str(cfg), "--json"]), capsys.readouterr().out)  # noqa: E731
    code, out = run("info")
    assert code == 0 and json.loads(out)["dof_per_section"] == [1, 1, 1]
    code, out = run("statics")
    assert code == 0
    st = json.loads(out)
    assert [r["joint"] for r in st["joint_limits"]] == ["joint:bob.1", "joint:bob.2"]
    for row in st["joint_limits"]:
        assert row["lo"] <= row["value"] + 1e-3 and row["value"] <= row["hi"] + 1e-3
    code, out = run("modes")
    assert code == 0 and len(json.loads(out)["frequencies_hz"]) == 3
    code, out = run("check", "--samples", "2")
    assert code == 0 and json.loads(out)["passed"] is True
    code, _ = run("simulate", "--controller", "none", "--time", "0.05", "--method", "RK45")
    assert code == 0
    png = tmp_path / "u.png"
    assert main(["render", "--config", str(cfg), "--statics", "--out", str(png)]) == 0
    assert png.stat().st_size > 0


@pytest.mark.parametrize(
    "extra, word",
    [
        ('kind = "universal"\naxes = [[1, 0, 0]]', "axes"),
        ('kind = "universal"\naxes = [[1, 0, 0], [0, 2, 0]]', "axes[1]"),
        ('kind = "universal"\naxes = [[1, 0, 0], [-1, 0, 0]]', "parallel"),
        ('kind = "universal"\naxis = [0, 0, 1]', "axis"),
        ('kind = "revolute"\naxes = [[1, 0, 0], [0, 1, 0]]', "axes"),
        ('kind = "spherical"\naxes = [[1, 0, 0], [0, 1, 0]]', "axes"),
        ('kind = "universal"\nstiffness = [1, 2, 3]', "stiffness"),
        ('kind = "universal"\nrest = "a"', "rest"),
        ('kind = "revolute"\ndamping = [1, 2]', "damping"),
    ],
)
def test_bad_universal_joints_exit_2(tmp_path, capsys, extra, word):
    code, err = cli_error(main, tmp_path, capsys, BAD.format(parent="rod", extra=extra))
    assert code == 2
    assert len(err.splitlines()) == 1 and word in err


def rodrigues(a, th):
    """exp(th â) of a unit axis a (Rodrigues' formula)."""
    A = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(th) * A + (1 - np.cos(th)) * A @ A


def test_a_rod_on_a_universal_joint_is_the_rod_turned_by_its_angles(rng):
    """At angles θ = θ* + q on the tilted axes a₁, a₂ the arm's M block, N rows and gravity
    equal those of the arm on a fixed joint turned by exp(θ₁ â₁) exp(θ₂ â₂) (Rodrigues)."""
    a1, a2 = np.array([0.0, 0.6, 0.8]), np.array([0.8, 0.0, 0.6])
    theta = np.array([0.7, -0.4])
    R = rodrigues(a1, theta[0]) @ rodrigues(a2, theta[1])
    uni = pcs_sym.build_model(hybrid("universal"))
    fixed = pcs_sym.build_model(hybrid("fixed", R.tolist()))
    names = list(uni.model.basis.names)
    # the arm's sections: s7, s8 after the joints' five; on the fixed joint s3, s4
    rename = {"s3": "s7", "s4": "s8"}
    fixed_names = [
        rename.get(x.split(".")[0], x.split(".")[0]) + x[2:] if x[0] == "s" else x
        for x in fixed.model.basis.names
    ]
    keep = [names.index(x) for x in fixed_names]
    arm = [names.index(x) for x in fixed_names if x[:3] in ("s7.", "s8.")]
    fixed_arm = [fixed_names.index(names[c]) for c in arm]
    q_f = rng.standard_normal(fixed.n)
    q = np.zeros(uni.n)
    q[keep] = q_f
    q[[names.index("joint:arm.1.kz"), names.index("joint:arm.2.kz")]] = theta - [0.1, -0.2]
    Mu, Mf = np.asarray(uni.M(q)), np.asarray(fixed.M(q_f))
    np.testing.assert_allclose(Mu[np.ix_(arm, arm)], Mf[np.ix_(fixed_arm, fixed_arm)], atol=1e-14)
    Nu, Nf = np.asarray(uni.N(q)), np.asarray(fixed.N(q_f))
    np.testing.assert_allclose(Nu[arm], Nf[fixed_arm], rtol=0, atol=1e-12 * np.abs(Nf).max())
    Gu, Gf = np.asarray(uni.G(q)).ravel(), np.asarray(fixed.G(q_f)).ravel()
    np.testing.assert_allclose(Gu[arm], Gf[fixed_arm], rtol=0, atol=1e-12 * np.abs(Gf).max())
