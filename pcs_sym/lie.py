"""se(3) / SE(3) kernels in CasADi operations only.

Every function accepts CasADi ``SX``, ``MX`` or plain numbers (lists, numpy
arrays, ``DM``); numbers come back as ``DM``. Conventions (docs/math.md):
6-vectors are angular first, ξ = (k, e), η = (ω, v), wrench = (m, f);

    ξ̂ = [[k̂, e], [0, 0]],  Ad_g = [[R, 0], [p̂R, R]],
    ad_ξ = [[k̂, 0], [ê, k̂]],  ad*_ξ = −ad_ξᵀ = [[k̂, ê], [0, k̂]].

Closed forms divide by powers of θ = ‖k‖. Below ``THETA_TAYLOR`` a Taylor
polynomial in θ² replaces them (its coefficients computed exactly from the
series of sin and cos); it is smooth, so the derivatives are right at θ = 0,
values and the first three derivatives agree with the exact series to 1e-10
relative on both sides of the switch, and the closed-form branch is evaluated
at a harmless dummy angle there, so no 0/0 leaks into reverse-mode derivatives.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import casadi as ca

__all__ = [
    "THETA_TAYLOR",
    "THETA_TAYLOR_LOG",
    "TAYLOR_TERMS",
    "hat3",
    "vee3",
    "hat",
    "vee",
    "ad",
    "coad",
    "Ad",
    "Ad_inv",
    "inverse",
    "exp",
    "log",
    "tangent",
    "exp_coefficients",
    "tangent_coefficients",
]

#: Below this rotation angle (rad) the Taylor branches of exp and the tangent operator are
#: used. Just above it the closed forms lose to cancellation about ε/θ^(p+j) in the j-th
#: derivative (p the power of θ they divide by); at θ = 1 that is below 1e-10 relative for
#: values and the first three derivatives, and the series (:data:`TAYLOR_TERMS` terms in
#: θ²) is exact to rounding up to it (tests/test_lie.py compares both with the series
#: summed in rational arithmetic).
THETA_TAYLOR = 1.0
#: Terms in θ² of the exp and tangent series: the first omitted term is below 1e-12
#: relative at θ = 1 for the values and their first three derivatives.
TAYLOR_TERMS = 9
#: The Taylor switch of :func:`log` (not differentiated by the dynamics).
THETA_TAYLOR_LOG = 0.1


def _closed_form_series(parts: tuple[tuple[int, int, str], ...], power: int, den: int) -> tuple:
    """Taylor coefficients in t = θ² of Σ c θ^shift g(θ) / (den θ^power), g ∈ {1, sin, cos}.

    Exact (rational arithmetic), then rounded: ``parts`` = ((c, shift, "1" | "sin" | "cos")).
    """
    degree = 2 * TAYLOR_TERMS + power + 2
    series: dict[str, dict[int, Fraction]] = {
        "1": {0: Fraction(1)},
        "sin": {2 * j + 1: Fraction((-1) ** j, math.factorial(2 * j + 1)) for j in range(degree)},
        "cos": {2 * j: Fraction((-1) ** j, math.factorial(2 * j)) for j in range(degree)},
    }
    numerator: dict[int, Fraction] = {}
    for c, shift, g in parts:
        for p, v in series[g].items():
            numerator[p + shift] = numerator.get(p + shift, Fraction(0)) + c * v
    coefficients = [numerator.get(2 * k + power, Fraction(0)) / den for k in range(TAYLOR_TERMS)]
    return tuple(float(c) for c in coefficients)


_SERIES = {
    # sin θ / θ
    "A": _closed_form_series(((1, 0, "sin"),), 1, 1),
    # (1 − cos θ) / θ²
    "B": _closed_form_series(((1, 0, "1"), (-1, 0, "cos")), 2, 1),
    # (θ − sin θ) / θ³
    "C": _closed_form_series(((1, 1, "1"), (-1, 0, "sin")), 3, 1),
    # (4 − 4 cos θ − θ sin θ) / (2 θ²)
    "f1": _closed_form_series(((4, 0, "1"), (-4, 0, "cos"), (-1, 1, "sin")), 2, 2),
    # (4θ − 5 sin θ + θ cos θ) / (2 θ³)
    "f2": _closed_form_series(((4, 1, "1"), (-5, 0, "sin"), (1, 1, "cos")), 3, 2),
    # (2 − 2 cos θ − θ sin θ) / (2 θ⁴)
    "f3": _closed_form_series(((2, 0, "1"), (-2, 0, "cos"), (-1, 1, "sin")), 4, 2),
    # (2θ − 3 sin θ + θ cos θ) / (2 θ⁵)
    "f4": _closed_form_series(((2, 1, "1"), (-3, 0, "sin"), (1, 1, "cos")), 5, 2),
    # θ / (2 sin θ), for log
    "half_theta_over_sin": (1 / 2, 1 / 12, 7 / 720, 31 / 30240, 127 / 1209600),
    # (1/θ²)(1 − θ sin θ / (2(1 − cos θ))), for log
    "logc": (1 / 12, 1 / 720, 1 / 30240, 1 / 1209600, 1 / 47900160),
}


def _as_casadi(x: Any) -> Any:
    """Leave SX/MX/DM alone, turn numbers into DM."""
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        return x
    return ca.DM(x)


def _poly(t: Any, coefficients: tuple[float, ...]) -> Any:
    """Horner evaluation of Σ c_i tⁱ."""
    out = coefficients[-1]
    for c in reversed(coefficients[:-1]):
        out = out * t + c
    return out


def _theta_parts(k: Any) -> tuple[Any, Any, Any]:
    """θ² = ‖k‖², a flag for the Taylor branch, and a θ safe for closed forms."""
    t = ca.dot(k, k)
    small = t < THETA_TAYLOR**2
    theta_safe = ca.sqrt(ca.if_else(small, 1.0, t))
    return t, small, theta_safe


def hat3(v: Any) -> Any:
    """Skew matrix v̂ with v̂ w = v × w."""
    v = _as_casadi(v)
    zero = 0 * v[0]
    return ca.vertcat(
        ca.horzcat(zero, -v[2], v[1]),
        ca.horzcat(v[2], zero, -v[0]),
        ca.horzcat(-v[1], v[0], zero),
    )


def vee3(m: Any) -> Any:
    """Inverse of :func:`hat3` (uses the skew part of m)."""
    m = _as_casadi(m)
    return 0.5 * ca.vertcat(m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1])


def hat(xi: Any) -> Any:
    """ξ̂ ∈ se(3) (4×4) of ξ = (k, e)."""
    xi = _as_casadi(xi)
    top = ca.horzcat(hat3(xi[0:3]), xi[3:6])
    return ca.vertcat(top, ca.horzcat(0 * xi[0:4].T))


def vee(m: Any) -> Any:
    """Inverse of :func:`hat`."""
    m = _as_casadi(m)
    return ca.vertcat(vee3(m[0:3, 0:3]), m[0:3, 3])


def ad(xi: Any) -> Any:
    """ad_ξ = [[k̂, 0], [ê, k̂]] (6×6)."""
    xi = _as_casadi(xi)
    k_hat = hat3(xi[0:3])
    e_hat = hat3(xi[3:6])
    zero = 0 * k_hat
    return ca.vertcat(ca.horzcat(k_hat, zero), ca.horzcat(e_hat, k_hat))


def coad(xi: Any) -> Any:
    """Coadjoint ad*_ξ = −ad_ξᵀ = [[k̂, ê], [0, k̂]]."""
    return -ad(xi).T


def Ad(g: Any) -> Any:
    """Ad_g = [[R, 0], [p̂R, R]] of g = [[R, p], [0, 1]]."""
    g = _as_casadi(g)
    R = g[0:3, 0:3]
    pR = ca.mtimes(hat3(g[0:3, 3]), R)
    return ca.vertcat(ca.horzcat(R, 0 * R), ca.horzcat(pR, R))


def Ad_inv(g: Any) -> Any:
    """Ad_g⁻¹ = Ad_{g⁻¹} = [[Rᵀ, 0], [−Rᵀp̂, Rᵀ]]."""
    g = _as_casadi(g)
    Rt = g[0:3, 0:3].T
    mid = -ca.mtimes(Rt, hat3(g[0:3, 3]))
    return ca.vertcat(ca.horzcat(Rt, 0 * Rt), ca.horzcat(mid, Rt))


def inverse(g: Any) -> Any:
    """g⁻¹ = [[Rᵀ, −Rᵀp], [0, 1]]."""
    g = _as_casadi(g)
    Rt = g[0:3, 0:3].T
    return ca.vertcat(ca.horzcat(Rt, -ca.mtimes(Rt, g[0:3, 3])), g[3:4, :])


def exp_coefficients(k: Any) -> tuple[Any, Any, Any]:
    """(sin θ/θ, (1 − cos θ)/θ², (θ − sin θ)/θ³) with θ = ‖k‖, Taylor near 0."""
    t, small, th = _theta_parts(_as_casadi(k))
    s, c = ca.sin(th), ca.cos(th)
    closed = (s / th, (1 - c) / th**2, (th - s) / th**3)
    return tuple(
        ca.if_else(small, _poly(t, _SERIES[name]), value)
        for name, value in zip(("A", "B", "C"), closed, strict=True)
    )  # type: ignore[return-value]


def exp(xi: Any) -> Any:
    """exp(ξ̂) ∈ SE(3) (4×4), Rodrigues' formula (Murray–Li–Sastry eq. 2.36)."""
    xi = _as_casadi(xi)
    k, e = xi[0:3], xi[3:6]
    A, B, C = exp_coefficients(k)
    K = hat3(k)
    K2 = ca.mtimes(K, K)
    eye = ca.DM.eye(3)
    R = eye + A * K + B * K2
    p = ca.mtimes(eye + B * K + C * K2, e)
    return ca.vertcat(ca.horzcat(R, p), ca.DM([[0, 0, 0, 1]]))


def tangent_coefficients(k: Any) -> tuple[Any, Any, Any, Any]:
    """Coefficients (f1, f2, f3, f4) of :func:`tangent`, Taylor near θ = 0."""
    t, small, th = _theta_parts(_as_casadi(k))
    s, c = ca.sin(th), ca.cos(th)
    closed = (
        (4 - 4 * c - th * s) / (2 * th**2),
        (4 * th - 5 * s + th * c) / (2 * th**3),
        (2 - 2 * c - th * s) / (2 * th**4),
        (2 * th - 3 * s + th * c) / (2 * th**5),
    )
    return tuple(
        ca.if_else(small, _poly(t, _SERIES[name]), value)
        for name, value in zip(("f1", "f2", "f3", "f4"), closed, strict=True)
    )  # type: ignore[return-value]


def tangent(xi: Any) -> Any:
    """Tangent operator T(ξ) of exp: (exp(ξ̂)⁻¹ d/dt exp(ξ̂))^∨ = T(ξ) ξ̇.

    T(ξ) = Σₖ (−1)ᵏ ad_ξᵏ / (k+1)! = I − f1 ad + f2 ad² − f3 ad³ + f4 ad⁴,
    closed because ad_ξ (ad_ξ² + θ²)² = 0 (Renda et al. 2018, eq. 13, in our
    sign convention for ad).
    """
    xi = _as_casadi(xi)
    f1, f2, f3, f4 = tangent_coefficients(xi[0:3])
    a1 = ad(xi)
    a2 = ca.mtimes(a1, a1)
    a3 = ca.mtimes(a2, a1)
    a4 = ca.mtimes(a2, a2)
    return ca.DM.eye(6) - f1 * a1 + f2 * a2 - f3 * a3 + f4 * a4


def log(g: Any) -> Any:
    """ξ = log(g)^∨ for a rotation angle in [0, π) (inverse of :func:`exp`)."""
    g = _as_casadi(g)
    R, p = g[0:3, 0:3], g[0:3, 3]
    # θ from atan2(sin θ, cos θ): accurate at small and large angles alike
    axis_sin = vee3(R)  # = sin θ · k / θ
    theta = ca.atan2(ca.norm_2(axis_sin), 0.5 * (ca.trace(R) - 1))
    t = theta**2
    small = t < THETA_TAYLOR_LOG**2
    th = ca.if_else(small, 1.0, theta)
    scale = ca.if_else(small, _poly(t, _SERIES["half_theta_over_sin"]), th / (2 * ca.sin(th)))
    k = 2 * scale * axis_sin
    K = hat3(k)
    logc_closed = (1 - th * ca.sin(th) / (2 * (1 - ca.cos(th)))) / th**2
    logc = ca.if_else(small, _poly(t, _SERIES["logc"]), logc_closed)
    V_inv = ca.DM.eye(3) - 0.5 * K + logc * ca.mtimes(K, K)
    return ca.vertcat(k, ca.mtimes(V_inv, p))
