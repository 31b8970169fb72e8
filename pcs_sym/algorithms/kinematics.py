"""Kinematics along the rod: g(X), J(X), J̇(X) (PCS), and the section-local kinematics.

Generalized coordinates are strain deviations, ξ_i = ξ0 + B_i q_i (docs/math.md).
For X in section i with local abscissa s = X − L_{i−1},

    g(X) = g(L_{i−1}) h,   h = exp(s ξ̂_i),
    J(X) = Ad_{h⁻¹} J(L_{i−1}) + [0 … s T(s ξ_i) B_i … 0],

the PCS Jacobian recursion (Renda et al. 2018, eq. 20), with T the tangent
operator of exp (:func:`pcs_sym.lie.tangent`). Its true time derivative,
using d/dt Ad_{h⁻¹} = −ad_{Δη} Ad_{h⁻¹} with Δη = s T B_i q̇_i, is

    J̇(X) = Ad_{h⁻¹} J̇(L_{i−1}) − ad_{Δη} Ad_{h⁻¹} J(L_{i−1}) + [0 … Ṡ_i … 0],

where Ṡ_i = d/dt (s T(s ξ_i) B_i) is the directional derivative along q̇_i
(CasADi ``jtimes`` on a 6×m_i block; exact, not finite differences).

Points are given as (section, local abscissa) pairs, so a node shared by two sections
is the end of one and the start of the other, each with its own section's data.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from .. import lie
from ..bases import selected_modes
from ..model import XI0

if TYPE_CHECKING:
    from ..model import Model

__all__ = [
    "PointKinematics",
    "rod_kinematics",
    "rod_poses",
    "locations",
    "LocalPoint",
    "SectionPowers",
    "section_powers",
    "point_from_powers",
    "section_points",
]


@dataclass
class PointKinematics:
    """Kinematics at one point: section, local s, pose g (base frame), J, J̇, η = J q̇, J̇ q̇."""

    section: int
    s: float
    g: Any
    J: Any
    Jdot: Any
    eta: Any
    Jdot_dq: Any


def locations(model: Model, X: Sequence[float] | np.ndarray) -> list[tuple[int, float]]:
    """(section, local s) of ascending abscissae X (a boundary belongs to the section it ends)."""
    X = [float(x) for x in X]
    if any(b < a for a, b in zip(X, X[1:], strict=False)):
        raise ValueError("X: expected ascending abscissae")
    return [model.locate(x) for x in X]


def rod_kinematics(
    model: Model,
    q: Any,
    dq: Any,
    where: Sequence[tuple[int, float]],
    *,
    with_rates: bool = True,
) -> list[PointKinematics]:
    """g, J, J̇ at the points ``where`` = [(section, s), …] (sections ascending).

    ``q`` and ``dq`` must be SX symbols (``jtimes`` differentiates with respect
    to their entries). With ``with_rates=False`` J̇ is skipped (None).
    """
    basis, lengths = model.basis, model.lengths
    n = basis.n
    by_section: dict[int, list[float]] = {}
    for i, s in where:
        by_section.setdefault(int(i), []).append(float(s))
    if any(b < a for a, b in zip(list(by_section), list(by_section)[1:], strict=False)):
        raise ValueError("where: expected ascending sections")
    out: list[PointKinematics] = []
    need, is_parent = _needed(model, by_section)
    ends: dict[int, tuple[Any, Any, Any]] = {}
    for i in need:
        g0, J0, Jdot0 = _start(model, i, ends, (ca.SX.eye(4), ca.SX(6, n), ca.SX(6, n)))
        sl = basis.slices[i]
        B_i = ca.DM(basis.B[i])
        q_i, dq_i = q[sl], dq[sl]
        local = list(by_section.get(i, []))
        if i in is_parent:
            local.append(float(lengths[i]))  # section end: start of the next sections
        if basis.variable:
            marched = _gvs_local(model, i, q_i, dq_i, local, with_rates)
        else:
            xi_i = ca.DM(model.section_rest(i)) + ca.mtimes(B_i, q_i)
        for k, s in enumerate(local):
            if basis.variable:
                h, S, S_dot_gvs = marched[k]
            else:
                h = lie.exp(s * xi_i)
                S = s * ca.mtimes(lie.tangent(s * xi_i), B_i)
            Ad_h_inv = lie.Ad_inv(h)
            transported = ca.mtimes(Ad_h_inv, J0)
            J = ca.horzcat(
                transported[:, : sl.start], transported[:, sl] + S, transported[:, sl.stop :]
            )
            g = ca.mtimes(g0, h)
            Jdot: Any = None
            if with_rates:
                d_eta = ca.mtimes(S, dq_i)
                if basis.variable:
                    S_dot = S_dot_gvs
                else:
                    S_dot = ca.reshape(ca.jtimes(ca.vec(S), q_i, dq_i), S.shape)
                Jdot_t = ca.mtimes(Ad_h_inv, Jdot0) - ca.mtimes(lie.ad(d_eta), transported)
                Jdot = ca.horzcat(
                    Jdot_t[:, : sl.start], Jdot_t[:, sl] + S_dot, Jdot_t[:, sl.stop :]
                )
            is_end = i in is_parent and k == len(local) - 1
            if is_end:
                ends[i] = (g, J, Jdot)
            else:
                eta = ca.mtimes(J, dq)
                out.append(
                    PointKinematics(
                        section=i,
                        s=s,
                        g=g,
                        J=J,
                        Jdot=Jdot,
                        eta=eta,
                        Jdot_dq=ca.mtimes(Jdot, dq) if with_rates else None,
                    )
                )
    return out


def _needed(model: Model, by_section: dict[int, list[float]]) -> tuple[list[int], set[int]]:
    """The sections to visit for points on ``by_section`` (those and their ancestors, in
    order) and those among them whose end starts another visited section."""
    need: set[int] = set()
    for i in by_section:
        while i >= 0 and i not in need:
            need.add(i)
            i = model.section_parent(i)
    parents = {model.section_parent(i) for i in need} - {-1}
    return sorted(need), parents


def _start(
    model: Model, i: int, ends: dict[int, tuple[Any, Any, Any]], base: tuple[Any, Any, Any]
) -> tuple[Any, Any, Any]:
    """(g, J, J̇) at section i's start: the base's, or its parent's end times the offset
    (g ← g g_PC, J ← Ad_{g_PC⁻¹} J)."""
    p = model.section_parent(i)
    g, J, Jdot = base if p < 0 else ends[p]
    off = model.section_offset(i)
    if off is None:
        return g, J, Jdot
    A = lie.Ad_inv(ca.DM(off))
    return (
        ca.mtimes(g, ca.DM(off)),
        None if J is None else ca.mtimes(A, J),
        None if Jdot is None else ca.mtimes(A, Jdot),
    )


def rod_poses(model: Model, q: Any, where: Sequence[tuple[int, float]]) -> list[Any]:
    """Poses g (base frame, 4×4) at the points ``where``, without Jacobians.

    The same products g(L_{i−1}) exp(s ξ̂_i) as :func:`rod_kinematics`, for plotting and
    tip positions where J is not needed.
    """
    basis, lengths = model.basis, model.lengths
    by_section: dict[int, list[float]] = {}
    for i, s in where:
        by_section.setdefault(int(i), []).append(float(s))
    out: list[Any] = []
    need, is_parent = _needed(model, by_section)
    ends: dict[int, tuple[Any, Any, Any]] = {}
    for i in need:
        g0 = _start(model, i, ends, (ca.SX.eye(4), None, None))[0]
        q_i = q[basis.slices[i]]
        if basis.variable:
            local = [*by_section.get(i, []), float(lengths[i])]
            marched = _gvs_local(model, i, q_i, ca.DM.zeros(q_i.shape[0]), local, False)
            out.extend(ca.mtimes(g0, h) for h, _, _ in marched[:-1])
            if i in is_parent:
                ends[i] = (ca.mtimes(g0, marched[-1][0]), None, None)
            continue
        xi_i = ca.DM(model.section_rest(i)) + ca.mtimes(ca.DM(basis.B[i]), q_i)
        out.extend(ca.mtimes(g0, lie.exp(s * xi_i)) for s in by_section.get(i, []))
        if i in is_parent:
            ends[i] = (ca.mtimes(g0, lie.exp(float(lengths[i]) * xi_i)), None, None)
    return out


def _gvs_local(
    model: Model, i: int, q_i: Any, dq_i: Any, local: Sequence[float], rates: bool
) -> list[tuple[Any, Any, Any]]:
    """(h, S, Ṡ) at the local abscissae of section i of a variable-strain basis: the one
    Magnus march of :func:`pcs_sym.algorithms.gvs.march`."""
    from .gvs import march

    layout = model.basis
    ell = float(model.lengths[i])
    fractions = [min(float(s) / ell, 1.0) for s in local]
    return march(
        layout.basis, layout.modes, model.section_rest(i), q_i, dq_i, ell, fractions, rates=rates
    )


# ------------------------------------------------------------- section-local kinematics
#
# The recursive algorithms (pcs_sym.algorithms) need, per point of a section, only
# quantities relative to the section start: h = exp(s ξ̂_i) as (R, t), the own-section
# Jacobian block S = s T(s ξ_i) B_i, and its rates. All points of a section share ξ_i,
# so the powers ad_ξ^k (and their time derivatives) are formed once per section and every
# point only combines them with its scalar coefficients:
#
#     T(s ξ) = I − f1 s ad_ξ + f2 s² ad_ξ² − f3 s³ ad_ξ³ + f4 s⁴ ad_ξ⁴,
#     exp(s ξ̂) = (I + A s k̂ + B s² k̂²,  (s I + B s² k̂ + C s³ k̂²) e),
#
# with the coefficients of :func:`pcs_sym.lie.tangent_coefficients` and
# :func:`pcs_sym.lie.exp_coefficients` at s k — the same closed forms and Taylor branches
# as :func:`pcs_sym.lie.tangent` and :func:`pcs_sym.lie.exp`, regrouped.


@dataclass
class LocalPoint:
    """Kinematics at local abscissa s of a section, relative to the section start.

    ``R``, ``t``: h = exp(s ξ̂_i) = [[R, t], [0, 1]]; ``S`` = s T(s ξ_i) B_i (6 × m_i);
    ``d_eta`` = S q̇_i; ``Sdot_dq`` = Ṡ q̇_i; ``S_dot`` = Ṡ (6 × m_i, only on request).
    """

    s: Any
    R: Any
    t: Any
    S: Any
    d_eta: Any = None
    Sdot_dq: Any = None
    S_dot: Any = None

    @property
    def Ad_inv(self) -> Any:
        """Ad_{h⁻¹} = [[Rᵀ, 0], [−Rᵀ t̂, Rᵀ]] (twists from the section start to the point)."""
        Rt = self.R.T
        return ca.vertcat(
            ca.horzcat(Rt, ca.SX(3, 3)), ca.horzcat(-ca.mtimes(Rt, lie.hat3(self.t)), Rt)
        )


@dataclass
class SectionPowers:
    """Per-section quantities shared by all points of a section (see :func:`section_points`).

    ξ = ξ0 + B q_i = (k, e); ``K`` = k̂, ``K2`` = k̂², ``Ke`` = k̂ e, ``K2e`` = k̂² e;
    ``P[j]`` = ad_ξ^{j+1} B, ``v[j]`` = ad_ξ^{j+1} ξ̇, ``w[j]`` = (d/dt ad_ξ^{j+1}) ξ̇,
    ``dP[j]`` = (d/dt ad_ξ^{j+1}) B, ``dxi`` = ξ̇ = B q̇_i, ``kdot`` = its angular part.
    """

    B: Any
    k: Any
    e: Any
    K: Any
    K2: Any
    Ke: Any
    K2e: Any
    P: list[Any]
    dxi: Any = None
    kdot: Any = None
    v: list[Any] | None = None
    w: list[Any] | None = None
    dP: list[Any] | None = None


def section_powers(
    B_i: np.ndarray,
    q_i: Any,
    dq_i: Any,
    *,
    rates: bool = True,
    S_dot: bool = False,
    xi0: Any = XI0,
) -> SectionPowers:
    """The powers of ad_ξ (and their rates) that every point of a section combines.

    ξ = ξ* + B_i q_i with the rest strain ξ* = ``xi0`` (default: straight, unstretched).
    """
    idx = selected_modes(B_i)
    Bdm = ca.DM(B_i)
    xi = ca.DM(np.asarray(xi0, dtype=float)) + ca.mtimes(Bdm, q_i)
    k, e = xi[0:3], xi[3:6]
    K = lie.hat3(k)
    K2 = ca.mtimes(K, K)
    A1 = lie.ad(xi)
    A2 = ca.mtimes(A1, A1)
    A3 = ca.mtimes(A2, A1)
    A4 = ca.mtimes(A2, A2)
    pw = SectionPowers(
        B=Bdm,
        k=k,
        e=e,
        K=K,
        K2=K2,
        Ke=ca.mtimes(K, e),
        K2e=ca.mtimes(K2, e),
        P=[A[:, idx] for A in (A1, A2, A3, A4)],
    )
    if rates or S_dot:
        dxi = ca.mtimes(Bdm, dq_i)
        ad_dxi = lie.ad(dxi)
        v = [ca.mtimes(A1, dxi)]
        w: list[Any] = [ca.SX(6, 1)]
        for _ in range(3):
            w.append(ca.mtimes(A1, w[-1]) + ca.mtimes(ad_dxi, v[-1]))
            v.append(ca.mtimes(A1, v[-1]))
        pw.dxi, pw.kdot, pw.v, pw.w = dxi, dxi[0:3], v, w
    if S_dot:
        dA = [ad_dxi]
        for j in range(3):
            dA.append(ca.mtimes(A1, dA[-1]) + ca.mtimes(ad_dxi, (A1, A2, A3)[j]))
        pw.dP = [D[:, idx] for D in dA]
    return pw


def point_from_powers(pw: SectionPowers, s: Any, k_sym: Any, kdot: Any = None) -> LocalPoint:
    """:class:`LocalPoint` at local abscissa ``s`` from a section's :class:`SectionPowers`.

    ``k_sym`` is the symbol the curvature k depends on and ``kdot`` its rate direction
    (``jtimes`` gives the rates of the scalar coefficients); rates are formed when
    ``pw`` has them.
    """
    eye3 = ca.DM.eye(3)
    a, b, c = lie.exp_coefficients(s * pw.k)
    R = eye3 + (a * s) * pw.K + (b * s * s) * pw.K2
    t = s * pw.e + (b * s * s) * pw.Ke + (c * s**3) * pw.K2e
    f = lie.tangent_coefficients(s * pw.k)
    signs = (-1.0, 1.0, -1.0, 1.0)
    coef = [sg * fk * s ** (j + 1) for j, (sg, fk) in enumerate(zip(signs, f, strict=True))]
    S: Any = pw.B
    for cj, Pj in zip(coef, pw.P, strict=True):
        S = S + cj * Pj
    point = LocalPoint(s=s, R=R, t=t, S=s * S)
    if pw.v is not None and pw.w is not None:
        d_eta = pw.dxi
        for cj, vj in zip(coef, pw.v, strict=True):
            d_eta = d_eta + cj * vj
        point.d_eta = s * d_eta
        dcoef = ca.jtimes(ca.vertcat(*coef), k_sym, kdot)
        acc: Any = ca.SX(6, 1)
        for j in range(4):
            acc = acc + dcoef[j] * pw.v[j] + coef[j] * pw.w[j]
        point.Sdot_dq = s * acc
        if pw.dP is not None:
            Sd: Any = ca.SX(*pw.P[0].shape)
            for j in range(4):
                Sd = Sd + dcoef[j] * pw.P[j] + coef[j] * pw.dP[j]
            point.S_dot = s * Sd
    return point


def section_points(
    B_i: np.ndarray,
    q_i: Any,
    dq_i: Any,
    s_values: Sequence[Any],
    *,
    rates: bool = True,
    S_dot: bool = False,
    xi0: Any = XI0,
) -> list[LocalPoint]:
    """Section-local kinematics at the local abscissae ``s_values``, in their order.

    Parameters
    ----------
    B_i : numpy.ndarray
        6 × m_i strain basis of the section (columns of I6).
    q_i, dq_i : casadi.SX
        The section's coordinates and rates (symbols: ``jtimes`` differentiates with
        respect to ``q_i``).
    s_values : sequence of float or casadi.SX
        Local abscissae in [0, ℓ_i] (numbers, or expressions such as ℓ ν_k).
    rates : bool
        Also form S q̇_i and Ṡ q̇_i.
    S_dot : bool
        Also form the matrix Ṡ (the Coriolis matrices need it; implies ``rates``).

    Returns
    -------
    list of LocalPoint
    """
    pw = section_powers(B_i, q_i, dq_i, rates=rates, S_dot=S_dot, xi0=xi0)
    return [point_from_powers(pw, s, q_i, dq_i) for s in s_values]
