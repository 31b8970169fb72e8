"""The recursive dynamics (RNEA, CRBA, composite assemblies) against the direct assembly.

``build_model(cfg, algorithm="direct")`` is the straightforward Σ_p w Jᵀ(…)J over the
quadrature points (the reference path); the default recursive model must give the same
functions to 1e-12 relative at seeded random states, on rods that exercise every branch:
unequal sections, planar and subset modes, fluid with drag and added mass, dead (world,
base) and follower point loads, the uniform (endpoint) quadrature.
"""

import casadi as ca
import numpy as np
import pytest

import pcs_sym

from .conftest import small_config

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
    ref = pcs_sym.build_model(cfg, algorithm="direct")
    n = fast.n
    for _ in range(3):
        q, dq = 0.3 * rng.normal(size=n), rng.normal(size=n)
        u, ddq = rng.normal(size=fast.n_u), rng.normal(size=n)
        args = {"q": q, "dq": dq, "u": u, "ddq": ddq}
        for name in FUNCTIONS:
            f, g = fast._functions[name], ref._functions[name]
            inputs = [args[f.name_in(i)] for i in range(f.n_in())]
            for a, b in zip(f.call(inputs), g.call(inputs), strict=True):
                assert rel(a, b) <= 1e-12, (case, name, rel(a, b))
        # fd: the backward error of the solve is at rounding level whatever cond(M) is
        M = np.asarray(fast.M(q))
        ddq_fast = np.asarray(fast.fd(q, dq, u)).ravel()
        tau = np.asarray(ref.id(q, dq, ddq_fast)).ravel()
        Bu = np.asarray(ref.B(q)) @ u
        assert np.linalg.norm(tau - Bu) <= 1e-12 * np.linalg.norm(M) * np.linalg.norm(ddq_fast)


def test_recursive_expressions_are_smaller(arm):
    direct = pcs_sym.build_model(pcs_sym.octopus_arm(), algorithm="direct")
    for name, factor in (("fd", 2.0), ("M", 2.5), ("C", 2.0), ("id", 4.0), ("bias", 3.0)):
        assert (
            arm._functions[name].n_instructions() * factor
            < direct._functions[name].n_instructions()
        ), name


def test_flat_model_is_the_kernels_inlined(planar2):
    # the model's SX Functions and the MX skeleton of the kernels are the same computation
    from pcs_sym.recursive import Recursion

    rec = Recursion(planar2.config, planar2.basis, planar2.theta_nominal)
    q = ca.MX.sym("q", planar2.n)
    M_mx = ca.Function("M", [q], [rec.mass(q)[0]])
    x = 0.3 * np.arange(1, planar2.n + 1) / planar2.n
    assert rel(M_mx(x), planar2.M(x)) <= 1e-15


def test_unknown_algorithm_is_refused():
    with pytest.raises(ValueError, match="algorithm"):
        pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}), algorithm="fast")


@pytest.mark.parametrize("case", ["arm", "unequal", "wet-loads", "uniform"])
def test_recursive_regressor_equals_the_direct_one(case):
    from pcs_sym.recursive import Recursion

    cfg = CASES[case]()
    model = pcs_sym.build_model(cfg)
    rec = Recursion(cfg, model.basis, model.theta_nominal)
    q, dq, ddq = (ca.SX.sym(s, model.n) for s in ("q", "dq", "ddq"))
    Y = ca.Function("Y", [q, dq, ddq], [rec.regressor(q, dq, ddq)])
    rng = np.random.default_rng(11)
    x = [0.3 * rng.normal(size=model.n), rng.normal(size=model.n), rng.normal(size=model.n)]
    Y_fast, Y_ref = np.asarray(Y(*x)), np.asarray(model.Y(*x))
    theta = model.theta_nominal
    assert rel(Y_fast @ theta, Y_ref @ theta) <= 1e-12
    if cfg.rod.quadrature == "gauss":
        assert rel(Y_fast, Y_ref) <= 1e-12
