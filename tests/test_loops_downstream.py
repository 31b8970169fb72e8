"""`workspace`, `export` and `branches` on closed chains and at body points.

References independent of the command under test:

- forward statics (`solve_statics`, from the rest shape) at each workspace sample's inputs: the
  parallel robot's platform where the workspace drew it (1e-10 L), and the weld between the
  right rod's tip and the platform's right end held (1e-9 m), measured on the two frames;
- the planar PCS kinematics written here (each section's SE(2) exponential of its constant
  strain, composed along the Y-branch's trunk and left branch): the workspace of `--body left`;
- the Functions of the model against the exported files (1e-12), and the dynamics' multipliers
  of the exported ``constraint_forces`` at a static equilibrium (q̇ = 0, q̈ = 0) against the
  statics' multipliers (1e-8);
- forward statics at each point of a `branches` path on the pinned arm (1e-9); the buckling
  load of a clamped column whose tip slides on its axis (a roller): β² E I / L², β the first
  root of tan β = β (Timoshenko & Gere, *Theory of Elastic Stability*, § 2.3: 20.19 E I / L²);
  its buckled branch as the free cantilever's equilibrium under the roller's reaction.
"""

import json
import math
import pathlib

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

import pcs_sym
from pcs_sym.branches import continuation
from pcs_sym.cli import main
from pcs_sym.frames import frame_pose_world
from pcs_sym.interop.export import CONSTRAINT_FUNCTIONS

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"
L = 0.2  # the parallel robot's rods and the pinned arm (m)
ON_AXIS = ["0", "0.1729", "0"]  # a platform target below its rest height (docs/constraints.md)


def run(capsys, argv):
    """exit code and the JSON printed by ``pcs-sym argv --json``."""
    code = main([*argv, "--json"])
    return code, json.loads(capsys.readouterr().out)


def pose(model, q, frame, at=None, offset=None):
    g = frame_pose_world(model.model, model.q, frame, at, offset)
    return np.asarray(ca.Function("g", [model.q], [g])(q), dtype=float)


@pytest.fixture(scope="module")
def robot():
    return pcs_sym.build_model(pcs_sym.load_config(EXAMPLES / "parallel_robot.toml"))


def test_workspace_on_the_parallel_robot_is_forward_statics(robot, tmp_path, capsys):
    """Eight samples of the platform's workspace: each is the forward statics at its u (the
    platform within 1e-10 L at --tol 1e-12), holds the weld (the right rod's tip on the
    platform's right end within 1e-9 m, frames parallel within 1e-9 rad); all reachable."""
    code, out = run(
        capsys,
        [
            "workspace",
            "--config",
            str(EXAMPLES / "parallel_robot.toml"),
            "--samples",
            "8",
            "--body",
            "platform",
            "--tol",
            "1e-12",
            "--target",
            *ON_AXIS,
            "--out",
            str(tmp_path),
        ],
    )
    assert code == 0 and out["body"] == "platform" and out["at"] is None
    reach = out["reach"]  # of the same point, warm-started from these samples
    assert reach["reachable"] is True and reach["body"] == "platform"
    assert (
        np.linalg.norm(np.asarray(reach["tip_position"], dtype=float) - [0, 0.1729, 0]) <= 1e-8 * L
    )
    assert pathlib.Path(out["figure"]).stat().st_size > 0
    assert out["reachable_fraction"] == 1.0 and out["unreachable"] == []
    assert out["constraint_violation_max"] <= 1e-9
    data = np.load(out["data"])
    assert data["positions"].shape == (8, 3) and bool(np.all(data["converged"]))
    weld = robot.config.constraints[0].b
    offset = np.eye(4)
    offset[:3, :3], offset[:3, 3] = np.asarray(weld.rotation), np.asarray(weld.position)
    for u, p in zip(data["u"], data["positions"], strict=True):
        st = pcs_sym.solve_statics(robot, u=u, tol=1e-12)
        assert st.converged
        assert np.linalg.norm(pose(robot, st.q, "platform")[:3, 3] - p) <= 1e-10 * L
        g_a, g_b = pose(robot, st.q, "right", L), pose(robot, st.q, "platform", None, offset)
        assert np.linalg.norm(g_a[:3, 3] - g_b[:3, 3]) <= 1e-9
        assert np.linalg.norm(g_a[:3, :3] - g_b[:3, :3]) <= 1e-9
    assert np.allclose(out["point_min"], data["positions"].min(axis=0), rtol=0, atol=1e-15)
    assert np.allclose(out["point_max"], data["positions"].max(axis=0), rtol=0, atol=1e-15)
    # the cable tensions (0…10 N) move the platform: the cloud is not one point
    assert np.ptp(data["positions"][:, 0]) > 1e-4


def _planar_tip(strains, length, g):
    """g (3 × 3, SE(2)) times each section's exp of its constant planar strain (kz; ex, ey):
    the rotation by θ = kz ℓ and the translation V(θ) (ex, ey) ℓ, V = [[sin θ, cos θ − 1],
    [1 − cos θ, sin θ]] / θ."""
    ell = length / len(strains)
    for _, _, kz, ex, ey, _ in strains:
        th = kz * ell
        V = np.eye(2)
        if abs(th) >= 1e-12:
            V = np.array([[math.sin(th), math.cos(th) - 1], [1 - math.cos(th), math.sin(th)]]) / th
        step = np.eye(3)
        step[:2, :2] = [[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]]
        step[:2, 2] = V @ np.array([ex, ey]) * ell
        g = g @ step
    return g


def test_workspace_at_a_branch_tip_is_its_kinematics(tmp_path, capsys):
    """`workspace --body left` on the Y-branch: each sample's point is the left branch's tip
    composed by hand (trunk: two sections of 0.2 m from the base turned 90°; the fixed joint
    turned +40°; left: two sections of 0.12 m) from forward statics' strains, 1e-10 L."""
    cfg = EXAMPLES / "y_branch.toml"
    argv = ["workspace", "--config", str(cfg), "--samples", "4", "--body", "left"]
    code, out = run(capsys, [*argv, "--tol", "1e-12", "--out", str(tmp_path)])
    assert code == 0 and out["body"] == "left" and out["at"] == pytest.approx(0.12, abs=0)
    model = pcs_sym.build_model(pcs_sym.load_config(cfg))
    data = np.load(out["data"])
    c, s = 0.766044443118978, 0.642787609686539
    joint = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    base = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    for u, p in zip(data["u"], data["positions"], strict=True):
        st = pcs_sym.solve_statics(model, u=u, tol=1e-12)
        xi = np.asarray(model.strains(st.q), dtype=float)  # trunk 0, 1; left 2, 3; right 4, 5
        g = _planar_tip(xi[0:2], 0.2, base)
        g = _planar_tip(xi[2:4], 0.12, g @ joint)
        assert np.linalg.norm(g[:2, 2] - p[:2]) <= 1e-10 * 0.32 and abs(p[2]) <= 1e-15
    assert np.ptp(data["positions"], axis=0).max() > 1e-3  # the cables bend the branch


def test_workspace_reports_the_samples_without_an_equilibrium(tmp_path, capsys):
    """A pin 0.5 m from the base of an inextensible 0.2 m arm: no sample closes the loop;
    exit 1, every sample listed with its reason, no figure."""
    text = (EXAMPLES / "pinned_arm.toml").read_text()
    far = text.replace("position = [0.2, 0, 0]", "position = [0.5, 0, 0]")
    far = far.replace('strain_modes = "planar"', 'strain_modes = ["kz"]')
    assert far.count("0.5, 0, 0") == 1 and '["kz"]' in far
    toml = tmp_path / "far.toml"
    toml.write_text(far)
    argv = ["workspace", "--config", str(toml), "--samples", "2", "--out", str(tmp_path / "w")]
    code, out = run(capsys, argv)
    assert code == 1 and out["reachable_fraction"] == 0.0
    assert [f["sample"] for f in out["unreachable"]] == [0, 1]
    assert all(f["reason"].startswith("statics did not converge") for f in out["unreachable"])
    assert "figure" not in out and not (tmp_path / "w" / "workspace.png").exists()


def test_workspace_reports_a_sample_that_violates_its_constraint(monkeypatch):
    """A statics result whose q is moved 1e-4 off the equilibrium (so the pin is violated by
    about 1e-5 m, measured by the constraint report at that q) is reported, not drawn; the
    other samples stay reachable."""
    import pcs_sym.workspace as ws_module
    from pcs_sym.statics import constraint_results

    model = pcs_sym.build_model(pcs_sym.load_config(EXAMPLES / "pinned_arm.toml"))
    solve = ws_module.solve_statics

    def moved(m, *, u, **kw):
        st = solve(m, u=u, **kw)
        if u[0] > 0.5:
            st.q = st.q + 1e-4
            mu = np.asarray(st.constraint_forces)[m.constraint_terms.keep]
            st.constraints = constraint_results(m, st.q, mu)["constraints"]
        return st

    monkeypatch.setattr(ws_module, "solve_statics", moved)
    ws = ws_module.sample_workspace(model, 4)
    high = ws.u[:, 0] > 0.5
    assert 0 < high.sum() < 4 and np.array_equal(ws.converged, ~high)
    assert np.all(ws.violation[high] > 1e-7) and np.all(ws.violation[~high] <= 1e-9)
    assert all(ws.reasons[k].startswith("a constraint is violated") for k in np.flatnonzero(high))
    assert np.all(np.isnan(ws.points[high])) and np.all(np.isfinite(ws.points[~high]))
    assert [f["sample"] for f in ws.failures()] == np.flatnonzero(high).tolist()


def test_workspace_bad_point_exit_2(capsys):
    code = main(
        ["workspace", "--config", str(EXAMPLES / "parallel_robot.toml"), "--out", "/tmp/x"]
        + ["--body", "platform", "--at", "0.1", "--json"]
    )
    captured = capsys.readouterr()
    assert code == 2 and "at: only on a rod" in captured.err and "Traceback" not in captured.err


def test_export_round_trip_on_the_parallel_robot(robot, tmp_path, capsys):
    """The export of a closed chain holds fd (constrained), fd_free and the constraints'
    Functions; each loaded file equals the model's Function at random arguments (1e-12 of the
    largest entry); λ of the loaded constraint_forces at a static equilibrium equals the
    statics' multipliers (1e-8 of the largest)."""
    code, out = run(
        capsys,
        ["export", "--config", str(EXAMPLES / "parallel_robot.toml"), "--out", str(tmp_path)],
    )
    assert code == 0
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert (
        manifest["constraints"]["rows"] == 6
        and manifest["constraints"]["items"][0]["kind"] == "weld"
    )
    kept = manifest["constraints"]["kept"]
    assert kept == [int(k) for k in robot.constraint_terms.keep]
    rng = np.random.default_rng(7)
    args = {
        "q": 0.1 * rng.standard_normal(robot.n),
        "dq": rng.standard_normal(robot.n),
        "u": rng.uniform(0, 10, robot.n_u),
        "lam": rng.standard_normal(len(kept)),
    }
    for name in ("fd", *CONSTRAINT_FUNCTIONS):
        loaded = ca.Function.load(out["functions"][name])
        inputs = [args[loaded.name_in(i)] for i in range(loaded.n_in())]
        got = loaded.call(inputs)
        want = ca.Function(getattr(robot, name)).call(inputs)
        for a, b in zip(got, want, strict=True):
            a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
            assert a.shape == b.shape and np.max(np.abs(a - b)) <= 1e-12 * max(
                1.0, np.max(np.abs(b))
            )
    # the constrained fd is not the free one: the weld's forces change q̈
    fd_free = np.asarray(robot.fd_free(args["q"], args["dq"], args["u"]))
    assert np.max(np.abs(np.asarray(robot.fd(args["q"], args["dq"], args["u"])) - fd_free)) > 1.0
    st = pcs_sym.solve_statics(robot, u=[3.0, 1.0])
    lam = ca.Function.load(out["functions"]["constraint_forces"])(
        st.q, np.zeros(robot.n), [3.0, 1.0]
    )
    lam = np.asarray(lam, dtype=float).ravel()
    assert np.max(np.abs(lam - st.constraint_forces)) <= 1e-8 * np.max(np.abs(st.constraint_forces))
    phi = ca.Function.load(out["functions"]["constraint_state"])(st.q, np.zeros(robot.n))[0]
    assert np.max(np.abs(np.asarray(phi))) <= 1e-9


def test_branches_on_the_pinned_arm_is_forward_statics(capsys):
    """`branches --param u[0]` on the pinned arm: at every point forward statics at its u
    holds the same q (1e-9) and the rod's middle where the branch does (1e-9 L), with the
    same pin force (1e-8); stable (a cable lifting a propped beam)."""
    argv = ["branches", "--config", str(EXAMPLES / "pinned_arm.toml"), "--param", "u[0]"]
    code, out = run(capsys, [*argv, "--from", "0", "--to", "1"])
    assert code == 0 and out["success"] and out["special_points"] == []
    model = pcs_sym.build_model(pcs_sym.load_config(EXAMPLES / "pinned_arm.toml"))
    res = continuation(model, "u[0]", 0.0, 1.0)
    assert len(res.points) == len(out["points"]) >= 10
    for pt, js in zip(res.points, out["points"], strict=True):
        st = pcs_sym.solve_statics(model, u=pt.u, tol=1e-12)
        assert st.converged and js["parameter"] == pt.parameter
        assert np.max(np.abs(st.q - pt.q)) <= 1e-9 * max(1.0, np.max(np.abs(st.q)))
        assert np.linalg.norm(np.asarray(js["tip_position"]) - [0.2, 0, 0]) <= 1e-9 * L
        mid = pose(model, pt.q, "rod", 0.1)[:3, 3]
        assert np.linalg.norm(mid - pose(model, st.q, "rod", 0.1)[:3, 3]) <= 1e-9 * L
        assert js["stable"] and min(js["eigenvalues"]) > 0
        lam = np.asarray(js["constraint_forces"])
        assert np.max(np.abs(lam - st.constraint_forces)) <= 1e-8 * np.max(np.abs(lam))
    lift = [pose(model, pt.q, "rod", 0.1)[1, 3] for pt in (res.points[0], res.points[-1])]
    assert lift[1] - lift[0] > 1e-3  # the cable does lift the middle


def _roller_column(sections, roller=True):
    E, r, length = 1e9, 0.01, 1.0
    cfg = pcs_sym.config_from_dict(
        {
            "rod": {
                "sections": sections,
                "length": length,
                "radius": r,
                "youngs_modulus": E,
                "poisson_ratio": 0.45,
                "density": 1000.0,
                "shear_viscosity": 0.0,
                "strain_modes": "planar",
                "quadrature_points": 1,
            },
            "base": {"rotation": np.eye(3).tolist(), "position": [0.0, 0.0, 0.0]},
            "environment": {"gravity": [0.0, 0.0, 0.0]},
            "loads": [{"kind": "tip_wrench", "force": [0, 0, 0], "moment": [0, 0, 0]}],
            "constraints": [
                {
                    "kind": "point_on_line",
                    "a": "rod",
                    "b": {"frame": "world", "position": [length, 0.0, 0.0]},
                    "axis": [1.0, 0.0, 0.0],
                }
            ]
            if roller
            else [],
        }
    )
    return pcs_sym.build_model(cfg), E * math.pi * r**4 / 4 / length**2


def test_branches_find_the_buckling_load_of_a_propped_column():
    """A clamped column whose tip slides on its axis (point_on_line) under an axial tip load:
    the branch point is β² EI / L², tan β = β (β = 4.4934), within 1e-2 at 16 sections and
    3e-3 Richardson-extrapolated from 8 and 16 (PCS error O(1/N²)); beyond it the straight
    column has one unstable mode (of the reduced stiffness on the null space of A)."""
    beta = brentq(lambda b: math.tan(b) - b, 4.4, 4.5)
    loads = []
    for sections in (8, 16):
        model, ei_l2 = _roller_column(sections)
        exact = beta**2 * ei_l2
        res = continuation(model, "loads[0].force[0]", 0.0, -1.3 * exact, switch=0)
        bps = [sp for sp in res.special_points if sp.kind == "branch_point"]
        assert len(bps) == 1 and bps[0].located
        loads.append(-bps[0].parameter)
        assert res.points[0].stable and res.points[-1].unstable_modes == 1
        after = [pt for pt in res.points if -pt.parameter > 1.05 * exact]
        assert after and all(pt.unstable_modes == 1 for pt in after)
    assert abs(loads[1] / exact - 1) <= 1e-2
    assert abs((4 * loads[1] - loads[0]) / 3 / exact - 1) <= 3e-3
    assert abs(loads[0] / exact - 1) > abs(loads[1] / exact - 1)  # converging with N


def test_the_buckled_branch_of_the_propped_column_is_a_cantilever_under_its_reaction():
    """Switched at the branch point (8 sections): the buckled column keeps its tip on the axis
    (1e-12 m), is stable and carries a rising load (a supercritical pitchfork); each point is
    an equilibrium of the free cantilever (no constraint code) under the dead tip force
    p x̂ + λ₂ n₂, n₂ = x̂ × (x̂ × ŷ) = −ŷ the line's second normal (Φ₂ = n₂ · (p_B − p_A), so
    −Aᵀλ is the force λ₂ n₂ on the tip): its residual ≤ 1e-9 of ‖K q‖."""
    from pcs_sym.statics import statics_residual

    model, ei_l2 = _roller_column(8)
    free, _ = _roller_column(8, roller=False)
    exact = 4.4934**2 * ei_l2
    res = continuation(model, "loads[0].force[0]", 0.0, -1.3 * exact, switch=1, max_points=30)
    buckled = [pt for pt in res.points if pt.branch == 1]
    assert len(buckled) == 30 and res.branches[1]["from_special_point"] == 0
    n2 = np.cross([1.0, 0, 0], np.cross([1.0, 0, 0], [0, 1.0, 0]))
    r = statics_residual(free)
    for pt in buckled:
        assert abs(pt.tip_position[1]) <= 1e-12 and abs(pt.tip_position[2]) <= 1e-12
        assert pt.stable
        lam = pt.constraint_forces
        assert lam is not None and lam.shape == (2,) and lam[0] == 0.0  # z: holds for every q
        force = pt.parameter * np.array([1.0, 0, 0]) + lam[1] * n2
        res_free = np.asarray(r(pt.q, 1.0, [], np.r_[np.zeros(3), force]), dtype=float)
        assert np.max(np.abs(res_free)) <= 1e-9 * np.linalg.norm(free.K_matrix @ pt.q)
    loads = [-pt.parameter for pt in buckled]
    assert loads[0] > 0.99 * exact and np.all(np.diff(loads) > 0)
    assert buckled[-1].tip_position[0] < 0.95  # the tip slides towards the clamp
    assert abs(buckled[-1].q).max() > 0.1  # bent
