"""Derivatives of the recursion (pcs_sym.algorithms.derivatives) against two references.

- CasADi's AD of the model's flat SX expression (fd, id): 1e-10 relative (Frobenius);
- central differences with one Richardson step (error O(h⁴)) of the model's fd: 1e-8
  relative (the truncation and rounding of the differences, not of the Jacobian).

On seeded random states of a small arm (2 planar sections, n = 6) and the default arm
(4 sections, all six modes, n = 24, with its dead tip load).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.algorithms.derivatives import (
    closed_loop_jacobian,
    fd_jacobian_terms,
    residual_jacobian,
)


def rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


@pytest.fixture(scope="module", params=["small", "default"])
def model(request):
    if request.param == "small":
        cfg = pcs_sym.octopus_arm(rod={"sections": 2, "strain_modes": "planar"})
    else:
        cfg = pcs_sym.octopus_arm()
    return pcs_sym.build_model(cfg)


@pytest.fixture(scope="module")
def jac(model):
    n, n_u = model.n, model.n_u
    q, dq, u = ca.MX.sym("q", n), ca.MX.sym("dq", n), ca.MX.sym("u", n_u)
    t = fd_jacobian_terms(model, q, dq, u)
    outs = [t["ddq"], t["jac_ddq_q"], t["jac_ddq_dq"], t["jac_ddq_u"]]
    return ca.Function("fd_jac", [q, dq, u], outs)


def states(model, count=2, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield 0.3 * rng.normal(size=model.n), rng.normal(size=model.n), rng.normal(size=model.n_u)


def test_fd_jacobian_matches_ad_of_the_flat_expression(model, jac):
    n, n_u = model.n, model.n_u
    q, dq, u = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("u", n_u)
    a = model.fd(q, dq, u)
    ref = ca.Function("ref", [q, dq, u], [a, *(ca.jacobian(a, v) for v in (q, dq, u))])
    for x in states(model):
        got, want = jac(*x), ref(*x)
        assert rel(got[0], want[0]) <= 1e-12  # q̈ itself
        for g, w in zip(got[1:], want[1:], strict=True):
            assert rel(g, w) <= 1e-10


def test_fd_jacobian_matches_finite_differences(model, jac):
    fd, n = model.fd, model.n

    def central(x0, u, h):
        def f(x):
            return np.asarray(fd(x[:n], x[n:], u), dtype=float).ravel()

        cols = [(f(x0 + h * e) - f(x0 - h * e)) / (2 * h) for e in np.eye(2 * n)]
        return np.column_stack(cols)

    for q, dq, u in states(model, count=1, seed=3):
        x0 = np.concatenate([q, dq])
        h = 1e-3
        fdiff = (4 * central(x0, u, h / 2) - central(x0, u, h)) / 3  # Richardson: O(h⁴)
        got = np.hstack([np.asarray(J) for J in jac(q, dq, u)[1:3]])
        assert rel(got, fdiff) <= 1e-8
        # the input Jacobian is exact in u (fd is affine in u): one difference suffices
        du = np.column_stack(
            [
                (np.asarray(fd(q, dq, u + e)) - np.asarray(fd(q, dq, u - e))).ravel() / 2
                for e in np.eye(model.n_u)
            ]
        )
        assert rel(jac(q, dq, u)[3], du) <= 1e-8


def test_residual_jacobian_is_the_jacobian_of_inverse_dynamics(model):
    n, n_u = model.n, model.n_u
    q, dq, ddq, u = (ca.SX.sym(s, k) for s, k in (("q", n), ("dq", n), ("a", n), ("u", n_u)))
    r = model.id(q, dq, ddq) - ca.mtimes(model.B(q), u)
    ref = ca.Function("ref", [q, dq, ddq, u], [r, ca.jacobian(r, q), ca.jacobian(r, dq)])
    J = residual_jacobian(model)
    rng = np.random.default_rng(7)
    for x in states(model, seed=7):
        args = [x[0], x[1], rng.normal(size=n), x[2]]
        for g, w in zip(J(*args), ref(*args), strict=True):
            assert rel(g, w) <= 1e-10


def test_closed_loop_jacobian_composed_from_pieces(model, jac):
    """PD law u = −Kp B̃ᵀ q − Kd B̃ᵀ q̇ with one integrator state ż = Σ q: J vs AD of ẋ."""
    n, n_u = model.n, model.n_u
    P = np.random.default_rng(11).normal(size=(n_u, n))
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 2 * n + 1)
    u = -2.0 * ca.mtimes(P, x[:n]) - 0.5 * ca.mtimes(P, x[n : 2 * n]) + ca.sin(t) * x[2 * n]
    z_dot = ca.sum1(x[:n])
    uf = ca.Function("u", [t, x], [u])
    zf = ca.Function("z_dot", [t, x], [z_dot])
    qm, dqm, um, out = ca.MX.sym("q", n), ca.MX.sym("dq", n), ca.MX.sym("u", n_u), ca.MX.sym("o", n)
    _, A_q, A_dq, A_u = jac(qm, dqm, um)
    jac_fd = ca.Function("jac_fd", [qm, dqm, um, out], [A_q, A_dq, A_u])
    J = closed_loop_jacobian(jac_fd, uf, zf, n)
    xdot = ca.vertcat(x[n : 2 * n], model.fd(x[:n], x[n : 2 * n], u), z_dot)
    ref = ca.Function("ref", [t, x], [ca.jacobian(xdot, x)])
    rng = np.random.default_rng(12)
    x0 = np.concatenate([0.3 * rng.normal(size=n), rng.normal(size=n), [0.4]])
    assert rel(J(0.3, x0), ref(0.3, x0)) <= 1e-10


def test_the_adjoint_jacobian_option_agrees_with_the_sweep():
    from pcs_sym.codegen import BuildOptions, library_functions

    model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 2, "strain_modes": "planar"}))
    sweep = library_functions(model, BuildOptions(jacobian="sweep", functions=("jac_fd",)))[
        "jac_fd"
    ]
    adjoint = library_functions(model, BuildOptions(jacobian="adjoint", functions=("jac_fd",)))
    for q, dq, u in states(model, seed=21):
        x = [q, dq, u, np.zeros(model.n)]
        for a, b in zip(sweep(*x), adjoint["jac_fd"](*x), strict=True):
            assert rel(a, b) <= 1e-10


def test_jac_id_is_the_jacobian_of_id(model):
    from pcs_sym.codegen import BuildOptions, library_functions

    n = model.n
    lib = library_functions(model, BuildOptions(functions=("id", "jac_id"), jacobian="sweep"))
    q, dq, ddq = (ca.SX.sym(s, n) for s in ("q", "dq", "a"))
    tau = model.id(q, dq, ddq)
    ref = ca.Function("ref", [q, dq, ddq], [ca.jacobian(tau, v) for v in (q, dq, ddq)])
    rng = np.random.default_rng(31)
    x = [0.3 * rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)]
    for a, b in zip(lib["jac_id"](*x, np.zeros(n)), ref(*x), strict=True):
        assert rel(a, b) <= 1e-10


def test_jacobian_option_auto_and_bad_values():
    from pcs_sym.codegen import BuildOptions, CodegenError, library_functions

    def names(sections, jacobian="auto"):
        cfg = pcs_sym.octopus_arm(rod={"sections": sections, "strain_modes": "planar"})
        opts = BuildOptions(jacobian=jacobian, functions=None)
        return set(library_functions(pcs_sym.build_model(cfg), opts))

    assert "jac_id" in names(2)  # auto is the sweep: jac_id comes with it
    assert "jac_id" in names(8)  # at any size
    assert "jac_id" not in names(2, "adjoint")
    with pytest.raises(CodegenError, match="jacobian"):
        names(1, "bogus")
