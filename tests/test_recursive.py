"""The recursive dynamics (RNEA, CRBA, composite assemblies) against the direct assembly.

The oracle (tests/oracles/direct.py) is the straightforward Σ_p w Jᵀ(…)J over the
quadrature points; the model (pcs_sym.algorithms, recursive) must give the same
functions to 1e-12 relative at seeded random states, on rods that exercise every branch:
unequal sections, planar and subset modes, fluid with drag and added mass, dead (world,
base) and follower point loads, the uniform (endpoint) quadrature.
"""

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.algorithms.crba import mass_matrix
from pcs_sym.algorithms.regressor import regressor

from .conftest import small_config
from .oracles.direct import direct_functions, direct_regressor

CASES = {
    "arm": lambda: pcs_sym.octopus_arm(),
    "unequal": lambda: small_config(),
    "planar2": lambda: pcs_sym.octopus_arm(
        rod={"sections": 2, "length": 0.4, "strain_modes": "planar"}
    ),
    "wet-loads": lambda: pcs_sym.octopus_arm(
        rod={"sections": 2, "strain_modes": ["kx", "kz", "ex", "ey"]},
        environment={"fluid_density": 997.0, "added_mass": True, "axial_drag_coefficient": 0.3},
        loads=[
            {"kind": "tip_wrench", "force": [1, 2, 3], "moment": [0.1, 0, 0.2], "frame": "world"},
            {"kind": "point_wrench", "at": 0.3, "force": [1, 0, 0], "frame": "body"},
            {"kind": "point_wrench", "at": 0.4, "force": [0, -1, 0], "frame": "base"},
        ],
    ),
    "uniform": lambda: pcs_sym.octopus_arm(
        rod={"sections": 2, "length": 0.4, "quadrature": "uniform", "quadrature_points": 7}
    ),
}

FUNCTIONS = ("M", "C", "C_paper", "bias", "N", "G", "D", "F", "id", "energy", "fd")


def rel(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = np.linalg.norm(b)
    return np.linalg.norm(a - b) / scale if scale > 0 else np.linalg.norm(a - b)


@pytest.mark.parametrize("case", list(CASES))
def test_recursive_model_equals_direct_assembly(case):
    rng = np.random.default_rng(20261213)
    cfg = CASES[case]()
    fast = pcs_sym.build_model(cfg)
    ref = direct_functions(fast)
    n = fast.n
    for _ in range(3):
        q, dq = 0.3 * rng.normal(size=n), rng.normal(size=n)
        u, ddq = rng.normal(size=fast.n_u), rng.normal(size=n)
        args = {"q": q, "dq": dq, "u": u, "ddq": ddq}
        for name in FUNCTIONS:
            f, g = fast.function(name), ref[name]
            inputs = [args[f.name_in(i)] for i in range(f.n_in())]
            for a, b in zip(f.call(inputs), g.call(inputs), strict=True):
                assert rel(a, b) <= 1e-12, (case, name, rel(a, b))
        # fd: the backward error of the solve is at rounding level whatever cond(M) is
        M = np.asarray(fast.M(q))
        ddq_fast = np.asarray(fast.fd(q, dq, u)).ravel()
        tau = np.asarray(ref["id"](q, dq, ddq_fast)).ravel()
        Bu = np.asarray(ref["B"](q)) @ u
        assert np.linalg.norm(tau - Bu) <= 1e-12 * np.linalg.norm(M) * np.linalg.norm(ddq_fast)


def test_recursive_expressions_are_smaller(arm):
    direct = direct_functions(arm)
    for name, factor in (("fd", 2.0), ("M", 2.5), ("C", 2.0), ("id", 4.0), ("bias", 3.0)):
        assert arm.function(name).n_instructions() * factor < direct[name].n_instructions(), name
    assert arm.Y.n_instructions() < 60_000 < direct_regressor(arm).n_instructions()


def test_flat_model_is_the_kernels_inlined(planar2):
    # the model's SX Functions and the MX skeleton of the kernels are the same computation
    q = ca.MX.sym("q", planar2.n)
    M_mx = ca.Function("M", [q], [mass_matrix(planar2.model, q)[0]])
    x = 0.3 * np.arange(1, planar2.n + 1) / planar2.n
    assert rel(M_mx(x), planar2.M(x)) <= 1e-15


@pytest.mark.parametrize("case", ["arm", "unequal", "wet-loads", "uniform"])
def test_recursive_regressor_equals_the_direct_one(case):
    cfg = CASES[case]()
    model = pcs_sym.build_model(cfg)
    rng = np.random.default_rng(11)
    x = [0.3 * rng.normal(size=model.n), rng.normal(size=model.n), rng.normal(size=model.n)]
    Y_ref = np.asarray(direct_regressor(model)(*x))
    assert rel(model.Y(*x), Y_ref) <= 1e-12
    # the MX skeleton (generated C) is the same recursion
    q, dq, ddq = (ca.MX.sym(s, model.n) for s in ("q", "dq", "ddq"))
    Y_mx = ca.Function("Y", [q, dq, ddq], [regressor(model.model, q, dq, ddq)])
    assert rel(Y_mx(*x), Y_ref) <= 1e-12


@pytest.mark.parametrize("case", ["unequal", "wet-loads", "uniform"])
def test_slotine_li_regressor_equals_the_direct_one(case):
    model = pcs_sym.build_model(CASES[case]())
    rng = np.random.default_rng(12)
    x = [0.3 * rng.normal(size=model.n), *rng.normal(size=(3, model.n))]
    Y_ref = np.asarray(direct_regressor(model, slotine_li=True)(*x))
    assert rel(model.Y_r(*x), Y_ref) <= 1e-12


def test_shared_uniform_node_takes_each_sections_parameters():
    # defect 1: with the trapezoid rule the node shared by sections i and i+1 is the end of
    # one and the start of the other; with Θ differing between sections (section 2 twice
    # as dense, 3× stiffer, 0.5× as viscous, 4× as heavy) Y Θ must equal τ(Θ) of both the
    # direct assembly and the recursion evaluated with that Θ
    from pcs_sym.algorithms.coriolis import coriolis_matrix
    from pcs_sym.algorithms.crba import mass_matrix
    from pcs_sym.algorithms.elastic import elastic_matrices
    from pcs_sym.algorithms.rnea import gravity_force

    from .oracles.direct import direct_expressions

    model = pcs_sym.build_model(CASES["uniform"]())
    layout = model.model.theta
    theta = np.array(model.theta_nominal)
    for kind, factor in (("inertia", 2.0), ("stiffness", 3.0), ("viscosity", 0.5), ("weight", 4)):
        theta[layout.block(kind, 1)] *= factor
    rng = np.random.default_rng(5)
    q, dq, ddq = 0.3 * rng.normal(size=model.n), rng.normal(size=model.n), rng.normal(size=model.n)
    Y_theta = np.asarray(model.Y(q, dq, ddq)) @ theta

    def tau_of(ex):
        f = ca.Function("tau", [model.q, model.dq], [ex])
        return np.asarray(f(q, dq)).ravel()

    ex = direct_expressions(model, ca.DM(theta))
    dd = ca.DM(ddq)
    direct = ca.mtimes(ex["M"], dd) + ex["bias"] + ca.mtimes(ex["D"] + ex["V"], model.dq)
    direct = direct + ca.mtimes(ex["K"], model.q) - ex["G"]
    assert rel(Y_theta, tau_of(direct)) <= 1e-12

    mdl, par = model.model, model.model.parameters(theta)
    K, V = elastic_matrices(mdl, par)
    rec = ca.mtimes(mass_matrix(mdl, model.q, params=par)[0], dd)
    rec = rec + ca.mtimes(coriolis_matrix(mdl, model.q, model.dq, params=par), model.dq)
    rec = rec + ca.mtimes(K, model.q) + ca.mtimes(V, model.dq)
    rec = rec - gravity_force(mdl, model.q, params=par)
    assert rel(Y_theta, tau_of(rec)) <= 1e-12
    # and the defect's size: the sections really differ at the shared node
    assert rel(Y_theta, np.asarray(model.Y(q, dq, ddq)) @ model.theta_nominal) > 0.1
