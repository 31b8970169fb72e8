"""Derivatives of the recursion: ∂τ/∂q, ∂τ/∂q̇ of RNEA and ∂fd/∂x, section by section.

The inverse dynamics τ(q, q̇, q̈) = M q̈ + C q̇ + D q̇ − G − F + K q + V q̇ − B u is one
forward and one backward pass over the sections (:mod:`pcs_sym.algorithms.rnea`), each
section a call of one SX kernel k_l (inputs q_l, q̇_l, q̈_l and the section-start state
η_{l−1}, η̇_{l−1}, a_{l−1}; outputs the local forces, the end state and the end pose).
Its tangent in the directions δx = (δq, δq̇) is the chain rule through the sweep,

    δ(out_l) = (∂k_l/∂in_l) δ(in_l),   δ(in_{l+1}) ⊂ δ(out_l),

with ∂k_l/∂in_l the Jacobian of the kernel *as an SX Function* (structural zeros kept:
the kinematics of a section depend on q_l only, the velocities enter linearly), so one
forward sweep carries all 2n directions and each kernel's Jacobian is evaluated once
per section — the forward-mode counterpart of the analytical RNEA derivatives of
Carpentier & Mansard (2018, RSS, "Analytical derivatives of rigid body dynamics
algorithms"), applied to the PCS kernels instead of rigid joints.

The tangents of all directions travel as one matrix per value
(:mod:`pcs_sym.algorithms.dual`: one call of (x, p) ↦ (y, ∂y/∂x) and one sparse product
per kernel call), so the generated code has as many operations as the pass itself,
whatever n. The forward-dynamics Jacobian then follows from the inverse-dynamics
identity at q̈ = fd (Carpentier & Mansard 2018, eq. 9):

    ∂fd/∂(q, q̇) = −M⁻¹ ∂τ/∂(q, q̇) |_{q̈ = fd},   ∂fd/∂u = M⁻¹ B,

with one LDLᵀ factorization of M (CasADi's ``ldl``). For small n, M⁻¹ itself is formed
and applied to the forces and to the 2n + n_u columns by the product kernels of
:func:`pcs_sym.algorithms.dual.tangent_product` (one column per call: code small enough
to stay in the instruction cache), which is faster than ``ldl``'s 2n + n_u solves; for
large n the solves are (:data:`FD_JACOBIAN_SOLVE`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import casadi as ca

from . import dual
from . import loads as _loads
from . import rnea as _rnea
from .sweeps import Sweep

if TYPE_CHECKING:
    from ..functions import PCSModel

__all__ = [
    "FD_JACOBIAN_SOLVE",
    "INVERSE_MAX_N",
    "SOLVE_PRODUCT_FMAS",
    "TangentPlant",
    "residual_jacobian",
    "fd_jacobian_terms",
    "closed_loop_jacobian",
    "reference_products",
]


#: Multiply-adds per call of the M⁻¹ product kernel (its columns: this over n²)
SOLVE_PRODUCT_FMAS = 1000
#: How :func:`fd_jacobian_terms` applies M⁻¹: ``"inverse"`` (M⁻¹ by ``ldl``, then product
#: kernels), ``"ldl"`` (2n + n_u solves by ``ldl``, the reference) or ``"auto"``:
#: ``"inverse"`` up to :data:`INVERSE_MAX_N` unknowns (measured on the b2 arm, n = 24:
#: ``jac_fd`` 144 against 159 µs; at n = 96 the product kernels' straight-line code, n²
#: multiply-adds per column, no longer stays in the instruction cache: 7.8 against 5.1 ms;
#: development runs of 2026-12-16, CPU time of a C driver, not a stored benchmark)
FD_JACOBIAN_SOLVE = "auto"
INVERSE_MAX_N = 48


@contextmanager
def reference_products() -> Iterator[None]:
    """While active, Jacobians are built as before issue 13's work: CasADi's sparse
    products of the stacked tangents (``dual.PRODUCT_COLUMNS = 0``) and 2n + n_u ``ldl``
    solves (``FD_JACOBIAN_SOLVE = "ldl"``); the same-run baseline of the benchmarks."""
    global FD_JACOBIAN_SOLVE
    saved = dual.PRODUCT_COLUMNS, FD_JACOBIAN_SOLVE
    dual.PRODUCT_COLUMNS, FD_JACOBIAN_SOLVE = 0, "ldl"
    try:
        yield
    finally:
        dual.PRODUCT_COLUMNS, FD_JACOBIAN_SOLVE = saved


class TangentPlant:
    """A :class:`~pcs_sym.functions.PCSModel` as a control law reads it, with F(q) and G(q)
    MX Functions (kernel calls) whose Jacobians are the dual passes of
    :mod:`pcs_sym.algorithms.dual` (CasADi's ``custom_jacobian``).

    A law written against the model (``u = −Kp q̃ − Kd q̇ − F(q) − G(q) …``) evaluated on
    this plant with MX symbols has exact Jacobians ∂u/∂x whose code is the kernels'
    Jacobians (the gravity and load passes), not the flat SX Jacobian of G(q) (≈ 2 MB of
    C on the paper's arm). Every other attribute is the model's own (its flat SX Functions:
    :func:`pcs_sym.integrators.law_fallback` names those a law calls).
    """

    def __init__(self, model: PCSModel, granularity: str = "hybrid") -> None:
        self._model = model
        mdl, n = model.model, model.n
        sw = Sweep(mdl, None, granularity)
        (T,) = dual.seeds(n, 1)
        q = ca.MX.sym("q", n)
        G = _rnea.gravity_force(mdl, q, granularity=granularity)
        F = _loads.load_force(mdl, q, granularity=granularity)[0]
        tangents = {
            "G": dual.gravity_tangent(sw, dual.Dual(q, T), n),
            "F": dual.load_tangent(sw, dual.Dual(q, T), n),
        }
        for name, value in (("G", G), ("F", F)):
            out = ca.MX.sym(f"out_{name}", n)
            t = tangents[name].T
            jac = ca.Function(
                f"jac_{name}_t",
                [q, out],
                [ca.MX(n, n) if t is None else ca.densify(t)],
                ["q", f"out_{name}"],
                [f"jac_{name}_q"],
            )
            opts: dict[str, Any] = {"custom_jacobian": jac, "jac_penalty": 0}
            fn = ca.Function(f"{name}_t", [q], [value], ["q"], [name], opts)  # type: ignore[list-item]
            setattr(self, name, fn)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._model, name)


def residual_jacobian(model: PCSModel, granularity: str = "hybrid") -> ca.Function:
    """``pcs_residual_jac(q, dq, ddq, u) → (r, r_q, r_dq)``, r = τ − B u.

    τ = id(q, q̇, q̈) without Rayleigh's α M(q) q̇ (RNEA with gravity, drag, point loads,
    K q and V q̇; :func:`fd_jacobian_terms` and ``codegen``'s ``jac_id`` add it); the two
    Jacobians (n × n each) by one forward sweep of 2n directions through the section
    kernels (module docstring). ``ddq`` is held fixed (∂r/∂q̈ = M is not formed).

    Examples
    --------
    >>> import numpy as np, pcs_sym
    >>> from pcs_sym.algorithms.derivatives import residual_jacobian
    >>> model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))
    >>> J = residual_jacobian(model)
    >>> [J.size_out(i) for i in range(3)]
    [(6, 1), (6, 6), (6, 6)]
    """
    mdl, n, n_u = model.model, model.n, model.n_u
    sw = Sweep(mdl, None, granularity)
    q, dq, ddq, u = (ca.MX.sym(s, k) for s, k in (("q", n), ("dq", n), ("ddq", n), ("u", n_u)))
    T_q, T_dq = dual.seeds(n, 2)
    tau = dual.rnea_tangent(sw, dual.Dual(q, T_q), dual.Dual(dq, T_dq), ddq, 2 * n)
    K, V = ca.sparsify(ca.DM(model.K_matrix)), ca.sparsify(ca.DM(model.V_matrix))
    r = tau.v + ca.mtimes(K, q) + ca.mtimes(V, dq)
    J = tau.T + ca.mtimes(K, T_q) + ca.mtimes(V, T_dq)
    if n_u:
        qs, us = ca.SX.sym("q", n), ca.SX.sym("u", n_u)
        Bu = ca.mtimes(model.B(qs), us)
        Bu_fn = ca.Function("pcs_Bu", [qs, us], [Bu, ca.jacobian(Bu, qs)], {"cse": True})
        Bu_v, Bu_q = Bu_fn(q, u)
        r = r - Bu_v
        J = J - ca.horzcat(Bu_q, ca.MX(n, n))
    return ca.Function(
        "pcs_residual_jac",
        [q, dq, ddq, u],
        [r, J[:, :n], J[:, n:]],
        ["q", "dq", "ddq", "u"],
        ["r", "r_q", "r_dq"],
    )


def fd_jacobian_terms(
    model: PCSModel,
    q: Any,
    dq: Any,
    u: Any,
    *,
    granularity: str = "hybrid",
) -> dict[str, Any]:
    """q̈ = fd(q, q̇, u) and its Jacobians as MX expressions of MX arguments.

    One pass of the dynamics kernels gives M and the bias forces, q̈ = M⁻¹ (B u − bias −
    K q − V q̇ + Q_s), then ∂fd/∂(q, q̇) = −M⁻¹ ∂τ/∂(q, q̇) at q̈ (:func:`residual_jacobian`,
    less ∂Q_s/∂(q, q̇)) and ∂fd/∂u = M⁻¹ B; Q_s, the obstacles' and joint limits' force of
    the model (:mod:`pcs_sym.state_force`; none without them). M⁻¹ is applied as
    :data:`FD_JACOBIAN_SOLVE` says: M⁻¹ by one LDLᵀ, then product kernels
    (:func:`pcs_sym.algorithms.dual.tangent_product`, :data:`SOLVE_PRODUCT_FMAS` per call,
    B's structural zeros kept), or LDLᵀ solves.

    Returns
    -------
    dict
        ``ddq``, ``jac_ddq_q``, ``jac_ddq_dq``, ``jac_ddq_u``, ``M``.
    """
    mdl, n, n_u = model.model, model.n, model.n_u
    M, bias = _rnea.forward_dynamics_terms(mdl, q, dq, granularity=granularity)
    B = model.B(q)
    K, V = ca.sparsify(ca.DM(model.K_matrix)), ca.sparsify(ca.DM(model.V_matrix))
    forces = (ca.mtimes(B, u) if n_u else ca.MX(n, 1)) - bias - ca.mtimes(K, q)
    forces = forces - ca.mtimes(V, dq)
    Q_q: Any = 0
    Q_dq: Any = 0
    if model.has_state_force:
        from ..state_force import state_force_function, state_force_jacobian

        Q_fn, Q_jac = state_force_function(model), state_force_jacobian(model)
        assert Q_fn is not None and Q_jac is not None
        forces = forces + Q_fn(q, dq)
        Q_q, Q_dq = Q_jac(q, dq)
    solve = FD_JACOBIAN_SOLVE
    if solve == "auto":
        solve = "inverse" if n <= INVERSE_MAX_N else "ldl"
    if solve == "ldl":
        ddq = ca.solve(M, forces, "ldl")
        _, r_q, r_dq = residual_jacobian(model, granularity)(q, dq, ddq, u)
        r_q, r_dq = r_q - Q_q, r_dq - Q_dq
        rhs = ca.horzcat(r_q, r_dq, B) if n_u else ca.horzcat(r_q, r_dq)
        sol = ca.solve(M, rhs, "ldl")
    else:
        M_inv = ca.solve(M, ca.MX.eye(n), "ldl")
        columns = max(1, min(dual.PRODUCT_COLUMNS, SOLVE_PRODUCT_FMAS // (n * n)))
        ddq = dual.tangent_product(M_inv, [(n, forces)], 1, 1)
        _, r_q, r_dq = residual_jacobian(model, granularity)(q, dq, ddq, u)
        r_q, r_dq = r_q - Q_q, r_dq - Q_dq
        rhs = ca.horzcat(r_q, r_dq, B) if n_u else ca.horzcat(r_q, r_dq)
        sol = dual.tangent_product(M_inv, [(n, rhs)], rhs.size2(), columns)
    # Rayleigh: fd − α q̇, ∂/∂q̇ − α I (r is without α M q̇)
    return {
        "ddq": mdl.rayleigh_damped(ddq, dq),
        "jac_ddq_q": -sol[:, :n],
        "jac_ddq_dq": mdl.rayleigh_damped(-sol[:, n : 2 * n], ca.MX.eye(n)),
        "jac_ddq_u": sol[:, 2 * n :] if n_u else ca.MX(n, 0),
        "M": M,
    }


def closed_loop_jacobian(
    jac_fd: ca.Function, u_of_x: ca.Function, z_dot_of_x: ca.Function, n: int
) -> ca.Function:
    """The Jacobian of ẋ = (q̇, fd(q, q̇, u(t, x)), ż(t, x)) composed from compiled pieces.

    ∂ẋ/∂x = [[0, I, 0], [A_q + A_u U_q, A_q̇ + A_u U_q̇, A_u U_z], ∂ż/∂x], with
    (A_q, A_q̇, A_u) from ``jac_fd(q, dq, u, out_ddq)`` (compiled, e.g.
    ``CompiledModel.functions["jac_fd"]``) and U = ∂u/∂x, ∂ż/∂x from the (small) control
    law — no symbolic Jacobian of the closed loop is formed.

    Parameters
    ----------
    jac_fd : casadi.Function
        (q, dq, u, out_ddq) → (jac_ddq_q, jac_ddq_dq, jac_ddq_u).
    u_of_x, z_dot_of_x : casadi.Function
        (t, x) → u and (t, x) → ż, x = (q, q̇, z).
    n : int
        Generalized coordinates.

    Returns
    -------
    casadi.Function
        ``closed_loop_jac(t, x) → J``.
    """
    n_x = u_of_x.size1_in(1)
    n_z = n_x - 2 * n
    t, x = ca.MX.sym("t"), ca.MX.sym("x", n_x)
    u = u_of_x(t, x)
    U = ca.jacobian(u, x)
    A_q, A_dq, A_u = jac_fd(x[:n], x[n : 2 * n], u, ca.MX(n, 1))
    A = ca.horzcat(A_q, A_dq, ca.MX(n, n_z)) + ca.mtimes(A_u, U)
    top = ca.horzcat(ca.MX(n, n), ca.MX.eye(n), ca.MX(n, n_z))
    rows = [top, A]
    if n_z:
        rows.append(ca.jacobian(z_dot_of_x(t, x), x))
    return ca.Function("closed_loop_jac", [t, x], [ca.vertcat(*rows)], ["t", "x"], ["J"])
