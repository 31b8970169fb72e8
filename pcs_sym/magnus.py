"""Rod kinematics of a variable strain by the 4th-order Magnus (Zanna) expansion.

On one sub-interval [X_a, X_b] of length h of a strain field ξ(X) = ξ*(X) + Φ(X) q (Φ the
6 × n strain matrix B Φ of :mod:`pcs_sym.bases`, placed in the columns of its section),
with the two Gauss points X_{1,2} = X_a + h (1/2 ∓ √3/6) and ξ_j = ξ(X_j), Φ_j = Φ(X_j):

    Ω = h/2 (ξ₁ + ξ₂) + (√3 h² / 12) ad_{ξ₁} ξ₂                                  (M1)
    ∂Ω/∂q = h/2 (Φ₁ + Φ₂) + (√3 h² / 12) (ad_{ξ₁} Φ₂ − ad_{ξ₂} Φ₁)               (M2)
    g(X_b) = g(X_a) exp(Ω̂)                                                       (M3)
    J(X_b) = Ad⁻¹_{exp Ω̂} J(X_a) + T(Ω) ∂Ω/∂q                                     (M4)

(M1) is the fourth-order Magnus integrator of Iserles & Nørsett / Zanna for the right-
multiplied equation g' = g ξ̂ (for Y' = A Y the commutator term has the opposite sign);
it is the form of Renda et al.'s geometric variable-strain (GVS) model, Renda, Armanini,
Lebastard, Candelier, Boyer, "A geometric variable-strain approach for static modeling of
soft manipulators with tendon and fluidic actuation", IEEE RA-L 2020, and SoRoSim.
(M2) is the chain rule of (M1), using ad_a b = −ad_b a. (M4) differentiates (M3) in time:
g⁻¹ġ at X_b is Ad⁻¹_{exp Ω} η(X_a) + T(Ω) Ω̇ with T the tangent operator of
:func:`pcs_sym.lie.tangent` ((exp Ω̂)⁻¹ d/dt exp Ω̂ = (T(Ω) Ω̇)^); it equals Renda's
J_b = Ad⁻¹_{exp Ω}(J_a + T_L(Ω) ∂Ω/∂q) with the left tangent T_L = Ad_{exp Ω} T.

For a constant strain on the interval (PCS), ξ₁ = ξ₂ = ξ and ad_ξ ξ = 0, so Ω = h ξ and
(M3)–(M4) are today's exact PCS recursion (Renda et al. 2018, eq. 20).

The time derivative of (M4) (:func:`step_rates`), with Ω̇ = ∂Ω/∂q q̇, Δη = T(Ω) Ω̇,
d/dt Ad⁻¹_{exp Ω} = −ad_{Δη} Ad⁻¹_{exp Ω}, and ξ̇_j = Φ_j q̇ (Φ does not depend on q):

    J̇(X_b) = Ad⁻¹ J̇(X_a) − ad_{Δη} Ad⁻¹ J(X_a) + DT(Ω)[Ω̇] ∂Ω/∂q
             + T(Ω) (√3 h²/12)(ad_{ξ̇₁} Φ₂ − ad_{ξ̇₂} Φ₁)                            (M5)

with DT(Ω)[Ω̇] the directional derivative of the tangent operator (CasADi ``jtimes``,
exact).

Every function uses CasADi operations only (via :mod:`pcs_sym.lie`): arguments may be
SX, MX or numbers (results are then DM).

>>> import numpy as np
>>> xi = [0.0, 0.0, 1.0, 1.0, 0.0, 0.0]
>>> float(np.abs(np.asarray(omega(xi, xi, 0.5)).ravel() - 0.5 * np.array(xi)).max())
0.0
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import casadi as ca
import numpy as np

from pcs_sym import lie
from pcs_sym.bases import StrainBasis

__all__ = [
    "GAUSS_NODES",
    "omega",
    "omega_jacobian",
    "step",
    "step_rates",
    "integrate",
    "integrate_rates",
    "section_strain",
    "StrainField",
]

#: Gauss–Legendre nodes of [0, 1] used by (1): 1/2 ∓ √3/6.
GAUSS_NODES: tuple[float, float] = (0.5 - math.sqrt(3.0) / 6.0, 0.5 + math.sqrt(3.0) / 6.0)

#: X ↦ (ξ(X) (6 × 1), ∂ξ/∂q (6 × n)).
StrainField = Callable[[float], tuple[Any, Any]]


def _c(x: Any) -> Any:
    return x if isinstance(x, (ca.SX, ca.MX, ca.DM)) else ca.DM(x)


def omega(xi1: Any, xi2: Any, h: float) -> Any:
    """Ω of (M1): the 4th-order Magnus exponent over a sub-interval of length h."""
    xi1, xi2 = _c(xi1), _c(xi2)
    return 0.5 * h * (xi1 + xi2) + (math.sqrt(3.0) * h * h / 12.0) * ca.mtimes(lie.ad(xi1), xi2)


def omega_jacobian(xi1: Any, xi2: Any, Phi1: Any, Phi2: Any, h: float) -> Any:
    """∂Ω/∂q of (M2) (6 × n), Φ_j = ∂ξ/∂q at the Gauss points."""
    xi1, xi2, Phi1, Phi2 = _c(xi1), _c(xi2), _c(Phi1), _c(Phi2)
    c = math.sqrt(3.0) * h * h / 12.0
    return 0.5 * h * (Phi1 + Phi2) + c * (
        ca.mtimes(lie.ad(xi1), Phi2) - ca.mtimes(lie.ad(xi2), Phi1)
    )


def step(g_a: Any, J_a: Any, Omega: Any, dOmega_dq: Any) -> tuple[Any, Any]:
    """(g(X_b), J(X_b)) from (g(X_a), J(X_a)) by (M3)–(M4); J is the body Jacobian."""
    E = lie.exp(Omega)
    g_b = ca.mtimes(_c(g_a), E)
    J_b = ca.mtimes(lie.Ad_inv(E), _c(J_a)) + ca.mtimes(lie.tangent(Omega), _c(dOmega_dq))
    return g_b, J_b


def _tangent_derivative() -> ca.Function:
    """DT(Ω)[Ω̇] as a CasADi Function (callable on SX, MX and numbers)."""
    x, v = ca.SX.sym("Omega", 6), ca.SX.sym("dOmega", 6)
    dT = ca.reshape(ca.jtimes(ca.vec(lie.tangent(x)), x, v), 6, 6)
    return ca.Function("tangent_derivative", [x, v], [dT])


_DTANGENT = _tangent_derivative()


def step_rates(
    g_a: Any,
    J_a: Any,
    Jdot_a: Any,
    xi1: Any,
    xi2: Any,
    Phi1: Any,
    Phi2: Any,
    h: float,
    dq: Any,
) -> tuple[Any, Any, Any]:
    """(g, J, J̇) at X_b from their values at X_a by (M1)–(M5)."""
    xi1, xi2, Phi1, Phi2, dq = _c(xi1), _c(xi2), _c(Phi1), _c(Phi2), _c(dq)
    Omega = omega(xi1, xi2, h)
    S = omega_jacobian(xi1, xi2, Phi1, Phi2, h)
    E = lie.exp(Omega)
    Ad_inv = lie.Ad_inv(E)
    T = lie.tangent(Omega)
    transported = ca.mtimes(Ad_inv, _c(J_a))
    g_b = ca.mtimes(_c(g_a), E)
    J_b = transported + ca.mtimes(T, S)
    dOmega = ca.mtimes(S, dq)
    d_eta = ca.mtimes(T, dOmega)
    c = math.sqrt(3.0) * h * h / 12.0
    S_dot = c * (
        ca.mtimes(lie.ad(ca.mtimes(Phi1, dq)), Phi2) - ca.mtimes(lie.ad(ca.mtimes(Phi2, dq)), Phi1)
    )
    Jdot_b = (
        ca.mtimes(Ad_inv, _c(Jdot_a))
        - ca.mtimes(lie.ad(d_eta), transported)
        + ca.mtimes(_DTANGENT(Omega, dOmega), S)
        + ca.mtimes(T, S_dot)
    )
    return g_b, J_b, Jdot_b


def integrate_rates(
    strain: StrainField,
    X_a: float,
    X_b: float,
    subintervals: int,
    dq: Any,
    g0: Any = None,
    J0: Any = None,
    Jdot0: Any = None,
) -> tuple[list[Any], list[Any], list[Any]]:
    """As :func:`integrate`, with J̇ (M5) along the generalized velocity ``dq``."""
    if subintervals < 1:
        raise ValueError(f"subintervals: expected >= 1, got {subintervals}")
    dq = _c(dq)
    n = int(dq.shape[0])
    h = (X_b - X_a) / subintervals
    g = ca.DM.eye(4) if g0 is None else _c(g0)
    J = ca.DM.zeros(6, n) if J0 is None else _c(J0)
    Jdot = ca.DM.zeros(6, n) if Jdot0 is None else _c(Jdot0)
    gs, Js, Jdots = [g], [J], [Jdot]
    for i in range(subintervals):
        X = X_a + i * h
        xi1, Phi1 = strain(X + GAUSS_NODES[0] * h)
        xi2, Phi2 = strain(X + GAUSS_NODES[1] * h)
        g, J, Jdot = step_rates(g, J, Jdot, xi1, xi2, Phi1, Phi2, h, dq)
        gs.append(g)
        Js.append(J)
        Jdots.append(Jdot)
    return gs, Js, Jdots


def integrate(
    strain: StrainField,
    X_a: float,
    X_b: float,
    subintervals: int,
    g0: Any = None,
    J0: Any = None,
    n: int | None = None,
) -> tuple[list[Any], list[Any]]:
    """g and J at the ``subintervals + 1`` equally spaced points of [X_a, X_b].

    ``strain(X)`` returns ξ(X) and ∂ξ/∂q (6 × n); g0 defaults to the identity and J0 to
    zeros (6 × n, n from the first strain call when not given). Returns the lists
    ``[g(X_a), …, g(X_b)]`` and ``[J(X_a), …, J(X_b)]``.
    """
    if subintervals < 1:
        raise ValueError(f"subintervals: expected >= 1, got {subintervals}")
    h = (X_b - X_a) / subintervals
    g = ca.DM.eye(4) if g0 is None else _c(g0)
    if J0 is None:
        if n is None:
            n = int(_c(strain(X_a)[1]).shape[1])
        J = ca.DM.zeros(6, n)
    else:
        J = _c(J0)
    gs, Js = [g], [J]
    for i in range(subintervals):
        X = X_a + i * h
        xi1, Phi1 = strain(X + GAUSS_NODES[0] * h)
        xi2, Phi2 = strain(X + GAUSS_NODES[1] * h)
        g, J = step(g, J, omega(xi1, xi2, h), omega_jacobian(xi1, xi2, Phi1, Phi2, h))
        gs.append(g)
        Js.append(J)
    return gs, Js


def section_strain(
    basis: StrainBasis,
    mode_indices: Sequence[int],
    q: Any,
    length: float,
    *,
    xi_rest: Any = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0),
    X0: float = 0.0,
    offset: int = 0,
    n: int | None = None,
) -> StrainField:
    """The strain field of one section [X0, X0 + length]: ξ(X) = ξ* + B Φ(s) q_i, s = (X − X0)/ℓ.

    ``q`` is the whole generalized-coordinate vector (length n, SX/MX or numbers) and the
    section's coordinates q_i = q[offset : offset + (p+1) m]; ∂ξ/∂q is B Φ(s) in those
    columns and zero elsewhere. ``xi_rest`` is the rest strain ξ* (6, or a callable of s).
    """
    q = _c(q)
    dof = basis.dof(len(mode_indices))
    n_total = int(q.shape[0]) if n is None else n
    if offset < 0 or offset + dof > n_total:
        raise ValueError(f"offset: section columns {offset}..{offset + dof} outside q ({n_total})")
    q_i = q[offset : offset + dof]

    def field(X: float) -> tuple[Any, Any]:
        s = (X - X0) / length
        BPhi = basis.strain_matrix(s, mode_indices)
        rest = xi_rest(s) if callable(xi_rest) else xi_rest
        xi = ca.DM(np.asarray(rest, dtype=float).reshape(6, 1)) + ca.mtimes(ca.DM(BPhi), q_i)
        full = np.zeros((6, n_total))
        full[:, offset : offset + dof] = BPhi
        return xi, ca.DM(full)

    return field
