"""Tendons through guides (``kind = "tendon"``, ``via``): references built here.

The guide positions come from the rod's forward kinematics (``m.kinematics``: g and the
body Jacobian J at the guides' arc lengths), the tendon's forces and length from those
positions, in numpy; nothing here calls the tendon code except through B(q).
"""

import json
import pathlib

import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.statics import solve_statics

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "guided_tendon.toml"
#: A 3-D rod of three unequal sections, all six strains, under gravity.
ROD3 = {
    "section_lengths": [0.08, 0.07, 0.09],
    "strain_modes": "all",
    "radius": 0.01,
    "youngs_modulus": 1e6,
}
GRAVITY = {"gravity": [0.0, 0.0, -9.81]}
#: (X, r): guides winding around the rod, inside sections and on a boundary (X = 0.15).
WINDING = [
    (0.0, [0.0, 0.01, 0.0]),
    (0.05, [0.0, 0.008, 0.004]),
    (0.15, [0.0, 0.0, 0.01]),
    (0.2, [0.0, -0.006, 0.006]),
    (0.24, [0.0, -0.01, 0.0]),
]


def _tendon(rows, **extra):
    return {"kind": "tendon", "via": [{"at": X, "offset": r} for X, r in rows], **extra}


def _guides(model, rows, q):
    """World-free (base frame) guide positions p_k = p(X_k) + R(X_k) r_k, their body
    Jacobians J_k (6 × n) and r_k, from the rod's kinematics at the guides' X."""
    X = sorted({float(x) for x, _ in rows})
    kinematics = model.cached(f"test_tendons.kinematics{X}", lambda: model.kinematics(X))
    g, J, _ = kinematics(q, np.zeros(model.n))
    g, J = np.asarray(g), np.asarray(J)
    n = model.n
    out = []
    for x, r in rows:
        k = X.index(float(x))
        g_k, r = g[:, 4 * k : 4 * k + 4], np.asarray(r, dtype=float)
        out.append((g_k[:3, 3] + g_k[:3, :3] @ r, g_k[:3, :3], J[:, n * k : n * k + n], r))
    return out


def _length(model, rows, q):
    p = [p for p, *_ in _guides(model, rows, q)]
    return sum(np.linalg.norm(b - a) for a, b in zip(p, p[1:], strict=False))


def _point_forces(model, rows, q, T):
    """Σ_k J_kᵀ (r_k × f_k, f_k): the guides' point forces F_k = T (û_k − û_{k−1}) (base
    frame; û_k the unit vector from guide k to k + 1), f_k = R_kᵀ F_k in the body frame."""
    guides = _guides(model, rows, q)
    p = np.array([gd[0] for gd in guides])
    u_hat = np.diff(p, axis=0)
    u_hat /= np.linalg.norm(u_hat, axis=1)[:, None]
    u_hat = np.vstack([np.zeros(3), u_hat, np.zeros(3)])  # no tendon before 0 or after the anchor
    tau = np.zeros(model.n)
    forces = []
    for k, (_, R, J, r) in enumerate(guides):
        F = T * (u_hat[k + 1] - u_hat[k])
        f = R.T @ F
        tau += J.T @ np.concatenate([np.cross(r, f), f])
        forces.append(F)
    return tau, forces


def _static_force(model, q):
    """K q − G(q): the generalized force the actuators hold at an equilibrium (no loads)."""
    return model.K_matrix @ q - np.asarray(model.G(q)).ravel()


def test_equilibrium_equals_the_guides_point_forces():
    """At a solved equilibrium (T = 1.5 N through five guides winding round a 3-D rod under
    gravity), K q − G equals Σ J_kᵀ (r_k × f_k, f_k) with the frictionless guide forces
    F_k = T (û_k − û_{k−1}), to 1e-10 N·m (measured 3e-17; the solve's residual ~1e-13)."""
    cfg = pcs_sym.config_from_dict(
        {"rod": ROD3, "environment": GRAVITY, "loads": [], "actuators": [_tendon(WINDING)]}
    )
    model = pcs_sym.build_model(cfg)
    T = 1.5
    res = solve_statics(model, u=[T], tol=1e-12)
    assert res.converged and res.residual <= 1e-11
    tau, _ = _point_forces(model, WINDING, res.q, T)
    assert np.linalg.norm(tau) > 1e-3  # the tendon does act
    np.testing.assert_allclose(_static_force(model, res.q), tau, rtol=0, atol=1e-10)


@pytest.mark.parametrize("basis", ["constant", "legendre"])
def test_column_is_minus_the_derivative_of_the_length(basis, rng):
    """B(q) = −∂ℓ/∂q (virtual work −T δℓ) against central differences of the polyline length
    built here from the guide positions, at a random q: 1e-7 of the column's size (measured
    5e-10 constant, 2e-9 Legendre: the differences' own error)."""
    rod = dict(ROD3, strain_basis={"kind": basis, "degree": 1}) if basis != "constant" else ROD3
    cfg = pcs_sym.config_from_dict({"rod": rod, "actuators": [_tendon(WINDING)]})
    model = pcs_sym.build_model(cfg)
    q = 0.5 * rng.standard_normal(model.n) * np.where(np.arange(model.n) % 6 < 3, 5.0, 0.05)
    h = 1e-6
    fd = np.array(
        [
            (_length(model, WINDING, q + h * e) - _length(model, WINDING, q - h * e)) / (2 * h)
            for e in np.eye(model.n)
        ]
    )
    B = np.asarray(model.B(q)).ravel()
    assert np.max(np.abs(B + fd)) <= 1e-7 * np.max(np.abs(fd))


def test_dense_guides_converge_to_the_offset_cable():
    """Guides every L/m along a constant offset d: the tendon's equilibrium tends to the
    offset cable's (it runs along p + R d) at second order, the polyline's chord error:
    the tip distance over L falls by 4 ± 0.2 per halving (measured 4.16, 4.04) and is
    below 1e-3 at m = 16 (measured 6.4e-4)."""
    rod = {"sections": 2, "length": 0.2, "strain_modes": "all", "radius": 0.01}
    rod["youngs_modulus"] = 1e6
    d = [0.0, 0.008, 0.004]

    def tip(actuator):
        cfg = pcs_sym.config_from_dict(
            {"rod": rod, "environment": GRAVITY, "loads": [], "actuators": [actuator]}
        )
        res = solve_statics(pcs_sym.build_model(cfg), u=[1.0], tol=1e-12)
        assert res.converged
        return res.tip_position

    cable = tip({"kind": "cable", "offset": d})
    errors = [
        np.linalg.norm(tip(_tendon([(0.2 * j / m, d) for j in range(m + 1)])) - cable) / 0.2
        for m in (4, 8, 16)
    ]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(np.abs(ratios - 4.0) <= 0.2), ratios
    assert errors[-1] <= 1e-3


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_a_guide_on_a_tip_payload_pulls_there():
    """A tendon anchored on a rigid payload (its joint offset and rotated, the anchor in the
    body frame): at the equilibrium, K q − G (G with the payload's weight) equals the guides'
    point forces with the anchor at r = R_j p + t_j in the tip frame, built here (1e-10);
    and the same forces as dead `point_wrench` loads give the same equilibrium (tip 1e-10 L)."""
    R_j, t_j, p_B = _rot_x(0.5), np.array([0.01, 0.004, 0.0]), np.array([0.0, 0.012, 0.003])
    payload = {
        "name": "p",
        "kind": "rigid",
        "mass": 0.03,
        "com": [0.005, 0.0, 0.0],
        "inertia": [[1e-6, 0, 0], [0, 1e-6, 0], [0, 0, 1e-6]],
    }
    joint = {"parent": "rod", "child": "p", "kind": "fixed"}
    joint.update(position=t_j.tolist(), rotation=R_j.tolist())
    rod_rows = [(0.0, [0.0, 0.01, 0.0]), (0.12, [0.0, 0.01, 0.002])]
    via = [{"at": X, "offset": r} for X, r in rod_rows] + [{"body": "p", "point": p_B.tolist()}]
    data = {"rod": ROD3, "environment": GRAVITY, "loads": [], "bodies": [payload]}
    data["joints"] = [joint]
    model = pcs_sym.build_model(
        pcs_sym.config_from_dict({**data, "actuators": [{"kind": "tendon", "via": via}]})
    )
    T = 2.0
    res = solve_statics(model, u=[T], tol=1e-12)
    assert res.converged
    rows = [*rod_rows, (0.24, R_j @ p_B + t_j)]
    tau, forces = _point_forces(model, rows, res.q, T)
    np.testing.assert_allclose(_static_force(model, res.q), tau, rtol=0, atol=1e-10)

    loads = []  # the guide forces, frozen at the equilibrium, as dead base-frame loads
    for (_, R, _, r), F, (X, _) in zip(_guides(model, rows, res.q), forces, rows, strict=True):
        if X > 0.0:  # a guide at the base moves nothing
            moment = np.cross(R @ r, F)  # about the centreline point at X
            loads.append(
                {"kind": "point_wrench", "at": X, "force": F.tolist(), "moment": moment.tolist()}
            )
    dead = pcs_sym.build_model(pcs_sym.config_from_dict({**data, "loads": loads, "actuators": []}))
    ref = solve_statics(dead, tol=1e-12)
    assert ref.converged
    assert np.linalg.norm(ref.tip_position - res.tip_position) <= 1e-10 * 0.24


BAD = """
[rod]
sections = 2
length = 0.2
[[actuators]]
kind = "tendon"
via = {via}
{extra}
"""


@pytest.mark.parametrize(
    ("via", "extra", "message"),
    [
        (
            "[{at = 0.0, offset = [0, 0.01, 0]}, {at = 0.25, offset = [0, 0.01, 0]}]",
            "",
            "actuators[0].via[1].at: expected an arc length in [0, 0.2]",
        ),
        (
            "[{at = -0.1, offset = [0, 0.01, 0]}, {at = 0.2, offset = [0, 0.01, 0]}]",
            "",
            "actuators[0].via[0].at: expected an arc length >= 0",
        ),
        (
            '[{at = 0.0, offset = [0, 0.01, 0]}, {body = "cap", point = [0, 0, 0]}]',
            "",
            "actuators[0].via[1].body: expected one of the [[bodies]] (none), got 'cap'",
        ),
        (
            "[{at = 0.2, offset = [0, 0.01, 0]}]",
            "",
            "actuators[0].via: expected an array of at least 2 via points",
        ),
        ("[{offset = [0, 0.01, 0]}, {at = 0.2}]", "", "actuators[0].via[0].at: missing"),
        (
            "[{at = 0.0, offset = [0.01, 0.01, 0]}, {at = 0.2}]",
            "",
            "actuators[0].via[0].offset: expected (0, d_y, d_z)",
        ),
        ("[{at = 0.1}, {at = 0.1}]", "", "actuators[0].via[1]: expected a point other than"),
        ("[{at = 0.0}, {at = 0.2}]", "min = -1.0", "actuators[0].min: expected a non-negative"),
        ("[{at = 0.0}, {at = 0.2}]", "offset = [0, 0.01, 0]", "actuators[0].offset: unknown key"),
    ],
)
def test_bad_via_points_exit_2_with_one_line(tmp_path, capsys, via, extra, message):
    path = tmp_path / "bad.toml"
    path.write_text(BAD.format(via=via, extra=extra))
    assert main(["info", "--config", str(path), "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err


def test_guides_at_the_same_place_are_refused():
    """A rod guide at the tip's centre then a body anchor at the body's origin there: the
    same point in the rest shape, a segment of no length (ℓ not differentiable): exit 2."""
    cap = {"name": "cap", "kind": "rigid", "mass": 0.01, "com": [0, 0, 0]}
    cap["inertia"] = [[1e-7, 0, 0], [0, 1e-7, 0], [0, 0, 1e-7]]
    via = [{"at": 0.0, "offset": [0, 0.01, 0]}, {"at": 0.2}, {"body": "cap"}]
    cfg = pcs_sym.config_from_dict(
        {
            "rod": {"sections": 2, "length": 0.2},
            "actuators": [{"kind": "tendon", "via": via}],
            "bodies": [cap],
            "joints": [{"parent": "rod", "child": "cap", "kind": "fixed"}],
        }
    )
    with pytest.raises(pcs_sym.ConfigError, match=r"^actuators\[0\]\.via\[2\]: expected a guide"):
        pcs_sym.build_model(cfg)


def test_the_example_round_trips_and_renders_its_polylines():
    """examples/guided_tendon.toml: to_dict round-trips; `render` draws each tendon as the
    polyline through its guides, at the world positions built here (1e-12 m)."""
    from pcs_sym.render.scene import render

    cfg = pcs_sym.load_config(EXAMPLE)
    assert pcs_sym.config_from_dict(cfg.to_dict()) == cfg
    model = pcs_sym.build_model(cfg)
    q = np.linspace(-2.0, 2.0, model.n) * np.tile([1.0, 0.01, 0.01], model.n // 3)
    g_r = np.eye(4)
    g_r[:3, :3], g_r[:3, 3] = np.asarray(cfg.base.rotation), np.asarray(cfg.base.position)
    lines = [np.array(line.get_data_3d()).T for line in render(model, q).axes[0].lines]
    for act in cfg.actuators:
        # the cap is fixed at the tip without offset: its point is r in the tip frame
        rows = [(p.at, p.offset) if p.body is None else (0.2, p.point) for p in act.via]
        p_W = np.array([g_r[:3, :3] @ p + g_r[:3, 3] for p, *_ in _guides(model, rows, q)])
        assert any(
            line.shape == p_W.shape and np.max(np.abs(line - p_W)) <= 1e-12 for line in lines
        )


def test_statics_reach_and_mpc_run_on_the_example(capsys):
    """`check`, `statics`, `reach` (a target held by tensions 1.5, 0 N) and `mpc --config`
    exit 0 on examples/guided_tendon.toml; reach finds the target within 1e-6 m, tensions
    within [0, max]."""
    assert main(["check", "--samples", "2", "--config", str(EXAMPLE), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["passed"] is True
    assert main(["statics", "--config", str(EXAMPLE), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["converged"] is True
    model = pcs_sym.build_model(pcs_sym.load_config(EXAMPLE))
    target = solve_statics(model, u=[1.5, 0.0]).tip_position
    argv = ["reach", "--config", str(EXAMPLE), "--target", *map(str, target), "--starts", "2"]
    argv.append("--json")
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["reachable"] is True and out["tip_error"] <= 1e-6
    assert min(out["u"]) >= 0.0 and max(out["u"]) <= 5.0
    argv = ["mpc", "--config", str(EXAMPLE), "--tensions", "1.0", "0.0", "--time", "0.1"]
    assert main([*argv, "--horizon", "3", "--no-codegen", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["constraint_violation"] <= 1e-9


def test_tendons_and_cables_are_tension_inputs_together():
    """A tendon and a cable in one arm: the OCP sees tensions ("cable" inputs) with the
    config's bounds [0, max] for both."""
    import ocp

    cfg = pcs_sym.octopus_arm(
        rod={"sections": 1, "strain_modes": "planar"},
        actuators=[
            {"kind": "cable", "offset": [0, 0.05, 0], "max": 50.0},
            _tendon([(0.0, [0, -0.05, 0]), (0.4, [0, -0.05, 0]), (0.8, [0, -0.04, 0])], max=30.0),
        ],
    )
    problem = ocp.declare_ocp(pcs_sym.build_model(cfg), horizon=2, sample_time=0.1, Q_q=1.0)
    assert problem.input_kind == "cable"
    np.testing.assert_array_equal(problem.u_min, [0.0, 0.0])
    np.testing.assert_array_equal(problem.u_max, [50.0, 30.0])
