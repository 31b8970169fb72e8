"""Static equilibria: K q = λ (F(q) + G(q) + B(q) u + J_tipᵀ ℱ_extra), λ → 1.

Solved with CasADi's Newton rootfinder (exact Jacobian) and load continuation
in λ: the step grows after a success and halves after a failure.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from .errors import UsageError
from .functions import CheckedFunction, PCSModel
from .model import rod_config_of, section_at
from .validate import finite_scalar, vector

__all__ = [
    "StaticsResult",
    "statics_residual",
    "constrained_residual",
    "constraint_equations",
    "constraint_results",
    "solve_statics",
    "validity_warnings",
    "at_fold",
    "material_strain",
    "overlap_warnings",
    "FRAMES",
    "MAX_MATERIAL_STRAIN",
]

FRAMES = ("base", "world", "body")
#: Largest material strain (1 = 100 %) inside the model's linear-elastic validity.
MAX_MATERIAL_STRAIN = 1.0


@dataclass
class StaticsResult:
    """An equilibrium: q, the world tip pose, ‖residual‖∞ (N or N·m), convergence."""

    q: np.ndarray
    tip_position: np.ndarray
    tip_rotation: np.ndarray
    residual: float
    converged: bool
    load_steps: int
    message: str
    warnings: list[str] = field(default_factory=list)
    #: with ``[[constraints]]``: the multipliers λ (every row; docs/constraints.md) and the
    #: per-constraint report (:func:`pcs_sym.constraints.constraint_report`)
    constraint_forces: np.ndarray | None = None
    constraints: list[dict[str, Any]] | None = None

    def as_dict(self) -> dict[str, Any]:
        extra: dict[str, Any] = {}
        if self.constraints is not None and self.constraint_forces is not None:
            extra = {
                "constraint_forces": self.constraint_forces.tolist(),
                "constraints": self.constraints,
            }
        return {
            **extra,
            "q": self.q.tolist(),
            "tip_position": self.tip_position.tolist(),
            "tip_rotation": self.tip_rotation.tolist(),
            "residual": self.residual,
            "converged": self.converged,
            "load_steps": self.load_steps,
            "message": self.message,
            "warnings": list(self.warnings),
        }


def statics_residual(model: PCSModel) -> ca.Function:
    """r(q, λ, u, w) = λ (F + G + B u + J_tipᵀ ℱ(w)) − K q.

    ``w`` = (m, f) is an extra tip wrench in the base frame (a dead load);
    :func:`solve_statics` rotates world- or body-frame wrenches into it.
    """
    return model.cached("statics_residual", lambda: _statics_residual(model))


def _statics_residual(model: PCSModel) -> ca.Function:
    q = ca.SX.sym("q", model.n)
    lam = ca.SX.sym("lam")
    u = ca.SX.sym("u", model.n_u)
    w = ca.SX.sym("w", 6)
    g_WT = model.tip_pose(q)
    R_base = ca.mtimes(ca.DM(np.asarray(model.config.base.rotation)).T, g_WT[0:3, 0:3])
    wrench_body = ca.vertcat(ca.mtimes(R_base.T, w[0:3]), ca.mtimes(R_base.T, w[3:6]))
    load = model.F(q) + model.G(q) + ca.mtimes(model.tip_jacobian(q).T, wrench_body)
    # obstacles (friction needs slip: none) and joint limits (their dampers need a rate: none)
    load += model.state_force(q, ca.DM.zeros(model.n))
    if model.n_u:
        load += ca.mtimes(model.B(q), u)
    r = lam * load - ca.mtimes(ca.DM(model.K_matrix), q)
    return ca.Function("statics_residual", [q, lam, u, w], [r], ["q", "lam", "u", "w"], ["r"])


def material_strain(model: PCSModel, q: Any) -> np.ndarray:
    """(sections, 6): ρ·|κ − κ*| for torsion and bending (ρ: the section's own surface
    distance, see :func:`validity_warnings`), |ε − ε*| for stretch and shear."""
    return material_strains(model, np.asarray(q, dtype=float).reshape(1, -1))[0]


def material_strains(model: PCSModel, Q: Any) -> np.ndarray:
    """:func:`material_strain` at every row of Q (k × n) as (k, sections, 6): the section
    strains are affine in q (ξ*_i + B ∫Φ q_i), so their map and the sections' surface
    distances are computed once per model (:func:`_material_map`), then one product."""
    Q = np.asarray(Q, dtype=float).reshape(-1, model.n)
    _, cols, reach, joints = model.cached("material_map", lambda: _material_map(model))
    dxi = np.einsum("sjn,kn->ksj", cols, Q)
    out = np.concatenate([reach * np.abs(dxi[..., :3]), np.abs(dxi[..., 3:])], axis=-1)
    out[:, joints] = 0.0  # a joint's section is no material
    return out


def _material_map(model: PCSModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """(the section strains at q = 0 (sections, 6), ∂ξ_i/∂q (sections, 6, n), each section's
    largest surface distances for torsion and the two bendings (sections, 3), the joints'
    sections) of :func:`material_strains`."""
    rest = np.asarray(model.strains(model.zeros()), dtype=float)
    cols = np.stack(
        [np.asarray(model.strains(e), dtype=float) - rest for e in np.eye(model.n)], axis=-1
    )
    mdl = model.model
    inside = 1e-9 * mdl.lengths  # each section's own ends (a segment's boundary is shared)
    ends = zip(mdl.starts + inside, mdl.ends - inside, strict=True)
    views = [rod_config_of(model.config, mdl, i) for i in range(mdl.sections)]  # tree: own rod
    reach = np.array(
        [
            np.max([_surface_reach(section_at(cfg, x)) for x in e], axis=0)
            for cfg, e in zip(views, ends, strict=True)
        ]
    )
    return rest, cols.reshape(*rest.shape, model.n), reach, [jt.section for jt in mdl.joints]


def validity_warnings(model: PCSModel, q: Any) -> list[str]:
    """Warnings when q lies outside the model's validity (empty list: inside).

    Criterion: the largest material strain of a section — ρ·|κ − κ*| for bending and
    torsion (ρ the section's own distance of the surface from the centreline: its largest
    over the section of the outer radius for torsion, of the half-width along z for bending
    about y, of the half-height along y for bending about z; r for a circle, the local r of a
    taper), |ε − ε*| for stretch and shear — above
    :data:`MAX_MATERIAL_STRAIN` (100 %), or a non-positive axial stretch (the rod folded
    onto itself). The linear elastic law K and the rigid cross-sections are then far from
    any real material.
    """
    if model.n == 0:
        return []
    CheckedFunction._check("q", (model.n, 1), q)
    rest, cols, _, _ = model.cached("material_map", lambda: _material_map(model))
    xi = rest + cols @ np.asarray(q, dtype=float).reshape(-1)  # model.strains(q), affine
    xi[[jt.section for jt in model.model.joints], 3] = 1.0  # a joint's section: no stretch
    material = material_strain(model, q)
    warnings = []
    worst = float(np.max(material))
    if worst > MAX_MATERIAL_STRAIN or np.any(xi[:, 3] <= 0):
        section, mode = np.unravel_index(int(np.argmax(material)), material.shape)
        names = ("kx", "ky", "kz", "ex", "ey", "ez")
        warnings.append(
            f"material strain {worst:.3g} ({names[mode]} of section {section}) is above "
            f"{MAX_MATERIAL_STRAIN:g} (100 %): far outside the model's linear-elastic validity"
            + ("; the axial stretch is not positive" if np.any(xi[:, 3] <= 0) else "")
        )
    return warnings


def _surface_reach(section: Any) -> np.ndarray:
    """(ρ_x, ρ_y, ρ_z): the surface's distance that torsion and bending about y, z strain."""
    a_y, a_z = section.half_extents
    return np.array([section.outer_radius, a_z, a_y])


#: A stalled load continuation is at a fold when the smallest |eigenvalue| of the tangent
#: stiffness is below this fraction of the smallest eigenvalue of K (near a fold it vanishes
#: like the square root of the remaining load step, here below 1e-5).
FOLD_EIGENVALUE_RATIO = 0.05


def at_fold(model: PCSModel, q: Any, lam: float, u: Any, w: Any) -> bool:
    """Whether (q, λ) is at a fold of r(q, λ, u, w) = 0: K_t = −∂r/∂q nearly singular
    (:data:`FOLD_EIGENVALUE_RATIO`); :mod:`pcs_sym.branches` locates folds exactly."""
    qs = ca.SX.sym("q", model.n)
    r = statics_residual(model)
    Kt = -np.asarray(ca.Function("Kt", [qs], [ca.jacobian(r(qs, lam, u, w), qs)])(q))
    smallest = float(np.min(np.abs(np.linalg.eigvals(Kt))))
    reference = float(np.min(np.abs(np.linalg.eigvalsh(model.K_matrix))))
    return smallest < FOLD_EIGENVALUE_RATIO * reference


def _extra_wrench_base(model: PCSModel, force: Any, moment: Any, frame: str) -> np.ndarray:
    if frame not in FRAMES:
        raise UsageError(f"frame: expected one of {', '.join(FRAMES)}, got {frame!r}")
    if frame == "body":
        raise UsageError("frame: a body-frame (follower) tip force is given in the config's loads")
    f = np.zeros(3) if force is None else vector(force, 3, "tip_force")
    m = np.zeros(3) if moment is None else vector(moment, 3, "tip_moment")
    if frame == "world":
        R_r = np.asarray(model.config.base.rotation, dtype=float)
        f, m = R_r.T @ f, R_r.T @ m
    return np.concatenate([m, f])


def solve_statics(
    model: PCSModel,
    *,
    u: Any = None,
    tip_force: Any = None,
    tip_moment: Any = None,
    frame: str = "base",
    q0: Any = None,
    tol: float = 1e-9,
    max_steps: int = 200,
) -> StaticsResult:
    """Equilibrium of the model under its config's loads (plus an optional tip load).

    Parameters
    ----------
    model : PCSModel
    u : array_like, optional
        Constant actuation (default zero).
    tip_force, tip_moment : array_like, optional
        An extra dead load at the tip, N and N·m, in ``frame`` ("base" or "world").
    q0 : array_like, optional
        Initial guess (default: the straight rod, at λ = 0).
    tol : float
        Newton tolerance on ‖r‖∞ (N, N·m).

    Returns
    -------
    StaticsResult

    Examples
    --------
    >>> import pcs_sym
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 2}, environment={"gravity": [0, 0, 0]})
    >>> st = pcs_sym.solve_statics(pcs_sym.build_model(cfg))
    >>> bool(st.converged)
    True
    """
    if not finite_scalar(tol, "tol") > 0:
        raise UsageError(f"tol: expected a positive tolerance, got {tol}")
    w = _extra_wrench_base(model, tip_force, tip_moment, frame)
    u_val = np.zeros(model.n_u) if u is None else vector(u, model.n_u, "u")
    r = statics_residual(model)
    q_start = q = np.zeros(model.n) if q0 is None else vector(q0, model.n, "q0")
    n_mu = len(model.constraint_terms.keep) if model.n_lambda else 0
    xs = ca.SX.sym("x", model.n + n_mu)
    qs = xs[: model.n]
    ps = ca.SX.sym("p", 1 + model.n_u + 6)
    res = r(qs, ps[0], ps[1 : 1 + model.n_u], ps[1 + model.n_u :])
    if n_mu:  # K q − loads + Aᵀμ = 0 and Φ(q) = (1 − λ) Φ(q_start): a homotopy from q_start
        res, phi = constrained_residual(model)(
            qs, ps[0], ps[1 : 1 + model.n_u], ps[1 + model.n_u :], xs[model.n :]
        )
        phi_start = np.asarray(constraint_equations(model)(q_start)[0], dtype=float).ravel()
        res = ca.vertcat(res, phi - (1 - ps[0]) * phi_start)
    scale = max(1.0, float(np.max(np.abs(np.diag(model.K_matrix)))) * 1e-6)
    newton = ca.rootfinder(
        "statics",
        "newton",
        ca.Function("g", [xs, ps], [res]),
        {"abstol": tol * scale, "max_iter": 30, "error_on_fail": False, "print_iteration": False},
    )
    full = ca.Function("r_full", [xs, ps], [res])
    q = np.concatenate([q, np.zeros(n_mu)])
    lam, step, steps, message = (0.0, 1.0, 0, "converged")
    while lam < 1.0:
        if steps >= max_steps or step < 1e-5:
            message = f"load continuation stalled at λ = {lam:.4g}"
            if at_fold(model, q[: model.n], lam, u_val, w):
                message += (
                    ": a fold (limit point; the tangent stiffness is singular there), no "
                    "equilibrium nearby beyond it (`pcs-sym branches` traces through it)"
                )
            break
        target = min(1.0, lam + step)
        p = np.concatenate([[target], u_val, w])
        q_new = np.asarray(newton(q, p)).reshape(-1)
        ok = bool(newton.stats()["success"]) and np.all(np.isfinite(q_new))
        steps += 1
        if ok:
            q, lam, step = q_new, target, min(1.0, step * 2.0)
        else:
            step *= 0.5
    p_end = np.concatenate([[1.0], u_val, w])
    residual = float(np.max(np.abs(np.asarray(full(q, p_end))))) if model.n else 0.0
    q, mu = q[: model.n], q[model.n :]
    converged = lam >= 1.0 and residual <= max(10 * tol * scale, 1e-8)
    if lam >= 1.0 and not converged:
        message = f"residual {residual:.3g} above tolerance"
    held = constraint_results(model, q, mu)
    worst = max((c["violation"] for c in held.get("constraints", [])), default=0.0)
    if converged and worst > 1e-6:  # e.g. a weld's frames half a turn apart (Φ = 0 there)
        converged = False
        message = (
            f"a constraint is not held (violation {worst:.3g} m or rad): the solve reached "
            "another root of Φ, such as a weld turned by π; start nearer the closed loop"
        )
    g_WT = np.asarray(model.tip_pose(q))
    return StaticsResult(
        q=q,
        tip_position=g_WT[:3, 3].copy(),
        tip_rotation=g_WT[:3, :3].copy(),
        residual=residual,
        converged=bool(converged),
        load_steps=steps,
        message=message,
        warnings=overlap_warnings(model, q_start) + validity_warnings(model, q),
        **held,
    )


def constraint_equations(model: PCSModel) -> ca.Function:
    """q ↦ (Φ, A) of the constraint rows kept
    (:func:`pcs_sym.constraint_terms.independent_rows`)."""
    terms = model.constraint_terms
    return model.cached(
        "constraint_equations", lambda: ca.Function("phi_A", [model.q], [terms.phi, terms.A])
    )


def constrained_residual(model: PCSModel) -> ca.Function:
    """(q, λ, u, w, μ) ↦ (r − Aᵀμ, Φ(q)): a closed chain's equilibrium (docs/constraints.md),
    r of :func:`statics_residual`, μ the multipliers of the rows kept (N, N·m)."""

    def build() -> ca.Function:
        q, lam = ca.SX.sym("q", model.n), ca.SX.sym("lam")
        u, w = ca.SX.sym("u", model.n_u), ca.SX.sym("w", 6)
        mu = ca.SX.sym("mu", len(model.constraint_terms.keep))
        phi, A = constraint_equations(model)(q)
        res = statics_residual(model)(q, lam, u, w) - ca.mtimes(A.T, mu)
        names = (["q", "lam", "u", "w", "mu"], ["r", "phi"])
        return ca.Function("constrained_residual", [q, lam, u, w, mu], [res, phi], *names)

    return model.cached("constrained_residual", build)


def constraint_results(model: PCSModel, q: np.ndarray, mu: np.ndarray) -> dict[str, Any]:
    """``constraint_forces`` (every row) and ``constraints`` (the report) of a solve."""
    if not model.n_lambda:
        return {}
    from .constraints import constraint_report

    lam = np.asarray(model.constraint_terms.full(ca.DM(mu)), dtype=float).ravel()
    return {"constraint_forces": lam, "constraints": constraint_report(model, q, lam)}


#: Contact points deeper than this fraction of the rod's radius inside an obstacle at the
#: initial state are an overlap, not a resting contact (the default penalty stiffness keeps a
#: point carrying the whole weight at ≤ 0.5 % of r, :func:`pcs_sym.contact.default_stiffness`).
OVERLAP_FRACTION = 0.1


def overlap_warnings(model: PCSModel, q: Any) -> list[str]:
    """A warning when the rod at q already penetrates an obstacle by more than
    :data:`OVERLAP_FRACTION` of its radius (empty list otherwise)."""
    if not model.config.obstacles:
        return []
    from .contact import contact_report

    depth = float(contact_report(model, q)["max_penetration"])
    radius = float(np.min(model.model.contact_radius))
    if not depth > OVERLAP_FRACTION * radius:
        return []
    where = "the straight rod (q = 0)" if not np.any(q) else "the initial q"
    return [
        f"{where} already penetrates an obstacle by {depth:.3g} m ({depth / radius:.3g} r): "
        "the obstacles overlap the initial state, so the equilibrium is the penalty pushing "
        "the rod out, not a resting contact; move the obstacles clear of the rod"
    ]
