"""Joint motors ([[actuators]] kind = "joint"; docs/bodies.md, "Motors on joints").

References written here, independent of pcs_sym.algorithms: a pendulum held by a torque
τ = m g c sin θ, a mass held on a prismatic joint by f = m g (its spring unstretched), a
body held on a spherical joint by τ_J = −(R c) × m g (the torques about the pivot), the
driven double pendulum's textbook equations integrated by scipy's solve_ivp, and the
hybrid arm's and the Y branch's CLI runs.
"""

import json
import pathlib

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.input_bounds import input_bounds
from pcs_sym.statics import solve_statics

from .conftest import cli_error
from .double_pendulum import DOWN, G, inertia, pendulum, robot, swing
from .test_joints import rodrigues

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"
HYBRID = str(EXAMPLES / "hybrid_arm.toml")
Y_BRANCH = str(EXAMPLES / "y_branch.toml")


def one_link(kind="revolute", motor=None, **joint):
    """A rigid link (0.3 kg, com 0.2 m along its x) on one joint from the world."""
    link = {"name": "link", "kind": "rigid", "mass": 0.3, "com": [0.2, 0, 0]}
    return robot(
        [{**link, "inertia": inertia(1e-4)}],
        [{"parent": "world", "child": "link", "kind": kind, **joint}],
        actuators=[{"kind": "joint", "joint": "link", **(motor or {})}],
    )


def test_revolute_motor_holds_the_pendulum_at_m_g_c_sin_theta():
    """A link hung down on a revolute joint: the torque τ holds it where τ = m g c sin θ
    (θ from the downward vertical), within 1e-10 rad; B is the unit column on θ."""
    model = pcs_sym.build_model(one_link(rotation=DOWN, motor={"min": -2.0, "max": 2.0}))
    assert model.n_u == 1
    np.testing.assert_array_equal(input_bounds(model), ([-2.0], [2.0]))
    j = list(model.model.basis.names).index("joint:link.kz")
    for theta in (0.3, -1.1, 2.0):
        tau = 0.3 * G * 0.2 * np.sin(theta)
        st = solve_statics(model, u=[tau], q0=np.eye(model.n)[j] * (theta + 0.05), tol=1e-12)
        assert st.converged
        assert abs(st.q[j] - theta) <= 1e-10
        B = np.asarray(model.B(st.q)).ravel()
        np.testing.assert_array_equal(B, np.eye(model.n)[j])


def test_prismatic_motor_holds_a_mass_with_m_g():
    """A mass m on a vertical prismatic joint with a spring k about ``rest``: the force
    f = m g holds it at rest (q = 0), f = 2 m g at m g / k above it (within 1e-12 m)."""
    m_, k = 0.3, 40.0
    cfg = one_link("prismatic", axis=[0, 1, 0], stiffness=k, rest=0.05)  # up the world's y
    model = pcs_sym.build_model(cfg)
    j = list(model.model.basis.names).index("joint:link.ez")
    for f, d in ((m_ * G, 0.0), (2 * m_ * G, m_ * G / k), (0.0, -m_ * G / k)):
        st = solve_statics(model, u=[f], tol=1e-12)
        assert st.converged
        assert abs(st.q[j] - d) <= 1e-12


def test_spherical_motor_torques_are_about_the_joint_frame_axes(rng):
    """A body on a spherical joint (frame J = the world's) at ψ, held by the torque
    τ_J = −(R c) × m g about the pivot (J components, three inputs): its generalized force
    B(ψ) τ_J balances the weight's, K q = G + B u on ψ within 1e-12 N m, for turns up to
    2 rad (where unit columns on ψ would be off by far more)."""
    model = pcs_sym.build_model(one_link("spherical", motor={"min": -1.0, "max": 1.0}))
    assert model.n_u == 3
    np.testing.assert_array_equal(input_bounds(model)[0], [-1.0] * 3)
    sl = model.model.basis.slices[-1]
    c, weight = np.array([0.2, 0, 0]), 0.3 * np.array([0.0, -G, 0.0])
    for _ in range(4):
        q = np.zeros(model.n)
        q[sl] = rng.uniform(-1.0, 1.0, 3)
        q[sl] *= rng.uniform(0.5, 2.0) / np.linalg.norm(q[sl])
        tau_J = -np.cross(rodrigues(q[sl])[0] @ c, weight)
        K, Gq = np.asarray(model.K_matrix), np.asarray(model.G(q)).ravel()
        B = np.asarray(model.B(q))
        residual = (K @ q - Gq - B @ tau_J)[sl]
        assert np.abs(residual).max() <= 1e-12
        assert np.abs(Gq[sl] + tau_J).max() > 1e-2  # the unit columns would not balance it
    np.testing.assert_allclose(np.asarray(model.B(np.zeros(model.n)))[sl], np.eye(3), atol=0)


class TorqueProgram:
    """Open-loop motor torques u(t) = (τ1(t), τ2(t)) for :func:`pcs_sym.simulate.simulate`."""

    n_z = 0

    def __init__(self, tau1, tau2):
        self.tau1, self.tau2 = tau1, tau2

    def expressions(self, model, t, q, dq, z):
        return ca.vertcat(self.tau1(t), self.tau2(t)), ca.SX(0, 1)


MOTORS = [{"kind": "joint", "joint": "l1"}, {"kind": "joint", "joint": "l2"}]


@pytest.fixture(scope="module")
def driven_pendulum():
    return pcs_sym.build_model(pendulum(actuators=MOTORS))


def torques():
    """τ1(t) = 0.8 sin 3t (world on link 1), τ2 = 0.15 (link 1 on link 2), N m; the same
    functions on floats and CasADi symbols."""
    return (lambda t: 0.8 * np.sin(3.0 * t) if isinstance(t, float) else 0.8 * ca.sin(3 * t)), (
        lambda t: 0.15
    )


@pytest.mark.parametrize("method, tol", [("DOP853", 1e-8), ("dopri5", 1e-6)])
def test_driven_double_pendulum_matches_the_textbook(driven_pendulum, method, tol):
    """2 s of the double pendulum driven by τ1(t) = 0.8 sin 3t and τ2 = 0.15 N m: the joint
    angles equal solve_ivp of the textbook equations with those torques, within 1e-8 rad
    (DOP853, rtol 1e-12) and 1e-6 rad (the compiled dopri5 loop, rtol 1e-10)."""
    tau1, tau2 = torques()
    law = TorqueProgram(tau1, tau2)
    rtol, atol = (1e-12, 1e-14) if method == "DOP853" else (1e-10, 1e-12)
    traj, th1, th2 = swing(
        driven_pendulum,
        2.0,
        method,
        rtol,
        atol,
        controller=law,
        torque=lambda t: (tau1(float(t)), tau2(t)),
    )
    free, f1, _ = swing(driven_pendulum, 2.0, "DOP853", 1e-8, 1e-10)
    assert np.abs(traj.q[:, 1] - free.q[:, 1]).max() > 0.1  # the motors drive it
    assert np.abs(traj.q[:, 1] - th1).max() <= tol
    assert np.abs(traj.q[:, 1] + traj.q[:, 2] - th2).max() <= tol


def test_motors_in_fd_id_and_the_regressor(driven_pendulum, rng):
    """The motors' u on both sides: q̈ = fd(q, q̇, u) makes id(q, q̇, q̈) = B u (id holds
    the loads F), and Y(q, q̇, q̈) Θ = B u + F (the regressor's τ side),
    both within 1e-10; the textbook's generalized forces are (τ1 − τ2, τ2) in the absolute
    angles, (τ1, τ2) on (θ1, φ2): B's joint block is the identity."""
    from pcs_sym.regressor import applied_force

    m = driven_pendulum
    for _ in range(3):
        q, dq, u = rng.uniform(-1, 1, m.n), rng.uniform(-1, 1, m.n), rng.uniform(-1, 1, 2)
        ddq = np.asarray(m.fd(q, dq, u)).ravel()
        tau = applied_force(m, q, u)
        force = np.asarray(m.id(q, dq, ddq)).ravel() + np.asarray(m.F(q)).ravel()
        assert np.abs(force - tau).max() <= 1e-10
        Y = np.asarray(m.Y(q, dq, ddq))
        assert np.abs(Y @ m.theta_nominal - tau).max() <= 1e-10
        np.testing.assert_array_equal(np.asarray(m.B(q))[1:], np.eye(2))


def test_the_ocp_keeps_each_motor_bounds(driven_pendulum):
    """The OCP's input kind and box: motors alone are "joint" (bounds from the config,
    −2 ≤ τ1 ≤ 2 and τ2 unbounded); beside a cable they take its kind and keep their own
    bounds while the tension's is [0, T_max]."""
    import ocp

    problem = ocp.declare_ocp(pcs_sym.build_model(pendulum(actuators=BOUNDED)), Q_q=1.0)
    assert problem.input_kind == "joint"
    np.testing.assert_array_equal(problem.u_min, [-2.0, -np.inf])
    np.testing.assert_array_equal(problem.u_max, [2.0, np.inf])
    cable = {"kind": "cable", "offset": [0, 0.004, 0], "until": 0.1, "max": 3.0}
    model = pcs_sym.build_model(pendulum(actuators=[*BOUNDED, cable]))
    problem = ocp.declare_ocp(model, Q_q=1.0)
    assert problem.input_kind == "cable"
    np.testing.assert_array_equal(problem.u_min, [-2.0, -np.inf, 0.0])
    np.testing.assert_array_equal(problem.u_max, [2.0, np.inf, 3.0])


BOUNDED = [{**MOTORS[0], "min": -2.0, "max": 2.0}, MOTORS[1]]


def run_json(capsys, args):
    code = main([*args, "--json"])
    out = capsys.readouterr().out
    return code, (json.loads(out) if code == 0 else out)


def test_hybrid_arm_statics_reach_and_mpc(capsys):
    """examples/hybrid_arm.toml (a shoulder motor, a forearm cable): `statics --u 0.1 2`
    converges with K q = G + τ on the shoulder (k = 0.6 N m/rad); `reach` of that tip
    finds inputs within the bounds that put the tip there (1e-9 m); `mpc` exits 0 (with
    explicit --tensions: its default is the four-cable task's)."""
    code, st = run_json(capsys, ["statics", "--config", HYBRID, "--u", "0.1", "2.0"])
    assert code == 0 and st["converged"]
    model = pcs_sym.build_model(pcs_sym.load_config(HYBRID))
    assert model.n_u == 2
    j = list(model.model.basis.names).index("joint:upper.kz")
    q = np.asarray(st["q"])
    Gj = float(np.asarray(model.G(q)).ravel()[j])
    assert abs(0.6 * q[j] - (Gj + 0.1)) <= 1e-9
    # the target docs/bodies.md gives `reach` (the mount's tip, 7 digits)
    np.testing.assert_allclose(st["tip_position"], [-0.0015920, 0.0499386, 0.0], atol=1e-7)
    target = [str(x) for x in st["tip_position"]]
    code, rc = run_json(capsys, ["reach", "--config", HYBRID, "--target", *target])
    assert code == 0 and rc["reachable"]
    assert rc["tip_error"] <= 1e-9
    assert -0.5 <= rc["u"][0] <= 0.5 and 0.0 <= rc["u"][1] <= 5.0
    args = ["mpc", "--config", HYBRID, "--tensions", "0.1", "2.0", "--time", "0.3"]
    code, mpc = run_json(capsys, [*args, "--horizon", "4", "--no-codegen"])
    assert code == 0
    assert mpc["constraint_violation"] <= 1e-6
    assert mpc["task"]["T_max_N"] > 0.5  # the cable's bound, not the motor's


def test_hybrid_arm_gravity_torque_is_about_a_tenth_of_a_newton_metre():
    """The arm's weight about the shoulder, rods straight: at most g Σ m_k r_k (upper link
    0.08 kg at 0.05 m, forearm ρ π r² ℓ at 0.16 m, hand 0.02 kg at 0.23 m) = 0.108 N m
    within 1e-3: the motor's ±0.5 N m holds it with room to move."""
    model = pcs_sym.build_model(pcs_sym.load_config(HYBRID))
    j = list(model.model.basis.names).index("joint:upper.kz")
    forearm = 1100.0 * np.pi * 0.006**2 * 0.12
    ref = 9.81 * (0.08 * 0.05 + forearm * 0.16 + 0.02 * 0.23)
    turns = np.linspace(-np.pi, np.pi, 721)
    peak = max(abs(float(np.asarray(model.G(np.eye(model.n)[j] * a)).ravel()[j])) for a in turns)
    assert abs(peak - ref) <= 1e-3 * ref
    assert 0.1 <= peak <= 0.12


def test_y_branch_cables_bend_each_branch(capsys):
    """examples/y_branch.toml: `statics --u 1 1` exits 0; each branch's cable curls it
    towards the other (the mirror image: opposite curvatures, equal within 1e-9)."""
    code, st = run_json(capsys, ["statics", "--config", Y_BRANCH, "--u", "1", "1"])
    assert code == 0 and st["converged"]
    _, rest = run_json(capsys, ["statics", "--config", Y_BRANCH])
    model = pcs_sym.build_model(pcs_sym.load_config(Y_BRANCH))
    names = list(model.model.basis.names)
    q, q0 = np.asarray(st["q"]), np.asarray(rest["q"])
    left, right = (names.index(f"s{k}.kz") for k in (3, 5))
    assert abs(q[left] + q[right]) <= 1e-9
    assert q[left] < q0[left] - 0.1  # the cable lifts the drooping branch


BAD = """
[rod]
sections = 1
length = 0.1
strain_modes = "planar"
[[bodies]]
name = "link"
kind = "rigid"
mass = 0.1
inertia = [[1e-5, 0, 0], [0, 1e-5, 0], [0, 0, 1e-5]]
[[joints]]
parent = "rod"
child = "link"
kind = "{kind}"
[[actuators]]
kind = "joint"
{extra}
"""


@pytest.mark.parametrize(
    "kind, extra, words",
    [
        ("fixed", 'joint = "link"', ("actuators[0].joint", "fixed joint")),
        ("revolute", 'joint = "hand"', ("actuators[0].joint", "'hand'")),
        ("revolute", "", ("actuators[0].joint", "missing")),
        ("revolute", 'joint = "link"\noffset = [0, 0.01, 0]', ("actuators[0].offset",)),
        ("revolute", 'joint = "link"\nmin = 1.0\nmax = -1.0', ("actuators[0].max",)),
    ],
)
def test_bad_joint_motors_exit_2(tmp_path, capsys, kind, extra, words):
    """A motor on a fixed joint, on an unknown joint, without a joint, with a cable's key or
    with empty bounds: exit 2, one line naming the key."""
    code, err = cli_error(main, tmp_path, capsys, BAD.format(kind=kind, extra=extra))
    assert code == 2
    assert len(err.splitlines()) == 1 and all(w in err for w in words), err
