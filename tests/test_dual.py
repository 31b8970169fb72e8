"""The dual (matrix-tangent) passes of pcs_sym.algorithms.dual against CasADi's AD.

References: the Jacobians of the model's own flat SX Functions (G, F, the inverse dynamics)
by CasADi's AD, 1e-10 relative (Frobenius), on seeded random states of rods that exercise
every branch of the passes: the default arm (dead tip load), a rod with a dead load at
mid-length plus a follower (body) load (the rotations of dead loads through the sections
before it), a Legendre-basis rod (Magnus kinematics inside the kernels), a tapered rod,
a two-material rod of two segments, and a pre-curved finger driven by a chamber (B(q)
depends on q). Also: the size of the generated derivative graph grows
linearly with the number of sections (the point of carrying all directions as one matrix).
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.algorithms.derivatives import TangentPlant, residual_jacobian

TOL = 1e-10
ROOT = Path(__file__).resolve().parents[1]


def rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def _loaded() -> pcs_sym.RobotConfig:
    loads = [
        {"kind": "point_wrench", "at": 0.1, "force": [0.3, -1.0, 0.2], "moment": [0.01, 0, 0.02]},
        {"kind": "tip_wrench", "force": [0.0, 0.2, -0.5], "moment": [0, 0.01, 0], "frame": "body"},
    ]
    return pcs_sym.octopus_arm(rod={"sections": 3}, loads=loads)


CONFIGS = {
    "default": lambda: pcs_sym.octopus_arm(),
    "dead+follower loads": _loaded,
    "legendre": lambda: pcs_sym.load_config(ROOT / "examples/legendre_octopus_arm.toml"),
    "tapered": lambda: pcs_sym.load_config(ROOT / "examples/tapered_octopus_arm.toml"),
    "two segments": lambda: pcs_sym.load_config(ROOT / "examples/two_material_arm.toml"),
    "pre-curved, chamber": lambda: pcs_sym.load_config(
        ROOT / "examples/precurved_gripper_finger.toml"
    ),
}


@pytest.fixture(scope="module", params=sorted(CONFIGS))
def model(request):
    return pcs_sym.build_model(CONFIGS[request.param]())


def _states(model, count=2, seed=1):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield 0.3 * rng.normal(size=model.n), rng.normal(size=model.n), rng.normal(size=model.n)


def test_G_and_F_jacobians_are_the_flat_ad_jacobians(model):
    plant = TangentPlant(model)
    q_mx = ca.MX.sym("q", model.n)
    got = ca.Function(
        "got",
        [q_mx],
        [plant.G(q_mx), ca.jacobian(plant.G(q_mx), q_mx), ca.jacobian(plant.F(q_mx), q_mx)],
    )
    q = ca.SX.sym("q", model.n)
    want = ca.Function(
        "want",
        [q],
        [model.G(q), ca.jacobian(model.G(q), q), ca.jacobian(model.F(q), q)],
    )
    for x, _, _ in _states(model):
        g, w = got(x), want(x)
        assert rel(g[0], w[0]) < TOL
        assert rel(g[1], w[1]) < TOL
        if np.linalg.norm(np.asarray(w[2])) > 0:
            assert rel(g[2], w[2]) < TOL
        else:
            assert np.linalg.norm(np.asarray(g[2])) == 0.0


def test_residual_jacobian_is_the_flat_ad_jacobian_of_id(model):
    n = model.n
    J = residual_jacobian(model)
    q, dq, ddq = (ca.SX.sym(s, n) for s in ("q", "dq", "ddq"))
    u = ca.SX.sym("u", model.n_u)
    r = model.id(q, dq, ddq) - ca.mtimes(model.B(q), u)
    want = ca.Function("want", [q, dq, ddq, u], [r, ca.jacobian(r, q), ca.jacobian(r, dq)])
    rng = np.random.default_rng(2)
    for x, v, a in _states(model):
        uu = rng.normal(size=model.n_u)
        got, ref = J(x, v, a, uu), want(x, v, a, uu)
        for g, w in zip(got, ref, strict=True):
            assert rel(g, w) < TOL


def test_derivative_graph_grows_linearly_with_sections():
    sizes = {}
    for N in (2, 4, 8):
        m = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": N}))
        sizes[N] = residual_jacobian(m).n_nodes()
    # one node set per section (plus the n × n blocks) and one product call per block of
    # dual.PRODUCT_COLUMNS = 6 directions: measured 2.2× and 2.6× per doubling of N; CasADi's
    # MX forward mode, one node per operation *and* direction, grows with N × 2n (4× here)
    assert sizes[8] / sizes[4] < 3.0
    assert sizes[4] / sizes[2] < 3.0
