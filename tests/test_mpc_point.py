"""The MPC's task point on any body (``mpc --body/--at/--point``, ``--target``; ocp.tasks).

References written here: forward statics (``pcs_sym.solve_statics``) at the task's inputs and
the point's world position by ``frame_pose_world`` (the kinematics of the tree), not the
task's own numbers.
"""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from ocp import tasks
from ocp.cli import _target_inputs
from pcs_sym.body_point import body_point
from pcs_sym.cli import main
from pcs_sym.config import load_config
from pcs_sym.frames import frame_pose_world

HYBRID = "examples/hybrid_arm.toml"
#: a hand position the shoulder motor and the forearm cable reach (m, world)
TARGET = [-0.21, 0.09, 0.0]


@pytest.fixture(scope="module")
def arm():
    model = pcs_sym.build_model(load_config(HYBRID))
    q = ca.SX.sym("q", model.n)
    hand = ca.Function("hand", [q], [frame_pose_world(model.model, q, "hand")[0:3, 3]])
    return model, hand


def test_the_setpoint_task_weighs_and_measures_the_hand(arm):
    """p* is the hand at the statics equilibrium of T* (1e-9 m), and the tracking OCP's
    tip term weighs the hand's position (1e-12 m), not the mount's tip."""
    model, hand = arm
    point = body_point(model, "hand")
    tensions = np.array([0.1, 2.0])
    task = tasks.setpoint_task(model, tensions, u_max=np.array([0.5, 5.0]), point=point)
    st = pcs_sym.solve_statics(model, u=tensions)
    p_hand = np.asarray(hand(st.q)).ravel()
    assert np.max(np.abs(task.extras["p_star"] - p_hand)) < 1e-9
    assert np.linalg.norm(p_hand - np.asarray(model.tip_pose(st.q))[:3, 3]) > 0.1  # not the tip
    problem = tasks.tracking_ocp(task)
    assert np.max(np.abs(problem.tip_position(st.q) - p_hand)) < 1e-12
    assert tasks.task_summary(task)["point"] == {"body": "hand", "at": None, "point": [0, 0, 0]}


def test_a_target_gives_the_inputs_whose_equilibrium_puts_the_hand_there(arm):
    """Inverse statics' inputs: forward statics at them puts the hand at the target (1e-7 m)."""
    model, hand = arm
    u = _target_inputs(model, TARGET, body_point(model, "hand"))
    st = pcs_sym.solve_statics(model, u=u)
    assert st.converged
    assert np.max(np.abs(np.asarray(hand(st.q)).ravel() - TARGET)) < 1e-7


def test_cli_mpc_on_the_hand(capsys):
    """``mpc --body hand --target``: exit 0, the JSON's task names the hand and its target."""
    args = ["mpc", "--config", HYBRID, "--body", "hand", "--target", *map(str, TARGET)]
    code = main([*args, "--time", "0.2", "--no-codegen", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["success"]
    assert out["task"]["point"]["body"] == "hand"
    assert "hand [-0.21, 0.09, 0.0] m" in out["task"]["description"]


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--target", "5", "5", "5"], "not reachable"),
        (["--target", "0", "0", "0", "--tensions", "0.1", "1"], "either --target or --tensions"),
        (["--body", "elbow"], "expected"),
        (["--task", "tracking", "--target", "0", "0", "0"], "only the setpoint task"),
    ],
)
def test_bad_points_and_targets_exit_2(capsys, extra, needle):
    code = main(["mpc", "--config", HYBRID, *extra, "--time", "0.2", "--no-codegen"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and needle in err, err
