"""Review checks of trees of rods, closed chains, tendons, dopri5 and rollouts(params=Θ).

References written here, not shared with the code under test: a closed chain's equilibrium
against the open rod under the multipliers read as a dead wrench (the force on frame A at
its origin, the moment about it, world frame) and its Φ written by hand from the rod's
pose; a tree's Θ against the model built from the changed config; dopri5 against scipy's
DOP853 at tight tolerance.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.algorithms.kinematics import rod_poses
from pcs_sym.config import config_from_dict

from .conftest import rotation

# --------------------------------------------------------------------------- constraints

L_C = 0.2
AT = 0.15  # an interior section end of the 4-section rod
OFF_A = {"position": [0.004, 0.01, -0.006], "rotation": (rotation(2, 0.3) @ rotation(0, 0.5))}
R_B = rotation(1, 0.4) @ rotation(2, -0.6)


def soft_rod(constraints, loads=(), **extra):
    """A 3-D soft rod (all six strains) along x from the world, gravity −y (``extra``:
    more top-level tables, e.g. bodies and joints)."""
    return config_from_dict(
        {
            "rod": {
                "sections": 4,
                "length": L_C,
                "radius": 0.006,
                "youngs_modulus": 2e6,
                "density": 1000.0,
                "shear_viscosity": 0.0,
            },
            "base": {"rotation": np.eye(3).tolist()},
            "environment": {"gravity": [0.0, -9.81, 0.0]},
            "loads": list(loads),
            "actuators": [],
            "constraints": constraints,
            **extra,
        }
    )


def frame_a(model, q):
    """(R_WX, p_WX) of the rod frame at AT and (R_WA, p_WA) of the offset frame A."""
    (g,) = rod_poses(model.model, ca.DM(q), [model.model.locate(AT)])
    g = np.asarray(model.model.g_r) @ np.asarray(ca.evalf(g))
    R_X, p_X = g[:3, :3], g[:3, 3]
    R_off, p_off = np.asarray(OFF_A["rotation"]), np.asarray(OFF_A["position"])
    return R_X, p_X, R_X @ R_off, p_X + R_X @ p_off


def constraint(kind, b, axis):
    """A ``kind`` constraint from frame A (the rod at AT times OFF_A) to the frame ``b``."""
    c = {
        "kind": kind,
        "a": {"frame": "rod", "at": AT, "position": OFF_A["position"]}
        | {"rotation": OFF_A["rotation"].tolist()},
        "b": b,
    }
    return c | ({"axis": axis} if kind in ("point_on_line", "point_on_plane") else {})


def wrench_on_a(kind, lam, R_B, axis):
    """(moment, force) on frame A in the world frame read from λ as the docs define it: a
    weld's (moment, force), a pin's force, the line's force ⊥ its axis (in the code's row
    basis of two normals), the plane's λ n (n = R_B axis)."""
    from pcs_sym.constraint_terms import perpendicular_axes

    n = R_B @ (np.asarray(axis) / np.linalg.norm(axis))
    if kind == "weld":
        return lam[:3], lam[3:]
    if kind == "pin":
        return np.zeros(3), lam
    if kind == "point_on_line":
        f = (R_B @ perpendicular_axes(axis).T) @ lam
        assert abs(f @ n) <= 1e-12 * np.linalg.norm(f)
        return np.zeros(3), f
    return np.zeros(3), lam[0] * n


@pytest.fixture(scope="module")
def rest_pose():
    free = pcs_sym.build_model(soft_rod([]))
    return frame_a(free, np.zeros(free.n))


@pytest.mark.parametrize("kind", ["weld", "pin", "point_on_line", "point_on_plane"])
def test_offset_rotated_frames_equal_the_open_rod_under_the_multipliers(kind, rest_pose):
    """Frame A: the rod's frame at an interior section end times a rotated offset; frame B:
    the world at a rotated pose 5 mm and 0.1 rad from A's rest pose (the homotopy closes
    it), the line/plane axis tilted in B. At the closed equilibrium Φ written here from the
    rod's pose vanishes (1e-10), and the open rod under the dead wrench read from λ (the
    force on A's origin and, for a weld, the moment about it, world frame: docs) moved to
    the rod point at AT reaches the same q (1e-8 relative)."""
    _, _, R_A0, p_A0 = rest_pose
    R_Bw = R_A0 @ rotation(0, 0.1) @ rotation(1, -0.05) if kind == "weld" else R_B
    p_Bw = p_A0 + np.array([0.002, 0.004, -0.003])
    axis = [0.3, 1.0, -0.2]
    b = {"frame": "world", "position": p_Bw.tolist(), "rotation": R_Bw.tolist()}
    model = pcs_sym.build_model(soft_rod([constraint(kind, b, axis)]))
    st = pcs_sym.solve_statics(model, tol=1e-12)
    assert st.converged
    q, lam = np.asarray(st.q), np.asarray(st.constraint_forces)
    R_X, p_X, R_A, p_A = frame_a(model, q)
    gap = p_Bw - p_A
    n_w = R_Bw @ (np.asarray(axis) / np.linalg.norm(axis))
    if kind == "weld":
        S = R_Bw @ R_A.T
        assert np.abs(S - np.eye(3)).max() <= 1e-10 and np.abs(gap).max() <= 1e-10 * L_C
    elif kind == "pin":
        assert np.abs(gap).max() <= 1e-10 * L_C
    elif kind == "point_on_line":
        assert np.linalg.norm(gap - n_w * (n_w @ gap)) <= 1e-10 * L_C
        assert abs(n_w @ gap) > 1e-4  # it slid along the line
    else:
        assert abs(n_w @ gap) <= 1e-10 * L_C
        assert np.linalg.norm(gap - n_w * (n_w @ gap)) > 1e-4  # it slid on the plane
    moment, force = wrench_on_a(kind, lam, R_Bw, axis)
    assert np.linalg.norm(force) > 1e-3  # N: the support carries load
    m_X = moment + np.cross(p_A - p_X, force)
    load = {"kind": "point_wrench", "at": AT, "frame": "world"}
    load |= {"force": force.tolist(), "moment": m_X.tolist()}
    free = pcs_sym.build_model(soft_rod([], [load]))
    st_free = pcs_sym.solve_statics(free, tol=1e-12)
    assert st_free.converged
    np.testing.assert_allclose(st_free.q, q, rtol=0, atol=1e-8 * np.abs(q).max())


# --------------------------------------------------------------------------- trees and Θ


def _tree(scale_a=1.0, mass_p=0.01):
    """test_tree's 3-D tree (a branch at an interior section end with a rotated offset, a
    rod from the world, a payload on the branch), branch "a"'s density and stiffness scaled
    by ``scale_a`` and the payload's mass ``mass_p``."""
    from .test_tree import tree_dict

    d = tree_dict()
    d["bodies"][0] |= {"density": 1000.0 * scale_a, "youngs_modulus": 5e6 * scale_a}
    d["bodies"][3] |= {"mass": mass_p}
    return config_from_dict(d)


def test_theta_of_a_tree_is_the_model_built_with_its_parameters(rng):
    """Θ on a tree (its per-section blocks in tree order, then the bodies' ten parameters):
    fd_theta of the tree at the Θ of the tree built with another branch material and payload
    mass equals that model's own fd (1e-10), and differs from the nominal (the blocks move);
    rollouts(params=Θ) equal the other model's rollouts (1e-10)."""
    from pcs_sym.batch_rollouts import rollouts

    base = pcs_sym.build_model(_tree())
    other = pcs_sym.build_model(_tree(scale_a=1.7, mass_p=0.03))
    theta = other.theta_nominal
    assert theta.shape == base.theta_nominal.shape
    n = base.n
    for _ in range(2):
        q, dq = 0.5 * rng.standard_normal(n), rng.standard_normal(n)
        u = np.zeros(base.n_u)
        ref = np.asarray(other.fd(q, dq, u)).ravel()
        got = np.asarray(base.fd_theta(q, dq, u, theta)).ravel()
        nominal = np.asarray(base.fd(q, dq, u)).ravel()
        assert np.abs(got - ref).max() <= 1e-10 * np.abs(ref).max()
        assert np.abs(nominal - ref).max() > 1e-3 * np.abs(ref).max()
    x0 = 0.05 * rng.standard_normal((2, 2 * n))
    kw = {"dt_out": 0.002, "dt": 1e-4}
    r = rollouts(base, x0, None, 0.01, params=theta, **kw)
    r_ref = rollouts(other, x0, None, 0.01, **kw)
    assert r.success.all() and r_ref.success.all()
    assert np.abs(r.x - r_ref.x).max() <= 1e-10 * max(1.0, np.abs(r_ref.x).max())


# --------------------------------------------------------------------------- dopri5


class _Forced:
    """A law with time in it and one internal state: u = a sin(ω t) + b z − c q̇₀,
    ż = cos(ω₂ t) − q₀ (what the dense output must carry between the steps)."""

    n_z = 1

    def expressions(self, model, t, q, dq, z):
        u = ca.vertcat(*[(0.4 + 0.1 * k) * ca.sin(37.0 * t) for k in range(model.n_u)])
        u = u + 0.5 * z[0] - 0.02 * dq[0]
        return u, ca.cos(23.0 * t) - q[0]


def test_dopri5_with_a_time_varying_law_and_samples_between_steps():
    """Two planar sections driven by the cables through a law with time and an integrator
    state, samples every 13.7 ms (never on a step) and a horizon that is not a multiple of
    them: dopri5 equals DOP853 at rtol 1e-11 (1e-10 of the state's scale) at every sample,
    and at rtol 1e-5 within 1e-4 (its steps rejected near the end included)."""
    from pcs_sym.simulate import closed_loop, simulate

    rod = {"sections": 2, "strain_modes": "planar", "shear_viscosity": 0.0}
    model = pcs_sym.build_model(pcs_sym.octopus_arm(rod=rod))
    loop = closed_loop(model, _Forced())
    kw = {"rtol": 1e-11, "atol": 1e-13, "dt_out": 0.0137}
    ref = simulate(loop, 0.25, method="DOP853", **kw)
    tr = simulate(loop, 0.25, method="dopri5", **kw)
    assert ref.success and tr.success, tr.message
    np.testing.assert_array_equal(tr.t, ref.t)
    assert tr.t[-1] == pytest.approx(0.25, abs=1e-15)
    scale = np.max(np.abs(ref.x))
    assert np.max(np.abs(ref.x[:, -1])) > 1e-3  # z moves
    assert np.max(np.abs(tr.x - ref.x)) <= 1e-10 * scale
    loose = simulate(loop, 0.25, method="dopri5", rtol=1e-5, atol=1e-7, dt_out=0.0137)
    assert loose.success
    assert np.max(np.abs(loose.x - ref.x)) <= 1e-4 * scale


@pytest.mark.parametrize("gravity", [0.0, -9.81])
def test_modes_of_a_loop_closed_away_from_rest_are_the_linearized_constrained_motion(gravity):
    """A soft rod whose tip is pinned 1.5 cm in and 7 cm up (the loop is open at q = 0 and
    pulls the rod up): ``natural_modes`` (default q) linearizes about the closed equilibrium
    (even with no load or gravity at all), and its ω² equal the nonzero eigenvalues of
    −∂q̈/∂q of the constrained forward dynamics (α = β = 0, central differences: a second
    formulation, the multipliers' geometric stiffness coming through λ(q)) to 1e-6."""
    from .test_constraints import beam

    pin = {"kind": "pin", "a": "rod", "b": {"frame": "world", "position": [0.185, 0.07, 0.0]}}
    cfg = beam(4, [pin | {"alpha": 0.0, "beta": 0.0}], modes=("kz", "ex"), radius=0.01)
    data = cfg.to_dict()
    data["rod"]["youngs_modulus"] = 2e5
    data["environment"]["gravity"] = [0.0, gravity, 0.0]
    model = pcs_sym.build_model(config_from_dict(data))
    st = pcs_sym.solve_statics(model, tol=1e-13)
    assert st.converged and np.linalg.norm(st.constraint_forces) > 0.05
    md = pcs_sym.natural_modes(model)
    np.testing.assert_allclose(md.q, st.q, atol=1e-9)
    n, h = model.n, 1e-6
    u, dq = np.zeros(model.n_u), np.zeros(n)
    J = np.zeros((n, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        J[:, k] = np.asarray(model.fd(st.q + e, dq, u) - model.fd(st.q - e, dq, u)).ravel()
    w2 = np.sort(-np.linalg.eigvals(J / (2 * h)).real)[2:]  # two constrained: 0
    assert md.stable
    np.testing.assert_allclose(md.eigenvalues, w2, rtol=1e-6)


# --------------------------------------------------------------------------- tendons


def test_a_tendon_through_a_body_on_a_chain_of_rotated_joints(rng):
    """A guide on body "k", itself on body "h" at an interior arc length (both joints
    rotated and offset), between two rod guides: ℓ(q) composed here from the config's joint
    poses (g_WX g_Xh g_hk p) and B's column = −∂ℓ/∂q against central differences of it
    (1e-7), at random q."""
    from .test_tendons import GRAVITY, ROD3

    R_h, R_k = rotation(2, 0.6) @ rotation(0, -0.3), rotation(1, 0.8)
    t_h, t_k, p_k = [0.002, 0.012, -0.004], [0.006, 0.0, 0.008], [0.001, -0.004, 0.01]
    inertia = [[1e-7, 0, 0], [0, 1e-7, 0], [0, 0, 1e-7]]
    bodies = [{"name": n, "kind": "rigid", "mass": 0.005, "inertia": inertia} for n in ("h", "k")]
    joints = [
        {"parent": "rod", "child": "h", "kind": "fixed", "at": 0.11, "position": t_h}
        | {"rotation": R_h.tolist()},
        {"parent": "h", "child": "k", "kind": "fixed", "position": t_k}
        | {"rotation": R_k.tolist()},
    ]
    rows = [(0.03, [0.0, 0.01, 0.0]), None, (0.24, [0.0, -0.008, 0.004])]
    via = [{"at": rows[0][0], "offset": rows[0][1]}, {"body": "k", "point": p_k}]
    via.append({"at": rows[2][0], "offset": rows[2][1]})
    data = {"rod": ROD3, "environment": GRAVITY, "loads": [], "bodies": bodies}
    data |= {"joints": joints, "actuators": [{"kind": "tendon", "via": via}]}
    model = pcs_sym.build_model(config_from_dict(data))

    def pose(q, X):
        (g,) = rod_poses(model.model, ca.DM(q), [model.model.locate(X)])
        return np.asarray(ca.evalf(g))

    def length(q):
        pts = []
        for row in rows:
            if row is None:
                g = pose(q, 0.11)
                g_h = np.eye(4)
                g_h[:3, :3], g_h[:3, 3] = R_h, t_h
                g_k = np.eye(4)
                g_k[:3, :3], g_k[:3, 3] = R_k, t_k
                pts.append((g @ g_h @ g_k @ np.array([*p_k, 1.0]))[:3])
            else:
                g = pose(q, row[0])
                pts.append(g[:3, 3] + g[:3, :3] @ np.asarray(row[1]))
        return sum(np.linalg.norm(b - a) for a, b in zip(pts, pts[1:], strict=False))

    h = 1e-6
    for _ in range(2):
        q = 0.5 * rng.standard_normal(model.n)
        col = np.asarray(model.B(q)).ravel()
        fd = np.array([(length(q + h * e) - length(q - h * e)) / (2 * h) for e in np.eye(model.n)])
        assert np.abs(col + fd).max() <= 1e-7 * np.abs(fd).max()


def test_a_tree_in_a_fluid_weighs_each_rod_by_its_own_density(rng):
    """test_tree's 3-D tree in a fluid (ρ_f = 800) with branches of other densities (1500,
    2500 kg/m³): G(q) = −∂U/∂q with U = −Σ w (ρ_i − ρ_f) π r_i² a·p − m_p a·p_c written
    here (each rod's net weight per length from its own config; the payloads — on "a", on
    "b" (a branch of a branch) and on "w" (a rod from the world), the last two on rotated
    joints — rigid bodies without buoyancy), by CasADi's gradient of that U (1e-10); the
    model's own energy there: its kinetic part ½ q̇ᵀ M q̇ (1e-12) and ∂U/∂q = K q − G
    (differences, 1e-8); M adds the last two payloads' kinetic energy written here from
    their rods' point twists (1e-12)."""
    from .test_tree import BASE_R, tree_dict

    d = tree_dict()
    d["environment"] |= {"fluid_density": 800.0}
    d["bodies"][0] |= {"density": 1500.0}
    d["bodies"][1] |= {"density": 2500.0}
    extra = [  # (name, parent rod, section, at, mass, com, joint rotation, joint position)
        ("p2", "b", 3, 0.05, 0.02, [0.001, 0.002, 0.0], rotation(2, 0.7), [0.003, 0.002, 0.0]),
        ("p3", "w", 4, 0.12, 0.015, [0.0, 0.0, 0.003], rotation(0, 0.9), [0.0, 0.004, 0.002]),
    ]
    inertia = [[1e-7, 0, 0], [0, 2e-7, 0], [0, 0, 1.5e-7]]
    for name, parent, _, at, mass, com, R, t in extra:
        d["bodies"].append({"name": name, "kind": "rigid", "mass": mass, "com": com})
        d["bodies"][-1]["inertia"] = inertia
        d["joints"].append({"parent": parent, "child": name, "kind": "fixed", "at": at})
        d["joints"][-1] |= {"rotation": R.tolist(), "position": t}
    cfg = config_from_dict(d)
    model = pcs_sym.build_model(cfg)
    mdl = model.model
    rods = [cfg.rod, *(b.rod for b in cfg.rod_bodies)]  # a, b, w: file order = tree order
    net = [(r.density - 800.0) * np.pi * r.radius**2 for r in rods for _ in range(r.sections)]
    a = BASE_R.T @ np.array([0.3, -2.0, -9.81])  # gravity in the base frame
    q = ca.SX.sym("q", model.n)
    where = [(int(i), float(s)) for i, s in zip(mdl.section, mdl.s, strict=True)]
    U = 0.0
    for (i, _), w, g in zip(where, mdl.w, rod_poses(mdl, q, where), strict=True):
        U -= w * net[i] * ca.dot(ca.DM(a), g[:3, 3])
    (g_p,) = rod_poses(mdl, q, [(2, 0.06)])  # the payload on "a" (section 2) at 0.06
    U -= 0.01 * ca.dot(ca.DM(a), (ca.mtimes(g_p, ca.DM([0.002, 0.0, 0.001, 1.0])))[:3])
    for _, _, i, at, mass, com, R, t in extra:  # on rods "b" and "w", rotated joints
        (g_X,) = rod_poses(mdl, q, [(i, at)])
        g_J = np.eye(4)
        g_J[:3, :3], g_J[:3, 3] = R, t
        p_c = ca.mtimes(g_X, ca.DM(g_J @ np.array([*com, 1.0])))[:3]
        U -= mass * ca.dot(ca.DM(a), p_c)
    minus_grad = ca.Function("G_ref", [q], [-ca.gradient(U, q)])
    # the payloads' kinetic energy from their rods' point twists η_X = J q̇ (angular first):
    # ω_B = R_Jᵀ ω, v_B = R_Jᵀ (v + ω × t_J), ½ m |v_B + ω_B × c|² + ½ ω_Bᵀ I_c ω_B
    from pcs_sym.algorithms.kinematics import rod_kinematics

    dq_s = ca.SX.sym("dq", model.n)
    T_p = 0.0
    for _, _, i, at, mass, com, R, t in extra:
        (pk,) = rod_kinematics(mdl, q, dq_s, [(i, at)], with_rates=False)
        eta = ca.mtimes(pk.J, dq_s)
        w_B = ca.mtimes(ca.DM(R.T), eta[:3])
        v_B = ca.mtimes(ca.DM(R.T), eta[3:] + ca.cross(eta[:3], ca.DM(t)))
        v_c = v_B + ca.cross(w_B, ca.DM(com))
        T_p += 0.5 * mass * ca.dot(v_c, v_c) + 0.5 * ca.dot(w_B, ca.mtimes(ca.DM(inertia), w_B))
    kinetic_payloads = ca.Function("T_p", [q, dq_s], [T_p])
    bare_data = d | {"bodies": d["bodies"][: -len(extra)], "joints": d["joints"][: -len(extra)]}
    bare = pcs_sym.build_model(config_from_dict(bare_data))
    for _ in range(2):
        qn = 0.5 * rng.standard_normal(model.n)
        ref = np.asarray(minus_grad(qn)).ravel()
        got = np.asarray(model.G(qn)).ravel()
        assert np.abs(got - ref).max() <= 1e-10 * np.abs(ref).max()
        # the model's energy on the tree: T = ½ q̇ᵀ M q̇, ∂U/∂q = K q − G (differences)
        dq = rng.standard_normal(model.n)
        E_, T_ = (float(v) for v in np.asarray(model.energy(qn, dq)[:2]).ravel()[:2])
        M = np.asarray(model.M(qn))
        assert abs(T_ - 0.5 * dq @ M @ dq) <= 1e-12 * abs(T_)
        T_ref = 0.5 * dq @ np.asarray(bare.M(qn)) @ dq + float(kinetic_payloads(qn, dq))
        assert abs(0.5 * dq @ M @ dq - T_ref) <= 1e-12 * T_ref

        def U_model(x):
            return float(np.asarray(model.energy(x, np.zeros(model.n))[0]).ravel()[0])

        h = 1e-6
        dU = [(U_model(qn + h * e) - U_model(qn - h * e)) / (2 * h) for e in np.eye(model.n)]
        force = model.K_matrix @ qn - got
        assert np.abs(np.array(dU) - force).max() <= 1e-8 * np.abs(force).max()


def test_dopri5_ends_and_chunk_boundaries_over_many_horizons():
    """The step loop in chunks of 3 attempts (chunk boundaries everywhere), a stiff-ish
    forced oscillator (ω = 40 rad/s, so steps are rejected), horizons and sample periods that
    do not divide each other: every sample, the last at exactly T, within 10 rtol of the
    exact solution written here; the attempts = accepted + rejected."""
    from pcs_sym import embedded_rk as E
    from pcs_sym.simulate import output_grid

    w = 40.0
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 2)
    f = ca.Function("f", [t, x], [ca.vertcat(x[1], -(w**2) * x[0] + ca.cos(3.0 * t))])
    fn = E.chunk_function(f, 2, attempts=3)

    def exact(tt):  # x(0) = (1, 0): the free cosine plus the forced response
        c = 1.0 / (w**2 - 9.0)
        x1 = (1.0 - c) * np.cos(w * tt) + c * np.cos(3.0 * tt)
        v1 = -(1.0 - c) * w * np.sin(w * tt) - 3.0 * c * np.sin(3.0 * tt)
        return np.column_stack([x1, v1])

    rtol = 1e-6
    rejected = 0
    for T, dt_out in ((0.37, 0.05), (1.013, 0.0113), (0.2, 0.2), (0.951, 0.3)):
        grid = output_grid(T, dt_out)
        t_out, X, n_rhs, accepted, ok, msg, facts = E.integrate(
            fn,
            f,
            grid,
            np.array([1.0, 0.0]),
            rtol,
            rtol * 1e-2,
            divergence=1e9,
            max_attempts=10**6,
        )
        assert ok, msg
        np.testing.assert_array_equal(t_out, grid)
        assert t_out[-1] == pytest.approx(T, abs=1e-15)
        ref = exact(t_out)
        assert np.abs(X - ref).max() <= 10 * rtol * np.abs(ref).max()
        assert n_rhs == 2 + 6 * (accepted + facts["rejected_steps"])
        rejected += facts["rejected_steps"]
    assert rejected > 0


def test_the_multipliers_of_dynamics_equal_those_of_statics():
    """The offset, rotated weld at rest at its equilibrium: the KKT multipliers of the
    Baumgarte ODE (CVODES) and of the DAE (IDAS) at every sample equal the statics' (1e-10
    relative), and the rod stays there (1e-10)."""
    from pcs_sym.simulate import simulate

    _, _, R_A0, p_A0 = frame_a(pcs_sym.build_model(soft_rod([])), np.zeros(24))
    c = {
        "kind": "weld",
        "a": {"frame": "rod", "at": AT, "position": OFF_A["position"]}
        | {"rotation": OFF_A["rotation"].tolist()},
        "b": {"frame": "world", "position": (p_A0 + [0.002, 0.004, -0.003]).tolist()}
        | {"rotation": (R_A0 @ rotation(0, 0.1)).tolist()},
    }
    model = pcs_sym.build_model(soft_rod([c]))
    st = pcs_sym.solve_statics(model, tol=1e-12)
    assert st.converged
    x0 = np.concatenate([st.q, np.zeros(model.n)])
    for how, method in (("baumgarte", "cvodes"), ("dae", "idas")):
        kw = {"rtol": 1e-10, "atol": 1e-12, "dt_out": 0.005, "constraints": how}
        tr = simulate(model, 0.01, x0, method=method, **kw)
        assert tr.success
        lam = np.asarray(tr.extras["constraint_forces"])
        scale = np.abs(st.constraint_forces).max()
        assert scale > 0.1
        assert np.abs(lam - st.constraint_forces).max() <= 1e-10 * scale
        assert np.abs(tr.q - st.q).max() <= 1e-10 * np.abs(st.q).max()


@pytest.mark.parametrize("kind", ["weld", "pin", "point_on_line", "point_on_plane"])
def test_a_loop_between_two_moving_frames_is_a_pair_of_opposite_loads(kind):
    """Frame A on the rod at AT (offset, rotated), frame B on a payload at the tip (its joint
    rotated, the constraint's offset rotated) reaching back near A: at the closed
    equilibrium, the open rod with the same payload under the dead loads read from λ — the
    force f (and moment m) on A at A's origin, −f (−m) on B at the same point (Newton's third
    law: B's rotation terms of A included) — reaches the same q (1e-8 relative)."""
    R_j, t_j = rotation(0, 0.4) @ rotation(2, -0.3), np.array([0.004, 0.002, 0.003])
    payload = {"name": "p", "kind": "rigid", "mass": 0.004, "com": [0.002, 0.0, 0.0]}
    payload["inertia"] = [[1e-7, 0, 0], [0, 1e-7, 0], [0, 0, 1e-7]]
    joint = {"parent": "rod", "child": "p", "kind": "fixed", "position": t_j.tolist()}
    joint["rotation"] = R_j.tolist()
    extra = {"bodies": [payload], "joints": [joint]}

    def build(constraints, loads=()):
        return pcs_sym.build_model(soft_rod(constraints, loads, **extra))

    open0 = build([])
    _, _, R_A0, p_A0 = frame_a(open0, np.zeros(open0.n))
    g_T0 = np.asarray(open0.tip_pose(np.zeros(open0.n)))
    g_WP = g_T0.copy()
    g_WP[:3, :3], g_WP[:3, 3] = g_T0[:3, :3] @ R_j, g_T0[:3, :3] @ t_j + g_T0[:3, 3]
    # B's offset in the payload frame: near A's rest pose (3 mm, 0.08 rad away)
    R_off = g_WP[:3, :3].T @ R_A0 @ rotation(1, 0.08)
    p_off = g_WP[:3, :3].T @ (p_A0 + [0.003, -0.002, 0.001] - g_WP[:3, 3])
    axis = [0.2, 1.0, 0.4]
    b = {"frame": "p", "position": p_off.tolist(), "rotation": R_off.tolist()}
    model = build([constraint(kind, b, axis)])
    st = pcs_sym.solve_statics(model, tol=1e-12)
    assert st.converged
    q, lam = np.asarray(st.q), np.asarray(st.constraint_forces)
    _, p_X, _, p_A = frame_a(model, q)
    g_T = np.asarray(model.tip_pose(q))
    R_B = g_T[:3, :3] @ R_j @ R_off
    m, f = wrench_on_a(kind, lam, R_B, axis)
    assert np.linalg.norm(f) > 1e-3
    loads = [
        {"kind": "point_wrench", "at": AT, "force": f.tolist()}
        | {"moment": (m + np.cross(p_A - p_X, f)).tolist(), "frame": "world"},
        {"kind": "point_wrench", "at": L_C, "force": (-f).tolist()}
        | {"moment": (-m - np.cross(p_A - g_T[:3, 3], f)).tolist(), "frame": "world"},
    ]
    st_open = pcs_sym.solve_statics(build([], loads), tol=1e-12)
    assert st_open.converged
    np.testing.assert_allclose(st_open.q, q, rtol=0, atol=1e-8 * np.abs(q).max())


def test_fd_theta_of_a_closed_chain_keeps_its_constraints(rng):
    """``fd_theta`` on a closed chain (what a user's parameter study calls) is the
    constrained q̈ like ``fd``: at the Θ of the chain built with another density and
    stiffness it equals that model's ``fd`` (1e-10), which the constraint changes."""
    pin = {"kind": "pin", "a": "rod", "b": {"frame": "world", "position": [0.19, 0.02, 0.0]}}
    model = pcs_sym.build_model(soft_rod([pin]))
    data = soft_rod([pin]).to_dict()
    data["rod"] |= {"density": 1700.0, "youngs_modulus": 3e6}
    other = pcs_sym.build_model(config_from_dict(data))
    q, dq = 0.3 * rng.standard_normal(model.n), rng.standard_normal(model.n)
    u = np.zeros(model.n_u)
    ref = np.asarray(other.fd(q, dq, u)).ravel()
    got = np.asarray(model.fd_theta(q, dq, u, other.theta_nominal)).ravel()
    free = np.asarray(other.fd_free(q, dq, u)).ravel()
    assert np.abs(free - ref).max() > 1e-3 * np.abs(ref).max()  # the constraint acts
    assert np.abs(got - ref).max() <= 1e-10 * np.abs(ref).max()


def test_a_weld_half_a_turn_apart_is_not_held():
    """The weld's rotation rows ½ vee(S − Sᵀ) = sin θ n vanish at θ = π: a straight rod whose
    tip frame is welded to the world's tip frame turned by π about x has Φ = 0 at rest, but
    the frames are half a turn apart. The report gives that angle (π, from the rotation
    matrices here) and statics does not call it converged."""
    from pcs_sym.constraints import constraint_report

    R_pi = rotation(0, np.pi)
    b = {"frame": "world", "position": [L_C, 0.0, 0.0], "rotation": R_pi.tolist()}
    cfg = soft_rod([{"kind": "weld", "a": "rod", "b": b}])
    cfg = config_from_dict(cfg.to_dict() | {"environment": {"gravity": [0.0, 0.0, 0.0]}})
    model = pcs_sym.build_model(cfg)
    q0 = np.zeros(model.n)
    phi = np.asarray(model.constraint_state(q0, q0)[0], dtype=float).ravel()
    assert np.max(np.abs(phi)) < 1e-12  # Φ's rows miss it
    (report,) = constraint_report(model, q0, np.zeros(6))
    angle = np.arccos(np.clip((np.trace(R_pi) - 1) / 2, -1, 1))  # π
    assert abs(report["violation"] - angle) < 1e-9
    st = pcs_sym.solve_statics(model)
    assert not st.converged and "not held" in st.message
