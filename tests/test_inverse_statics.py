"""Inverse statics (`pcs_sym.inverse_statics`, `pcs-sym reach`) and the workspace.

References independent of the NLP: forward statics at the returned u (the round trip, and
targets made by forward statics at random admissible u), the sampled workspace for the
nearest point of an unreachable target, a scalar minimisation over forward statics for the
least-squares point of one cable, the closed-form least-effort split between two identical
cables, and a finite-difference tangent stiffness for the stability.
"""

import json
import re

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.errors import ShapeError, UsageError
from pcs_sym.inverse_statics import input_bounds, inverse_statics
from pcs_sym.statics import statics_residual
from pcs_sym.workspace import WorkspaceResult, sample_workspace
from tests.test_docs import CLI, _first_column, _section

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
    assert res.reachable is True and res.tip_error <= 1e-8 * L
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
    assert res.reachable is True
    assert res.u[0] + res.u[1] == pytest.approx(2.5, rel=1e-7)
    assert res.u[0] / res.u[1] == pytest.approx(4.0, rel=1e-6)


def test_unreachable_target_gives_the_nearest_point(two_cables):
    """Beyond the tip (a stretch no cable can give): unreachable, nearest point reported."""
    target = np.array([0.0, 0.5, 0.0])  # base x is world y; the rod is 0.4 m long
    res = inverse_statics(two_cables, target)
    assert res.reachable is False and res.starts >= 8
    assert all(d == pytest.approx(0.1, abs=1e-6) for d in res.start_distances)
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
    assert alone.reachable is False and alone.active_bounds[0]["bound"] == "min"
    both = inverse_statics(two_cables, target)
    assert both.reachable is True and both.tip_error <= 1e-8 * L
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
    assert res.reachable is True and res.q[0] == pytest.approx(0.3, abs=1e-9)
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
    assert res.reachable is True and res.at == pytest.approx(0.2)


@pytest.fixture(scope="module")
def two_cable_workspace(two_cables):
    """32 Sobol samples of the 2-cable arm's box: the warm starts shared by many targets."""
    return sample_workspace(two_cables, 32, seed=5)


def _residual(model, res):
    """‖r(q, u)‖∞ at the (q, u) returned, evaluated here."""
    r = statics_residual(model)(res.q, 1.0, res.u, np.zeros(6))
    return float(np.max(np.abs(np.asarray(r))))


def test_fifty_workspace_targets_are_all_reachable(two_cables, two_cable_workspace):
    """Tips of equilibria at 50 random admissible u (forward statics): all reachable, and
    forward statics at each returned u comes back to its target within 1e-8 L."""
    rng = np.random.default_rng(11)
    for u_true in rng.uniform(0.0, 5.0, (50, 2)):
        target = pcs_sym.solve_statics(two_cables, u=u_true).tip_position
        res = inverse_statics(two_cables, target, workspace=two_cable_workspace)
        assert res.reachable is True, res.message
        assert res.tip_error <= 1e-8 * L and 1 <= res.starts <= 8
        assert np.all(res.u >= 0.0) and np.all(res.u <= 5.0)
        assert res.residual == pytest.approx(_residual(two_cables, res), rel=1e-9, abs=1e-14)
        assert res.residual <= 1e-8
        fwd = pcs_sym.solve_statics(two_cables, u=res.u, q0=res.q)
        assert np.linalg.norm(fwd.tip_position - target) <= 1e-8 * L
        assert res.stable is True and res.min_eigenvalue > 0


def test_curled_arm_target_missed_by_one_local_solve_is_reached():
    """One cable up to 30 N curls the arm past a full turn (κL = u d L / EI ≈ 8.7 rad), so
    ‖p(u) − p*‖ has several local minima along u. The tip at u = 10 N (forward statics):
    one solve from the lower bound stops at another minimum 0.19 m away; starting from the
    nearest workspace sample reaches it, with u = 10 N to 1e-6."""
    model = cable_model([{**UP, "max": 30.0}])
    target = pcs_sym.solve_statics(model, u=[10.0]).tip_position
    res = inverse_statics(model, target)
    assert res.reachable is True and res.least_squares is True
    assert res.tip_error <= 1e-8 * L
    assert res.u[0] == pytest.approx(10.0, abs=1e-6)
    empty = WorkspaceResult(np.zeros((0, 1)), np.zeros((0, model.n)), np.zeros((0, 3)), np.zeros(0))
    alone = inverse_statics(model, target, starts=1, workspace=empty)  # the lower bound only
    assert alone.reachable == "unknown" and alone.starts == 1
    assert alone.tip_error == pytest.approx(0.19, abs=0.005) and alone.u[0] == pytest.approx(30.0)


def test_one_start_is_no_evidence_of_unreachability(two_cables, two_cable_workspace):
    """The same target beyond the tip from a single start: "unknown", not false."""
    res = inverse_statics(two_cables, [0.0, 0.5, 0.0], starts=1, workspace=two_cable_workspace)
    assert res.reachable == "unknown" and res.starts == 1
    assert res.tip_error == pytest.approx(0.1, abs=1e-6)


@pytest.fixture(scope="module")
def one_cable():
    return cable_model([UP])


def _one_cable_tip(model, u):
    return pcs_sym.solve_statics(model, u=[u], tol=1e-12).tip_position


def test_one_cable_planar_target_is_a_least_squares_problem(one_cable):
    """One input, a planar target (2 components): over-determined. Off the curve of
    reachable tips the answer is the nearest point of that curve (scalar minimisation of
    ‖p(u) − p*‖ over forward statics) and reachable is false; on it, reachable is true."""
    p2 = _one_cable_tip(one_cable, 2.0)
    tangent = _one_cable_tip(one_cable, 2.0 + 1e-4) - _one_cable_tip(one_cable, 2.0 - 1e-4)
    normal = np.cross([0, 0, 1.0], tangent / np.linalg.norm(tangent))
    target = p2 + 2e-3 * L * normal
    ref = minimize_scalar(
        lambda u: np.linalg.norm(_one_cable_tip(one_cable, u) - target),
        bounds=(1.5, 2.5),
        method="bounded",
        options={"xatol": 1e-9},
    )
    res = inverse_statics(one_cable, target)
    assert res.least_squares is True and res.reachable is False
    assert res.starts >= 2 and "least-squares" in res.message
    assert res.u[0] == pytest.approx(ref.x, abs=1e-6)
    assert res.tip_error == pytest.approx(ref.fun, rel=1e-6)
    assert res.residual == pytest.approx(_residual(one_cable, res), rel=1e-9, abs=1e-14)
    on_curve = inverse_statics(one_cable, p2)
    assert on_curve.least_squares is True and on_curve.reachable is True
    assert on_curve.u[0] == pytest.approx(2.0, abs=1e-7)


def _fd_tangent_stiffness(model, q, u, h=1e-6):
    """−∂r/∂q by central differences of the residual (no symbolic Jacobian)."""
    r = statics_residual(model)
    cols = []
    for j in range(model.n):
        e = np.zeros(model.n)
        e[j] = h
        plus = np.asarray(r(q + e, 1.0, u, np.zeros(6))).ravel()
        minus = np.asarray(r(q - e, 1.0, u, np.zeros(6))).ravel()
        cols.append(-(plus - minus) / (2 * h))
    return np.column_stack(cols)


def test_returned_equilibrium_reports_its_stability(two_cables):
    """A bent arm held by its cables (no gravity, tension loads only) is stable; the
    smallest eigenvalue of K_t matches a finite-difference K_t to 1e-6."""
    target = pcs_sym.solve_statics(two_cables, u=[3.0, 0.5]).tip_position
    res = inverse_statics(two_cables, target)
    assert res.reachable is True and res.stable is True
    Kt = _fd_tangent_stiffness(two_cables, res.q, res.u)
    fd_min = float(np.min(np.linalg.eigvals(Kt).real))
    assert fd_min > 0
    assert res.min_eigenvalue == pytest.approx(fd_min, rel=1e-6)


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
    with pytest.raises(UsageError, match="starts: expected a positive integer"):
        inverse_statics(two_cables, [0, 0.3, 0], starts=0)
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
    assert out["starts"] >= 1 and out["stable"] is True and out["min_eigenvalue"] > 0
    documented = set(re.findall(r"`([a-z_A-Z0-9]+)`", _first_column(_section(CLI, "`reach`", ""))))
    assert sorted(set(out) - documented) == [], "cli.md, reach: keys without a row"
    argv = ["reach", "--config", arm_toml, "--target", "0", "0.5", "0", "--json"]
    assert main(argv) == 0
    far = json.loads(capsys.readouterr().out)
    assert far["reachable"] is False and far["starts"] >= 8  # not a failure: exit 0
    assert main([*argv, "--starts", "1"]) == 0
    assert json.loads(capsys.readouterr().out)["reachable"] == "unknown"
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
