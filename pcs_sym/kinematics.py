"""PCS kinematics along the rod: strain basis, g(X), J(X), J̇(X), quadrature.

Generalized coordinates are strain deviations, ξ_i = ξ0 + B_i q_i (DESIGN.md).
For X in section i with local abscissa s = X − L_{i−1},

    g(X) = g(L_{i−1}) h,   h = exp(s ξ̂_i),
    J(X) = Ad_{h⁻¹} J(L_{i−1}) + [0 … s T(s ξ_i) B_i … 0],

the PCS Jacobian recursion (Renda et al. 2018, eq. 20), with T the tangent
operator of exp (:func:`pcs_sym.lie.tangent`). Its true time derivative,
using d/dt Ad_{h⁻¹} = −ad_{Δη} Ad_{h⁻¹} with Δη = s T B_i q̇_i, is

    J̇(X) = Ad_{h⁻¹} J̇(L_{i−1}) − ad_{Δη} Ad_{h⁻¹} J(L_{i−1}) + [0 … Ṡ_i … 0],

where Ṡ_i = d/dt (s T(s ξ_i) B_i) is the directional derivative along q̇_i
(CasADi ``jtimes`` on a 6×m_i block; exact, not finite differences).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from . import lie
from .config import STRAIN_NAMES, RodConfig

__all__ = [
    "XI0",
    "StrainBasis",
    "strain_basis",
    "quadrature_rule",
    "PointKinematics",
    "rod_kinematics",
]

#: Reference strain: straight, unstretched, along local x.
XI0 = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])


@dataclass(frozen=True)
class StrainBasis:
    """Which strain components each section keeps, and where they sit in q.

    ``B[i]`` is the 6×m_i selection of columns of I6, ``slices[i]`` the slice
    of q holding q_i, ``names`` the coordinate names ("s1.kz", ...).
    """

    B: tuple[np.ndarray, ...]
    slices: tuple[slice, ...]
    names: tuple[str, ...]

    @property
    def n(self) -> int:
        return self.slices[-1].stop if self.slices else 0


def strain_basis(rod: RodConfig) -> StrainBasis:
    """Strain basis of a rod: the same modes in every section, in canonical order."""
    idx = list(rod.mode_indices)
    m = len(idx)
    B_i = np.eye(6)[:, idx]
    Bs: list[np.ndarray] = []
    slices: list[slice] = []
    names: list[str] = []
    for i in range(rod.sections):
        Bs.append(B_i.copy())
        slices.append(slice(i * m, (i + 1) * m))
        names.extend(f"s{i + 1}.{STRAIN_NAMES[j]}" for j in idx)
    return StrainBasis(tuple(Bs), tuple(slices), tuple(names))


def quadrature_rule(kind: str, points: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes in [0, 1] and weights summing to 1 for one section.

    ``gauss``: Gauss–Legendre; ``uniform``: the trapezoid rule on ``points``
    equally spaced nodes including both ends (the paper's microsolids).
    """
    if kind == "gauss":
        x, w = np.polynomial.legendre.leggauss(points)
        return 0.5 * (x + 1.0), 0.5 * w
    if kind == "uniform":
        x = np.linspace(0.0, 1.0, points)
        w = np.full(points, 1.0 / (points - 1))
        w[[0, -1]] *= 0.5
        return x, w
    raise ValueError(f"quadrature: expected 'gauss' or 'uniform', got {kind!r}")


@dataclass
class PointKinematics:
    """Kinematics at one abscissa X: pose g (base frame), J, J̇, η = J q̇, J̇ q̇."""

    X: float
    section: int
    g: Any
    J: Any
    Jdot: Any
    eta: Any
    Jdot_dq: Any


def _section_of(X: float, section_ends: np.ndarray) -> int:
    """Index of the section holding X (a boundary belongs to the section it ends)."""
    i = int(np.searchsorted(section_ends, X - 1e-12 * section_ends[-1], side="left"))
    return min(i, len(section_ends) - 1)


def rod_kinematics(
    rod: RodConfig,
    basis: StrainBasis,
    q: Any,
    dq: Any,
    X: Sequence[float] | np.ndarray,
    *,
    with_rates: bool = True,
) -> list[PointKinematics]:
    """g(X), J(X), J̇(X) at the abscissae X (ascending, in [0, L]) for symbolic q, q̇.

    ``q`` and ``dq`` must be SX symbols (``jtimes`` differentiates with respect
    to their entries). With ``with_rates=False`` J̇ is skipped (None).
    """
    lengths = np.asarray(rod.section_lengths, dtype=float)
    ends = np.cumsum(lengths)
    starts = ends - lengths
    n = basis.n
    X = [float(x) for x in X]
    if any(b < a for a, b in zip(X, X[1:], strict=False)):
        raise ValueError("X: expected ascending abscissae")
    by_section: dict[int, list[float]] = {}
    for x in X:
        by_section.setdefault(_section_of(x, ends), []).append(x)

    out: list[PointKinematics] = []
    g0 = ca.SX.eye(4)
    J0 = ca.SX(6, n)
    Jdot0 = ca.SX(6, n)
    last = max(by_section) if by_section else -1
    for i in range(last + 1):
        sl = basis.slices[i]
        B_i = ca.DM(basis.B[i])
        q_i, dq_i = q[sl], dq[sl]
        xi_i = ca.DM(XI0) + ca.mtimes(B_i, q_i)
        local = [x - starts[i] for x in by_section.get(i, [])]
        if i < last:
            local.append(lengths[i])  # section end: start of the next section
        for k, s in enumerate(local):
            h = lie.exp(s * xi_i)
            Ad_h_inv = lie.Ad_inv(h)
            S = s * ca.mtimes(lie.tangent(s * xi_i), B_i)
            transported = ca.mtimes(Ad_h_inv, J0)
            J = ca.horzcat(
                transported[:, : sl.start], transported[:, sl] + S, transported[:, sl.stop :]
            )
            g = ca.mtimes(g0, h)
            Jdot: Any = None
            if with_rates:
                d_eta = ca.mtimes(S, dq_i)
                S_dot = ca.reshape(ca.jtimes(ca.vec(S), q_i, dq_i), S.shape)
                Jdot_t = ca.mtimes(Ad_h_inv, Jdot0) - ca.mtimes(lie.ad(d_eta), transported)
                Jdot = ca.horzcat(
                    Jdot_t[:, : sl.start], Jdot_t[:, sl] + S_dot, Jdot_t[:, sl.stop :]
                )
            is_end = i < last and k == len(local) - 1
            if is_end:
                g0, J0 = g, J
                if with_rates:
                    Jdot0 = Jdot
            else:
                eta = ca.mtimes(J, dq)
                out.append(
                    PointKinematics(
                        X=float(starts[i] + s),
                        section=i,
                        g=g,
                        J=J,
                        Jdot=Jdot,
                        eta=eta,
                        Jdot_dq=ca.mtimes(Jdot, dq) if with_rates else None,
                    )
                )
    return out
