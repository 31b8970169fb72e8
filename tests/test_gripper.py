"""Rods on rigid bodies, static bodies on the world, contact on a tree of rods, and the
three-finger gripper (docs/bodies.md, docs/contact.md).

References written here, independent of the placement and contact code: poses composed by
hand (numpy products of the joints' offsets) in a second, equivalent config; the branch
alone (the single-rod contact path) clamped at the tree's trunk-tip frame; the sphere's
normal at each contact point from the rods' centreline poses; the gripper's 120° symmetry.
"""

import dataclasses
import json
import pathlib

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.algorithms.kinematics import rod_poses
from pcs_sym.cli import main
from pcs_sym.config import config_from_dict

from .conftest import rotation
from .test_tree import EXAMPLE as Y_EXAMPLE
from .test_tree import single

EXAMPLE = pathlib.Path(__file__).resolve().parent.parent / "examples" / "gripper.toml"
ROD = {
    "sections": 1,
    "length": 0.1,
    "radius": 0.006,
    "youngs_modulus": 1e6,
    "poisson_ratio": 0.45,
    "density": 1100.0,
    "shear_viscosity": 0.0,
    "strain_modes": "all",
}
PALM = {"name": "palm", "kind": "rigid", "mass": 0.1, "com": [0.001, 0.0, 0.002]} | {
    "inertia": [[2e-5, 0, 0], [0, 3e-5, 0], [0, 0, 4e-5]]
}
R1, P1 = rotation(2, 0.6) @ rotation(0, -0.3), np.array([0.02, -0.01, 0.03])
R2, P2 = rotation(1, 0.8) @ rotation(2, 0.4), np.array([0.005, 0.01, -0.004])


def _pose(R, p):
    g = np.eye(4)
    g[:3, :3], g[:3, 3] = R, p
    return g


def _joint(parent, child, R, p, **extra):
    return (
        {"parent": parent, "child": child, "kind": "fixed"}
        | extra
        | {
            "rotation": np.asarray(R).tolist(),
            "position": list(map(float, p)),
        }
    )


def _config(bodies, joints):
    return config_from_dict(
        {
            "rod": ROD,
            "base": {"rotation": rotation(0, 0.3).tolist(), "position": [0.0, 0.01, 0.0]},
            "environment": {"gravity": [0.4, -1.0, -9.81]},
            "loads": [],
            "actuators": [],
            "bodies": bodies,
            "joints": joints,
        }
    )


def _same_model(a, b, rng):
    """M at random q and the equilibrium under gravity equal to 1e-12."""
    A, B = pcs_sym.build_model(a), pcs_sym.build_model(b)
    assert A.n == B.n
    for _ in range(3):
        q = 0.5 * rng.standard_normal(A.n)
        np.testing.assert_allclose(np.asarray(A.M(q)), np.asarray(B.M(q)), atol=1e-12 * 1e-3)
        dq = rng.standard_normal(A.n)
        np.testing.assert_allclose(np.asarray(A.bias(q, dq)), np.asarray(B.bias(q, dq)), atol=1e-15)
    sa, sb = pcs_sym.solve_statics(A, tol=1e-13), pcs_sym.solve_statics(B, tol=1e-13)
    assert sa.converged and sb.converged
    np.testing.assert_allclose(sa.q, sb.q, atol=1e-12)
    assert np.max(np.abs(sa.q)) > 1e-3  # it bends under gravity
    return A, np.asarray(sa.q)


def test_a_rod_on_a_world_fixed_body_is_the_rod_on_the_world_at_the_composed_pose(rng):
    """palm on the world at g1, finger on the palm at g2 == finger on the world at g1 g2."""
    on_palm = _config(
        [PALM, {"name": "f", "kind": "rod"}],
        [_joint("world", "palm", R1, P1), _joint("palm", "f", R2, P2)],
    )
    g = _pose(R1, P1) @ _pose(R2, P2)  # composed here
    on_world = _config([{"name": "f", "kind": "rod"}], [_joint("world", "f", g[:3, :3], g[:3, 3])])
    model, _ = _same_model(on_palm, on_world, rng)
    (palm,) = model.model.static_bodies
    np.testing.assert_allclose(palm.offset, _pose(R1, P1), atol=1e-15)
    assert model.model.bodies == ()  # static: no DoF, no inertial parameters in Θ


def test_a_rod_on_a_rigid_body_at_a_tip_is_the_rod_on_the_tip_at_the_composed_offset(rng):
    """hub at [rod]'s tip (g1), finger on the hub (g2) == hub there and the finger on the tip
    at g1 g2 (the hub's mass on the rod in both)."""
    hub = PALM | {"name": "hub"}
    on_hub = _config(
        [hub, {"name": "f", "kind": "rod"}],
        [_joint("rod", "hub", R1, P1), _joint("hub", "f", R2, P2)],
    )
    g = _pose(R1, P1) @ _pose(R2, P2)
    on_tip = _config(
        [hub, {"name": "f", "kind": "rod"}],
        [_joint("rod", "hub", R1, P1), _joint("rod", "f", g[:3, :3], g[:3, 3])],
    )
    _same_model(on_hub, on_tip, rng)


def test_a_rod_on_a_body_inside_a_section_is_refused():
    with pytest.raises(pcs_sym.errors.ConfigError, match=r"joints\[0\].at: .*section end"):
        _config(
            [PALM | {"name": "hub"}, {"name": "f", "kind": "rod"}],
            [_joint("rod", "hub", R1, P1, at=0.05), _joint("hub", "f", R2, P2)],
        )


# ------------------------------------------------------------------ contact on a tree


def _branch_tip(mdl, q, part):
    last = part.first + part.count - 1
    (g,) = rod_poses(mdl, ca.DM(q), [(last, float(mdl.lengths[last]))])
    return (np.asarray(mdl.g_r) @ np.asarray(ca.evalf(g)))[:3, 3]


def test_a_branch_on_a_wall_is_the_branch_alone_on_the_wall():
    """Y-branch with a wall (plane x = −0.07, normal +x, explicit stiffness) that only the
    left branch reaches: the tree's left branch equals the branch alone (single rod, the
    one-rod contact path) clamped at the tree's trunk-tip frame, tips to 1e-9 L."""
    wall = {"kind": "plane", "point": [-0.07, 0, 0], "normal": [1, 0, 0], "stiffness": 2e4}
    y = pcs_sym.load_config(Y_EXAMPLE)
    cfg = config_from_dict(y.to_dict() | {"obstacles": [wall]})
    model = pcs_sym.build_model(cfg)
    st = pcs_sym.solve_statics(model, tol=1e-13)
    assert st.converged
    q = np.asarray(st.q)
    report = pcs_sym.contact.contact_report(model, q)
    assert report["active_points"] >= 1 and report["total_normal_force"][0] > 1e-3
    mdl = model.model
    left = mdl.rods[1]
    assert left.name == "left"
    g_WT = np.asarray(model.tip_pose(q))
    g_WR = g_WT @ next(jt for jt in cfg.joints if jt.child == "left").offset
    body = next(b for b in cfg.rod_bodies if b.name == "left")
    alone_cfg = dataclasses.replace(
        single(cfg, body.rod, g_WR[:3, :3], g_WR[:3, 3]), obstacles=cfg.obstacles
    )
    alone = pcs_sym.build_model(alone_cfg)
    sa = pcs_sym.solve_statics(alone, tol=1e-13)
    assert sa.converged
    assert np.linalg.norm(_branch_tip(mdl, q, left) - np.asarray(sa.tip_position)) <= 1e-9 * 0.12
    assert pcs_sym.contact.contact_report(alone, sa.q)["active_points"] >= 1
    # without the wall the branch reaches past it (the wall acts)
    free = pcs_sym.solve_statics(pcs_sym.build_model(y), tol=1e-13)
    assert _branch_tip(pcs_sym.build_model(y).model, free.q, left)[0] < -0.07


# ------------------------------------------------------------------ the gripper

U_CLOSE = 2.0  # N in each finger's cable: closes the fingers on the sphere


@pytest.fixture(scope="module")
def gripper():
    model = pcs_sym.build_model(pcs_sym.load_config(EXAMPLE))
    u = np.full(model.n_u, U_CLOSE)
    st = pcs_sym.solve_statics(model, u=u, tol=1e-12)
    assert st.converged
    return model, np.asarray(st.q)


def test_the_gripper_closes_symmetrically_on_the_sphere(gripper):
    """Each finger's tip is the first's turned by 120° about the palm's axis (1e-9 L), and
    every finger touches the sphere."""
    model, q = gripper
    mdl = model.model
    tips = [_branch_tip(mdl, q, part) for part in mdl.rods]
    for k in (1, 2):
        turned = rotation(2, 2 * np.pi * k / 3) @ tips[0]
        assert np.linalg.norm(tips[k] - turned) <= 1e-9 * 0.1
    _, f_n, _, _ = (np.asarray(v) for v in model.contact_state(q, np.zeros(model.n)))
    touching = {int(mdl.contact_where[k][0]) // 2 for k in np.flatnonzero(f_n[:, 0] > 0)}
    assert touching == {0, 1, 2}  # the three fingers (2 sections each)


def test_contact_forces_are_along_the_sphere_normal(gripper):
    """Frictionless sphere: the force at each contact point is along (p − c)/‖p − c‖, p the
    centreline point (the rods' poses), c the sphere's centre; it pushes outward."""
    model, q = gripper
    mdl = model.model
    ob = model.config.obstacles[0]
    _, f_n, _, f_W = (np.asarray(v) for v in model.contact_state(q, np.zeros(model.n)))
    poses = rod_poses(mdl, ca.DM(q), list(mdl.contact_where))
    active = np.flatnonzero(f_n[:, 0] > 0)
    assert active.size >= 3
    for k in active:
        p = (np.asarray(mdl.g_r) @ np.asarray(ca.evalf(poses[k])))[:3, 3]
        n = (p - np.asarray(ob.center)) / np.linalg.norm(p - np.asarray(ob.center))
        f = f_W[:, k]
        assert np.linalg.norm(np.cross(f, n)) <= 1e-9 * np.linalg.norm(f)
        assert f @ n > 0


def test_a_finger_on_the_palm_is_the_finger_alone_with_its_cable_on_the_sphere():
    """finger2 (a rod body on the static palm, its cable given by ``rod = "finger2"``) at
    2 N equals the same rod alone, on the world at the palm's frame times its joint offset,
    with the same cable on its [rod] (the single-rod cable and contact paths) and the same
    sphere (explicit stiffness: the default is the whole weight's): tips within 1e-9 L."""
    cfg = pcs_sym.load_config(EXAMPLE)
    sphere = dataclasses.replace(cfg.obstacles[0], stiffness=3e4)
    cfg = dataclasses.replace(cfg, obstacles=(sphere,))
    tree = pcs_sym.build_model(cfg)
    st = pcs_sym.solve_statics(tree, u=np.full(3, U_CLOSE), tol=1e-12)
    assert st.converged
    (jt,) = [j for j in cfg.joints if j.child == "finger2"]
    g = np.eye(4) @ jt.offset  # the palm is at the world origin (its joint: identity)
    rod = next(b.rod for b in cfg.rod_bodies if b.name == "finger2")
    cable = dataclasses.replace(cfg.actuators[1], rod="rod")
    base = dataclasses.replace(
        cfg.base, rotation=tuple(map(tuple, g[:3, :3])), position=tuple(g[:3, 3])
    )
    alone_cfg = dataclasses.replace(
        cfg, rod=rod, base=base, bodies=(), joints=(), actuators=(cable,), obstacles=(sphere,)
    )
    alone = pcs_sym.build_model(alone_cfg)
    sa = pcs_sym.solve_statics(alone, u=[U_CLOSE], tol=1e-12)
    assert sa.converged
    part = tree.model.rods[1]
    assert part.name == "finger2"
    tip = _branch_tip(tree.model, np.asarray(st.q), part)
    assert np.linalg.norm(tip - np.asarray(sa.tip_position)) <= 1e-9 * 0.1
    assert pcs_sym.contact.contact_report(alone, sa.q)["active_points"] >= 1
    B = np.asarray(tree.B(np.asarray(st.q)))
    assert np.all(B[: part.first * 3, 1] == 0) and np.any(B[part.first * 3 :, 1] != 0)


def test_the_gripper_runs_through_the_cli(tmp_path, capsys):
    u = [str(U_CLOSE)] * 3
    assert main(["statics", "--config", str(EXAMPLE), "--u", *u, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["converged"] and out["contact"]["active_points"] >= 3
    (tmp_path / "q.json").write_text(json.dumps(out))
    png = tmp_path / "g.png"
    assert (
        main(
            ["render", "--config", str(EXAMPLE), "--q", str(tmp_path / "q.json")]
            + ["--out", str(png), "--json"]
        )
        == 0
    )
    assert png.stat().st_size > 10_000
    capsys.readouterr()
    assert main(["check", "--config", str(EXAMPLE), "--json"]) == 0  # skew, regressor, energy
    capsys.readouterr()
    assert main(["info", "--config", str(EXAMPLE), "--json"]) == 0
    lines = json.loads(capsys.readouterr().out)["bodies"]
    assert lines[0] == "palm: rigid, 0.2 kg, fixed to the world (static)"
    assert lines[1].endswith("on 'palm'")
    assert main(["statics", "--config", str(EXAMPLE), "--u", "1", "--json"]) == 2
    assert "--u" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ({"rod": "palm"}, r"actuators\[0\].rod: expected a rod"),
        ({"rod": "finger2", "until": 0.2}, r"actuators\[0\].until"),
        ({"rod": "finger2", "until": None}, r"actuators\[0\].until: missing"),
    ],
)
def test_a_cable_on_a_body_that_is_not_a_rod_is_refused(extra, message):
    data = pcs_sym.load_config(EXAMPLE).to_dict()
    cable = {"kind": "cable", "offset": [0, 0.004, 0], "until": 0.1} | extra
    data["actuators"] = [{k: v for k, v in cable.items() if v is not None}]
    with pytest.raises(pcs_sym.errors.ConfigError, match=message):
        config_from_dict(data)
