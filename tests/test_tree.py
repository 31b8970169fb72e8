"""Trees of rods: rod bodies (``kind = "rod"``) on fixed joints (docs/bodies.md).

References written here, independent of the tree passes (pcs_sym.algorithms.sweeps and
the algorithms that visit the sections in tree order): single-rod models of each rod
(solved or differentiated alone, with the branch root's wrench as a point load), a
Lagrangian composed in this file from the single rods' kinematics (frames and twists
moved across the joints by hand) differentiated by CasADi, finite differences and energy
conservation.
"""

import dataclasses
import pathlib

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym import config_hash
from pcs_sym.algorithms.kinematics import rod_poses
from pcs_sym.cli import main
from pcs_sym.config import config_from_dict
from pcs_sym.errors import ConfigError

from .conftest import energy_drift, rotation, run_example
from .test_bodies import ROD as BODIES_ROD

EXAMPLE = pathlib.Path(__file__).resolve().parent.parent / "examples" / "y_branch.toml"
L_T = 0.2  # the trunk's length (the example's [rod])
G_WORLD = np.array([0.0, -9.81, 0.0])


def hat(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _ad_inv(g):
    """Ad_{g⁻¹} = [[Rᵀ, 0], [−Rᵀ p̂, Rᵀ]] (numbers or SX)."""
    R, p = g[:3, :3], g[:3, 3]
    Rt = R.T
    if isinstance(g, np.ndarray):
        return np.block([[Rt, np.zeros((3, 3))], [-Rt @ hat(p), Rt]])
    p_hat = ca.vertcat(
        ca.horzcat(0, -p[2], p[1]), ca.horzcat(p[2], 0, -p[0]), ca.horzcat(-p[1], p[0], 0)
    )
    return ca.vertcat(ca.horzcat(Rt, ca.SX(3, 3)), ca.horzcat(-ca.mtimes(Rt, p_hat), Rt))


def single(cfg, rod, rotation=None, position=None, loads=()):
    """A one-rod config: ``rod`` alone, on the base pose given (default: cfg's), without
    actuators."""
    base = cfg.base
    if rotation is not None:
        base = dataclasses.replace(
            base, rotation=tuple(map(tuple, rotation)), position=tuple(position)
        )
    # the branches' cables run on rods this config does not have
    one = dataclasses.replace(cfg, rod=rod, base=base, bodies=(), joints=(), loads=(), actuators=())
    if not loads:
        return one
    data = one.to_dict() | {"loads": list(loads)}
    return config_from_dict(data)


@pytest.fixture(scope="module")
def y_cfg():
    return pcs_sym.load_config(EXAMPLE)


@pytest.fixture(scope="module")
def y_model(y_cfg):
    return pcs_sym.build_model(y_cfg)


def test_a_config_without_rod_bodies_is_todays_model():
    """No rod bodies: no tree in the Model, the pinned hashes of test_bodies unchanged, and
    the tree's config round-trips through its dict."""
    cfg = pcs_sym.octopus_arm()
    assert pcs_sym.build_model(cfg).model.rods == ()
    assert config_hash(cfg)[:16] == "91ea757cf5203767"
    y = pcs_sym.load_config(EXAMPLE)
    assert config_from_dict(y.to_dict()) == y
    bare = dataclasses.replace(y, bodies=(), joints=(), actuators=())  # cables on branches
    assert config_hash(y) != config_hash(bare)


def test_each_branch_is_a_single_rod_and_the_trunk_carries_their_sum(y_cfg):
    """Y-branch under gravity (the example with its right branch shortened to 0.08 m, so
    that the trunk also carries a moment): each branch's equilibrium is that of the branch
    alone on the trunk tip's frame (tips to 1e-9 L); the trunk's is that of the trunk alone
    with a dead point wrench at its tip equal to the sum of the branches' root wrenches
    (their weights and the moments of their weights about the joint, at the branches'
    quadrature points: statics of a free body, written here)."""
    data = y_cfg.to_dict()
    data["bodies"][1]["section_lengths"] = [0.04, 0.04]
    data["actuators"] = []  # slack cables; the right one would outrun its branch
    y_cfg = config_from_dict(data)
    y_model = pcs_sym.build_model(y_cfg)
    st = pcs_sym.solve_statics(y_model, tol=1e-14)
    assert st.converged
    q = np.asarray(st.q)
    mdl = y_model.model
    g_WT = np.asarray(y_model.tip_pose(q))
    p_T = g_WT[:3, 3]
    total_f, total_m = np.zeros(3), np.zeros(3)
    joint = {jt.child: jt for jt in y_cfg.joints}
    for part in mdl.rods[1:]:
        body = next(b for b in y_cfg.rod_bodies if b.name == part.name)
        g_WR = g_WT @ joint[part.name].offset  # the branch root: trunk tip times the joint
        alone = pcs_sym.build_model(single(y_cfg, body.rod, g_WR[:3, :3], g_WR[:3, 3]))
        sb = pcs_sym.solve_statics(alone, tol=1e-14)
        assert sb.converged
        last = part.first + part.count - 1
        (g_tip,) = rod_poses(mdl, ca.DM(q), [(last, float(mdl.lengths[last]))])
        tip_tree = (np.asarray(mdl.g_r) @ np.asarray(ca.evalf(g_tip)))[:3, 3]
        assert np.linalg.norm(tip_tree - np.asarray(sb.tip_position)) <= 1e-9 * L_T
        np.testing.assert_allclose(
            q[mdl.basis.slices[part.first].start :][: alone.n], sb.q, atol=1e-9
        )
        # the branch's weight at its quadrature points (its own model's poses), about p_T
        am = alone.model
        g_pts = rod_poses(
            am, ca.DM(sb.q), [(int(i), float(s)) for i, s in zip(am.section, am.s, strict=True)]
        )
        p_pts = [(np.asarray(am.g_r) @ np.asarray(ca.evalf(g)))[:3, 3] for g in g_pts]
        dm = am.w * am.weight  # kg at each point
        total_f += dm.sum() * G_WORLD
        total_m += sum(m * np.cross(p - p_T, G_WORLD) for m, p in zip(dm, p_pts, strict=True))
    assert np.linalg.norm(total_f) > 0.1  # N: the branches weigh on the trunk
    assert np.linalg.norm(total_m) > 1e-3  # N m: and bend it
    load = {"kind": "point_wrench", "at": L_T, "force": list(total_f), "moment": list(total_m)}
    trunk = pcs_sym.build_model(single(y_cfg, y_cfg.rod, loads=[load | {"frame": "world"}]))
    s_t = pcs_sym.solve_statics(trunk, tol=1e-14)
    assert s_t.converged
    assert np.linalg.norm(p_T - np.asarray(s_t.tip_position)) <= 1e-9 * L_T
    np.testing.assert_allclose(q[: trunk.n], s_t.q, atol=1e-9)
    assert np.linalg.norm(st.tip_position - np.array([0.0, L_T, 0.0])) > 1e-3  # it bends


# --------------------------------------------------------------------------- 3-D tree

ROD = BODIES_ROD | {"sections": 2}  # test_bodies' undamped rod, all six strains
R_A, R_B, R_W = (
    rotation(2, 0.7) @ rotation(0, 0.4),
    rotation(1, -0.9),
    rotation(0, 0.5) @ rotation(2, 1.2),
)
P_A, P_B, P_W = [0.003, 0.01, -0.002], [0.0, 0.004, 0.002], [0.05, -0.03, 0.02]
BASE_R = rotation(2, 0.2) @ rotation(0, 0.5)


def tree_dict():
    """[rod] (2 sections); "a" (1 section, thinner) at its first section end with a pose
    offset; "b" on a's tip; "w" from the world at its own base pose; a payload on "a"."""
    bodies = [
        {"name": "a", "kind": "rod", "sections": 1, "length": 0.1, "radius": 0.006},
        {"name": "b", "kind": "rod", "sections": 1, "length": 0.08, "radius": 0.005},
        {"name": "w", "kind": "rod", "sections": 1, "length": 0.12},
        {"name": "p", "kind": "rigid", "mass": 0.01, "com": [0.002, 0.0, 0.001]}
        | {"inertia": [[2e-7, 0, 0], [0, 3e-7, 0], [0, 0, 2.5e-7]]},
    ]
    joints = [
        {"parent": "rod", "child": "a", "kind": "fixed", "at": 0.1, "position": P_A},
        {"parent": "a", "child": "b", "kind": "fixed", "position": P_B},
        {"parent": "world", "child": "w", "kind": "fixed", "position": P_W},
        {"parent": "a", "child": "p", "kind": "fixed", "at": 0.06},
    ]
    joints[0]["rotation"], joints[1]["rotation"] = R_A.tolist(), R_B.tolist()
    joints[2]["rotation"] = R_W.tolist()
    return {
        "rod": ROD,
        "base": {"rotation": BASE_R.tolist(), "position": [0.01, 0.0, 0.02]},
        "environment": {"gravity": [0.3, -2.0, -9.81]},
        "loads": [],
        "actuators": [],
        "bodies": bodies,
        "joints": joints,
    }


@pytest.fixture(scope="module")
def tree3():
    return pcs_sym.build_model(config_from_dict(tree_dict()))


def test_tree_dynamics_is_euler_lagrange_of_a_lagrangian_built_here(tree3):
    """``id``, Y Θ and M q̈ + C q̇ + K q − G of the tree against the Euler–Lagrange equations
    of T − U composed here: each rod's points from its own single-rod model (kinematics at
    its quadrature points, 𝕄 and weight per length), its root frame and twist those of its
    parent's point times the joint (η_root = Ad_{g_off⁻¹} (Ad_{g_X⁻¹} η_parent + J_X q̇_p)),
    the payload ½ m |v + ω × c|² + ½ ωᵀ I_c ω, K block-diagonal from the single rods.
    Tolerance 1e-10 relative."""
    cfg = tree3.config
    mdl = tree3.model
    n = tree3.n
    q, dq, ddq = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("ddq", n)
    grav = BASE_R.T @ np.array([0.3, -2.0, -9.81])  # in the base frame
    rods = {"rod": cfg.rod} | {b.name: b.rod for b in cfg.rod_bodies}
    singles = {name: pcs_sym.build_model(single(cfg, rod)) for name, rod in rods.items()}
    part = {p.name: p for p in mdl.rods}
    joint = {jt.child: jt for jt in cfg.joints}
    g_r = np.eye(4)
    g_r[:3, :3], g_r[:3, 3] = BASE_R, [0.01, 0.0, 0.02]
    T, U = 0.0, 0.0
    K = np.zeros((n, n))
    roots = {}
    for name in ("rod", "a", "b", "w"):  # parents first
        one = singles[name]
        sl = slice(mdl.basis.slices[part[name].first].start, None)
        q_r, dq_r = q[sl][: one.n], dq[sl][: one.n]
        start = mdl.basis.slices[part[name].first].start
        K[start : start + one.n, start : start + one.n] = one.K_matrix
        if name == "rod":
            g0, eta0 = np.eye(4), ca.SX.zeros(6)
        elif name == "w":
            g0, eta0 = np.linalg.solve(g_r, joint[name].offset), ca.SX.zeros(6)
        else:
            parent = joint[name].parent
            gP, etaP, qP, dqP = roots[parent]
            g_X, J_X, _ = singles[parent].kinematics([joint[name].at])(qP, dqP)
            off = joint[name].offset
            g0 = ca.mtimes(ca.mtimes(gP, g_X), ca.DM(off))
            eta0 = ca.mtimes(
                ca.DM(_ad_inv(off)), ca.mtimes(_ad_inv(g_X), etaP) + ca.mtimes(J_X, dqP)
            )
        roots[name] = (g0, eta0, q_r, dq_r)
        om = one.model
        g_all, J_all, _ = one.kinematics(om.X)(q_r, dq_r)
        for k in range(om.points):
            g_k, J_k = g_all[:, 4 * k : 4 * k + 4], J_all[:, one.n * k : one.n * (k + 1)]
            eta = ca.mtimes(_ad_inv(g_k), eta0) + ca.mtimes(J_k, dq_r)
            T += 0.5 * om.w[k] * ca.dot(eta, ca.mtimes(ca.DM(om.inertia[k]), eta))
            p = ca.mtimes(ca.mtimes(g0, g_k), ca.DM([0, 0, 0, 1]))[:3]
            U -= om.w[k] * om.weight[k] * ca.dot(ca.DM(grav), p)
    # the payload on "a" at 0.06 (its centre c in the rod frame there; I_c, m)
    g0, eta0, q_a, dq_a = roots["a"]
    g_X, J_X, _ = singles["a"].kinematics([0.06])(q_a, dq_a)
    eta = ca.mtimes(_ad_inv(g_X), eta0) + ca.mtimes(J_X, dq_a)
    w_X, v_X = eta[0:3], eta[3:6]
    m, c = 0.01, ca.DM([0.002, 0.0, 0.001])
    v_c = v_X + ca.cross(w_X, c)
    T += 0.5 * m * ca.dot(v_c, v_c) + 0.5 * ca.dot(
        w_X, ca.mtimes(ca.DM(np.diag([2e-7, 3e-7, 2.5e-7])), w_X)
    )
    p_c = ca.mtimes(ca.mtimes(g0, g_X), ca.vertcat(c, 1))[:3]
    U -= m * ca.dot(ca.DM(grav), p_c)
    U += 0.5 * ca.dot(q, ca.mtimes(ca.DM(K), q))
    Lag = T - U
    dL = ca.gradient(Lag, dq)
    tau = ca.jtimes(dL, q, dq) + ca.jtimes(dL, dq, ddq) - ca.gradient(Lag, q)
    ref = ca.Function("ref", [q, dq, ddq], [tau])
    np.testing.assert_allclose(tree3.K_matrix, K, rtol=0, atol=1e-15 * np.abs(K).max())
    rng = np.random.default_rng(3)
    for _ in range(2):
        qn, dqn, ddqn = (0.8 * rng.standard_normal(n) for _ in range(3))
        t_ref = np.asarray(ref(qn, dqn, ddqn)).ravel()
        scale = np.abs(t_ref).max()
        M, C, G = (np.asarray(x) for x in (tree3.M(qn), tree3.C(qn, dqn), tree3.G(qn)))
        for tau_code in (
            np.asarray(tree3.id(qn, dqn, ddqn)).ravel(),
            np.asarray(tree3.Y(qn, dqn, ddqn)) @ tree3.theta_nominal,
            M @ ddqn + C @ dqn + tree3.K_matrix @ qn - G.ravel(),
        ):
            assert np.abs(tau_code - t_ref).max() <= 1e-10 * scale


def test_mass_matrix_of_the_tree(tree3, rng):
    """M SPD; zero blocks between sections of different branches (neither an ancestor of
    the other); Ṁ (finite differences along q̇) − 2C̄ skew; Y_r Θ = M q̈_r + C̄ q̇_r + K q − G."""
    mdl = tree3.model
    n = tree3.n
    sl = mdl.basis.slices
    for _ in range(2):
        q, dq = rng.standard_normal(n), rng.standard_normal(n)
        M = np.asarray(tree3.M(q))
        assert np.abs(M - M.T).max() <= 1e-15 * np.abs(M).max()
        assert np.linalg.eigvalsh(M).min() > 0
        # sections: rod 0, 1; a 2 (on section 0); b 3 (on a); w 4 (on the world)
        for i, j in ((1, 2), (1, 3), (0, 4), (1, 4), (2, 4), (3, 4)):
            assert np.abs(M[sl[i], sl[j]]).max() == 0.0
        for i, j in ((0, 1), (0, 2), (0, 3), (2, 3)):
            assert np.abs(M[sl[i], sl[j]]).max() > 1e-6 * np.abs(M).max()
        h = 1e-6
        Mdot = (np.asarray(tree3.M(q + h * dq)) - np.asarray(tree3.M(q - h * dq))) / (2 * h)
        S = Mdot - 2 * np.asarray(tree3.C(q, dq))
        assert np.abs(S + S.T).max() <= 1e-7 * np.abs(Mdot).max()
        dq_r, ddq_r = rng.standard_normal(n), rng.standard_normal(n)
        ref = M @ ddq_r + np.asarray(tree3.C(q, dq)) @ dq_r + tree3.K_matrix @ q
        ref = ref - np.asarray(tree3.G(q)).ravel()
        Y_r = np.asarray(tree3.Y_r(q, dq, dq_r, ddq_r))
        assert np.abs(Y_r @ tree3.theta_nominal - ref).max() <= 1e-11 * np.abs(ref).max()


def test_energy_is_conserved_on_the_y_branch(y_cfg):
    """Undamped, softer (E = 1 MPa) Y-branch released straight under gravity: E(t)
    constant to 1e-7 of the kinetic swing (DOP853, rtol 1e-12)."""
    soft = {"shear_viscosity": 0.0, "youngs_modulus": 1e6}
    cfg = dataclasses.replace(
        y_cfg,
        rod=dataclasses.replace(y_cfg.rod, **soft),
        bodies=tuple(
            dataclasses.replace(b, rod=dataclasses.replace(b.rod, **soft)) for b in y_cfg.bodies
        ),
    )
    model = pcs_sym.build_model(cfg)
    assert np.all(model.V_matrix == 0)
    drift, swing = energy_drift(model, 0.06, 0.003)
    assert swing > 1e-5  # J: the branches swing down
    assert drift <= 1e-7 * swing


def test_the_example_runs_through_the_cli(tmp_path, capsys):
    """`statics`, `simulate`, `check` and `render` on examples/y_branch.toml, exit 0;
    `check` passes; the figure draws the three rods."""
    from pcs_sym.render.scene import render

    ex = str(EXAMPLE)
    run_example(main, EXAMPLE, tmp_path, capsys)
    model = pcs_sym.build_model(pcs_sym.load_config(ex))
    trunk_cfg = dataclasses.replace(model.config, bodies=(), joints=(), actuators=())
    trunk = pcs_sym.build_model(trunk_cfg)
    q = np.zeros(model.n)
    assert len(render(model, q).axes[0].collections) > len(
        render(trunk, q[: trunk.n]).axes[0].collections
    )


def _with(extra_bodies=(), extra_joints=(), **over):
    d = tree_dict()
    d["bodies"] = d["bodies"] + list(extra_bodies)
    d["joints"] = d["joints"] + list(extra_joints)
    return d | over


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            _with(
                [{"name": "c", "kind": "rod", "strain_modes": "planar"}],
                [{"parent": "rod", "child": "c", "kind": "fixed"}],
            ),
            "strain_modes",
        ),
        (
            _with(
                [{"name": "c", "kind": "rod"}],
                [{"parent": "rod", "child": "c", "kind": "fixed", "at": 0.15}],
            ),
            "section end",
        ),
    ],
)
def test_what_is_not_tree_aware_is_refused(data, message):
    with pytest.raises(ConfigError, match=message):
        pcs_sym.build_model(config_from_dict(data))


def test_the_derivative_passes_follow_the_tree(tree3, rng):
    """The dual passes (compiled loops, codegen's Jacobians): ∂τ/∂q, ∂τ/∂q̇ of
    ``residual_jacobian`` equal CasADi's AD of the model's ``id`` on the tree (1e-12)."""
    from pcs_sym.algorithms.derivatives import residual_jacobian

    n = tree3.n
    q, dq, ddq = (rng.standard_normal(n) for _ in range(3))
    r, r_q, r_dq = (np.asarray(x) for x in residual_jacobian(tree3)(q, dq, ddq, np.zeros(0)))
    qs, dqs = ca.SX.sym("q", n), ca.SX.sym("dq", n)
    tau = tree3.id(qs, dqs, ddq)
    ad = ca.Function("ad", [qs, dqs], [tau, ca.jacobian(tau, qs), ca.jacobian(tau, dqs)])
    for mine, ref in zip((r.ravel(), r_q, r_dq), ad(q, dq), strict=True):
        ref = np.asarray(ref).reshape(mine.shape)
        assert np.abs(mine - ref).max() <= 1e-12 * np.abs(ref).max()


def test_pyvista_draws_the_branches(tmp_path, capsys, pyvista_drawn):
    """``render --backend pyvista`` on the Y-branch: exit 0, and the plotter receives each
    rod's tube: for the trunk and both branches a surface whose points are that rod's tube
    at the statics-free q = 0."""
    from pcs_sym.render.mesh import Tube
    from pcs_sym.render.pyvista_backend import render_pyvista

    out = tmp_path / "cli.png"
    args = ["render", "--backend", "pyvista", "--out", str(out), "--config", str(EXAMPLE)]
    assert main(args) == 0, capsys.readouterr().err
    pyvista_drawn.clear()  # the CLI's meshes; the Python call's follow
    model = pcs_sym.build_model(pcs_sym.load_config(EXAMPLE))
    render_pyvista(model, path=tmp_path / "tree.png", window_size=(320, 240))
    rods = model.model.rods
    assert len(rods) == 3
    for k in range(len(rods)):
        tube = Tube(model, rod=k).mesh(model.zeros()).points
        same = (p.shape == tube.shape and np.allclose(p, tube, atol=1e-12) for p in pyvista_drawn)
        assert any(same), k


def test_simulate_animates_a_tree(tmp_path, capsys, monkeypatch):
    """``simulate --animate`` on the Y-branch: exit 0 and a GIF of a frame per sample (0,
    10 and 20 ms), each frame drawing the trunk's and both branches' tubes (the meshes the
    frames hand to ``draw_arm`` start at each rod's first section)."""
    import importlib

    from PIL import Image

    anim = importlib.import_module("pcs_sym.render.animate")  # the module, not the function

    first_sections = []
    draw_arm = anim.draw_arm

    def spy(ax, model, mesh, **kw):
        first_sections.append(int(mesh.section[0]))
        return draw_arm(ax, model, mesh, **kw)

    monkeypatch.setattr(anim, "draw_arm", spy)
    monkeypatch.chdir(tmp_path)
    args = ["simulate", "--controller", "none", "--time", "0.02", "--animate", "y.gif"]
    code = main([*args, "--config", str(EXAMPLE)])
    assert code == 0, capsys.readouterr().err
    with Image.open(tmp_path / "y.gif") as gif:
        assert gif.n_frames == 3
    rods = pcs_sym.build_model(pcs_sym.load_config(EXAMPLE)).model.rods
    firsts = [r.first for r in rods]
    assert len(set(firsts)) == 3
    for f in firsts:  # the first (colour-bar) draw, then every frame: each rod at least 3 times
        assert first_sections.count(f) >= 3, (f, first_sections)
