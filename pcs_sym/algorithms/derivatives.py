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

This is CasADi's own MX forward mode with every kernel built with ``jac_penalty = 0``
(forward directions = kernel Jacobian × seeds, :class:`TangentKernels`), so the loads, the
drag and the backward pass are differentiated by the same rule without hand-written
tangents. The forward-dynamics Jacobian then follows from the inverse-dynamics identity
at q̈ = fd (Carpentier & Mansard 2018, eq. 9):

    ∂fd/∂(q, q̇) = −M⁻¹ ∂τ/∂(q, q̇) |_{q̈ = fd},   ∂fd/∂u = M⁻¹ B,

with one LDLᵀ factorization of M for the 2n + n_u right-hand sides.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING, Any

import casadi as ca

from . import rnea as _rnea
from .kernels import SectionKernels
from .sweeps import Sweep

if TYPE_CHECKING:
    from ..functions import PCSModel

__all__ = [
    "TangentKernels",
    "residual_jacobian",
    "fd_jacobian_terms",
    "closed_loop_jacobian",
]


def _tangent(f: ca.Function) -> ca.Function:
    """``f`` as an SX Function whose forward derivatives are its Jacobian times the seeds."""
    g = f if f.is_a("SXFunction") else f.expand()
    sx = g.sx_in()
    opts = {"cse": True, "jac_penalty": 0}
    return ca.Function(f"{f.name()}_t", sx, g.call(sx), f.name_in(), f.name_out(), opts)


class TangentKernels:
    """The kernels of a :class:`~pcs_sym.algorithms.kernels.SectionKernels`, as SX
    Functions whose forward derivatives are their (structurally sparse) Jacobians.

    Attribute access returns the kernel of the same name expanded to SX (one Function per
    kernel, cached), built with ``jac_penalty = 0``: CasADi's MX forward mode then
    evaluates the kernel Jacobian once per call and multiplies it by all the seeds,
    instead of propagating each direction through the kernel's operations.
    """

    def __init__(self, kernels: SectionKernels) -> None:
        self._kernels = kernels
        self._cache: dict[str, ca.Function] = {}
        self.m = kernels.m

    def _t(self, f: ca.Function) -> ca.Function:
        if f.name() not in self._cache:
            self._cache[f.name()] = _tangent(f)
        return self._cache[f.name()]

    def force_back(self, cols: int) -> ca.Function:
        return self._t(self._kernels.force_back(cols))

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._kernels, name)
        return self._t(value) if isinstance(value, ca.Function) else value


@lru_cache(maxsize=16)
def _tangent_kernels(kernels: SectionKernels) -> TangentKernels:
    return TangentKernels(kernels)


def residual_jacobian(model: PCSModel, granularity: str = "hybrid") -> ca.Function:
    """``pcs_residual_jac(q, dq, ddq, u) → (r, r_q, r_dq)``, r = τ − B u.

    τ = id(q, q̇, q̈) (RNEA with gravity, drag, point loads, K q and V q̇); the two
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
    sw.kernels = _tangent_kernels(sw.kernels)  # type: ignore[assignment]
    sw._section_kernels = [_tangent_kernels(k) for k in sw._section_kernels]  # type: ignore[misc]
    q, dq, ddq, u = (ca.MX.sym(s, k) for s, k in (("q", n), ("dq", n), ("ddq", n), ("u", n_u)))
    out, _ = _rnea._rnea_pass(sw, "rnea", q, dq, ddq, True, True, True)
    r = out["tau"] + ca.mtimes(ca.DM(model.K_matrix), q) + ca.mtimes(ca.DM(model.V_matrix), dq)
    if n_u:
        r = r - ca.mtimes(model.B(q), u)
    J = ca.jacobian(r, ca.vertcat(q, dq))
    return ca.Function(
        "pcs_residual_jac",
        [q, dq, ddq, u],
        [r, J[:, :n], J[:, n:]],
        ["q", "dq", "ddq", "u"],
        ["r", "r_q", "r_dq"],
    )


def fd_jacobian_terms(
    model: PCSModel, q: Any, dq: Any, u: Any, *, granularity: str = "hybrid"
) -> dict[str, Any]:
    """q̈ = fd(q, q̇, u) and its Jacobians as MX expressions of MX arguments.

    One pass of the dynamics kernels gives M and the bias forces; q̈ by LDLᵀ; then
    ∂fd/∂(q, q̇) = −M⁻¹ ∂τ/∂(q, q̇) at q̈ (:func:`residual_jacobian`) and
    ∂fd/∂u = M⁻¹ B, from one factorization.

    Returns
    -------
    dict
        ``ddq``, ``jac_ddq_q``, ``jac_ddq_dq``, ``jac_ddq_u``, ``M``.
    """
    mdl, n, n_u = model.model, model.n, model.n_u
    M, bias = _rnea.forward_dynamics_terms(mdl, q, dq, granularity=granularity)
    B = model.B(q)
    forces = (ca.mtimes(B, u) if n_u else ca.MX(n, 1)) - bias - ca.mtimes(ca.DM(model.K_matrix), q)
    forces = forces - ca.mtimes(ca.DM(model.V_matrix), dq)
    ddq = ca.solve(M, forces, "ldl")
    _, r_q, r_dq = residual_jacobian(model, granularity)(q, dq, ddq, u)
    rhs = ca.horzcat(r_q, r_dq, B) if n_u else ca.horzcat(r_q, r_dq)
    sol = ca.solve(M, rhs, "ldl")
    return {
        "ddq": ddq,
        "jac_ddq_q": -sol[:, :n],
        "jac_ddq_dq": -sol[:, n : 2 * n],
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
