"""Loads, routed cables and tendons on the rod bodies of a tree of rods (docs/bodies.md).

References written here: a branch alone clamped at the tree's trunk-tip frame with the same
loads, and the trunk alone with the branches' root wrench (statics of a free body); the
finite-difference gradient of a tendon's length built from its guides' world positions
(:func:`pcs_sym.frames.frame_pose_world` and the guide offsets); the moment balance of an
inextensible branch, EI κ = T d for a constant offset and EI L κ = −T ∂ℓ/∂κ for a tendon
whose chord between two guides is ℓ(κ) = 2 (1/κ − d) sin(κ L / 2).
"""

from __future__ import annotations

import pathlib

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

import pcs_sym
from pcs_sym.algorithms.kinematics import rod_poses
from pcs_sym.cli import main
from pcs_sym.config import config_from_dict
from pcs_sym.frames import frame_pose_world

from .test_tree import G_WORLD, L_T, single

EXAMPLE = pathlib.Path(__file__).resolve().parent.parent / "examples" / "y_branch.toml"
L_B = 0.12  # the example's branches (m)


@pytest.fixture(scope="module")
def y_cfg():
    return pcs_sym.load_config(EXAMPLE)


def _world(mdl, g):
    return np.asarray(mdl.g_r) @ np.asarray(ca.evalf(g))


# ----------------------------------------------------------------------------- loads


def test_loads_on_the_branches_equal_each_branch_alone_and_the_trunk_their_root_wrench(y_cfg):
    """The Y-branch under gravity with a dead tip wrench on the left branch (world frame), a
    dead point force at mid-branch on the right (the tree's base frame) and a follower force
    on the right's tip: each branch's equilibrium is that of the branch alone on the trunk
    tip's frame with the same loads (tips and q within 1e-9 L), and the trunk's that of the
    trunk alone with the branches' weights and loads summed about its tip (1e-9 L)."""
    R_r = np.asarray(y_cfg.base.rotation)
    f_tip, m_tip = np.array([0.03, 0.05, -0.02]), np.array([0.0, 0.001, 0.002])
    f_mid_base = np.array([0.02, -0.01, 0.0])  # in the tree's base frame
    f_follow = np.array([0.0, 0.04, 0.0])  # the right tip's own frame
    loads = {
        "left": [
            {"kind": "tip_wrench", "force": list(f_tip), "moment": list(m_tip), "frame": "world"}
        ],
        "right": [
            {"kind": "point_wrench", "at": 0.06, "force": list(R_r @ f_mid_base), "frame": "world"},
            {"kind": "tip_wrench", "force": list(f_follow), "frame": "body"},
        ],
    }
    data = y_cfg.to_dict()
    data["actuators"] = []
    data["loads"] = [
        loads["left"][0] | {"rod": "left"},
        {"kind": "point_wrench", "at": 0.06, "force": list(f_mid_base), "frame": "base"}
        | {"rod": "right"},
        loads["right"][1] | {"rod": "right"},
    ]
    cfg = config_from_dict(data)
    tree = pcs_sym.build_model(cfg)
    st = pcs_sym.solve_statics(tree, tol=1e-14)
    assert st.converged
    q, mdl = np.asarray(st.q), tree.model
    g_WT = np.asarray(tree.tip_pose(q))  # the trunk's tip
    p_T = g_WT[:3, 3]
    joint = {jt.child: jt for jt in cfg.joints}
    total_f, total_m = np.zeros(3), np.zeros(3)
    for part in mdl.rods[1:]:
        body = next(b for b in cfg.rod_bodies if b.name == part.name)
        g_WR = g_WT @ joint[part.name].offset
        alone = pcs_sym.build_model(
            single(cfg, body.rod, g_WR[:3, :3], g_WR[:3, 3], loads=loads[part.name])
        )
        sb = pcs_sym.solve_statics(alone, tol=1e-14)
        assert sb.converged
        last = part.first + part.count - 1
        (g_tip,) = rod_poses(mdl, ca.DM(q), [(last, float(mdl.lengths[last]))])
        tip_tree = _world(mdl, g_tip)
        assert np.linalg.norm(tip_tree[:3, 3] - np.asarray(sb.tip_position)) <= 1e-9 * L_T
        start = mdl.basis.slices[part.first].start
        np.testing.assert_allclose(q[start : start + alone.n], sb.q, atol=1e-9)
        # the branch's weight and loads as forces at world points, about the trunk tip
        am = alone.model
        where = [(int(i), float(s)) for i, s in zip(am.section, am.s, strict=True)]
        p_pts = [_world(am, g)[:3, 3] for g in rod_poses(am, ca.DM(sb.q), where)]
        dm = am.w * am.weight
        total_f += dm.sum() * G_WORLD
        total_m += sum(m * np.cross(p - p_T, G_WORLD) for m, p in zip(dm, p_pts, strict=True))
        for ld in loads[part.name]:
            at = ld.get("at", L_B)
            (g_at,) = rod_poses(am, ca.DM(sb.q), [am.locate(at)])
            g_W = _world(am, g_at)
            R = g_W[:3, :3] if ld["frame"] == "body" else np.eye(3)
            f, m = R @ np.asarray(ld["force"]), R @ np.asarray(ld.get("moment", [0, 0, 0]))
            total_f += f
            total_m += m + np.cross(g_W[:3, 3] - p_T, f)
    wrench = {"kind": "point_wrench", "at": L_T, "frame": "world"}
    wrench |= {"force": list(total_f), "moment": list(total_m)}
    trunk = pcs_sym.build_model(single(cfg, cfg.rod, loads=[wrench]))
    s_t = pcs_sym.solve_statics(trunk, tol=1e-14)
    assert s_t.converged
    assert np.linalg.norm(p_T - np.asarray(s_t.tip_position)) <= 1e-9 * L_T
    np.testing.assert_allclose(q[: trunk.n], s_t.q, atol=1e-9)
    # the loads matter: without them the left tip is elsewhere by more than 1 mm
    bare = pcs_sym.solve_statics(pcs_sym.build_model(config_from_dict(data | {"loads": []})))
    assert np.linalg.norm(np.asarray(bare.q) - q) > 1e-2


def test_the_potential_of_dead_loads_on_a_branch_is_minus_f_dot_p(y_cfg):
    """F(q) = −∂U_load/∂q with U_load = −f · p_W(X) of a dead world force on the left
    branch at X = 0.09 m (p_W from the branch's world frame, finite differences here; 1e-7
    relative), at a bent state of the tree; the energy's ``load`` output is that U_load
    (1e-12 |f| L)."""
    f = np.array([0.2, -0.1, 0.05])
    data = y_cfg.to_dict() | {"actuators": []}
    data["loads"] = [
        {"kind": "point_wrench", "at": 0.09, "force": list(f), "frame": "world", "rod": "left"}
    ]
    model = pcs_sym.build_model(config_from_dict(data))
    mdl = model.model
    q = np.random.default_rng(3).normal(scale=0.5, size=mdl.n) * np.tile([3.0, 0.01, 0.01], 6)
    q_s = ca.SX.sym("q", mdl.n)
    p = ca.Function("p", [q_s], [frame_pose_world(mdl, q_s, "left", 0.09)[0:3, 3]])

    def U(x):
        return -float(f @ np.asarray(p(x)).ravel())

    h = 1e-6
    grad = np.array([(U(q + h * e) - U(q - h * e)) / (2 * h) for e in np.eye(mdl.n)])
    F = np.asarray(model.function("F")(q)).ravel()
    assert np.linalg.norm(F - (-grad)) <= 1e-7 * np.linalg.norm(grad)
    energy = model.function("energy")
    U_model = float(energy.call([q, np.zeros(mdl.n)])[energy.index_out("load")])
    assert abs(U_model - U(q)) <= 1e-12 * np.linalg.norm(f) * L_T
    assert np.linalg.norm(grad[6:12]) > 1e-3  # N: the left branch feels it
    np.testing.assert_array_equal(F[12:], 0.0)  # the right branch does not


def test_the_derivative_passes_carry_the_branches_loads(y_cfg):
    """The dual passes (compiled loops, codegen's Jacobians) with dead loads in the world
    and base frames and a follower load on the branches: ∂τ/∂q, ∂τ/∂q̇ of
    ``residual_jacobian`` equal CasADi's AD of ``id`` (1e-12), and ``id`` at rest carries
    −F (the same load pass)."""
    from pcs_sym.algorithms.derivatives import residual_jacobian

    data = y_cfg.to_dict() | {"actuators": []}
    data["loads"] = [
        {"kind": "tip_wrench", "force": [0.1, 0.2, 0.0], "frame": "world", "rod": "left"},
        {"kind": "point_wrench", "at": 0.05, "force": [0.3, 0, 0], "moment": [0, 0, 0.01]}
        | {"frame": "base", "rod": "right"},
        {"kind": "tip_wrench", "force": [0, 0.1, 0], "frame": "body", "rod": "right"},
    ]
    model = pcs_sym.build_model(config_from_dict(data))
    n = model.n
    rng = np.random.default_rng(5)
    q, dq, ddq = (rng.standard_normal(n) for _ in range(3))
    r, r_q, r_dq = (np.asarray(x) for x in residual_jacobian(model)(q, dq, ddq, np.zeros(0)))
    qs, dqs = ca.SX.sym("q", n), ca.SX.sym("dq", n)
    tau = model.id(qs, dqs, ddq)
    ad = ca.Function("ad", [qs, dqs], [tau, ca.jacobian(tau, qs), ca.jacobian(tau, dqs)])
    for mine, ref in zip((r.ravel(), r_q, r_dq), ad(q, dq), strict=True):
        ref = np.asarray(ref).reshape(mine.shape)
        assert np.abs(mine - ref).max() <= 1e-12 * np.abs(ref).max()
    F = np.asarray(model.function("F")(q)).ravel()
    bare = pcs_sym.build_model(config_from_dict(data | {"loads": []}))
    tau0 = np.asarray(model.id(q, np.zeros(n), np.zeros(n))).ravel()
    tau0_bare = np.asarray(bare.id(q, np.zeros(n), np.zeros(n))).ravel()
    np.testing.assert_allclose(tau0 - tau0_bare, -F, rtol=0, atol=1e-12 * np.abs(F).max())
    assert np.abs(F[6:]).max() > 1e-3  # N: the branches are loaded


# ----------------------------------------------------------------------------- tendons

ANCHOR = [0.05, 0.3, 0.01]  # m, the static anchor's world position


def _tendon_tree(y_cfg):
    """The Y-branch with a static anchor (a body on the world), a clip on the left branch
    at 0.09 m and a tendon anchor → trunk (0.1, 0.2 m) → left (0.06 m) → clip → left tip."""
    data = y_cfg.to_dict() | {"loads": []}
    inertia = [[1e-7, 0, 0], [0, 1e-7, 0], [0, 0, 1e-7]]
    rigid = {"kind": "rigid", "mass": 0.005, "com": [0, 0, 0], "inertia": inertia}
    data["bodies"] += [rigid | {"name": "anchor"}, rigid | {"name": "clip"}]
    data["joints"] += [
        {"parent": "world", "child": "anchor", "kind": "fixed", "position": ANCHOR},
        {"parent": "left", "child": "clip", "kind": "fixed", "at": 0.09},
    ]
    via = [
        {"body": "anchor", "point": [0.0, 0.0, 0.002]},
        {"at": 0.1, "offset": [0, 0.003, 0.001]},
        {"at": 0.2, "offset": [0, -0.003, 0]},
        {"rod": "left", "at": 0.06, "offset": [0, -0.004, 0.001]},
        {"body": "clip", "point": [0.0, -0.005, 0.0]},
        {"rod": "left", "at": L_B, "offset": [0, -0.003, 0]},
    ]
    data["actuators"] = [*data["actuators"], {"kind": "tendon", "via": via, "max": 5.0}]
    return config_from_dict(data), via


def test_a_tendon_across_trunk_and_branch_has_the_gradient_of_its_length(y_cfg):
    """B's tendon column equals −∂ℓ/∂q of ℓ = Σ ‖p_{k+1} − p_k‖ built here from the guides'
    world positions (each rod's world frame at X times its offset, the bodies' frames times
    their points, the anchor fixed), central differences, 1e-7 relative; the virtual work
    uᵀ B δq of a tension T along a random δq equals −T δℓ (1e-7); its entries on the right
    branch are zero."""
    cfg, via = _tendon_tree(y_cfg)
    model = pcs_sym.build_model(cfg)
    mdl = model.model
    q_s = ca.SX.sym("q", mdl.n)
    points = []
    for v in via:
        if v.get("body") == "anchor":  # fixed to the world at ANCHOR, not rotated
            points.append(ca.DM(np.add(ANCHOR, v["point"])))
        elif "body" in v:
            g = frame_pose_world(mdl, q_s, v["body"])
            points.append(ca.mtimes(g, ca.DM([*v["point"], 1.0]))[0:3])
        else:
            g = frame_pose_world(mdl, q_s, v.get("rod", "rod"), v["at"])
            points.append(ca.mtimes(g, ca.DM([*v["offset"], 1.0]))[0:3])
    P = ca.Function("P", [q_s], [ca.horzcat(*points)])

    def length(x):
        p = np.asarray(P(x))
        return float(np.sum(np.linalg.norm(np.diff(p, axis=1), axis=0)))

    rng = np.random.default_rng(11)
    p0 = np.asarray(P(np.zeros(mdl.n)))
    np.testing.assert_allclose(p0[:, 0], np.array(ANCHOR) + [0, 0, 0.002], atol=1e-15)
    for _ in range(3):
        q = rng.normal(scale=0.4, size=mdl.n) * np.tile([3.0, 0.01, 0.01], 6)
        h = 1e-6
        grad = np.array([(length(q + h * e) - length(q - h * e)) / (2 * h) for e in np.eye(mdl.n)])
        B = np.asarray(model.function("B")(q))
        col = B[:, -1]
        assert np.linalg.norm(col - (-grad)) <= 1e-7 * np.linalg.norm(grad)
        np.testing.assert_array_equal(col[12:], 0.0)  # the right branch: no guide
        dq = rng.normal(size=mdl.n)
        T = 1.7
        u = np.zeros(B.shape[1])
        u[-1] = T
        dl = (length(q + h * dq) - length(q - h * dq)) / (2 * h)
        assert abs((B @ u) @ dq - (-T * dl)) <= 1e-7 * abs(T * dl)


BRANCH = {"sections": 1, "length": L_B, "radius": 0.006}
D = 0.004  # m, the offset of the cable and the tendon


def _straight_tree(actuator):
    """A weightless straight trunk (0.1 m) with one inextensible branch (κ_z only) at 30°
    on its tip, and one actuator."""
    c, s = np.cos(0.5236), np.sin(0.5236)
    return config_from_dict(
        {
            "rod": {"sections": 1, "length": 0.1, "radius": 0.01, "strain_modes": ["kz"]}
            | {"youngs_modulus": 5e6},
            "environment": {"gravity": [0, 0, 0]},
            "loads": [],
            "actuators": [actuator],
            "bodies": [{"name": "b", "kind": "rod"} | BRANCH],
            "joints": [
                {
                    "parent": "rod",
                    "child": "b",
                    "kind": "fixed",
                    "rotation": [[c, -s, 0], [s, c, 0], [0, 0, 1]],
                }
            ],
        }
    )


def _EI(cfg):
    r = cfg.rod_bodies[0].rod.radius
    return cfg.rod_bodies[0].rod.youngs_modulus * np.pi * r**4 / 4


@pytest.mark.parametrize(
    "actuator",
    [
        {"kind": "cable", "rod": "b", "offset": [0, D, 0], "until": L_B},
        {"kind": "cable", "rod": "b", "routing": [[0.0, D, 0.0], [0.05, D, 0.0], [L_B, D, 0.0]]},
    ],
    ids=["cable", "routed"],
)
def test_a_constant_offset_on_a_branch_bends_it_by_T_d_over_EI(actuator):
    """A cable (constant or routed at a constant offset) along an inextensible branch:
    the moment balance EI κ = T d (the tension's moment about the centreline, written
    here), 1e-8 relative; the trunk stays straight (the tension is internal to the branch)."""
    cfg = _straight_tree(actuator)
    model = pcs_sym.build_model(cfg)
    T = 2.0
    st = pcs_sym.solve_statics(model, u=[T], tol=1e-14)
    assert st.converged
    kappa = T * D / _EI(cfg)
    assert abs(st.q[1] - kappa) <= 1e-8 * kappa
    assert abs(st.q[0]) <= 1e-12


def test_a_tendon_on_a_branch_balances_the_moment_of_its_chord():
    """A tendon between two guides at offset d, the branch's root and its tip: on the arc of
    curvature κ they lie on the circle of radius 1/κ − d, the chord ℓ(κ) = 2 (1/κ − d)
    sin(κ L / 2), and the tension's virtual work gives EI L κ = −T ℓ′(κ) (brentq here;
    1e-8 relative). For small κ, ℓ′ ≈ −d L − κ L³/12: κ ≈ T d / (EI − T L²/12) (the chord
    pulls the tip towards the root; within 1 %), above the cable's T d / EI."""
    via = [{"rod": "b", "at": X, "offset": [0, D, 0]} for X in (0.0, L_B)]
    cfg = _straight_tree({"kind": "tendon", "via": via})
    model = pcs_sym.build_model(cfg)
    T, EI, L = 0.1, _EI(cfg), L_B
    st = pcs_sym.solve_statics(model, u=[T], tol=1e-14)
    assert st.converged

    def dl(k):
        return -2 / k**2 * np.sin(k * L / 2) + (1 / k - D) * L * np.cos(k * L / 2)

    kappa = brentq(lambda k: EI * L * k + T * dl(k), 1e-6, 50.0, xtol=1e-15, rtol=1e-14)
    assert abs(st.q[1] - kappa) <= 1e-8 * kappa
    assert abs(st.q[0]) <= 1e-12
    assert abs(kappa - T * D / (EI - T * L**2 / 12)) <= 0.01 * kappa
    assert kappa > 1.02 * T * D / EI


_CLI_EXTRA = """
[[loads]]
kind = "tip_wrench"
rod = "left"
force = [0.0, 0.05, 0.0]
frame = "world"

[[bodies]]
name = "anchor"
kind = "rigid"
mass = 0.005
inertia = [[1e-7, 0, 0], [0, 1e-7, 0], [0, 0, 1e-7]]

[[joints]]
parent = "world"
child = "anchor"
kind = "fixed"
position = [0.05, 0.3, 0.01]

[[actuators]]
kind = "tendon"
via = [{body = "anchor"}, {at = 0.2, offset = [0, 0.003, 0]}, {rod = "right", at = 0.12}]
max = 5.0
"""


def test_the_cli_runs_a_tree_with_branch_loads_and_a_tendon(tmp_path, capsys):
    """`statics --u` (the tendon pulls: the right tip moves), `check` (M SPD, Ṁ − 2C̄ skew,
    Y Θ, energy balance with the branch load's potential) and `render` exit 0."""
    import json

    text = EXAMPLE.read_text().replace("loads = []\n", "") + _CLI_EXTRA
    path = tmp_path / "tree.toml"
    path.write_text(text)
    ex = str(path)
    out = []
    for u in ("0", "2"):
        assert main(["statics", "--config", ex, "--u", "0", "0", u, "--json"]) == 0
        out.append(json.loads(capsys.readouterr().out))
        assert out[-1]["converged"] is True
    assert np.linalg.norm(np.subtract(out[1]["q"], out[0]["q"])[12:]) > 1e-2
    assert main(["check", "--samples", "2", "--config", ex, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["passed"] is True
    assert main(["render", "--config", ex, "--statics", "--out", str(tmp_path / "t.png")]) == 0


# ----------------------------------------------------------------------------- bad input

_BAD = """
[rod]
sections = 2
length = 0.2
[[bodies]]
name = "left"
kind = "rod"
length = 0.12
[[joints]]
parent = "rod"
child = "left"
kind = "fixed"
{extra}
"""


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            '[[loads]]\nkind = "tip_wrench"\nrod = "lift"\nforce = [0, 1, 0]',
            "loads[0].rod: expected a rod (rod, left), got 'lift'",
        ),
        (
            '[[loads]]\nkind = "point_wrench"\nrod = "left"\nat = 0.15\nforce = [0, 1, 0]',
            "loads[0].at: expected a number in (0, 0.12]",
        ),
        (
            '[[actuators]]\nkind = "tendon"\n'
            'via = [{at = 0.0, offset = [0, 0.01, 0]}, {rod = "lift", at = 0.1}]',
            "actuators[0].via[1].rod: expected a rod (rod, left), got 'lift'",
        ),
        (
            '[[actuators]]\nkind = "tendon"\n'
            'via = [{at = 0.0, offset = [0, 0.01, 0]}, {rod = "left", at = 0.13}]',
            "actuators[0].via[1].at: expected an arc length in [0, 0.12]",
        ),
        (
            '[[actuators]]\nkind = "cable"\nrod = "left"\n'
            "routing = [[0, 0.004, 0], [0.13, 0.004, 0]]",
            "actuators[0].until: expected a number in (0, 0.12]",
        ),
        (
            '[[actuators]]\nkind = "tendon"\nrod = "left"\n'
            "via = [{at = 0.0, offset = [0, 0.01, 0]}, {at = 0.1}]",
            "actuators[0].rod: unknown key",
        ),
    ],
)
def test_unknown_rods_and_arc_lengths_beyond_a_rod_exit_2(tmp_path, capsys, extra, message):
    path = tmp_path / "bad.toml"
    path.write_text(_BAD.format(extra=extra))
    assert main(["info", "--config", str(path), "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err


def test_loads_and_tendons_on_rod_bodies_round_trip(y_cfg):
    """to_dict keeps the new ``rod`` keys (and omits them on the [rod]: old hashes stay)."""
    cfg, _ = _tendon_tree(y_cfg)
    data = cfg.to_dict()
    data["loads"] = [{"kind": "tip_wrench", "force": [0, 1, 0], "rod": "right"}]
    cfg = config_from_dict(data)
    assert config_from_dict(cfg.to_dict()) == cfg
    assert cfg.to_dict()["actuators"][-1]["via"][1] == {"at": 0.1, "offset": [0, 0.003, 0.001]}
    assert cfg.loads[0].at == L_B


def test_a_branch_load_is_not_a_tip_parameter_of_branches(y_cfg):
    """`branches --param loads[i].force[j]` holds a load at the [rod]'s tip: a load on a
    branch is refused with one line (a usage error, exit 2)."""
    from pcs_sym.branch_parameter import branch_parameter

    data = y_cfg.to_dict() | {"actuators": []}
    data["loads"] = [{"kind": "tip_wrench", "rod": "left", "force": [0.0, 0.05, 0.0]}]
    model = pcs_sym.build_model(config_from_dict(data))
    with pytest.raises(pcs_sym.UsageError, match=r"expected a tip load on \[rod\], got .* 'left'"):
        branch_parameter(model, "loads[0].force[1]")


def test_a_tendon_through_fixed_guides_only_is_refused(y_cfg, tmp_path, capsys):
    """Guides on a body fixed to the world and on the base of a rod on the world: its
    length cannot change, exit 2 with one line."""
    text = EXAMPLE.read_text().replace("loads = []\n", "") + _CLI_EXTRA
    text = text.replace('{rod = "right", at = 0.12}', "{at = 0.0, offset = [0, 0.003, 0]}")
    text = text.replace("{at = 0.2, offset = [0, 0.003, 0]}, ", "")
    path = tmp_path / "fixed.toml"
    path.write_text(text)
    assert main(["info", "--config", str(path), "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "expected a guide that moves with q" in err, err


def test_render_draws_tendons_and_loads_on_every_body_at_their_world_points(y_cfg):
    """The figure's tendon polyline and load arrows on a tree (guides on the trunk, a branch,
    a body on the world and a body on the branch; loads on both branches), at a random q:
    each guide at its body's world frame times its offset (:func:`frame_pose_world`,
    1e-12 m), each load at its rod's point, a dead force as given in the world and a
    follower force turned with its point's frame (1e-12)."""
    from pcs_sym.render.mesh import Tube
    from pcs_sym.render.scene import load_vectors
    from pcs_sym.render.tendons import tendon_polylines

    cfg, via = _tendon_tree(y_cfg)
    data = cfg.to_dict()
    f_dead, f_follow = [0.01, -0.02, 0.03], [0.0, 0.04, 0.0]
    data["loads"] = [
        {"kind": "point_wrench", "at": 0.05, "force": f_dead, "frame": "world", "rod": "left"},
        {"kind": "tip_wrench", "force": f_follow, "frame": "body", "rod": "right"},
    ]
    model = pcs_sym.build_model(config_from_dict(data))
    mdl = model.model
    q = 0.3 * np.random.default_rng(5).standard_normal(mdl.n)
    mesh = Tube(model, per_section=2, points_around=6).mesh(q)

    def world(body, at=None):
        return np.asarray(ca.evalf(frame_pose_world(mdl, ca.DM(q), body, at)))

    expected = []
    for v in via:
        if v.get("body") == "anchor":
            expected.append(np.add(ANCHOR, v["point"]))
        elif "body" in v:
            expected.append((world(v["body"]) @ [*v["point"], 1.0])[:3])
        else:
            expected.append((world(v.get("rod", "rod"), v["at"]) @ [*v["offset"], 1.0])[:3])
    (drawn,) = tendon_polylines(model, mesh)
    np.testing.assert_allclose(drawn, np.array(expected), rtol=0, atol=1e-12)
    (p1, f1, m1), (p2, f2, m2) = load_vectors(model, mesh)
    g_left, g_right = world("left", 0.05), world("right", L_B)
    np.testing.assert_allclose(p1, g_left[:3, 3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(f1, f_dead, rtol=0, atol=1e-12)
    np.testing.assert_allclose(p2, g_right[:3, 3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(f2, g_right[:3, :3] @ f_follow, rtol=0, atol=1e-12)
    assert np.all(m1 == 0) and np.all(m2 == 0)


def test_vtk_writes_every_rod_and_body_of_a_tree(y_cfg, tmp_path):
    """``export_vtk`` on the Y-branch with a body on the world and one on a branch: per time
    step a part per rod (the trunk, ``left`` as rod 1, ``right`` as rod 2) and one of the
    bodies; the left
    branch's centreline at its point data ``X`` is its world frame's origin there
    (:func:`frame_pose_world`, 1e-12 m), and each body's points lie on its default sphere
    (radius 0.04 L about its centre of mass: its frame times ``com``, 1e-12 m)."""
    import xml.etree.ElementTree as ET
    from types import SimpleNamespace

    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    from pcs_sym.render import export_vtk

    cfg, _ = _tendon_tree(y_cfg)
    model = pcs_sym.build_model(cfg)
    mdl = model.model
    rng = np.random.default_rng(8)
    q = 0.3 * rng.standard_normal((2, mdl.n))
    traj = SimpleNamespace(t=np.array([0.0, 0.1]), q=q, dq=np.zeros_like(q))
    pvd = export_vtk(traj, model, tmp_path / "vtk")
    sets = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
    files = [s.get("file") for s in sets]
    assert files == [
        f"arm{part}_{j:05d}.vtp" for j in range(2) for part in ("", "_rod1", "_rod2", "_rigid")
    ]
    assert [s.get("part") for s in sets] == ["0", "1", "2", "3"] * 2

    def read(name):
        reader = vtkXMLPolyDataReader()
        reader.SetFileName(str(tmp_path / "vtk" / name))
        reader.Update()
        poly = reader.GetOutput()
        xyz = vtk_to_numpy(poly.GetPoints().GetData())
        data = poly.GetPointData()
        return xyz, {
            data.GetArrayName(i): vtk_to_numpy(data.GetArray(i))
            for i in range(data.GetNumberOfArrays())
        }

    def world(body, at=None):
        return np.asarray(ca.evalf(frame_pose_world(mdl, ca.DM(q[1]), body, at)))

    xyz, data = read("arm_rod1_00001.vtp")
    P = len(data["X"]) // 17  # 16 ring points + the centreline point per sample
    X, centre = data["X"][-P:], xyz[-P:]
    expected = np.array([world("left", float(x))[:3, 3] for x in X])
    assert X[0] == 0.0 and X[-1] == pytest.approx(L_B, abs=1e-15)
    np.testing.assert_allclose(centre, expected, rtol=0, atol=1e-12)
    xyz, data = read("arm_rigid_00001.vtp")
    radius = 0.04 * cfg.rod.length
    clip, anchor = (
        next(b for b in mdl.bodies + mdl.static_bodies if b.name == n) for n in ("clip", "anchor")
    )
    centres = [world("clip") @ [*clip.com, 1.0], np.append(np.add(ANCHOR, anchor.com), 1.0)]
    for label, c in zip((1.0, 2.0), centres, strict=True):
        pts = xyz[data["body"] == label]
        assert len(pts) > 0
        np.testing.assert_allclose(np.linalg.norm(pts - c[:3], axis=1), radius, rtol=0, atol=1e-12)
