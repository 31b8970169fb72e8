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
- a slider-crank of two rigid links (a point on a rigid body, `--point`): the torques of the
  virtual-work balance and the two-link inverse kinematics, by hand;
- a pinned point: it stays at the pin whatever u (distance to an off target by hand);
- the reduced Hessian against central differences of r(q, u) − A(q)ᵀλ (λ held) on the null
  space of A;
- the examples through the CLI (the docs' commands), a `reach` sweep naming the platform,
  and bad points (exit 2, one line).
"""

import json
import pathlib

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.constraint_terms import perpendicular_axes
from pcs_sym.constraints import null_space
from pcs_sym.frames import frame_pose_world
from pcs_sym.inverse_statics import inverse_statics, point_pose_function
from pcs_sym.statics import constraint_equations, statics_residual

from .test_joints import DOWN
from .test_parallel_robot import G0, MIRROR, L, W

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"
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


#: the slider-crank's links (kg, m; DOWN: joint frames whose x axis points down) and line
M1, M2, C1, C2, L1, L2, X0 = 1.0, 0.5, 0.2, 0.15, 0.4, 0.3, 0.3


def test_a_pinned_point_cannot_move():
    """The pinned arm's tip is held at the pin (0.2, 0, 0): no target direction is left to
    impose. At the pin any u holds it, so the least effort is u ≈ 0 (≤ 1e-5 N, the ε‖q‖²
    tie-break); 1 cm from it nothing is nearer than the pin: not reachable, 0.01 m away
    (1e-9 m)."""
    model = pcs_sym.build_model(pcs_sym.load_config(EXAMPLES / "pinned_arm.toml"))
    at_pin = inverse_statics(model, [0.2, 0.0, 0.0])
    assert at_pin.reachable is True and not at_pin.least_squares and at_pin.u[0] <= 1e-5
    off = inverse_statics(model, [0.19, 0.0, 0.0])
    assert off.reachable is False and abs(off.tip_error - 0.01) <= 1e-9


def slider_crank():
    """Two rigid links on revolute joints hung from the world (x down, z out of the plane),
    the second link's end on the vertical line x = X0 (`point_on_line`, a slider), torques
    on both joints (a `generalized` actuator: also one on the short [rod] hanging beside)."""
    rod = {"sections": 1, "length": 0.1, "radius": 0.005, "strain_modes": ["kz"]}
    rigid = [
        {"name": f"l{k}", "kind": "rigid", "mass": m, "com": [c, 0, 0], "inertia": np.eye(3) * i}
        for k, m, c, i in ((1, M1, C1, 2e-4), (2, M2, C2, 3e-4))
    ]
    return pcs_sym.config_from_dict(
        {
            "rod": {**rod, "youngs_modulus": 1e6, "density": 1000.0, "shear_viscosity": 0.0},
            "base": {"rotation": DOWN, "position": [0.5, 0, 0]},
            "environment": {"gravity": [0, -G0, 0]},
            "loads": [],
            "actuators": [{"kind": "generalized", "min": -20.0, "max": 20.0}],
            "bodies": [{**b, "inertia": b["inertia"].tolist()} for b in rigid],
            "joints": [
                {"parent": "world", "child": "l1", "kind": "revolute", "rotation": DOWN},
                {"parent": "l1", "child": "l2", "kind": "revolute", "position": [L1, 0, 0]},
            ],
            "constraints": [
                {
                    "kind": "point_on_line",
                    "a": {"frame": "l2", "position": [L2, 0, 0]},
                    "b": {"frame": "world", "position": [X0, 0, 0]},
                    "axis": [0, 1, 0],
                }
            ],
        }
    )


def test_the_slider_cranks_torques_by_virtual_work():
    """The slider's end at (X0, −0.5): the angles are the two-link inverse kinematics (law
    of cosines, the elbow branch reach took; 1e-9 rad), the torques the least-norm τ of the
    virtual-work balance τ·z = ∂V/∂q·z along the motion z the slider allows (1e-8 of |τ|),
    V = −g (m₁ y₁ + m₂ y₂) written here, and the slider's force normal to its line with the
    magnitude of J_endᵀ F = ∂V/∂q − τ (1e-8); forward statics at τ holds the same q."""
    model = pcs_sym.build_model(slider_crank())
    Y = -0.5
    res = inverse_statics(model, [X0, Y, 0.0], body="l2", point=[L2, 0, 0])
    assert res.reachable is True and res.body == "l2" and res.point == (L2, 0.0, 0.0)
    rod, q1, q2 = res.q
    elbow = np.sign(q2) * np.arccos((X0**2 + Y**2 - L1**2 - L2**2) / (2 * L1 * L2))
    th1 = np.arctan2(X0, -Y) - np.arctan2(L2 * np.sin(elbow), L1 + L2 * np.cos(elbow))
    th2 = th1 + elbow  # absolute angles from the downward vertical
    assert abs(q1 - th1) <= 1e-9 and abs(q2 - elbow) <= 1e-9 and abs(rod) <= 1e-9
    s1, c1, s2, c2 = np.sin(th1), np.cos(th1), np.sin(th2), np.cos(th2)
    dV = G0 * np.array([(M1 * C1 + M2 * L1) * s1 + M2 * C2 * s2, M2 * C2 * s2])  # ∂V/∂(q1, q2)
    J_end = np.array([[L1 * c1 + L2 * c2, L2 * c2], [L1 * s1 + L2 * s2, L2 * s2]])
    z = np.array([J_end[0, 1], -J_end[0, 0]])  # δx_end = 0: the slider's motion
    tau = (dV @ z) / (z @ z) * z
    assert np.max(np.abs(res.u[1:] - tau)) <= 1e-8 * np.linalg.norm(tau)
    assert abs(res.u[0]) <= 1e-9  # the [rod] hangs straight: no torque of its own
    force = np.linalg.solve(J_end.T, dV - tau)  # the slider's force on the end, world
    assert abs(force[1]) <= 1e-9 * abs(force[0])  # normal to the line (frictionless)
    lam = np.asarray(res.constraint_forces)
    normals = perpendicular_axes([0, 1, 0])  # the rows' directions (docs/constraints.md)
    np.testing.assert_allclose(lam @ normals, [force[0], force[1], 0], atol=1e-8 * abs(force[0]))
    fwd = pcs_sym.solve_statics(model, u=res.u)
    assert fwd.converged and np.max(np.abs(fwd.q - res.q)) <= 1e-9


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


def test_a_reach_sweep_names_the_platform(tmp_path, robot, cli_json):
    """A `reach` sweep with ``body = "platform"`` over one job: its row reaches the target
    that tensions (3, 1) N made (forward statics), with those tensions (1e-6 relative)."""
    from pcs_sym.sweep import find_table, read_table

    st = pcs_sym.solve_statics(robot, u=[3.0, 1.0])
    target = pose(robot, st.q, "platform")[:3, 3]
    spec = tmp_path / "reach.toml"
    spec.write_text(
        f'task = "reach"\nconfig = "{EXAMPLES / "parallel_robot.toml"}"\n[task_options]\n'
        f'target = {target.tolist()}\nbody = "platform"\n[grid]\n"actuators[0].max" = [10.0]\n'
    )
    code, out = cli_json(
        "sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "0", "--json"
    )
    assert code == 0 and out["done"] == 1
    (row,) = read_table(find_table(tmp_path / "o"))
    assert row["reachable"] is True and row["tip_error"] <= 1e-8 * L
    np.testing.assert_allclose([row["u[0]"], row["u[1]"]], [3.0, 1.0], rtol=1e-6)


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
