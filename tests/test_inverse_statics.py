"""Inverse statics (`pcs_sym.inverse_statics`, `pcs-sym reach`) and the workspace.

References independent of the NLP: forward statics at the returned u (the round trip),
the sampled workspace for the nearest point of an unreachable target, and the closed-form
least-effort split between two identical cables.
"""

import json

import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.errors import ShapeError, UsageError
from pcs_sym.inverse_statics import input_bounds, inverse_statics
from pcs_sym.workspace import sample_workspace

L = 0.4
ROD = {"sections": 2, "length": L, "radius": 0.02, "strain_modes": "planar"}
UP = {"kind": "cable", "offset": [0, 0.01, 0], "max": 5.0}
DOWN = {"kind": "cable", "offset": [0, -0.01, 0], "max": 5.0}


def cable_model(actuators, **env):
    cfg = pcs_sym.octopus_arm(
        rod=ROD, environment={"gravity": [0, 0, 0], **env}, loads=[], actuators=actuators
    )
    return pcs_sym.build_model(cfg)


@pytest.fixture(scope="module")
def two_cables():
    return cable_model([UP, DOWN])


@pytest.fixture(scope="module")
def four_cables():
    mid = {"until": 0.2}
    return cable_model([UP, DOWN, {**UP, **mid}, {**DOWN, **mid}])


def test_bounds_from_config(four_cables):
    lo, hi = input_bounds(four_cables)
    np.testing.assert_array_equal(lo, np.zeros(4))
    np.testing.assert_array_equal(hi, np.full(4, 5.0))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_round_trip_redundant_cables(four_cables, seed):
    """Forward statics at the returned u reaches the target within 1e-8 L; bounds hold."""
    u_true = np.random.default_rng(seed).uniform(0.0, 4.0, 4)
    target = pcs_sym.solve_statics(four_cables, u=u_true).tip_position
    res = inverse_statics(four_cables, target)
    assert res.reachable and res.tip_error <= 1e-8 * L
    assert np.all(res.u >= 0.0) and np.all(res.u <= 5.0)
    fwd = pcs_sym.solve_statics(four_cables, u=res.u)
    assert fwd.converged
    assert np.linalg.norm(fwd.tip_position - target) <= 1e-8 * L
    assert res.residual <= 1e-8
    # least effort: never more than the tensions that generated the target
    assert np.sum(res.u**2) <= np.sum(u_true**2) * (1 + 1e-9)


def test_least_effort_split_between_identical_cables():
    """Two identical cables, weights (1, 2): ½(u₁² + 4u₂²) at fixed u₁ + u₂ gives u₁ = 4 u₂."""
    model = cable_model([UP, UP])
    target = pcs_sym.solve_statics(model, u=[1.0, 1.5]).tip_position
    res = inverse_statics(model, target, weights=[1.0, 2.0])
    assert res.reachable
    assert res.u[0] + res.u[1] == pytest.approx(2.5, rel=1e-7)
    assert res.u[0] / res.u[1] == pytest.approx(4.0, rel=1e-6)


def test_unreachable_target_gives_the_nearest_point(two_cables):
    """Beyond the tip (a stretch no cable can give): unreachable, nearest point reported."""
    target = np.array([0.0, 0.5, 0.0])  # base x is world y; the rod is 0.4 m long
    res = inverse_statics(two_cables, target)
    assert not res.reachable
    assert res.tip_error == pytest.approx(np.linalg.norm(res.tip_position - target), rel=1e-9)
    ws = sample_workspace(two_cables, 64, seed=3)
    sampled = np.min(np.linalg.norm(ws.tip_positions[ws.converged] - target, axis=1))
    assert res.tip_error <= sampled + 1e-9  # no sampled equilibrium is nearer
    assert res.tip_error == pytest.approx(0.1, abs=1e-6)  # the rest shape, cables slack
    assert {b["bound"] for b in res.active_bounds} == {"min"}


def test_target_needing_a_push_is_reached_by_the_other_cable(two_cables):
    """A bend towards −y needs a negative tension in the +y cable: the −y cable does it."""
    target = pcs_sym.solve_statics(two_cables, u=[0.0, 2.0]).tip_position
    one = cable_model([UP])
    alone = inverse_statics(one, target)
    assert not alone.reachable and alone.active_bounds[0]["bound"] == "min"
    both = inverse_statics(two_cables, target)
    assert both.reachable and both.tip_error <= 1e-8 * L
    assert both.u[0] == pytest.approx(0.0, abs=1e-7) and both.u[1] == pytest.approx(2.0, rel=1e-6)
    assert {"index": 0, "bound": "min"}.items() <= both.active_bounds[0].items()


def test_mixed_problem_and_pose_target():
    """Generalized actuation with one strain prescribed; the tip pose (position + rotation)."""
    cfg = pcs_sym.octopus_arm(
        rod=ROD,
        environment={"gravity": [0, 0, 0]},
        loads=[],
        actuators=[{"kind": "generalized", "min": -50.0, "max": 50.0}],
    )
    model = pcs_sym.build_model(cfg)
    u_true = np.random.default_rng(4).uniform(-5, 5, model.n)
    st = pcs_sym.solve_statics(model, u=u_true)
    res = inverse_statics(model, st.tip_position, st.tip_rotation, prescribed={0: 0.3})
    assert res.reachable and res.q[0] == pytest.approx(0.3, abs=1e-9)
    assert res.rotation_error is not None and res.rotation_error <= 1e-8
    fwd = pcs_sym.solve_statics(model, u=res.u)
    assert np.linalg.norm(fwd.tip_position - st.tip_position) <= 1e-8 * L
    assert np.max(np.abs(fwd.tip_rotation - st.tip_rotation)) <= 1e-8


def test_point_along_the_rod(four_cables):
    """`at` = mid-length: the point at 0.2 m reaches a target set by the mid cables."""
    u_true = np.array([0.0, 0.0, 2.0, 0.5])
    st = pcs_sym.solve_statics(four_cables, u=u_true)
    p_mid = np.asarray(four_cables.backbone(st.q)).T
    X = np.linspace(0, L, p_mid.shape[0])
    target = p_mid[np.argmin(np.abs(X - 0.2))]
    res = inverse_statics(four_cables, target, at=0.2)
    assert res.reachable and res.at == pytest.approx(0.2)


def test_bad_inputs(two_cables):
    with pytest.raises(ShapeError, match="target_position"):
        inverse_statics(two_cables, [0.0, 0.3])
    with pytest.raises(ShapeError, match="finite"):
        inverse_statics(two_cables, [np.nan, 0.3, 0.0])
    with pytest.raises(UsageError, match="at: expected an arc length"):
        inverse_statics(two_cables, [0, 0.3, 0], at=1.0)
    with pytest.raises(UsageError, match="rotation matrix"):
        inverse_statics(two_cables, [0, 0.3, 0], np.ones((3, 3)))
    free = pcs_sym.build_model(pcs_sym.octopus_arm(rod=ROD, actuators=[]))
    with pytest.raises(UsageError, match="at least one actuator"):
        inverse_statics(free, [0, 0.3, 0])
    with pytest.raises(UsageError, match="finite min and max"):
        sample_workspace(cable_model([{"kind": "cable", "offset": [0, 0.01, 0]}]), 4)


@pytest.fixture
def arm_toml(tmp_path):
    path = tmp_path / "arm.toml"
    path.write_text(
        "loads = []\n[rod]\nsections = 2\nlength = 0.4\nradius = 0.02\n"
        'strain_modes = "planar"\n[environment]\ngravity = [0, 0, 0]\n'
        '[[actuators]]\nkind = "cable"\noffset = [0, 0.01, 0]\nmax = 5.0\n'
        '[[actuators]]\nkind = "cable"\noffset = [0, -0.01, 0]\nmax = 5.0\n'
    )
    return str(path)


def test_cli_reach_and_workspace(capsys, tmp_path, arm_toml):
    assert main(["reach", "--config", arm_toml, "--target", "0.05", "0.38", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("u", "q", "tip_position", "tip_error", "reachable", "residual", "active_bounds"):
        assert key in out
    assert out["reachable"] is True and out["tip_error"] <= 1e-8 * L
    assert main(["reach", "--config", arm_toml, "--target", "0", "0.5", "0", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["reachable"] is False  # not a failure: exit 0
    argv = ["workspace", "--config", arm_toml, "--samples", "16", "--out", str(tmp_path / "ws")]
    assert main([*argv, "--target", "0.05", "0.38", "0", "--json"]) == 0
    ws = json.loads(capsys.readouterr().out)
    for key in ("samples", "reachable_fraction", "figure", "data"):
        assert key in ws
    assert ws["samples"] == 16 and ws["reachable_fraction"] == 1.0
    assert (tmp_path / "ws" / "workspace.png").stat().st_size > 1000
    data = np.load(ws["data"])
    assert data["tip_positions"].shape == (16, 3)
    with pytest.raises(SystemExit) as bad:  # refused while parsing: exit 2, one line
        main(["reach", "--config", arm_toml, "--target", "nan", "0", "0"])
    assert bad.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--target" in err
