"""Closed chains: Φ(q) = 0, its Jacobian A = ∂Φ/∂q, Ȧ q̇, and the constrained dynamics.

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
from .errors import UsageError
from .frames import frame_pose_world
from .model import Model

if TYPE_CHECKING:
    from .config_constraints import ConstraintConfig
    from .functions import PCSModel

__all__ = [
    "ConstraintTerms",
    "constraint_residual",
    "constraint_terms",
    "constrained_acceleration",
    "perpendicular_axes",
    "require_unconstrained",
    "independent_rows",
    "constraint_report",
    "constraint_labels",
    "constraint_check",
    "constraint_acceleration_residual",
    "reduce_to_manifold",
    "null_space",
    "CHECK_TOLERANCES",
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
    S = ca.mtimes(terms.A, Minv_AT)
    S = 0.5 * (S + S.T)  # symmetric in value; LDLᵀ also needs a symmetric sparsity
    rhs = ca.mtimes(terms.A, ddq_free) - terms.gamma()
    lam = ca.ldl_solve(rhs, *ca.ldl(S))
    return ddq_free - ca.mtimes(Minv_AT, lam), lam


def constraint_labels(constraints: tuple[ConstraintConfig, ...]) -> list[str]:
    """``kind a to b`` of each constraint (``rod@X`` the rod at arc length X), for ``info``."""

    def name(ref: Any) -> str:
        return f"rod@{ref.at:g}" if ref.frame == "rod" else ref.frame

    return [f"{c.kind} {name(c.a)} to {name(c.b)}" for c in constraints]


def constraint_report(model: PCSModel, q: Any, lam: Any) -> list[dict[str, Any]]:
    """Per constraint: ``kind``, ``a``, ``b``, ``multipliers`` (its rows of λ: N, and N·m
    first for a weld; on frame A, world frame) and ``violation`` (‖Φ‖∞, m or rad)."""
    cons = model.config.constraints
    phi = np.asarray(model.constraint_state(q, np.zeros(model.n))[0], dtype=float).ravel()
    lam = np.asarray(lam, dtype=float).ravel()
    out, k = [], 0
    for c in cons:
        rows = slice(k, k + c.rows)
        out.append(
            {
                "kind": c.kind,
                "a": c.a.to_dict(),
                "b": c.b.to_dict(),
                "multipliers": lam[rows].tolist(),
                "violation": float(np.max(np.abs(phi[rows]))),
            }
        )
        k += c.rows
    return out


def require_unconstrained(model: Any, what: str) -> None:
    """:class:`UsageError` (exit 2) when ``model`` has ``[[constraints]]`` and ``what`` does
    not carry them yet."""
    config = getattr(model, "config", model)
    if getattr(config, "constraints", ()):
        raise UsageError(
            f"{what}: closed chains ([[constraints]]) are not supported here yet "
            "(statics, modes, simulate, check and render are; docs/constraints.md)"
        )


#: ``check``'s limits on a closed chain: drift max |Φ| (m, rad) over :data:`CHECK_HORIZON_S`
#: of motion at u = 0, the constraint forces' work relative to the largest kinetic energy, and the
#: relative residual of the stabilized constraint A q̈ = γ at random states.
CHECK_TOLERANCES = {"drift": 1e-8, "work": 1e-7, "acceleration": 1e-9}
CHECK_HORIZON_S = 0.2


def constraint_acceleration_residual(model: PCSModel, q: Any, dq: Any, u: Any) -> float:
    """‖A q̈ − γ‖∞ / (‖A q̈‖∞ + ‖γ‖∞) with q̈ = ``fd``: the KKT solve keeps the stabilized
    constraint Φ̈ + 2α Φ̇ + β² Φ = 0 (γ from its own Function of the terms)."""
    terms = model.constraint_terms
    f = model.cached(
        "constraint_gamma",
        lambda: ca.Function("gamma", [model.q, model.dq], [terms.A, terms.gamma()]),
    )
    A, gamma = (np.asarray(v, dtype=float) for v in f(q, dq))
    Addq = A @ np.asarray(model.fd(q, dq, u), dtype=float).ravel()
    gamma = gamma.ravel()
    scale = float(np.max(np.abs(Addq)) + np.max(np.abs(gamma)))
    err = float(np.max(np.abs(Addq - gamma))) if Addq.size else 0.0
    return err / scale if scale > 0 else err


def constraint_check(model: PCSModel, q0: Any, seed: int = 0) -> dict[str, Any]:
    """A short run at u = 0 from (q0, q̇0), q̇0 a seeded random rate in the null space of A
    (so Φ̇(0) = 0): the drift max |Φ|, the work ∫ Φ̇ · λ dt of the constraint forces relative
    to the largest kinetic energy, and the limits (:data:`CHECK_TOLERANCES`)."""
    from .simulate import simulate

    n = model.n
    null = null_space(np.asarray(model.constraint_state(q0, np.zeros(n))[2], dtype=float)).T
    rng = np.random.default_rng([seed, 7])
    # a rate that moves the rod by about 0.1 of its strain scale over the horizon
    dq0 = null.T @ rng.normal(size=null.shape[0]) if null.size else np.zeros(n)
    if null.size:
        dq0 *= 0.1 / CHECK_HORIZON_S / max(float(np.max(np.abs(dq0))), 1e-300)
    tr = simulate(
        model,
        CHECK_HORIZON_S,
        np.concatenate([q0, dq0]),
        method="cvodes",
        rtol=1e-10,
        atol=1e-12,
        dt_out=CHECK_HORIZON_S / 200,
    )
    k = len(tr.t)
    phi_dot = np.asarray(model.constraint_state.map(k)(tr.q.T, tr.dq.T)[1]).T
    power = np.sum(phi_dot * tr.extras["constraint_forces"], axis=1)
    work = float(np.abs(np.trapezoid(power, tr.t)))
    kinetic = np.asarray(model.energy.map(k)(tr.q.T, tr.dq.T)[1]).ravel()
    scale = float(np.max(kinetic)) or 1.0
    return {
        "drift": float(tr.extras["constraint_drift"]),
        "work": work / scale,
        "horizon_s": CHECK_HORIZON_S,
        "success": bool(tr.success),
        "tolerances": dict(CHECK_TOLERANCES),
    }


def null_space(A: np.ndarray) -> np.ndarray:
    """An orthonormal basis (columns) of the null space of A (SVD, relative rank 1e-10)."""
    _, s, Vt = np.linalg.svd(A)
    rank = int(np.sum(s > 1e-10 * max(float(s.max()) if s.size else 0.0, 1e-300)))
    return np.asarray(Vt[rank:].T)


def reduce_to_manifold(
    model: PCSModel, q: Any, u: Any, Kt: np.ndarray, M: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Zᵀ K_c Z, Zᵀ M Z, Z) about q: Z an orthonormal basis of the null space of A(q) (the
    motions the constraints allow), K_c = K_t + ∂²(λᵀΦ)/∂q² with λ the multipliers that
    balance the static residual there (least squares of Aᵀλ = F + G + B u − K q)."""
    from .statics import statics_residual

    terms = model.constraint_terms
    q = np.asarray(q, dtype=float).ravel()
    u_val = np.zeros(model.n_u) if u is None else np.asarray(u, dtype=float).ravel()
    lam = ca.SX.sym("lam", len(terms.keep))
    f = model.cached(
        "constraint_hessian",
        lambda: ca.Function(
            "H", [model.q, lam], [terms.A, ca.hessian(ca.dot(lam, terms.phi), model.q)[0]]
        ),
    )
    A = np.asarray(f(q, np.zeros(len(terms.keep)))[0], dtype=float)
    r = np.asarray(statics_residual(model)(q, 1.0, u_val, np.zeros(6)), dtype=float).ravel()
    lam_val = np.linalg.lstsq(A.T, r, rcond=None)[0]
    H = np.asarray(f(q, lam_val)[1], dtype=float)
    Z = null_space(A)
    Kc = Kt + H
    return Z.T @ Kc @ Z, Z.T @ M @ Z, Z
