"""The tangent products and the M⁻¹ products behind ``jac_fd`` against independent references.

- :func:`pcs_sym.algorithms.dual.tangent_product` (the chain rule T_y = J T_x of eq. 29 as
  SX product kernels grouped by direction pattern) against NumPy's dense product of the
  same matrices, 1e-14 relative, on random sparsity patterns with empty columns, absent
  (None) blocks, single-nonzero seed columns and interleaved column groups, for several
  kernel widths and CasADi's own sparse product (``PRODUCT_COLUMNS = 0``);
- ∂fd/∂(q, q̇, u) of :func:`pcs_sym.algorithms.derivatives.fd_jacobian_terms` by both ways
  of applying M⁻¹ (``"inverse"``: M⁻¹ then product kernels, the default; ``"ldl"``: the
  2n + n_u solves) against CasADi's AD of the model's flat SX fd, 1e-10 relative, on the
  paper's b2 arm (24 actuators, B diagonal: the single-nonzero columns) and a small
  planar arm.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.algorithms import derivatives, dual

TOL = 1e-10


def rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def _sparse(rng, rows: int, cols: int, density: float) -> ca.DM:
    mask = rng.random((rows, cols)) < density
    r, c = np.nonzero(mask)
    sp = ca.Sparsity.triplet(rows, cols, r.tolist(), c.tolist())
    return ca.DM(sp, rng.normal(size=sp.nnz()))


def _blocks(rng, n_d: int) -> list[tuple[int, ca.DM | None]]:
    """Three tangent blocks like a kernel's inputs: a seed (one nonzero per column), an
    absent one and a propagated one whose columns share patterns in interleaved groups."""
    seed = ca.DM(ca.Sparsity.triplet(4, n_d, [0, 1, 2, 3], [1, 4, 5, 7]), [1.0, 2.0, -1.0, 3.0])
    shared = np.zeros((5, n_d))
    for c in range(n_d):
        if c % 3 == 0:
            shared[[0, 2, 3], c] = rng.normal(size=3)
        elif c % 3 == 1:
            shared[:, c] = rng.normal(size=5)
    return [(4, seed), (3, None), (5, ca.sparsify(ca.DM(shared)))]


@pytest.mark.parametrize("columns", [0, 1, 4, 12])
def test_tangent_product_is_the_dense_product(monkeypatch, columns):
    monkeypatch.setattr(dual, "PRODUCT_COLUMNS", columns)
    rng = np.random.default_rng(7)
    n_d = 12
    J = _sparse(rng, 9, 12, 0.5)
    blocks = _blocks(rng, n_d)
    J_mx = ca.MX.sym("J", J.sparsity())
    syms = [
        (r, None if t is None else ca.MX.sym(f"T{i}", t.sparsity()))
        for i, (r, t) in enumerate(blocks)
    ]
    T_y = dual.tangent_product(J_mx, syms, n_d)
    f = ca.Function("f", [J_mx, *(t for _, t in syms if t is not None)], [ca.densify(T_y)])
    got = np.asarray(f(J, *(t for _, t in blocks if t is not None)))
    T_x = np.vstack(
        [np.zeros((r, n_d)) if t is None else np.asarray(ca.densify(t)) for r, t in blocks]
    )
    want = np.asarray(ca.densify(J)) @ T_x
    assert got.shape == want.shape
    assert rel(got, want) < 1e-14
    # empty columns stay structurally empty (column 11: no block has a nonzero there)
    assert T_y.sparsity().colind()[12] == T_y.sparsity().colind()[11]


def test_tangent_product_of_nothing_is_none():
    J = ca.MX.sym("J", 3, 4)
    assert dual.tangent_product(J, [(2, None), (2, ca.DM(2, 5))], 5) is None


def _b2_arm():
    from pcs_sym.paper import EXPERIMENTS, experiment_config

    return experiment_config(EXPERIMENTS["b2"], None)


ARMS = {
    "b2 arm": _b2_arm,
    "planar pair": lambda: pcs_sym.octopus_arm(rod={"sections": 2, "strain_modes": "planar"}),
}


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request):
    model = pcs_sym.build_model(ARMS[request.param]())
    n, n_u = model.n, model.n_u
    q, dq, u = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("u", n_u)
    a = model.fd(q, dq, u)
    ref = ca.Function("ref", [q, dq, u], [a, *(ca.jacobian(a, v) for v in (q, dq, u))])
    return model, ref


@pytest.mark.parametrize("solve", ["inverse", "ldl"])
def test_fd_jacobian_by_both_solves_is_the_flat_ad_jacobian(monkeypatch, arm, solve):
    monkeypatch.setattr(derivatives, "FD_JACOBIAN_SOLVE", solve)
    model, ref = arm
    n, n_u = model.n, model.n_u
    q, dq, u = ca.MX.sym("q", n), ca.MX.sym("dq", n), ca.MX.sym("u", n_u)
    t = derivatives.fd_jacobian_terms(model, q, dq, u)
    keys = ("ddq", "jac_ddq_q", "jac_ddq_dq", "jac_ddq_u")
    got_fn = ca.Function("got", [q, dq, u], [t[k] for k in keys])
    rng = np.random.default_rng(11)
    for _ in range(2):
        x = (0.3 * rng.normal(size=n), rng.normal(size=n), rng.normal(size=n_u))
        got, want = got_fn(*x), ref(*x)
        for k, g, w in zip(keys, got, want, strict=True):
            assert rel(g, w) < TOL, k
