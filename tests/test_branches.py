"""Equilibrium branches (pcs_sym.branches) against classical solutions written here.

- Euler buckling of a clamped–free column (r/L = 0.01): the branch points of the straight
  branch at P_k = (2k − 1)² π² EI / (4 L²) (Euler 1744), k = 1, 2;
- the post-buckling elastica: P / P_cr = (2 K(k) / π)², k = sin(θ_tip / 2) (Love, §263);
- snap-through of a shallow pre-curved strip (rest curvature κ₀, axial load P > P_cr) under a
  lateral tip load: the folds of the inextensible elastica EI θ'' = −P sin θ − H cos θ,
  θ(0) = 0, θ'(L) = κ₀, found here by shooting (scipy) — a code independent of the model.

The model is extensible and shearable; with r/L = 0.01 its own critical load differs from
Euler's by O(r²/L²) ≈ 1e-4 (shear and stretch), below the tolerances used here.
"""

import io
import json
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate
import scipy.optimize
from scipy.special import ellipk

import pcs_sym
from pcs_sym.branch_parameter import branch_parameter
from pcs_sym.cli import main
from pcs_sym.statics import at_fold, statics_residual

from .conftest import cable_planar2

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
E, R_ROD, L = 1e9, 0.01, 1.0
EI = E * np.pi * R_ROD**4 / 4
P_CR = np.pi**2 * EI / (4 * L**2)


def column(sections, rest_kz=0.0, loads=None):
    """A planar clamped–free rod along base x, no gravity, tip loads in the base frame."""
    tip = {"kind": "tip_wrench", "force": [0, 0, 0], "moment": [0, 0, 0], "frame": "base"}
    return pcs_sym.config_from_dict(
        {
            "rod": {
                "sections": sections,
                "length": L,
                "radius": R_ROD,
                "youngs_modulus": E,
                "poisson_ratio": 0.45,
                "density": 1000.0,
                "strain_modes": "planar",
                "quadrature_points": 1,
                "shear_viscosity": 0.0,
                "rest_strain": [0, 0, rest_kz, 1, 0, 0],
            },
            "base": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "position": [0, 0, 0]},
            "environment": {"gravity": [0, 0, 0]},
            "loads": loads if loads is not None else [tip],
        }
    )


@pytest.fixture(scope="module")
def buckling():
    """The 32-section column from P = 0 to 9.3 P_cr, switched onto the buckled branch."""
    model = pcs_sym.build_model(column(32))
    return pcs_sym.continuation(model, "loads[0].force[0]", 0.0, -9.3 * P_CR)


@pytest.mark.slow
def test_euler_branch_points_at_32_sections(buckling):
    bps = [sp for sp in buckling.special_points if sp.kind == "branch_point" and sp.branch == 0]
    assert len(bps) == 2
    first, second = (-sp.parameter for sp in bps)
    assert abs(first / P_CR - 1) < 2e-3  # measured 8.4e-5
    assert abs(second / (9 * P_CR) - 1) < 1e-2
    assert second / (9 * P_CR) - 1 == pytest.approx(7.5e-4, rel=0.05)  # docs/branches.md's number
    for sp in bps:  # located to 1e-10: Newton's last step, and a singular K_t there
        assert sp.located and sp.last_step < 1e-10 * P_CR and sp.residual < 1e-8
        assert np.min(np.abs(sp.eigenvalues)) < 1e-9 * np.max(np.abs(sp.eigenvalues))
        assert np.allclose(sp.tip_position[1:], 0.0, atol=1e-12)  # on the straight branch


@pytest.mark.slow
def test_stability_along_the_straight_and_the_buckled_branch(buckling):
    first, second = (-sp.parameter for sp in buckling.special_points[:2])
    for pt in (p for p in buckling.points if p.branch == 0):
        negative = int(np.sum(pt.eigenvalues < 0))
        load = -pt.parameter
        if abs(load - first) > 1e-6 * P_CR and abs(load - second) > 1e-6 * P_CR:
            assert negative == (load > first) + (load > second)
            assert pt.stable == (load < first)
    buckled = [p for p in buckling.points if p.branch == 1]
    assert len(buckled) > 20 and all(p.stable for p in buckled)
    assert buckling.branches[1]["from_special_point"] == 0 and buckling.success


@pytest.mark.slow
def test_post_buckling_branch_is_the_elastica(buckling):
    buckled = [p for p in buckling.points if p.branch == 1]
    angles = np.array([p.tip_angle for p in buckled])
    assert angles.max() > np.radians(120)
    first = -buckling.special_points[0].parameter
    errors = []
    for pt in buckled:
        if pt.tip_angle > np.radians(120):
            continue
        k = np.sin(pt.tip_angle / 2)
        ratio = (2 * ellipk(k**2) / np.pi) ** 2
        errors.append(abs(-pt.parameter / P_CR / ratio - 1))  # Euler's P_cr
        errors.append(abs(-pt.parameter / first / ratio - 1))  # the rod's own
    assert len(errors) >= 16
    assert max(errors) < 1e-3  # the tolerance
    assert max(errors) < 2e-4  # docs/branches.md's "within 2e-4" (measured 1.3e-4)


#: The first branch point's relative error against π²EI/(4L²) for N sections
#: (docs/branches.md and docs/cli.md quote them; N = 32 is asserted above with the same numbers).
CONVERGENCE = {8: 3.1e-3, 16: 6.9e-4, 32: 8.4e-5}


@pytest.mark.parametrize("sections", [8, 16])
def test_first_branch_point_converges_with_sections(sections):
    res = pcs_sym.continuation(column(sections), "loads[0].force[0]", 0.0, -1.3 * P_CR, switch=0)
    (bp,) = [sp for sp in res.special_points if sp.kind == "branch_point"]
    error = -bp.parameter / P_CR - 1
    assert error == pytest.approx(CONVERGENCE[sections], rel=0.05)


def test_round_rod_in_3d_has_a_double_branch_point():
    """All six strain modes: the round rod buckles in two planes at once (two eigenvalues of
    K_t cross zero together, τ_bp keeps its sign); found from the count of negative
    eigenvalues, at the planar rod's load (the same discretization) and near Euler's."""
    cfg = pcs_sym.config_from_dict({"rod": {"strain_modes": "all"}}, base=column(8))
    res = pcs_sym.continuation(cfg, "loads[0].force[0]", 0.0, -1.3 * P_CR)
    (bp,) = res.special_points
    assert bp.kind == "branch_point" and bp.multiplicity == 2 and bp.located
    assert -bp.parameter / P_CR - 1 == pytest.approx(CONVERGENCE[8], rel=0.05)
    planar = pcs_sym.continuation(column(8), "loads[0].force[0]", 0.0, -1.3 * P_CR, switch=0)
    assert bp.parameter == pytest.approx(planar.special_points[0].parameter, rel=1e-9)
    assert np.all(np.abs(bp.eigenvalues[:2]) < 1e-9 * bp.eigenvalues[2])
    assert len(res.branches) == 1  # no switching at a multiple branch point
    assert [p.unstable_modes for p in res.points if -p.parameter > -bp.parameter] == [2] * sum(
        -p.parameter > -bp.parameter for p in res.points
    )


def test_convergence_table_at_32_matches(buckling):
    error = -buckling.special_points[0].parameter / P_CR - 1
    assert error == pytest.approx(CONVERGENCE[32], rel=0.05)


# --------------------------------------------------------------------------- snap-through

KAPPA0 = 0.02 / L  # shallow: the rest shape turns 0.02 rad (1.1°) over the length
P_SNAP = 1.1 * P_CR


def _elastica_fold(sigma0, H0):
    """A fold in H of the inextensible elastica at fixed P: g = 0 and ∂g/∂σ = 0, with
    g(σ, H) = θ'(L) − κ₀ from the shooting θ(0) = 0, θ'(0) = σ."""

    def g(sigma, H):
        def rhs(s, y):
            return [y[1], (-P_SNAP * np.sin(y[0]) - H * np.cos(y[0])) / EI]

        sol = scipy.integrate.solve_ivp(
            rhs, (0, L), [0.0, sigma], method="DOP853", rtol=1e-12, atol=1e-13
        )
        return sol.y[1, -1] - KAPPA0

    def system(z):
        sigma, H = z
        d = 1e-6
        return [g(sigma, H), (g(sigma + d, H) - g(sigma - d, H)) / (2 * d)]

    z, _, ok, _ = scipy.optimize.fsolve(system, [sigma0, H0], xtol=1e-12, full_output=True)
    assert ok == 1 and abs(g(*z)) < 1e-9
    return z[1]


@pytest.fixture(scope="module")
def snap():
    tip = {"kind": "tip_wrench", "force": [-P_SNAP, 0, 0], "moment": [0, 0, 0], "frame": "base"}
    lateral = {"kind": "tip_wrench", "force": [0, 0, 0], "moment": [0, 0, 0], "frame": "base"}
    model = pcs_sym.build_model(column(16, KAPPA0, [tip, lateral]))
    res = pcs_sym.continuation(model, "loads[1].force[1]", 0.08 * P_CR, -0.08 * P_CR)
    return model, res


def test_snap_through_folds_against_the_elastica(snap):
    _, res = snap
    folds = [sp for sp in res.special_points if sp.kind == "fold"]
    assert [sp.kind for sp in res.special_points] == ["fold", "fold"] and res.success
    for sp, measured in zip(folds, (3.1e-4, 3.1e-4), strict=True):
        assert sp.located and sp.last_step < 1e-10 * P_CR and sp.residual < 1e-8
        root_curvature = KAPPA0 + sp.q[0]  # kz of the first section
        reference = _elastica_fold(root_curvature, sp.parameter)
        assert abs(sp.parameter - reference) < 1e-3 * P_CR
        assert abs(sp.parameter - reference) / P_CR == pytest.approx(measured, rel=0.1)
    # the pre-curvature breaks the symmetry: the push against it needs more
    assert folds[0].parameter < -abs(folds[1].parameter) < 0 < folds[1].parameter


def test_snap_through_stability_flips_exactly_at_the_folds(snap):
    _, res = snap
    pts = res.points
    flips = [i for i in range(1, len(pts)) if pts[i].stable != pts[i - 1].stable]
    assert flips == [sp.after_point + 1 for sp in res.special_points]  # one flip per fold
    for i, sp in zip(flips, res.special_points, strict=True):
        # a fold is an extremum of the parameter: both neighbours on the same side
        sides = np.sign([pts[i - 1].parameter - sp.parameter, pts[i].parameter - sp.parameter])
        assert sides[0] == sides[1] != 0
    # stable, then unstable between the folds (the parameter goes back), then stable
    assert pts[0].stable and pts[-1].stable
    middle = pts[flips[0] : flips[1]]
    assert not any(p.stable for p in middle)
    assert all(sum(p.eigenvalues < 0) == 1 for p in middle)
    steps = np.diff([p.parameter for p in middle])
    assert np.all(steps > 0)  # traced back between the folds (the range goes downwards)
    # the jump: the tip's lateral position has changed sign between the two stable ends
    assert pts[0].tip_position[1] > 0 > pts[-1].tip_position[1]


def test_solve_statics_names_the_fold(snap):
    model, res = snap
    fold = res.special_points[0]
    w = np.array([0, 0, 0, 0, fold.parameter, 0])  # the lateral load as an extra tip wrench
    assert at_fold(model, fold.q, 1.0, np.zeros(0), w)
    assert not at_fold(model, res.points[0].q, 1.0, np.zeros(0), np.zeros(6))


# --------------------------------------------------------------------------- R(q, p)


@pytest.mark.parametrize(
    ("path", "value", "change", "frame"),
    [
        (
            "loads[0].force[1]",
            3.0,
            {"loads": [{"kind": "tip_wrench", "force": [0, 3.0, 0]}]},
            "base",
        ),
        (
            "loads[0].force[0]",
            -2.0,
            {"loads": [{"kind": "tip_wrench", "force": [-2.0, 1.0, 0]}]},
            "world",
        ),
        (
            "loads[0].force[1]",
            3.0,
            {"loads": [{"kind": "tip_wrench", "force": [0, 3.0, 0]}]},
            "body",
        ),
        (
            "loads[0].moment[2]",
            0.4,
            {"loads": [{"kind": "tip_wrench", "force": [0, 1.0, 0], "moment": [0, 0, 0.4]}]},
            "base",
        ),
        ("environment.gravity[1]", -4.0, {"environment": {"gravity": [0, -4.0, 0]}}, "base"),
        ("rod.youngs_modulus", 2e5, {"rod": {"youngs_modulus": 2e5}}, "base"),
    ],
)
def test_parameter_residual_equals_the_rebuilt_model(path, value, change, frame):
    """R(q, p) at p = value is the statics residual of the config with that value (dead
    loads in the base or world frame, follower loads in the body frame)."""
    data = {
        "rod": {"sections": 2, "length": 0.4, "radius": 0.02, "strain_modes": "planar"},
        "environment": {"gravity": [0, -9.81, 0]},
        "loads": [{"kind": "tip_wrench", "force": [0, 1.0, 0], "frame": frame}],
    }
    change = {
        k: [{**ld, "frame": frame} for ld in v] if k == "loads" else v for k, v in change.items()
    }
    base = pcs_sym.build_model(pcs_sym.config_from_dict(data))
    merged = {**data, **change, "rod": {**data["rod"], **change.get("rod", {})}}
    changed = pcs_sym.build_model(pcs_sym.config_from_dict(merged))
    bp = branch_parameter(base, path)
    q = np.random.default_rng(0).normal(scale=0.3, size=base.n)
    expected = np.asarray(statics_residual(changed)(q, 1.0, np.zeros(0), np.zeros(6)))
    got = np.asarray(bp.residual(q, value))
    assert np.allclose(got, expected, rtol=1e-10, atol=1e-10 * np.max(np.abs(expected)))


def test_actuator_branch_matches_solve_statics():
    """Along u[0] of a cable arm, every point is the equilibrium that solve_statics (CasADi's
    rootfinder with load continuation, a second method) finds at that tension."""
    model = cable_planar2()  # two antagonistic cables, a 10 N tip load, gravity out of plane
    res = pcs_sym.continuation(model, "u[0]", 0.0, 5.0, u=[0.0, 1.0])
    assert res.success and res.points[-1].parameter == 5.0 and not res.special_points
    for pt in res.points[:: max(1, len(res.points) // 4)] + [res.points[-1]]:
        st = pcs_sym.solve_statics(model, u=[pt.parameter, 1.0])
        assert st.converged
        assert np.allclose(pt.tip_position, st.tip_position, atol=1e-9)
        assert np.allclose(pt.q, st.q, atol=1e-7)


def test_rest_strain_parameter_equals_the_rebuilt_model():
    """R(q', p) with q' measured from the config's rest strain is the rebuilt model's residual
    at q = q' − d (p − p₀) (the same shape, ξ = ξ*₀ + B q')."""
    data = {
        "rod": {"sections": 3, "length": 0.4, "radius": 0.02, "strain_modes": "planar"},
        "environment": {"gravity": [0, -9.81, 0]},
        "loads": [{"kind": "tip_wrench", "force": [0, 1.0, 0]}],
    }
    base = pcs_sym.build_model(pcs_sym.config_from_dict(data))
    p = 2.5  # rest curvature kz, 1/m (nominal 0)
    rest = {**data["rod"], "rest_strain": [0, 0, p, 1, 0, 0]}
    changed = pcs_sym.build_model(pcs_sym.config_from_dict({**data, "rod": rest}))
    bp = branch_parameter(base, "rod.rest_strain[2]")
    assert bp.nominal == 0.0 and bp.unit == "1/m"
    q_prime = np.random.default_rng(1).normal(scale=0.3, size=base.n)
    q_new = q_prime.copy()
    q_new[0::3] -= p  # kz is the first planar mode of each section
    expected = np.asarray(statics_residual(changed)(q_new, 1.0, np.zeros(0), np.zeros(6)))
    got = np.asarray(bp.residual(q_prime, p))
    assert np.allclose(got, expected, rtol=1e-10, atol=1e-10 * np.max(np.abs(expected)))
    with pytest.raises(pcs_sym.UsageError, match="not among the strain modes"):
        branch_parameter(base, "rod.rest_strain[1]")


@pytest.mark.parametrize("kind", ["fold", "branch_point"])
def test_augmented_jacobians_match_finite_differences(kind):
    """The exact Jacobians of the fold and branch-point systems (eqs. (32)-(33) of
    docs/math.md) against central differences of the systems themselves."""
    from pcs_sym.branches import _System

    model = pcs_sym.build_model(column(3, 0.3))
    system = _System(model, branch_parameter(model, "loads[0].force[1]"), 0.0, 1.0)
    rng = np.random.default_rng(2)
    n = model.n
    z = rng.normal(scale=0.2, size=2 * n + 1 + (kind == "branch_point"))
    z[n] = 0.7  # the load, N
    G, J = system.augmented(kind, z)
    h = 1e-6
    fd = np.column_stack(
        [
            (system.augmented(kind, z + h * e)[0] - system.augmented(kind, z - h * e)[0]) / (2 * h)
            for e in np.eye(len(z))
        ]
    )
    assert np.allclose(J, fd, rtol=1e-6, atol=1e-6 * np.max(np.abs(J)))


def test_unknown_parameter_is_bad_input():
    model = pcs_sym.build_model(column(2))
    with pytest.raises(pcs_sym.UsageError, match="expected one of"):
        branch_parameter(model, "rod.radius")
    with pytest.raises(pcs_sym.UsageError, match="1 load"):
        branch_parameter(model, "loads[3].force[0]")


# --------------------------------------------------------------------------- CLI


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


def test_cli_branches_json_and_figure(tmp_path):
    toml = tmp_path / "column.toml"
    toml.write_text(
        "[rod]\nsections = 4\nlength = 1.0\nradius = 0.01\nyoungs_modulus = 1e9\n"
        'strain_modes = "planar"\nquadrature_points = 1\n'
        "[base]\nrotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n"
        "[environment]\ngravity = [0, 0, 0]\n"
        '[[loads]]\nkind = "tip_wrench"\nforce = [0, 0, 0]\n'
    )
    out = tmp_path / "out"
    status, stdout, _ = _run(
        [
            "branches",
            "--config",
            str(toml),
            "--param",
            "loads[0].force[0]",
            "--from",
            "0",
            "--to=-30",
            "--out",
            str(out),
            "--json",
        ]
    )
    assert status == 0
    result = json.loads(stdout)
    for key in ("points", "special_points"):
        assert result[key]
    pt = result["points"][0]
    assert {"parameter", "tip_position", "stable", "eigenvalues"} <= set(pt)
    sp = result["special_points"][0]
    assert sp["kind"] == "branch_point" and {"parameter", "tip_position"} <= set(sp)
    # 4 sections: the first branch point within 2 % of Euler's (a coarse rod)
    assert abs(-sp["parameter"] / P_CR - 1) < 2e-2
    assert (out / "branches.png").stat().st_size > 1000
    shapes = [out / f"shape_{i}_{sp['kind']}.png" for i, sp in enumerate(result["special_points"])]
    assert result["shapes"] == [str(path) for path in shapes]
    assert all(path.stat().st_size > 1000 for path in shapes)
    assert json.loads((out / "branches.json").read_text())["points"] == result["points"]


def _tiny(folder):
    path = folder / "tiny.toml"
    path.write_text(
        '[rod]\nsections = 1\nstrain_modes = ["kz", "ex"]\n[[actuators]]\nkind = "cable"\n'
        "offset = [0, 0.05, 0]\n"
    )
    return path


def test_cli_branches_bad_input(tmp_path):
    status, stdout, stderr = _run(
        ["branches", "--param", "rod.radius", "--from", "0", "--to", "1", "--json"]
    )
    assert status == 2 and stdout == "" and stderr.count("\n") == 1
    assert "--param" in stderr
    for option, value in (("--switch", "-1"), ("--max-points", "1"), ("--max-step", "0")):
        argv = ["branches", "--param", "u[0]", "--from", "0", "--to", "1", option, value]
        status, stdout, stderr = _run([*argv, "--config", str(_tiny(tmp_path)), "--json"])
        assert status == 2 and stdout == "" and option in stderr and stderr.count("\n") == 1
    for extra in (["u[0]", "--free", "0"], ["tip_position[0]"], ["tip_position[0]", "--free", "1"]):
        argv = ["branches", "--from", "0", "--to", "1", "--param", *extra]
        status, stdout, stderr = _run([*argv, "--config", str(_tiny(tmp_path)), "--json"])
        assert status == 2 and stdout == "" and "--free" in stderr and stderr.count("\n") == 1


def test_branches_sweep_task_scales_as_r4(tmp_path):
    """A sweep of the radius with the branches task: Euler's load π²EI/(4L²) ∝ r⁴."""
    from pcs_sym.sweep import find_table, read_table

    base = (
        "[rod]\nsections = 6\nlength = 1.0\nradius = 0.01\nyoungs_modulus = 1e9\n"
        'strain_modes = "planar"\nquadrature_points = 1\n'
        "[base]\nrotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n"
        "[environment]\ngravity = [0, 0, 0]\n"
        '[[loads]]\nkind = "tip_wrench"\nforce = [0, 0, 0]\n'
    )
    (tmp_path / "column.toml").write_text(base)
    (tmp_path / "spec.toml").write_text(
        'task = "branches"\nconfig = "column.toml"\n'
        '[task_options]\nparam = "loads[0].force[0]"\nstart = 0.0\nstop = -120.0\nswitch = 0\n'
        '[grid]\n"rod.radius" = [0.01, 0.014]\n'
    )
    status, stdout, _ = _run(
        ["sweep", str(tmp_path / "spec.toml"), "--out", str(tmp_path / "o"), "--workers", "0"]
        + ["--no-progress", "--json"]
    )
    assert status == 0 and json.loads(stdout)["done"] == 2
    rows = sorted(read_table(find_table(tmp_path / "o")), key=lambda r: r["rod.radius"])
    loads = [-row["first_branch_point"] for row in rows]
    euler = [np.pi**2 * E * np.pi * r**4 / 4 / (4 * L**2) for r in (0.01, 0.014)]
    for load, ref in zip(loads, euler, strict=True):
        assert abs(load / ref - 1) < 1e-2  # 6 sections: ~5e-3
    assert loads[1] / loads[0] == pytest.approx(1.4**4, rel=1e-3)  # same N: the error cancels


def test_cable_arm_fold_is_the_workspace_boundary_point(tmp_path):
    """The 2-cable arm (examples/cable_arm_fold.toml, cable 1 slack): holding the tip's world
    x with the tension u_0 as an unknown, the branch folds where no tension takes the tip
    further, x* = min x. That point must be the extreme of `pcs-sym workspace`'s sampled cloud
    (forward statics at sampled tensions, a second method): no sample of the tension box
    beyond it, and the samples along the box's edge u_1 = 0, refined around their extreme,
    within 1e-3 L of it (docs/branches.md: 2e-4 L)."""
    from pcs_sym.branch_shapes import shape_figure
    from pcs_sym.workspace import sample_workspace

    example = str(EXAMPLES / "cable_arm_fold.toml")
    length, u_max = 0.4, 1200.0
    argv = ["branches", "--config", example, "--param", "tip_position[0]", "--free", "0"]
    argv += ["--from=-0.03", "--to=-0.25", "--max-points", "90", "--out", str(tmp_path / "b")]
    status, stdout, _ = _run([*argv, "--json"])
    result = json.loads(stdout)
    folds = [sp for sp in result["special_points"] if sp["kind"] == "fold"]
    assert status == 0 and len(folds) == 1 and folds[0]["located"]
    fold = folds[0]
    tip, u = np.array(fold["tip_position"]), np.array(fold["u"])
    assert 0 < u[0] < u_max and u[1] == 0.0  # inside the tension box
    assert fold["last_step"] < 1e-10 and abs(fold["parameter"] - tip[0]) < 1e-12
    # the numbers of docs/branches.md
    assert abs(tip[0] + 0.21504) < 1e-5 and abs(u[0] - 820.7) < 0.05
    assert abs(np.degrees(fold["tip_angle"]) - 110) < 1
    model = pcs_sym.build_model(pcs_sym.load_config(example))
    # the 3-D shape written at the fold: its drawn backbone ends at the fold's tip
    assert Path(result["shapes"][0]).name == "shape_0_fold.png"
    assert Path(result["shapes"][0]).stat().st_size > 1000
    res = pcs_sym.continuation(model, "tip_position[0]", -0.03, -0.25, free=0, max_points=90)
    backbone = shape_figure(model, res, 0).axes[0].lines[0].get_data_3d()
    assert np.allclose(np.array(backbone)[:, -1], tip, atol=1e-9)
    assert np.allclose(np.array(backbone)[:, 0], model.config.base.position, atol=1e-12)
    # the forward statics at the fold's tension: the same tip, and x larger on either side
    assert np.allclose(pcs_sym.solve_statics(model, u=u).tip_position, tip, atol=1e-9)
    for du in (-5.0, 5.0):
        assert pcs_sym.solve_statics(model, u=u + [du, 0.0]).tip_position[0] > tip[0] + 1e-8
    # pcs-sym workspace over the box [0, 1200 N]²: no sampled tip beyond the fold
    argv = ["workspace", "--config", example, "--samples", "128", "--out", str(tmp_path)]
    status, stdout, _ = _run([*argv, "--json"])
    cloud = np.load(tmp_path / "workspace.npz")
    assert status == 0 and json.loads(stdout)["reachable_fraction"] == 1.0
    assert cloud["tip_positions"][:, 0].min() > tip[0] - 1e-9
    # and no fold of the map u -> tip inside the box: det d(tip x, y)/du keeps its sign there
    import casadi as ca

    qs, us = ca.SX.sym("q", model.n), ca.SX.sym("u", 2)
    r = statics_residual(model)(qs, 1.0, us, ca.DM.zeros(6))
    xy = model.tip_pose(qs)[:2, 3]
    jac = ca.Function("j", [qs, us], [ca.jacobian(r, qs), ca.jacobian(r, us), ca.jacobian(xy, qs)])
    dets = []
    for q_k, u_k in zip(cloud["q"], cloud["u"], strict=True):
        Rq, Ru, Jq = (np.asarray(m) for m in jac(q_k, u_k))
        dets.append(np.linalg.det(Jq @ np.linalg.solve(Rq, -Ru)))
    assert np.min(dets) * np.max(dets) > 0 and np.min(np.abs(dets)) > 1e-2 * np.max(np.abs(dets))
    # its sampler along the edge u_1 = 0, then four times around the extreme sample (a
    # quarter of the interval each time: 0.3 N apart at the end, 1e-4 m of tip travel)
    lo, hi = 0.0, u_max
    for _ in range(5):
        edge = sample_workspace(model, 16, bounds=([lo, 0.0], [hi, 0.0]))
        best = int(np.argmin(edge.tip_positions[:, 0]))
        width = (hi - lo) / 8
        lo, hi = edge.u[best, 0] - width, edge.u[best, 0] + width
    assert edge.tip_positions[best, 0] >= tip[0] - 1e-12
    distance = np.linalg.norm(edge.tip_positions[best] - tip)
    print(f"fold: u_0 = {u[0]:.4f} N, x = {tip[0]:.6f} m; {distance / length:.1e} L")
    assert distance < 2e-4 * length


def test_switching_at_a_transcritical_branch_point():
    """An asymmetric (transcritical) branch point: R = (a p q₀ − b q₀², −q₁, …), whose
    branches are q₀ = 0 and q₀ = a p / b (the normal form, solved by hand), crossing at
    p = 0. The algebraic bifurcation equation gives the oblique tangent (q₀, p) ∝ (a/b, 1)
    (the direction orthogonal to the incoming one would be (1, 0)), and the switched branch
    is q₀ = a p / b."""
    import casadi as ca

    from pcs_sym.branch_parameter import BranchParameter
    from pcs_sym.branches import _System, _Tracer

    model = pcs_sym.build_model(column(1))
    a, b = 2.0, 3.0
    q, p = ca.SX.sym("q", model.n), ca.SX.sym("p")
    R = ca.vertcat(a * p * q[0] - b * q[0] ** 2, -q[1:])
    bp = BranchParameter("normal_form", "1", -1.0, ca.Function("R", [q, p], [R]), model.zeros())
    res = pcs_sym.continuation(model, bp, -1.0, 1.0)
    (sp,) = res.special_points
    assert sp.kind == "branch_point" and sp.located and abs(sp.parameter) < 1e-10
    assert res.success and res.branches[1]["from_special_point"] == 0
    switched = [pt for pt in res.points if pt.branch == 1]
    assert len(switched) > 5 and max(pt.parameter for pt in switched) == 1.0
    for pt in switched:
        assert abs(pt.q[0] - a * pt.parameter / b) < 1e-12 and np.all(pt.q[1:] == 0)
    system = _System(model, bp, -1.0, 1.0)
    tangent = _Tracer(system, 0.02, 0.05, 1e-8, 10, 3).switch_direction(sp)
    physical = tangent * np.concatenate([system.scale, [system.span]])
    expected = np.zeros(model.n + 1)
    expected[0], expected[-1] = a / b, 1.0
    assert np.allclose(physical / np.linalg.norm(physical), expected / np.linalg.norm(expected))
