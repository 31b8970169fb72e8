"""`reach` (inverse statics) on closed chains and on any body point.

References independent of the reach NLP:

- forward statics (`solve_statics`, its own Newton homotopy) at the u that reach returns: the
  platform of the parallel robot at the target (1e-9 L) and the weld's multipliers equal;
- the mirror symmetry of the parallel robot about x = 0: a target on the axis needs equal
  tensions in the two mirrored cables, leaves the platform level and the rods mirrored, and
  the platform's statics by hand gives the weld's vertical force −W/2 (the cables are
  internal to each rod: only the weight is shared);
- the weld itself: the platform's right end (``--point``) is the right rod's tip, so both
  targets need the same inputs;
- the reduced Hessian against central differences of r(q, u) − A(q)ᵀλ (λ held) on the null
  space of A;
- the examples through the CLI (the docs' commands), and bad points (exit 2, one line).
"""

import json
import pathlib

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.constraints import null_space
from pcs_sym.frames import frame_pose_world
from pcs_sym.inverse_statics import inverse_statics, point_pose_function
from pcs_sym.statics import constraint_equations, statics_residual

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"
L, G0, MASS = 0.2, 9.81, 0.05  # the parallel robot's rod length, g, platform mass
W = MASS * G0  # the platform's weight (N)
#: the mirror x → −x on a planar rod's q (kz, ex, ey per section): bending and shear flip
MIRROR = np.array([-1.0, 1.0, -1.0])
#: the docs' targets (docs/constraints.md, docs/bodies.md)
ON_AXIS = [0.0, 0.1729, 0.0]  # below the platform's rest height 0.1731 m
PINNED_MID = ["0.1001503008", "-0.0089106384", "0"]  # forward statics at u = 0.5, --at 0.1
FINGER2_TIP = ["-0.0120929978", "0.0209456866", "-0.1088115642"]  # at u = (0, 1, 0)


@pytest.fixture(scope="module")
def robot():
    return pcs_sym.build_model(pcs_sym.load_config(EXAMPLES / "parallel_robot.toml"))


def pose(model, q, frame, at=None, offset=None):
    """g_WF of a named frame at numeric q (frame_pose_world as a Function of q)."""
    g = frame_pose_world(model.model, model.q, frame, at, offset)
    return np.asarray(ca.Function("g", [model.q], [g])(q), dtype=float)


def test_reach_on_the_loop_agrees_with_forward_statics(robot):
    """Unequal tensions (3, 1) N place the platform; reach finds them again (two inputs, two
    target components: unique, 1e-6 relative), forward statics at reach's u puts the platform
    at the target within 1e-9 L, and its weld multipliers equal reach's within 1e-8 of the
    largest; the loop is closed (violation ≤ 1e-12 m) and the equilibrium stable."""
    st = pcs_sym.solve_statics(robot, u=[3.0, 1.0])
    target = pose(robot, st.q, "platform")[:3, 3]
    assert abs(target[0]) > 1e-4  # unequal tensions do move it sideways (≈ 0.3 mm)
    res = inverse_statics(robot, target, body="platform")
    assert res.reachable is True and res.body == "platform" and res.at is None
    np.testing.assert_allclose(res.u, [3.0, 1.0], rtol=1e-6)
    fwd = pcs_sym.solve_statics(robot, u=res.u)
    assert fwd.converged
    assert np.linalg.norm(pose(robot, fwd.q, "platform")[:3, 3] - target) <= 1e-9 * L
    lam = np.asarray(fwd.constraint_forces)
    assert res.constraint_forces is not None and res.constraints is not None
    assert res.constraint_forces.shape == lam.shape == (6,)
    assert np.max(np.abs(res.constraint_forces - lam)) <= 1e-8 * np.max(np.abs(lam))
    assert res.constraint_violation is not None and res.constraint_violation <= 1e-12
    assert res.constraints[0]["kind"] == "weld" and res.constraints[0]["violation"] <= 1e-12
    assert res.residual <= 1e-9 and res.stable and res.min_eigenvalue > 0


def test_a_target_on_the_symmetry_axis_needs_equal_tensions(robot):
    """The target (0, 0.1729, 0), below the rest height on the mirror axis: equal tensions
    (1e-9 relative), the platform level (1e-9), the right rod the mirror of the left (1e-8
    of q), and the weld's vertical force −W/2 within 1e-9 W (the platform's statics by hand:
    the cables pull inside each rod, only the weight is shared), nothing out of the plane."""
    res = inverse_statics(robot, ON_AXIS, body="platform")
    assert res.reachable is True and res.tip_error <= 1e-9 * L
    assert res.u[0] > 0.1 and abs(res.u[0] - res.u[1]) <= 1e-9 * res.u[0]
    np.testing.assert_allclose(res.tip_rotation, np.eye(3), atol=1e-9)
    scale = np.max(np.abs(res.q))
    np.testing.assert_allclose(res.q[6:], np.tile(MIRROR, 2) * res.q[:6], atol=1e-8 * scale)
    assert res.constraint_forces is not None
    lam = res.constraint_forces
    assert abs(lam[4] + W / 2) <= 1e-9 * W
    np.testing.assert_allclose(lam[[0, 1, 5]], 0.0, atol=1e-14)


def test_the_platforms_right_end_is_the_right_rods_tip(robot):
    """``--point`` on a rigid body: the platform's right end (0.05, 0, 0) is welded to the
    right rod's tip, so reaching a target with either point needs the same u (1e-7
    relative) and puts both points there (1e-9 L)."""
    st = pcs_sym.solve_statics(robot, u=[1.0, 2.5])
    end = np.eye(4)
    end[0, 3] = 0.05
    target = pose(robot, st.q, "platform", offset=end)[:3, 3]
    by_point = inverse_statics(robot, target, body="platform", point=[0.05, 0, 0])
    by_rod = inverse_statics(robot, target, body="right")
    assert by_point.reachable is True and by_rod.reachable is True
    assert by_point.point == (0.05, 0.0, 0.0) and by_rod.at == pytest.approx(L)
    np.testing.assert_allclose(by_point.u, by_rod.u, rtol=1e-7)
    np.testing.assert_allclose(by_point.u, [1.0, 2.5], rtol=1e-6)
    tip = pose(robot, by_point.q, "right")[:3, 3]
    assert np.linalg.norm(tip - target) <= 1e-9 * L


def test_the_loops_stability_is_the_reduced_hessian(robot):
    """min_eigenvalue is the smallest eigenvalue of Zᵀ H Z, H = −∂(r − Aᵀλ)/∂q at λ held,
    here by central differences (step 1e-6, 1e-6 relative), Z the null space of A."""
    res = inverse_statics(robot, ON_AXIS, body="platform")
    keep = robot.constraint_terms.keep
    lam = np.asarray(res.constraint_forces)[keep]
    r = statics_residual(robot)
    phi_A = constraint_equations(robot)

    def force(q):
        A = np.asarray(phi_A(q)[1], dtype=float)
        return np.asarray(r(q, 1.0, res.u, np.zeros(6)), dtype=float).ravel() - A.T @ lam

    h, n = 1e-6, robot.n
    H = -np.column_stack(
        [(force(res.q + h * e) - force(res.q - h * e)) / (2 * h) for e in np.eye(n)]
    )
    Z = null_space(np.asarray(phi_A(res.q)[1], dtype=float))
    reduced = Z.T @ (0.5 * (H + H.T)) @ Z
    smallest = float(np.min(np.linalg.eigvalsh(reduced)))
    assert Z.shape[1] == n - len(keep)
    assert res.min_eigenvalue == pytest.approx(smallest, rel=1e-6)


def test_a_finger_of_the_gripper_by_name():
    """``body = "finger2"`` (a rod body of a tree, no loop): its tip at a target made by
    forward statics at u = (0, 1, 0) is reached, and forward statics at reach's u puts it
    there (1e-8 of the finger's length); its plane at 120° is no coordinate plane. Its own
    cable carries the 1 N (1e-5), the other two below 1e-5 N."""
    model = pcs_sym.build_model(pcs_sym.load_config(EXAMPLES / "gripper.toml"))
    st = pcs_sym.solve_statics(model, u=[0.0, 1.0, 0.0])
    target = np.asarray(point_pose_function(model, body="finger2")(st.q))[:3, 3]
    res = inverse_statics(model, target, body="finger2")
    assert res.reachable is True and res.at == pytest.approx(0.1)
    assert res.constraint_forces is None  # no loop: no multipliers
    fwd = pcs_sym.solve_statics(model, u=res.u)
    tip = np.asarray(point_pose_function(model, body="finger2")(fwd.q))[:3, 3]
    assert np.linalg.norm(tip - target) <= 1e-8 * 0.1
    assert res.u[1] == pytest.approx(1.0, rel=1e-5)  # its own cable does it
    assert max(res.u[0], res.u[2]) <= 1e-5  # the others slack (docs/bodies.md)


def test_the_examples_through_the_cli(cli_json):
    """The docs' commands: exit 0 and reachable on the three examples, with the keys and
    shapes of `statics` on a loop; the pinned arm's single cable found again (0.5 N, 1e-6)."""
    code, out = cli_json(
        "reach",
        "--config",
        str(EXAMPLES / "parallel_robot.toml"),
        "--body",
        "platform",
        "--target",
        *map(str, ON_AXIS),
        "--json",
    )
    assert code == 0 and out["reachable"] is True and out["body"] == "platform"
    assert len(out["constraint_forces"]) == 6 and len(out["constraints"]) == 1
    assert out["point"] == [0.0, 0.0, 0.0] and out["at"] is None
    argv = ["--config", str(EXAMPLES / "pinned_arm.toml"), "--at", "0.1", "--json"]
    code, out = cli_json("reach", "--target", *PINNED_MID, *argv)
    assert code == 0 and out["reachable"] is True and out["least_squares"] is True
    assert out["u"][0] == pytest.approx(0.5, rel=1e-6)
    assert len(out["constraint_forces"]) == 3 and out["constraint_violation"] <= 1e-12
    argv = ["--config", str(EXAMPLES / "gripper.toml"), "--body", "finger2", "--json"]
    code, out = cli_json("reach", "--target", *FINGER2_TIP, *argv)
    assert code == 0 and out["reachable"] is True and out["body"] == "finger2"
    assert "constraint_forces" not in out
    assert out["u"][1] == pytest.approx(1.0, rel=1e-5) and max(out["u"][0], out["u"][2]) <= 1e-5


@pytest.mark.parametrize(
    ("config", "extra", "words"),
    [
        ("parallel_robot", ["--body", "plat"], "body: expected a rod or a movable rigid body"),
        ("parallel_robot", ["--body", "right", "--at", "0.3"], "at: expected an arc length"),
        ("parallel_robot", ["--body", "platform", "--at", "0.1"], "at: only on a rod"),
        ("gripper", ["--body", "palm"], "fixed to the world"),
    ],
)
def test_bad_points_exit_2_with_one_line(capsys, config, extra, words):
    argv = ["reach", "--config", str(EXAMPLES / f"{config}.toml"), "--target", "0", "0.1", "0"]
    assert main([*argv, *extra, "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" or "error" in json.loads(captured.out)
    err = captured.err.strip()
    assert len(err.splitlines()) == 1 and words in err
