"""Closed chains' terms: Φ(q) = 0, its Jacobian A = ∂Φ/∂q, Ȧ q̇, the constrained q̈ and λ.

With frame A at (R_A, p_A) and frame B at (R_B, p_B) in the world (:mod:`pcs_sym.frames`),
the equations of each kind (:mod:`pcs_sym.config_constraints`), angular first, are

    weld:            Φ = (½ vee(R_B R_Aᵀ − R_A R_Bᵀ), p_B − p_A)        (6)
    pin:             Φ = p_B − p_A                                      (3)
    point_on_line:   Φ_k = (R_B n_k) · (p_B − p_A), n_1, n_2 ⊥ axis     (2)
    point_on_plane:  Φ = (R_B n) · (p_B − p_A), n = axis                (1)

so that a row's multiplier λ is the force (and for the weld, first, the moment about A's
origin) that the constraint exerts on frame A, in the world frame (B feels the opposite):
the generalized constraint force is −Aᵀ λ. The equations of motion (docs/constraints.md)

    M q̈ + C q̇ + … + K q + Aᵀ λ = B u + F + G,    Φ(q) = 0,

are integrated as the Baumgarte-stabilized ODE (Baumgarte 1972): the KKT system

    [M  Aᵀ] [q̈]   [τ        ]
    [A  0 ] [λ] = [γ        ],    γ = −Ȧ q̇ − 2α Φ̇ − β² Φ,  Φ̇ = A q̇,

solved by the Schur complement, q̈ = q̈_free − M⁻¹Aᵀλ with
λ = (A M⁻¹ Aᵀ)⁻¹ (A q̈_free − γ) (q̈_free the unconstrained forward dynamics), or as the
index-1 DAE with λ algebraic (:mod:`pcs_sym.constrained_dae`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from . import lie
from .frames import frame_pose_world
from .model import Model

if TYPE_CHECKING:
    from .config_constraints import ConstraintConfig

__all__ = [
    "ConstraintTerms",
    "constraint_residual",
    "constraint_terms",
    "constrained_acceleration",
    "schur_acceleration",
    "perpendicular_axes",
    "independent_rows",
]


def perpendicular_axes(axis: Any) -> np.ndarray:
    """Two orthonormal vectors (rows, 2 × 3) perpendicular to the unit ``axis``."""
    d = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    e = np.eye(3)[int(np.argmin(np.abs(d)))]
    n1 = np.cross(d, e)
    n1 /= np.linalg.norm(n1)
    return np.array([n1, np.cross(d, n1)])


def _equations(mdl: Model, c: ConstraintConfig, q: Any) -> Any:
    g_A = frame_pose_world(mdl, q, c.a.frame, c.a.at, c.a.offset)
    g_B = frame_pose_world(mdl, q, c.b.frame, c.b.at, c.b.offset)
    R_A, p_A, R_B, p_B = g_A[0:3, 0:3], g_A[0:3, 3], g_B[0:3, 0:3], g_B[0:3, 3]
    gap = p_B - p_A
    if c.kind == "pin":
        return gap
    if c.kind == "weld":
        S = ca.mtimes(R_B, R_A.T)
        return ca.vertcat(0.5 * lie.vee3(S - S.T), gap)
    normals = perpendicular_axes(c.axis) if c.kind == "point_on_line" else np.array([c.axis], float)
    return ca.vertcat(*[ca.dot(ca.mtimes(R_B, ca.DM(n)), gap) for n in normals])


def weld_angles(mdl: Model, constraints: tuple[ConstraintConfig, ...], q: Any) -> Any:
    """The angle (rad) of R_B R_Aᵀ of each weld, arccos((tr − 1)/2): Φ's rotation rows,
    ½ vee(S − Sᵀ) = sin θ n, vanish at θ = π too, so a weld is held only where this is 0."""
    out = []
    for c in constraints:
        if c.kind != "weld":
            continue
        g_A = frame_pose_world(mdl, q, c.a.frame, c.a.at, c.a.offset)
        g_B = frame_pose_world(mdl, q, c.b.frame, c.b.at, c.b.offset)
        S = ca.mtimes(g_B[0:3, 0:3], g_A[0:3, 0:3].T)
        # atan2(|sin θ|, cos θ): accurate near 0 and π (arccos loses digits near 0)
        out.append(ca.atan2(ca.norm_2(0.5 * lie.vee3(S - S.T)), 0.5 * (ca.trace(S) - 1)))
    return ca.vertcat(*out) if out else ca.SX(0, 1)


def constraint_residual(mdl: Model, constraints: tuple[ConstraintConfig, ...], q: Any) -> Any:
    """Φ(q): the equations of every constraint, stacked in order (module docstring)."""
    return ca.vertcat(*[_equations(mdl, c, q) for c in constraints])


@dataclass
class ConstraintTerms:
    """Φ, A = ∂Φ/∂q, Ȧ q̇ (exact, ``jtimes``) along q̇ = ``dq``, and the per-row Baumgarte
    rates α, β (1/s)."""

    phi: Any
    A: Any
    Adot_dq: Any
    alpha: np.ndarray
    beta: np.ndarray
    dq: Any
    #: the rows of the stacked equations kept (:func:`independent_rows`), of ``total``
    keep: np.ndarray
    total: int

    def full(self, lam: Any) -> Any:
        """λ with zeros at the dropped rows (length ``total``)."""
        P = np.zeros((self.total, len(self.keep)))
        P[self.keep, np.arange(len(self.keep))] = 1.0
        return ca.mtimes(ca.DM(P), lam)

    @property
    def phi_dot(self) -> Any:
        """Φ̇ = A q̇."""
        return ca.mtimes(self.A, self.dq)

    def gamma(self) -> Any:
        """γ = −Ȧ q̇ − 2α Φ̇ − β² Φ: the right-hand side of A q̈ = γ."""
        alpha, beta = ca.DM(self.alpha), ca.DM(self.beta)
        return -self.Adot_dq - 2 * alpha * self.phi_dot - beta * beta * self.phi


def constraint_terms(
    mdl: Model, constraints: tuple[ConstraintConfig, ...], q: Any, dq: Any
) -> ConstraintTerms:
    """Φ(q), A(q) and Ȧ q̇ = ∂(A q̇)/∂q q̇ as SX of the symbols ``q``, ``dq``."""
    phi_all = constraint_residual(mdl, constraints, q)
    keep = independent_rows(phi_all, q)
    phi = phi_all[keep.tolist()]
    A = ca.jacobian(phi, q)
    A_dq = ca.mtimes(A, dq)
    Adot_dq = ca.jtimes(A_dq, q, dq)
    alpha = np.concatenate([np.full(c.rows, c.alpha) for c in constraints])[keep]
    beta = np.concatenate([np.full(c.rows, c.beta) for c in constraints])[keep]
    return ConstraintTerms(phi, A, Adot_dq, alpha, beta, dq, keep, int(phi_all.shape[0]))


#: A row of Φ whose value and gradient stay below this at random q holds for every q.
_VACUOUS = 1e-12


def independent_rows(phi: Any, q: Any, samples: int = 4) -> np.ndarray:
    """Indices of the rows of Φ(q) that constrain q: rows with Φ_k and ∂Φ_k/∂q ≈ 0 at
    seeded random q (out-of-plane rows of a planar model) hold for every q and are dropped,
    or A would lose rank."""
    f = ca.Function("phi_rows", [q], [phi, ca.jacobian(phi, q)])
    rng = np.random.default_rng(0)
    live = np.zeros(phi.shape[0], dtype=bool)
    for _ in range(samples):
        value, jac = (np.asarray(v, dtype=float) for v in f(rng.uniform(-1, 1, q.shape[0])))
        live |= (np.abs(value.ravel()) > _VACUOUS) | (np.max(np.abs(jac), axis=1) > _VACUOUS)
    return np.flatnonzero(live)


def constrained_acceleration(terms: ConstraintTerms, ddq_free: Any, ldl: Any) -> tuple[Any, Any]:
    """(q̈, λ) of the Baumgarte KKT system by the Schur complement (module docstring);
    ``ldl`` = (D, Lᵀ, p) of M (``ca.ldl``), ``ddq_free`` the unconstrained q̈."""
    Minv_AT = ca.ldl_solve(terms.A.T, *ldl)
    return schur_acceleration(
        terms.A, terms.gamma(), ddq_free, Minv_AT, lambda S, b: ca.ldl_solve(b, *ca.ldl(S))
    )


def schur_acceleration(
    A: Any, gamma: Any, ddq_free: Any, Minv_AT: Any, solve: Any
) -> tuple[Any, Any]:
    """(q̈, λ) = (q̈_free − M⁻¹Aᵀλ, (A M⁻¹ Aᵀ)⁻¹ (A q̈_free − γ)) (module docstring) from
    M⁻¹Aᵀ, SX or MX alike: ``solve(S, b)`` solves the symmetric S x = b (``ca.ldl`` for the
    model's SX, CasADi's "ldl" linear solver in the generated code)."""
    S = ca.mtimes(A, Minv_AT)
    S = 0.5 * (S + S.T)  # symmetric in value; LDLᵀ also needs a symmetric sparsity
    lam = solve(S, ca.mtimes(A, ddq_free) - gamma)
    return ddq_free - ca.mtimes(Minv_AT, lam), lam
