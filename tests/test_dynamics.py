"""Dynamics identities: M SPD, the three C forms, potentials, loads, actuation, fd/id, energy."""

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pcs_sym
from pcs_sym import lie

from .conftest import IDENTITY_BASE


def arr(x):
    return np.asarray(x, dtype=float)


@pytest.mark.parametrize("name", ["arm", "rod3", "planar2"])
def test_mass_matrix_symmetric_positive_definite(name, request, rng):
    model = request.getfixturevalue(name)
    for _ in range(5):
        q = 0.3 * rng.normal(size=model.n)
        M = arr(model.M(q))
        assert np.linalg.norm(M - M.T) <= 1e-14 * np.linalg.norm(M)
        assert np.linalg.eigvalsh(M).min() > 0


@pytest.mark.parametrize("name", ["arm", "rod3", "planar2"])
def test_three_coriolis_forms_give_the_same_C_dq(name, request, rng):
    model = request.getfixturevalue(name)
    q, dq = 0.3 * rng.normal(size=model.n), rng.normal(size=model.n)
    bias = arr(model.bias(q, dq)).ravel()
    scale = np.linalg.norm(bias)
    for form in ("C", "C_paper", "C_christoffel"):
        C = arr(getattr(model, form)(q, dq))
        assert np.linalg.norm(C @ dq - bias) <= 1e-12 * scale, form
    # and C q̇ = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q by central differences of M (independent of AD)
    h = 1e-6
    Mdot = (arr(model.M(q + h * dq)) - arr(model.M(q - h * dq))) / (2 * h)
    grad = np.array(
        [
            dq @ (arr(model.M(q + h * e)) - arr(model.M(q - h * e))) @ dq / (2 * h)
            for e in np.eye(model.n)
        ]
    )
    np.testing.assert_allclose(bias, Mdot @ dq - 0.5 * grad, atol=1e-6 * scale)


def test_skew_forms(rod3, rng):
    q, dq = 0.3 * rng.normal(size=rod3.n), rng.normal(size=rod3.n)
    Mdot = arr(rod3.M_dot(q, dq))
    for form, passes in (("C", True), ("C_christoffel", True), ("C_paper", False)):
        S = Mdot - 2 * arr(getattr(rod3, form)(q, dq))
        skew_residual = np.linalg.norm(S + S.T) / np.linalg.norm(S)
        assert (skew_residual < 1e-12) == passes, (form, skew_residual)


def test_gravity_force_is_minus_gradient_of_potential(rod3, rng):
    q = 0.3 * rng.normal(size=rod3.n)
    G = arr(rod3.G(q)).ravel()

    def U(qq):
        return float(rod3.energy(qq, np.zeros(rod3.n))[3])

    h = 1e-6
    grad = np.array([(U(q + h * e) - U(q - h * e)) / (2 * h) for e in np.eye(rod3.n)])
    np.testing.assert_allclose(G, -grad, atol=1e-7 * np.abs(G).max())
    # N Ad⁻¹ 𝒢 with the weight of the rod: at q = 0 the generalized force on a stretch
    # coordinate is zero when gravity is orthogonal to the rod
    N = arr(rod3.N(q))
    assert N.shape == (rod3.n, 6)


def test_buoyancy_factor_scales_gravity(rng):
    dry = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))
    wet = pcs_sym.build_model(
        pcs_sym.octopus_arm(rod={"sections": 1}, environment={"fluid_density": 997.0})
    )
    q = 0.2 * rng.normal(size=6)
    np.testing.assert_allclose(arr(wet.G(q)), (1 - 997.0 / 2000.0) * arr(dry.G(q)), rtol=1e-13)


def test_weight_of_straight_rod_matches_statics_by_hand():
    # straight horizontal cantilever (base identity, gravity −y): the bending moment at the base
    # is w L²/2, so the generalized force on kz of a single section is the work-conjugate
    # ∫ (moment about z) ... checked via the exact virtual work of a uniform curvature change:
    # δp_y(X) = X²/2 δkz  ⇒  G_kz = −w ∫ X²/2 dX = −w L³/6
    cfg = pcs_sym.config_from_dict(
        {
            "rod": {"sections": 1, "strain_modes": "planar", "length": 0.5},
            "base": IDENTITY_BASE,
            "environment": {"gravity": [0, -9.81, 0]},
            "loads": [],
        }
    )
    model = pcs_sym.build_model(cfg)
    w = cfg.rod.density * cfg.rod.area * 9.81
    G = arr(model.G(model.zeros())).ravel()
    # planar order (kz, ex, ey): δp_y = X δey for shear, δp_x = X δex for stretch
    np.testing.assert_allclose(G, [-w * 0.5**3 / 6, 0.0, -w * 0.5**2 / 2], atol=1e-12 * w)


def test_dead_tip_force_is_gradient_of_work(rng):
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2},
        loads=[{"kind": "tip_wrench", "force": [1.0, -2.0, 3.0], "frame": "world"}],
    )
    model = pcs_sym.build_model(cfg)
    q = 0.3 * rng.normal(size=model.n)
    R_r = np.asarray(cfg.base.rotation)

    def work(qq):
        return np.array([1.0, -2.0, 3.0]) @ arr(model.tip_pose(qq))[:3, 3] - 0 * R_r[0, 0]

    h = 1e-6
    grad = np.array([(work(q + h * e) - work(q - h * e)) / (2 * h) for e in np.eye(model.n)])
    np.testing.assert_allclose(arr(model.F(q)).ravel(), grad, atol=1e-8)


def test_follower_and_base_frame_loads_agree_at_straight_rod():
    kw = {"rod": {"sections": 2}, "environment": {"gravity": [0, 0, 0]}}
    body = pcs_sym.build_model(
        pcs_sym.octopus_arm(
            **kw, loads=[{"kind": "tip_wrench", "force": [0, 1, 0], "frame": "body"}]
        )
    )
    base = pcs_sym.build_model(
        pcs_sym.octopus_arm(
            **kw, loads=[{"kind": "tip_wrench", "force": [0, 1, 0], "frame": "base"}]
        )
    )
    np.testing.assert_allclose(arr(body.F(body.zeros())), arr(base.F(base.zeros())), atol=1e-15)
    q = np.zeros(body.n)
    q[2] = 1.0  # bend: the follower force turns with the tip, the dead one does not
    assert np.linalg.norm(arr(body.F(q)) - arr(base.F(q))) > 1e-3


def cable_length(kin, offset, q, samples=400):
    # cable polyline p(X) + R(X) d from sampled poses (independent of the B(q) formula)
    g = arr(kin(q, np.zeros_like(q))[0])
    pts = np.array([g[:3, 4 * k + 3] + g[:3, 4 * k : 4 * k + 3] @ offset for k in range(samples)])
    return np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))


@pytest.mark.parametrize("kind", ["cable", "chamber"])
def test_cable_and_chamber_columns_are_length_gradients(kind, rng):
    offset = np.array([0.0, 0.05, -0.02])
    act = {"kind": kind, "offset": offset.tolist(), "until": 0.3}
    if kind == "chamber":
        act["area"] = 2e-4
    cfg = pcs_sym.octopus_arm(rod={"sections": 2, "length": 0.4}, actuators=[act])
    model = pcs_sym.build_model(cfg)
    q = 0.1 * rng.normal(size=model.n)
    h = 1e-5
    kin = model.kinematics(np.linspace(0, 0.3, 400))
    grad = np.array(
        [
            (cable_length(kin, offset, q + h * e) - cable_length(kin, offset, q - h * e)) / (2 * h)
            for e in np.eye(model.n)
        ]
    )
    column = arr(model.B(q)).ravel()
    expected = -grad if kind == "cable" else 2e-4 * grad
    # the polyline of straight chords is a 2nd-order approximation of the curved cable
    np.testing.assert_allclose(column, expected, atol=1e-5 * np.abs(expected).max())


def test_cable_tension_bends_towards_cable():
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2, "strain_modes": "planar"},
        base=IDENTITY_BASE,
        environment={"gravity": [0, 0, 0]},
        loads=[],
        actuators=[{"kind": "cable", "offset": [0, 0.05, 0], "until": 0.8}],
    )
    model = pcs_sym.build_model(cfg)
    st = pcs_sym.solve_statics(model, u=[5.0])
    # small-deflection theory: moment T d bends the rod to curvature T d / EI, tip y = κ L² / 2
    kappa = 5.0 * 0.05 / (cfg.rod.youngs_modulus * cfg.rod.Iz)
    assert st.converged
    np.testing.assert_allclose(st.tip_position[1], kappa * 0.8**2 / 2, rtol=0.02)


def test_forward_and_inverse_dynamics_are_inverse(rod3, rng):
    q, dq = 0.2 * rng.normal(size=rod3.n), rng.normal(size=rod3.n)
    u = rng.normal(size=rod3.n_u)
    ddq = arr(rod3.fd(q, dq, u)).ravel()
    tau = arr(rod3.id(q, dq, ddq)).ravel()
    np.testing.assert_allclose(tau, arr(rod3.B(q)) @ u, atol=1e-9 * np.abs(tau).max())


def test_power_balance_identity(rng):
    # dE/dt = q̇ᵀ (B u − V q̇ − D q̇) for conservative loads (gravity, dead forces), at random states
    cfg = pcs_sym.octopus_arm(rod={"sections": 2}, environment={"fluid_density": 997.0})
    model = pcs_sym.build_model(cfg)
    q, dq, u = 0.2 * rng.normal(size=model.n), rng.normal(size=model.n), rng.normal(size=model.n_u)
    ddq = arr(model.fd(q, dq, u)).ravel()
    h = 1e-6

    def E(t):
        return float(model.energy(q + t * dq + 0.5 * t * t * ddq, dq + t * ddq)[0])

    dE_fd = (E(h) - E(-h)) / (2 * h)
    power = dq @ (arr(model.B(q)) @ u - model.V_matrix @ dq - arr(model.D(q, dq)) @ dq)
    assert abs(dE_fd - power) < 1e-6 * max(1.0, abs(power))


def test_drag_dissipates_like_quadratic_drag(rng):
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2, "quadrature_points": 6}, environment={"fluid_density": 997.0}
    )
    model = pcs_sym.build_model(cfg)
    q, dq = 0.2 * rng.normal(size=model.n), rng.normal(size=model.n)
    D = arr(model.D(q, dq))
    assert np.linalg.eigvalsh(0.5 * (D + D.T)).min() >= -1e-12
    # q̇ᵀ D q̇ = ∫ c ‖v⊥‖³ dX, c = ½ ρ_f C_d (2r), from twists at the same 6 Gauss nodes
    nodes, weights = np.polynomial.legendre.leggauss(6)
    c = 0.5 * 997.0 * 0.82 * 0.2
    X = np.concatenate([start + 0.2 * (nodes + 1) for start in (0.0, 0.4)])
    J = arr(model.kinematics(X)(q, dq)[1])
    total = 0.0
    for k, wk in enumerate(np.tile(0.2 * weights, 2)):
        v = J[:, k * model.n : (k + 1) * model.n] @ dq
        total += wk * c * np.linalg.norm(v[4:6]) ** 3
    assert abs(dq @ D @ dq - total) < 1e-12 * total


def test_energy_conserved_without_dissipation_and_decays_with_it():
    base = {"rod": {"sections": 2, "length": 0.4, "strain_modes": "planar", "shear_viscosity": 0.0}}
    model = pcs_sym.build_model(pcs_sym.octopus_arm(**base))
    q0 = np.array([1.0, 0.05, 0.02, -0.5, 0.0, 0.01])
    x0 = np.concatenate([q0, np.zeros(model.n)])
    u0 = np.zeros(model.n_u)

    def rhs(t, x):
        return np.concatenate([x[model.n :], arr(model.fd(x[: model.n], x[model.n :], u0)).ravel()])

    sol = solve_ivp(rhs, (0, 0.3), x0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    assert sol.success
    E = np.array([float(model.energy(x[: model.n], x[model.n :])[0]) for x in sol.y.T])
    swing = np.ptp([float(model.energy(x[: model.n], x[model.n :])[1]) for x in sol.y.T])
    assert swing > 1.0, "the test must actually move (kinetic energy swings by > 1 J)"
    assert np.ptp(E) < 1e-7 * swing
    damped = pcs_sym.build_model(pcs_sym.octopus_arm(rod={**base["rod"], "shear_viscosity": 3e3}))
    sol = solve_ivp(
        lambda t, x: np.concatenate([x[6:], arr(damped.fd(x[:6], x[6:], u0)).ravel()]),
        (0, 0.3),
        x0,
        method="DOP853",
        rtol=1e-10,
        atol=1e-12,
    )
    E = np.array([float(damped.energy(x[:6], x[6:])[0]) for x in sol.y.T])
    assert np.all(np.diff(E) <= 1e-9 * abs(E[0])) and E[-1] < E[0] - 0.1 * swing


def test_shape_errors_name_the_argument(arm):
    with pytest.raises(pcs_sym.ShapeError, match=r"^q: expected shape \(24,\), got \(12,\)$"):
        arm.M(np.zeros(12))
    with pytest.raises(pcs_sym.ShapeError, match=r"^dq: expected shape \(24,\)"):
        arm.C(np.zeros(24), np.zeros(25))
    with pytest.raises(pcs_sym.ShapeError, match="finite"):
        arm.M(np.full(24, np.nan))
    # symbolic calls pass through
    assert isinstance(arm.M(ca.MX.sym("q", 24)), ca.MX)


def test_model_functions_are_casadi_functions(arm):
    for name in (
        "M",
        "C",
        "N",
        "G",
        "K",
        "fd",
        "id",
        "energy",
        "C_paper",
        "C_christoffel",
        "D",
        "F",
        "B",
    ):
        assert isinstance(getattr(arm, name), ca.Function), name
    assert arm.n == 24 and arm.basis.names[:3] == ("s1.kx", "s1.ky", "s1.kz")
    np.testing.assert_allclose(arr(arm.tip_pose(arm.zeros()))[:3, 3], [0, 0.8, 0], atol=1e-15)
    assert np.allclose(arr(lie.exp(np.zeros(6))), np.eye(4))


def test_call_conventions(arm):
    # a matrix-valued Function without inputs returns the matrix; extra arguments are refused
    np.testing.assert_array_equal(arr(arm.K()), arm.K_matrix)
    assert arr(arm.V()).shape == (24, 24)
    with pytest.raises(pcs_sym.ShapeError, match=r"^K: expected 0 arguments \(\), got 1$"):
        arm.K(np.zeros(24))
    with pytest.raises(pcs_sym.ShapeError, match=r"^fd: expected 3 arguments \(q, dq, u\), got 2$"):
        arm.fd(np.zeros(24), np.zeros(24))
    with pytest.raises(pcs_sym.ShapeError, match=r"^q: expected shape \(24,\), got \(26,\)$"):
        arm.strains(np.zeros(arm.n + 2))
    with pytest.raises(pcs_sym.ShapeError, match="finite"):
        arm.fd(np.zeros(24), np.full(24, np.inf), np.zeros(arm.n_u))
    with pytest.raises(pcs_sym.UsageError, match="config: expected a RobotConfig"):
        pcs_sym.build_model({"rod": {"sections": 1}})
    with pytest.raises(pcs_sym.UsageError, match="function: expected one of"):
        arm.function("nope")
    # every name the bundle lists is an explicit attribute (no __getattr__)
    assert not hasattr(type(arm), "__getattr__")
    for name in arm.function_names:
        assert isinstance(getattr(arm, name), ca.Function), name
    assert pcs_sym.PCSModel is pcs_sym.Functions


def test_model_is_resolved_and_immutable(arm):
    import dataclasses

    mdl = arm.model
    assert isinstance(mdl, pcs_sym.Model)
    with pytest.raises(dataclasses.FrozenInstanceError):
        mdl.n = 3  # type: ignore[misc]
    with pytest.raises(ValueError):
        mdl.X[0] = 1.0
    # per point: 4 sections × 5 Gauss points, weights summing to the length
    assert mdl.points == 20 and abs(mdl.w.sum() - 0.8) < 1e-15
    assert mdl.theta.size == len(arm.theta_names) == 4 * 19 + 2


def test_package_has_no_import_cycle_and_the_library_never_imports_the_cli():
    import ast
    from pathlib import Path

    root = Path(pcs_sym.__file__).parent
    graph = {}
    for path in root.rglob("*.py"):
        mod = ".".join(("pcs_sym", *path.relative_to(root).with_suffix("").parts))
        mod = mod.removesuffix(".__init__")
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                target = f"{base}.{node.module}" if node.module else base
                deps.add(target)
                deps.update(f"{target}.{a.name}" for a in node.names)
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("pcs_sym"):
                deps.add(node.module)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name.startswith("pcs_sym"))
        graph[mod] = deps
    graph = {m: {d for d in deps if d in graph and d != m} for m, deps in graph.items()}
    for mod, deps in graph.items():
        if not mod.startswith("pcs_sym.cli"):
            assert not any(d.startswith("pcs_sym.cli") for d in deps), mod
    # no cycle (a package __init__ re-exporting its modules is not a cycle)
    state = {}

    def visit(m, stack):
        state[m] = 1
        for d in graph[m]:
            if m.startswith(d + "."):
                continue
            if state.get(d) == 1:
                raise AssertionError(" -> ".join([*stack, m, d]))
            if d not in state:
                visit(d, [*stack, m])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [])
