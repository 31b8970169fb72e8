"""Closed chains across a tree of rods: the planar parallel robot (examples/parallel_robot.toml,
docs/constraints.md): two identical rods on the world at x = ∓d, leaning 30° inward, a rigid
platform fixed to the left rod's tip (a tree) and welded to the right rod's (a constraint).

References written here, independent of the code under test (the tree kinematics of frames,
the constraint rows, the KKT solves):

- by mirror symmetry about x = 0 under the platform's weight W at its centre, the platform
  translates vertically without turning, so each rod is a cantilever whose tip keeps its
  horizontal position and its rotation (a guided end) and carries W/2 downwards (the
  platform's statics by hand). The reference solves that one rod alone — the example's
  ``[rod]`` as a single-rod config, no bodies, no constraints — under a dead tip wrench
  (W/2 down, a horizontal force H, a moment M about z, world frame), with H and M found in
  this file by Newton's method on the two guided conditions. It runs the unconstrained
  tip-load statics of one rod: none of the tree passes, frames or constraint rows;
- the right rod's frames against a single-rod model of that rod on its own base pose;
- the energy T + U of the undamped loop, conserved (the weld does no work).
"""

from __future__ import annotations

import dataclasses
import pathlib

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.config import config_from_dict
from pcs_sym.errors import ConfigError
from pcs_sym.frames import frame_pose_world
from pcs_sym.simulate import simulate

EXAMPLE = pathlib.Path(__file__).resolve().parent.parent / "examples" / "parallel_robot.toml"
L, D, G0, MASS = 0.2, 0.15, 9.81, 0.05  # rod length, half spacing, g, platform mass
W = MASS * G0  # the platform's weight (N)
#: the mirror x → −x on a planar rod's q (kz, ex, ey per section): bending and shear flip
MIRROR = np.array([-1.0, 1.0, -1.0])


def pose(model, q, frame, at=None):
    """g_WF of a named frame at numeric q (frame_pose_world as a Function of q)."""
    g = frame_pose_world(model.model, model.q, frame, at)
    return np.asarray(ca.Function("g", [model.q], [g])(q), dtype=float)


@pytest.fixture(scope="module")
def robot():
    cfg = pcs_sym.load_config(EXAMPLE)
    model = pcs_sym.build_model(cfg)
    st = pcs_sym.solve_statics(model, tol=1e-12)
    assert st.converged and st.residual < 1e-12
    return cfg, model, st


@pytest.fixture(scope="module")
def guided(robot):
    """The single-rod reference (module docstring): (statics result, H, M)."""
    cfg = robot[0]
    one = pcs_sym.build_model(
        dataclasses.replace(cfg, bodies=(), joints=(), constraints=(), actuators=())
    )
    R0 = np.asarray(cfg.base.rotation)
    x_tip = cfg.base.position[0] + L * R0[0, 0]  # where the guided tip stays: −d + L sin 30°

    def conditions(x):
        st = pcs_sym.solve_statics(
            one, tip_force=[x[0], -W / 2, 0], tip_moment=[0, 0, x[1]], frame="world", tol=1e-13
        )
        assert st.converged
        turn = (R0.T @ np.asarray(st.tip_rotation))[1, 0]  # sin of the tip's rotation
        return np.array([st.tip_position[0] - x_tip, turn]), st

    x = np.zeros(2)
    for _ in range(10):
        r, st = conditions(x)
        if np.max(np.abs(r)) < 1e-15:
            break
        J = np.column_stack(
            [(conditions(x + h)[0] - conditions(x - h)[0]) / 2e-6 for h in 1e-6 * np.eye(2)]
        )
        x = x - np.linalg.solve(J, r)
    assert np.max(np.abs(r)) < 1e-14
    return st, x[0], x[1]


def test_symmetric_equilibrium_equals_the_guided_single_rod(robot, guided):
    """Each rod's equilibrium is the guided cantilever's: the left rod's q equal (1e-8
    relative), the right rod's its mirror; both tips, and the platform's centre midway, at
    the reference's tip and its mirror within 1e-8 L; the platform level."""
    cfg, model, st = robot
    ref, _, _ = guided
    q_ref = np.asarray(ref.q)
    scale = np.max(np.abs(q_ref))
    assert scale > 1e-3  # it does bend (≈ 5e-3 of curvature·length)
    np.testing.assert_allclose(st.q[:6], q_ref, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(st.q[6:], np.tile(MIRROR, 2) * q_ref, rtol=0, atol=1e-8 * scale)
    tip = np.asarray(ref.tip_position)
    mirrored = tip * [-1, 1, 1]
    g_right = pose(model, st.q, "right")
    g_plat = pose(model, st.q, "platform")
    np.testing.assert_allclose(st.tip_position, tip, atol=1e-8 * L)
    np.testing.assert_allclose(g_right[:3, 3], mirrored, atol=1e-8 * L)
    np.testing.assert_allclose(g_plat[:3, 3], [0.0, tip[1], 0.0], atol=1e-8 * L)
    np.testing.assert_allclose(g_plat[:3, :3], np.eye(3), atol=1e-8)
    assert tip[1] < L * np.cos(np.pi / 6) - 1e-5  # the platform did sink


def test_the_welds_force_is_the_load_share(robot, guided):
    """The weld's multipliers (on the right rod's tip, world frame, moment first): the
    vertical force −W/2 (the platform's statics by hand: each rod carries half its weight)
    within 1e-9 W, and the horizontal force and moment the mirror of the reference's H, M
    (1e-8 relative); nothing out of the plane."""
    _, _, st = robot
    _, H, M = guided
    lam = np.asarray(st.constraint_forces)
    np.testing.assert_allclose(lam[[0, 1, 5]], 0.0, atol=1e-14)
    assert abs(lam[4] + W / 2) < 1e-9 * W
    assert abs(lam[3] + H) < 1e-8 * abs(H) and abs(H) > 0.1 * W  # the rods' thrust
    assert abs(lam[2] + M) < 1e-8 * abs(M)


def test_a_rod_bodys_frame_is_that_rods_own_kinematics(robot):
    """frame = "right" at X (and a body on it would sit there) equals a single-rod model
    of the right rod on its base pose, at random q, within 1e-12 m."""
    cfg, model, _ = robot
    right = next(b for b in cfg.bodies if b.name == "right")
    joint = next(j for j in cfg.joints if j.child == "right")
    base = dataclasses.replace(
        cfg.base,
        rotation=tuple(map(tuple, joint.offset[:3, :3])),
        position=tuple(joint.offset[:3, 3]),
    )
    alone = dataclasses.replace(
        cfg, rod=right.rod, base=base, bodies=(), joints=(), constraints=(), actuators=()
    )
    single = pcs_sym.build_model(alone)
    rng = np.random.default_rng(3)
    for X in (0.05, 0.1, 0.17, L):
        q = rng.uniform(-2.0, 2.0, model.n)
        g = pose(model, q, "right", X)
        g_ref = np.asarray(single.model.g_r) @ np.asarray(
            single.kinematics([X])(q[6:], np.zeros(6))[0]
        )
        np.testing.assert_allclose(g, g_ref, atol=1e-12)


def test_undamped_loop_drift_and_energy():
    """5 s of the undamped, softer loop released from straight (DOP853, rtol 1e-9): the
    drift max |Φ| ≤ 1e-8 m and T + U conserved to 1e-7 of the largest kinetic energy."""
    data = pcs_sym.load_config(EXAMPLE).to_dict()
    soft = {"shear_viscosity": 0.0, "youngs_modulus": 2e5, "strain_modes": ["kz", "ex"]}
    data["rod"].update(soft)
    for b in data["bodies"]:
        if b["kind"] == "rod":
            b.update(soft)
    model = pcs_sym.build_model(config_from_dict(data))
    tr = simulate(model, 5.0, method="DOP853", rtol=1e-9, atol=1e-11, dt_out=0.01)
    assert tr.success
    assert tr.extras["constraint_drift"] <= 1e-8
    k = len(tr.t)
    energy, kinetic = (np.asarray(e).ravel() for e in model.energy.map(k)(tr.q.T, tr.dq.T)[:2])
    assert kinetic.max() > 1e-3  # it does swing (≈ 1.5 mJ)
    assert np.max(np.abs(energy - energy[0])) <= 1e-7 * kinetic.max()
    np.testing.assert_allclose(tr.q[:, 4:], tr.q[:, :4] * [-1, 1, -1, 1], atol=1e-8)  # mirror


def test_example_through_the_cli(tmp_path, capsys, cli_json):
    """info, statics, simulate (Baumgarte and the IDAS DAE), modes, check and render on the
    example."""
    config = ["--config", str(EXAMPLE), "--json"]

    def run(*args):
        return cli_json(*args, *config)

    code, info = run("info")
    assert code == 0 and info["constraints"] == ["weld right@0.2 to platform"]
    code, st = run("statics")
    assert code == 0 and st["converged"] and st["constraints"][0]["violation"] < 1e-9
    assert abs(st["constraints"][0]["multipliers"][4] + W / 2) < 1e-6 * W
    args = ("simulate", "--controller", "none", "--time", "0.1")
    for extra in ([], ["--constraints", "dae"]):
        code, sim = run(*args, *extra)
        assert code == 0 and sim["success"] and sim["constraint_drift"] < 1e-8
    code, modes = run("modes", "--count", "2")
    assert code == 0 and modes["stable"] and len(modes["frequencies_hz"]) == 2
    code, chk = run("check", "--samples", "2")
    assert code == 0 and chk["passed"] and chk["constraints"]["drift"] < 1e-8
    code, _ = run("render", "--statics", "--out", str(tmp_path / "robot.png"))
    assert code == 0 and (tmp_path / "robot.png").stat().st_size > 0


@pytest.mark.parametrize(
    ("frame", "message"),
    [
        ('{frame = "platform", at = 0.1}', "constraints[0].a.at: only for a rod's frame"),
        ('{frame = "right", at = 0.3}', "constraints[0].a.at"),
        ('{frame = "left"}', "constraints[0].a.frame: expected one of world, rod, right"),
        ('{frame = "world", at = 0.1}', "constraints[0].a.at: only for a rod's frame"),
    ],
)
def test_bad_frames_on_a_tree_exit_2_with_one_line(tmp_path, capsys, frame, message):
    text = EXAMPLE.read_text().replace('a = "right"', f"a = {frame}")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = main(["info", "--config", str(path)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and message in err, err
    with pytest.raises(ConfigError):
        pcs_sym.load_config(path)
