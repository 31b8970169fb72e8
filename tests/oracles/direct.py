"""The direct assembly of the PCS dynamics: the test oracle of the recursive algorithms.

The sums of paper eq. loads_full_form written as they read, with the full 6 × n Jacobians
J(X) of every quadrature point (:func:`pcs_sym.algorithms.kinematics.rod_kinematics`,
itself checked against finite differences in tests/test_kinematics.py):

    M  = Σ w Jᵀ 𝕄_a J
    C̄  = Σ w [Jᵀ (ad*_η 𝕄_a + 𝕄_a ad_η) J + Jᵀ 𝕄_a J̇]
    C₁+C₂ = Σ w [Jᵀ ad*_η 𝕄_a J + Jᵀ 𝕄_a J̇]
    N  = (1 − ρ_f/ρ) Σ w Jᵀ 𝕄 Ad⁻¹_g                        (n × 6)
    D  = Σ w Jᵀ 𝒟(η) J,  𝒟 = diag(0,0,0, c_ax|v_x|, c‖v_⊥‖, c‖v_⊥‖),  c = ½ ρ_f C_d (2r)
    K  = blockdiag(ℓ_i B_iᵀ Σ B_i),  V = blockdiag(ℓ_i B_iᵀ Υ B_i)
    F  = Σ_loads J(X̄)ᵀ ℱ_body

with Θ a symbol (``Y = ∂τ/∂Θ``) or numbers. It shares nothing with the recursion but
the kinematics and the resolved :class:`pcs_sym.model.Model` (the per-point data); the
drag law is written out again here on purpose. Every quadrature point carries its own
section index: a node shared by two sections (``uniform`` rule) is the end of one and
the start of the other, each with its own section's Θ.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from pcs_sym import lie
from pcs_sym.algorithms.kinematics import rod_kinematics

__all__ = ["direct_expressions", "direct_functions", "direct_regressor"]


def _safe_norm(v: Any) -> Any:
    t = ca.dot(v, v)
    positive = t > 0
    return ca.if_else(positive, ca.sqrt(ca.if_else(positive, t, 1.0)), 0.0)


def _split_theta(mdl: Any, theta: Any) -> dict[str, Any]:
    """Per-section slices of Θ; the layout by hand: 6 + 6 + 6 + 1 per section, C_d, C_ax."""
    per = 19
    out: dict[str, Any] = {"inertia": [], "stiffness": [], "viscosity": [], "weight": []}
    for i in range(mdl.sections):
        base = per * i
        out["inertia"].append(theta[base : base + 6])
        out["stiffness"].append(theta[base + 6 : base + 12])
        out["viscosity"].append(theta[base + 12 : base + 18])
        out["weight"].append(theta[base + 18])
    out["C_d"] = theta[per * mdl.sections]
    out["C_ax"] = theta[per * mdl.sections + 1]
    return out


def _quadrature_points(mdl: Any) -> list[tuple[int, float]]:
    """(section, local s) of every quadrature point, the section given explicitly."""
    return [(int(i), float(s)) for i, s in zip(mdl.section, mdl.s, strict=True)]


def direct_expressions(pm: Any, theta: Any = None) -> dict[str, Any]:
    """M, C̄, C₁+C₂, C q̇, D, G, N, F, K, V and the potentials as expressions of (q, q̇, Θ)."""
    mdl = pm.model
    q, dq = pm.q, pm.dq
    n = mdl.n
    theta = ca.DM(mdl.theta.nominal) if theta is None else theta
    par = _split_theta(mdl, theta)
    a_base = ca.DM(mdl.gravity_base)
    radius = float(mdl.drag_scale[0, 0] / mdl.fluid_density) if mdl.drag_on else 0.0
    rho_f = mdl.fluid_density
    c_drag = 0.5 * rho_f * 2 * radius * par["C_d"]
    c_axial = 0.5 * rho_f * np.pi * 2 * radius * par["C_ax"]
    points = rod_kinematics(mdl, q, dq, _quadrature_points(mdl))

    M = ca.SX(n, n)
    C_bar = ca.SX(n, n)
    C_paper = ca.SX(n, n)
    bias = ca.SX(n, 1)
    D = ca.SX(n, n)
    G = ca.SX(n, 1)
    N = ca.SX(n, 6)
    U_gravity = ca.SX(0)
    plain = ca.DM(mdl.inertia[0])
    for p, w in zip(points, mdl.w, strict=True):
        J, Jdot, eta = p.J, p.Jdot, p.eta
        Ma = ca.diag(par["inertia"][p.section])
        JT = J.T
        M += w * ca.mtimes(JT, ca.mtimes(Ma, J))
        coad_Ma = ca.mtimes(lie.coad(eta), Ma)
        common = ca.mtimes(JT, ca.mtimes(Ma, Jdot))
        C_paper += w * (ca.mtimes(JT, ca.mtimes(coad_Ma, J)) + common)
        C_bar += w * (ca.mtimes(JT, ca.mtimes(coad_Ma + ca.mtimes(Ma, lie.ad(eta)), J)) + common)
        bias += w * ca.mtimes(JT, ca.mtimes(Ma, p.Jdot_dq) + ca.mtimes(coad_Ma, eta))
        R = p.g[0:3, 0:3]
        weight = par["weight"][p.section]
        G += w * weight * ca.mtimes(JT[:, 3:6], ca.mtimes(R.T, a_base))
        U_gravity -= w * weight * ca.dot(p.g[0:3, 3], a_base)
        N += w * mdl.buoyancy * ca.mtimes(JT, ca.mtimes(plain, lie.Ad_inv(p.g)))
        if mdl.drag_on:
            v = eta[3:6]
            vn = _safe_norm(v[1:3])
            drag = ca.vertcat(0, 0, 0, c_axial * _safe_norm(v[0]), c_drag * vn, c_drag * vn)
            D += w * ca.mtimes(JT, ca.mtimes(ca.diag(drag), J))

    K = ca.SX(n, n)
    V = ca.SX(n, n)
    for i, (B_i, sl) in enumerate(zip(mdl.basis.B, mdl.basis.slices, strict=True)):
        B_dm = ca.DM(B_i)
        ell = float(mdl.lengths[i])
        K[sl, sl] = ell * ca.mtimes(B_dm.T, ca.mtimes(ca.diag(par["stiffness"][i]), B_dm))
        V[sl, sl] = ell * ca.mtimes(B_dm.T, ca.mtimes(ca.diag(par["viscosity"][i]), B_dm))

    # point loads: F = Σ J(X̄)ᵀ ℱ_body; dead forces also have a potential −f·p
    F = ca.SX(n, 1)
    U_load = ca.SX(0)
    for ld in mdl.loads:
        (p,) = rod_kinematics(mdl, q, dq, [(ld.section, ld.s)], with_rates=False)
        R = p.g[0:3, 0:3]
        if ld.body is not None:
            wrench = ca.DM(ld.body)
        else:
            m_b, f_b = ca.DM(ld.moment_base), ca.DM(ld.force_base)
            wrench = ca.vertcat(ca.mtimes(R.T, m_b), ca.mtimes(R.T, f_b))
            U_load -= ca.dot(f_b, p.g[0:3, 3])
        F += ca.mtimes(p.J.T, wrench)
    kinetic = 0.5 * ca.dot(dq, ca.mtimes(M, dq))
    return {
        "M": M,
        "C_bar": C_bar,
        "C_paper": C_paper,
        "bias": bias,
        "D": D,
        "G": G,
        "N": N,
        "F": F,
        "K": K,
        "V": V,
        "U_gravity": U_gravity,
        "U_load": U_load,
        "kinetic": kinetic,
    }


def _tau(ex: dict[str, Any], q: Any, dq: Any, ddq: Any) -> Any:
    """M q̈ + C q̇ + D q̇ + K q + V q̇ − G (= B u + F)."""
    return (
        ca.mtimes(ex["M"], ddq)
        + ex["bias"]
        + ca.mtimes(ex["D"], dq)
        + ca.mtimes(ex["K"], q)
        + ca.mtimes(ex["V"], dq)
        - ex["G"]
    )


def direct_functions(pm: Any, theta: Any = None) -> dict[str, ca.Function]:
    """The direct model's Functions (same names and signatures as the bundle's)."""
    q, dq = pm.q, pm.dq
    n, n_u = pm.n, pm.n_u
    ddq, u = ca.SX.sym("ddq", n), ca.SX.sym("u", n_u)
    ex = direct_expressions(pm, theta)
    B = pm.B(q)
    Bu = ca.mtimes(B, u) if n_u else ca.SX(n, 1)
    tau = _tau(ex, q, dq, ddq) - ex["F"]
    forces = Bu + ex["F"] + ex["G"] - ex["bias"] - ca.mtimes(ex["D"] + ex["V"], dq)
    forces = forces - ca.mtimes(ex["K"], q)
    D_ldl, LT, perm = ca.ldl(ex["M"])
    elastic = 0.5 * ca.dot(q, ca.mtimes(ex["K"], q))
    total = ex["kinetic"] + elastic + ex["U_gravity"] + ex["U_load"]

    def fn(name: str, ins: list[Any], in_names: list[str], outs: list[Any], out_names: list[str]):
        return ca.Function(name, ins, outs, in_names, out_names)

    return {
        "M": fn("M", [q], ["q"], [ex["M"]], ["M"]),
        "C": fn("C", [q, dq], ["q", "dq"], [ex["C_bar"]], ["C"]),
        "C_paper": fn("C_paper", [q, dq], ["q", "dq"], [ex["C_paper"]], ["C"]),
        "bias": fn("bias", [q, dq], ["q", "dq"], [ex["bias"]], ["Cdq"]),
        "N": fn("N", [q], ["q"], [ex["N"]], ["N"]),
        "G": fn("G", [q], ["q"], [ex["G"]], ["G"]),
        "D": fn("D", [q, dq], ["q", "dq"], [ex["D"]], ["D"]),
        "F": fn("F", [q], ["q"], [ex["F"]], ["F"]),
        "B": fn("B", [q], ["q"], [B], ["B"]),
        "fd": fn(
            "fd", [q, dq, u], ["q", "dq", "u"], [ca.ldl_solve(forces, D_ldl, LT, perm)], ["ddq"]
        ),
        "id": fn("id", [q, dq, ddq], ["q", "dq", "ddq"], [tau], ["tau"]),
        "energy": fn(
            "energy",
            [q, dq],
            ["q", "dq"],
            # the oracle has no obstacles and no joint limits (its configs have none): the
            # contact and limit energies are 0
            [total, ex["kinetic"], elastic, ex["U_gravity"], ex["U_load"], ca.SX(0.0), ca.SX(0.0)],
            ["total", "kinetic", "elastic", "gravity", "load", "contact", "limits"],
        ),
    }


def direct_regressor(pm: Any, *, slotine_li: bool = False) -> ca.Function:
    """Y = ∂τ/∂Θ (or Y_r) of the direct assembly with Θ a symbol."""
    q, dq, n = pm.q, pm.dq, pm.n
    theta = ca.SX.sym("theta", len(pm.theta_nominal))
    ex = direct_expressions(pm, theta)
    if slotine_li:
        dq_r, ddq_r = ca.SX.sym("dq_r", n), ca.SX.sym("ddq_r", n)
        tau = (
            ca.mtimes(ex["M"], ddq_r)
            + ca.mtimes(ex["C_bar"] + ex["D"] + ex["V"], dq_r)
            + ca.mtimes(ex["K"], q)
            - ex["G"]
        )
        Y = ca.jacobian(tau, theta)
        return ca.Function("Y_r", [q, dq, dq_r, ddq_r], [Y], ["q", "dq", "dq_r", "ddq_r"], ["Y_r"])
    ddq = ca.SX.sym("ddq", n)
    Y = ca.jacobian(_tau(ex, q, dq, ddq), theta)
    return ca.Function("Y", [q, dq, ddq], [Y], ["q", "dq", "ddq"], ["Y"])
