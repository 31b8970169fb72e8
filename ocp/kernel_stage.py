"""The collocation interval over the model's section kernels: its residuals and linearization.

The SX stage of :func:`ocp.transcription.collocation_residuals` inlines the flat inverse
dynamics at every collocation point, and its SX Jacobian is the flat Jacobian of that: 43 MB
of C on the 24-strain arm (:data:`ocp.compiled.AUTO_MAX_SOURCE_BYTES`). Here the same
residuals are an MX skeleton over the model's library Functions
(:func:`pcs_sym.codegen.library_functions`): ``id`` and ``jac_id`` (∂τ/∂q, ∂τ/∂q̇ and
∂τ/∂q̈ = M by one forward sweep through the section kernels,
:mod:`pcs_sym.algorithms.derivatives`). Everything else in the interval is linear in
z = (x_k, v_k, s_k) with constant coefficients (the Radau combinations): at point j

    q_j = L_q z,   q̇_j = L_q̇ z,   a_j = L_a z,   u = L_u z,   F(z) = D_z z,

so the dynamic rows' Jacobian is the chain rule

    ∂r_j/∂z = (∂τ/∂q − ∂(B u)/∂q) L_q + ∂τ/∂q̇ L_q̇ + M L_a − B(q_j) L_u,

and the kinematic rows and F have constant Jacobians. The L matrices are read off the SX
stage once (:func:`kernel_stage`), so the row order is the SX stage's by construction.
The generated C holds each kernel once whatever the number of points and intervals.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from pcs_sym.errors import UsageError

from .transcription import (
    Transcription,
    _gauss_newton,
    collocation_residuals,
    objective_constraints,
)

__all__ = ["kernel_stage", "KERNEL_FUNCTIONS"]

#: The model's library Functions the kernel stage calls.
KERNEL_FUNCTIONS = ("id", "jac_id")


def _constant(expr: Any, z: Any) -> ca.DM:
    """∂expr/∂z of an expression linear and homogeneous in z (checked), as a sparse DM."""
    J = ca.jacobian(expr, z)
    if ca.depends_on(J, z) or float(ca.norm_inf(ca.evalf(ca.substitute(expr, z, 0 * z)))):
        raise UsageError("kernel_stage: expected collocation combinations linear in z")
    return ca.DM(ca.evalf(J))


def kernel_stage(tr: Transcription) -> dict[str, ca.Function]:
    """The interval Functions of a collocation transcription over the section kernels.

    Returns
    -------
    dict
        ``"stage_con"`` (z, ref) → (c, xend), the signature of ``tr.stage``;
        ``"stage_linearization"`` (z, ref) → (c, xend, Jc, Jx, H, g), the signature of
        ``tr.function("stage_linearization")``; ``"diagnostics"`` (w, p) → (f, g), the
        NLP's objective and constraints through this ``stage_con``.
    """
    from pcs_sym.codegen import BuildOptions, library_functions

    if tr.method != "collocation":
        raise UsageError(f"kernel_stage: expected a collocation transcription, got {tr.method!r}")
    pr = tr.problem
    model = pr.model
    if model.n_lambda:  # the library's id has no constraint forces
        raise UsageError(
            "kernel_stage: closed chains ([[constraints]]) are not carried by the section "
            "kernels; use the SX stage (a − fd, the constrained q̈)"
        )
    n, nx, nu, nz = pr.n, pr.nx, pr.nu, tr.nz
    lib = library_functions(model, BuildOptions(jacobian="sweep", functions=KERNEL_FUNCTIONS))
    # The linear structure, from the SX residuals with each point's dynamics a new symbol.
    zs = ca.SX.sym("z", nz)
    points: list[tuple[Any, Any, Any]] = []
    r_syms: list[Any] = []

    def record(q: Any, dq: Any, a: Any, u: Any) -> Any:
        points.append((q, dq, a))
        r_syms.append(ca.SX.sym(f"r{len(r_syms)}", n))
        return r_syms[-1]

    c_lin, x_end = collocation_residuals(pr, tr.degree, tr.elements, zs, record)
    r_all = ca.vertcat(*r_syms)
    C_z = _constant(c_lin, ca.vertcat(zs, r_all))  # [∂c/∂z, ∂c/∂r]: kinematic rows, placement
    C_kin, P_dyn = C_z[:, :nz], C_z[:, nz:]
    D_z = _constant(x_end, zs)
    L = [tuple(_constant(v, zs) for v in pt) for pt in points]
    L_u = _constant(ca.DM(pr.u_scale) * zs[nx : nx + nu], zs)
    # B(q) u with its q-Jacobian, and B(q), as one SX Function (small: the cables' routing).
    qs, us = ca.SX.sym("q", n), ca.SX.sym("u", nu)
    Bq = model.B(qs)
    Bu = ca.mtimes(Bq, us)
    Bu_fn = ca.Function("ks_Bu", [qs, us], [Bu, ca.jacobian(Bu, qs), Bq], {"cse": True})
    # The MX interval.
    z, ref = ca.MX.sym("z", nz), ca.MX.sym("ref", pr.n_ref)
    u = ca.mtimes(L_u, z)
    r_vals, r_jacs = [], []
    for Lq, Ldq, La in L:
        q, dq, a = ca.mtimes(Lq, z), ca.mtimes(Ldq, z), ca.mtimes(La, z)
        tau = lib["id"](q, dq, a)
        tau_q, tau_dq, M = lib["jac_id"](q, dq, a, tau)
        bu, bu_q, B = Bu_fn(q, u)
        r_vals.append(tau - bu)
        r_jacs.append(
            ca.mtimes(tau_q - bu_q, Lq)
            + ca.mtimes(tau_dq, Ldq)
            + ca.mtimes(M, La)
            - ca.mtimes(B, L_u)
        )
    r_mx, Jr_mx = ca.vertcat(*r_vals), ca.vertcat(*r_jacs)
    c = ca.mtimes(C_kin, z) + ca.mtimes(P_dyn, r_mx)
    Jc = C_kin + ca.mtimes(P_dyn, Jr_mx)
    xend = ca.mtimes(D_z, z)
    stage = ca.Function("ks_stage_con", [z, ref], [c, xend], ["z", "ref"], ["c", "xend"])
    # Gauss–Newton blocks of the stage cost (SX, as the SX linearization's).
    zc, refc = ca.SX.sym("z", nz), ca.SX.sym("ref", pr.n_ref)
    _, r_cost = tr.stage_cost(zc, refc)
    H_gn, g_gn = _gauss_newton(pr, r_cost, zc)
    m = nx + nu
    gn = ca.Function("ks_stage_gn", [zc, refc], [H_gn[:m, :m], g_gn[:m]])
    H, g = gn(z, ref)
    outs = [c, xend, Jc, ca.MX(ca.DM(D_z)), H, g]
    lin = ca.Function(
        "ks_stage_linearization",
        [z, ref],
        [ca.densify(v) for v in outs],
        ["z", "ref"],
        ["c", "xend", "Jc", "Jx", "H", "g"],
    )
    w, p = ca.MX.sym("w", tr.n_w), ca.MX.sym("p", nx + (tr.N + 1) * pr.n_ref)
    f_w, g_w = objective_constraints(pr, stage, tr.stage_cost, w, p)
    diag = ca.Function("ks_diagnostics", [w, p], [f_w, g_w], ["w", "p"], ["f", "g"])
    return {"stage_con": stage, "stage_linearization": lin, "diagnostics": diag}
