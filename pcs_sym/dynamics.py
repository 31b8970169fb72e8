"""PCS Lagrangian dynamics as named CasADi Functions (paper eq. loads_full_form).

    M(q) q̈ + C(q,q̇) q̇ + D(q,q̇) q̇ + K q + V q̇ = B(q) u + F(q) + N(q) Ad⁻¹_{g_r} 𝒢

with, over the quadrature points X of every section (weights w),

    M  = Σ w Jᵀ 𝕄_a J
    C̄  = Σ w [Jᵀ (ad*_η 𝕄_a + 𝕄_a ad_η) J + Jᵀ 𝕄_a J̇]     (skew form, Ṁ − 2C̄ skew)
    C₁+C₂ = Σ w [Jᵀ ad*_η 𝕄_a J + Jᵀ 𝕄_a J̇]               (the paper's literal form)
    C_Γ = ½ (Ṁ + Z − Zᵀ),  Z = ∂(M q̇)/∂q                  (Christoffel, by AD of M)
    N  = (1 − ρ_f/ρ) Σ w Jᵀ 𝕄 Ad⁻¹_g                        (n × 6)
    D  = Σ w Jᵀ 𝒟(η) J,  𝒟 = diag(0,0,0, c_ax|v_x|, c‖v_⊥‖, c‖v_⊥‖),  c = ½ ρ_f C_d (2r)
    K  = blockdiag(ℓ_i B_iᵀ Σ B_i),  V = blockdiag(ℓ_i B_iᵀ Υ B_i)
    F  = Σ_loads J(X̄)ᵀ ℱ_body

All three C forms give the same C q̇ = Σ w Jᵀ (𝕄_a J̇ q̇ + ad*_η 𝕄_a η).

:func:`build_model` forms these sums by the recursions of :mod:`pcs_sym.recursive`
(RNEA for C q̇, G, F and the inverse dynamics, composite inertias for M, N, C̄, C₁+C₂,
D: a few 6 × 6 products per quadrature point); ``algorithm="direct"`` forms them as
written above, with the full 6 × n Jacobians (the reference; the same functions to
rounding, about 2–5× larger expressions).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from . import lie
from .config import RobotConfig
from .contact import ContactTerms, contact_abscissae, contact_terms
from .errors import ShapeError
from .kinematics import (
    XI0,
    PointKinematics,
    StrainBasis,
    quadrature_rule,
    rod_kinematics,
    rod_poses,
    strain_basis,
)

__all__ = [
    "ShapeError",
    "CheckedFunction",
    "PCSModel",
    "build_model",
    "cross_section_matrices",
    "theta_layout",
    "THETA_KINDS",
]


class CheckedFunction(ca.Function):
    """A ``casadi.Function`` whose numeric calls check argument shapes first.

    Symbolic (SX/MX) calls pass straight through; a numeric argument of the
    wrong size raises :class:`ShapeError` (``q: expected shape (24,), got (12,)``).
    """

    def __init__(self, f: ca.Function) -> None:
        super().__init__(f)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        for i, a in enumerate(args):
            self._check(self.name_in(i), self.size_in(i), a)
        for name, a in kwargs.items():
            if name in self.name_in():
                self._check(name, self.size_in(self.index_in(name)), a)
        return super().__call__(*args, **kwargs)

    @staticmethod
    def _check(name: str, expected: tuple[int, int], value: Any) -> None:
        if isinstance(value, (ca.SX, ca.MX)):
            return
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ShapeError(f"{name}: expected numbers, got {type(value).__name__}") from None
        rows, cols = expected
        if rows * cols == 0 and arr.size == 0:
            return
        ok = arr.shape in {(rows, cols), (rows * cols,)} if cols == 1 else arr.shape == (rows, cols)
        if rows * cols == 1 and arr.size == 1:
            ok = True
        if not ok:
            want = f"({rows},)" if cols == 1 else f"({rows}, {cols})"
            raise ShapeError(f"{name}: expected shape {want}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ShapeError(f"{name}: expected finite numbers")


def cross_section_matrices(cfg: RobotConfig) -> dict[str, np.ndarray]:
    """𝕄 (screw inertia per length), 𝕄_f (added mass), Σ (stiffness), Υ (viscosity).

    𝕄 = ρ diag(Ix, Iy, Iz, A, A, A); Σ = diag(G Ix, E Iy, E Iz, E A, G A, G A);
    Υ = μ diag(Ix, 3Iy, 3Iz, 3A, A, A) (DESIGN.md); 𝕄_f = ρ_f diag(0, Iy, Iz, 0, A, A)
    (potential-flow added mass of a cylinder moving sideways, coefficient 1),
    zero unless ``environment.added_mass``.
    """
    rod, env = cfg.rod, cfg.environment
    A, Ix, Iy, Iz = rod.area, rod.Ix, rod.Iy, rod.Iz
    E, G, mu = rod.youngs_modulus, rod.shear_modulus, rod.shear_viscosity
    inertia = rod.density * np.diag([Ix, Iy, Iz, A, A, A])
    added = np.zeros((6, 6))
    if env.added_mass:
        added = env.fluid_density * np.diag([0.0, Iy, Iz, 0.0, A, A])
    stiffness = np.diag([G * Ix, E * Iy, E * Iz, E * A, G * A, G * A])
    viscosity = mu * np.diag([Ix, 3 * Iy, 3 * Iz, 3 * A, A, A])
    return {"inertia": inertia, "added": added, "stiffness": stiffness, "viscosity": viscosity}


def _safe_norm(v: Any) -> Any:
    """‖v‖ with derivative 0 (not NaN) at v = 0, as d(‖v‖ v)/dv is there."""
    t = ca.dot(v, v)
    positive = t > 0
    return ca.if_else(positive, ca.sqrt(ca.if_else(positive, t, 1.0)), 0.0)


@dataclass
class PCSModel:
    """The symbolic PCS model of one :class:`RobotConfig`.

    Functions (all ``casadi.Function``, numeric calls shape-checked):
    ``M(q)``, ``C(q, dq)`` (skew form C̄), ``C_paper``, ``C_christoffel``,
    ``bias(q, dq)`` = C q̇, ``N(q)`` (n×6), ``G(q)`` = N Ad⁻¹_{g_r} 𝒢,
    ``D(q, dq)``, ``K()``, ``V()`` (no inputs; the matrices are also
    ``K_matrix``, ``V_matrix``), ``F(q)``, ``B(q)``, ``fd(q, dq, u)`` → q̈,
    ``id(q, dq, ddq)`` → τ, the generalized force B u that produces q̈,
    ``energy(q, dq)`` → (total, kinetic, elastic, gravity, load, contact),
    ``contact(q, dq)`` → Q_c, ``contact_state(q, dq)`` (penetrations and forces),
    ``tip_pose(q)`` (world 4×4), ``tip_jacobian(q)`` (6×n body), ``backbone(q)``
    (3×P world points along the rod).
    """

    config: RobotConfig
    basis: StrainBasis
    n: int
    n_u: int
    q: ca.SX = field(repr=False)
    dq: ca.SX = field(repr=False)
    u: ca.SX = field(repr=False)
    matrices: dict[str, np.ndarray] = field(repr=False)
    K_matrix: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    V_matrix: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    theta_names: tuple[str, ...] = ()
    theta_nominal: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    _functions: dict[str, ca.Function] = field(default_factory=dict, repr=False)
    _points: list[PointKinematics] = field(default_factory=list, repr=False)
    _weights: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    _expr: dict[str, Any] = field(default_factory=dict, repr=False)

    def __getattr__(self, name: str) -> Any:
        functions = self.__dict__.get("_functions", {})
        if name in functions:
            return functions[name]
        raise AttributeError(name)

    @property
    def function_names(self) -> tuple[str, ...]:
        return (*self._functions, "C_christoffel", "M_dot", "Y")

    @cached_property
    def C_christoffel(self) -> ca.Function:
        """C = ½(Ṁ + Z − Zᵀ), Z = ∂(M q̇)/∂q, Ṁ = jtimes(M, q, q̇) (AD of M only)."""
        q, dq = self.q, self.dq
        M = self._expr["M"]
        Mdot = ca.reshape(ca.jtimes(ca.vec(M), q, dq), M.shape)
        Z = ca.jacobian(ca.mtimes(M, dq), q)
        C = 0.5 * (Mdot + Z - Z.T)
        return CheckedFunction(ca.Function("C_christoffel", [q, dq], [C], ["q", "dq"], ["C"]))

    @cached_property
    def Y(self) -> ca.Function:
        """Regressor Y(q, q̇, q̈) with Y Θ = M q̈ + C q̇ + D q̇ + K q + V q̇ − G (built on first use)."""
        from .regressor import regressor_function

        return regressor_function(self)

    @cached_property
    def M_dot(self) -> ca.Function:
        """Ṁ(q, q̇) = d/dt M along q̇ (``jtimes``, exact)."""
        q, dq = self.q, self.dq
        M = self._expr["M"]
        Mdot = ca.reshape(ca.jtimes(ca.vec(M), q, dq), M.shape)
        return CheckedFunction(ca.Function("M_dot", [q, dq], [Mdot], ["q", "dq"], ["M_dot"]))

    def assemble(self, theta: Any) -> dict[str, Any]:
        """The parameter-dependent dynamics (M, C̄, C q̇, D, G, K, V, …) as expressions of Θ.

        ``theta`` may be an SX symbol (for the regressor) or numbers; the
        kinematics are those of this model (no second implementation).
        """
        if not self._points:  # the direct assembly's kinematics, formed on first use
            X_quad, _ = _quadrature_points(self.config.rod)
            self._points = rod_kinematics(self.config.rod, self.basis, self.q, self.dq, X_quad)
        return _assemble(
            self.config, self.basis, self.q, self.dq, self._points, self._weights, theta
        )

    def kinematics_function(self, X: list[float] | np.ndarray) -> ca.Function:
        """g (base frame, 4×4 each), J and J̇ at abscissae X, as one Function of (q, q̇)."""
        pts = rod_kinematics(self.config.rod, self.basis, self.q, self.dq, list(X))
        outs = [ca.horzcat(*[p.g for p in pts]), ca.horzcat(*[p.J for p in pts])]
        outs.append(ca.horzcat(*[p.Jdot for p in pts]))
        return ca.Function("kinematics", [self.q, self.dq], outs, ["q", "dq"], ["g", "J", "Jdot"])

    def zeros(self) -> np.ndarray:
        """q = 0: the straight, unstretched rod."""
        return np.zeros(self.n)

    def strains(self, q: Any) -> np.ndarray:
        """Section strains ξ_i = ξ0 + B_i q_i as a (sections, 6) array."""
        q = np.asarray(q, dtype=float).reshape(-1)
        return np.array(
            [XI0 + B @ q[sl] for B, sl in zip(self.basis.B, self.basis.slices, strict=True)]
        )


def _load_wrench_body(load: Any, R_base: Any, R_r: np.ndarray) -> Any:
    """Body-frame wrench (m, f) of a point load given in its frame."""
    m = ca.DM(load.moment)
    f = ca.DM(load.force)
    if load.frame == "body":
        return ca.vertcat(m, f)
    R = R_base if load.frame == "base" else ca.mtimes(ca.DM(R_r), R_base)
    return ca.vertcat(ca.mtimes(R.T, m), ca.mtimes(R.T, f))


def _actuation_columns(cfg: RobotConfig, basis: StrainBasis, q: Any) -> list[Any]:
    """Columns of B(q), one per actuator input (generalized adds n of them).

    Cable with body offset d, routed parallel to the backbone up to X̄: its
    length is ℓ_c = Σ x_i ‖e_i + k_i × d‖ (x_i = length of section i it
    spans), and a tension T ≥ 0 does virtual work −T δℓ_c, so its column is
    −∂ℓ_c/∂q = −Σ x_i B_iᵀ [d̂ t; t], t the unit cable tangent (body frame).
    A chamber of area A_c at offset d does work p A_c δℓ_c: column +A_c ∂ℓ_c/∂q.
    """
    lengths = np.asarray(cfg.rod.section_lengths)
    starts = np.cumsum(lengths) - lengths
    cols: list[Any] = []
    n = basis.n
    for act in cfg.actuators:
        if act.kind == "generalized":
            cols.extend(ca.SX(ca.DM.eye(n)[:, j]) for j in range(n))
            continue
        d = ca.DM(act.offset)
        d_hat = lie.hat3(d)
        grad = ca.SX(n, 1)
        for i, (B_i, sl) in enumerate(zip(basis.B, basis.slices, strict=True)):
            x_i = float(np.clip(act.until - starts[i], 0.0, lengths[i]))
            if x_i <= 0.0:
                continue
            xi = ca.DM(XI0) + ca.mtimes(ca.DM(B_i), q[sl])
            w = xi[3:6] + ca.cross(xi[0:3], d)
            t = w / ca.norm_2(w)
            block = x_i * ca.mtimes(ca.DM(B_i).T, ca.vertcat(ca.mtimes(d_hat, t), t))
            grad[sl] = grad[sl] + block
        cols.append(-grad if act.kind == "cable" else act.area * grad)
    return cols


#: Parameter kinds of Θ per section (DESIGN.md; regressor issue), 6 entries each but "weight".
THETA_KINDS = ("inertia", "stiffness", "viscosity", "weight")
_INERTIA_NAMES = ("rho_Ix", "rho_Iy", "rho_Iz", "rho_A_x", "rho_A_y", "rho_A_z")
_STIFFNESS_NAMES = ("G_Ix", "E_Iy", "E_Iz", "E_A", "G_A_y", "G_A_z")
_VISCOSITY_NAMES = ("mu_Ix", "mu_3Iy", "mu_3Iz", "mu_3A", "mu_A_y", "mu_A_z")


def theta_layout(cfg: RobotConfig) -> tuple[tuple[str, ...], np.ndarray]:
    """Names and nominal values of the parameter vector Θ.

    Per section i (prefix ``s{i}.``): the diagonal of 𝕄_a = 𝕄 + 𝕄_f (6,
    kg·m or kg/m per length), of Σ (6), of Υ (6), and the buoyant weight
    per unit length w = (ρ − ρ_f) A (kg/m, times the gravity vector); then the
    normal and axial drag coefficients C_d, C_ax. The dynamics are linear in Θ.
    """
    mats = cross_section_matrices(cfg)
    names: list[str] = []
    values: list[float] = []
    inertia = np.diag(mats["inertia"] + mats["added"])
    weight = (cfg.rod.density - cfg.environment.fluid_density) * cfg.rod.area
    for i in range(cfg.rod.sections):
        p = f"s{i + 1}."
        names += [p + k for k in _INERTIA_NAMES + _STIFFNESS_NAMES + _VISCOSITY_NAMES]
        names.append(p + "w")
        values += [*inertia, *np.diag(mats["stiffness"]), *np.diag(mats["viscosity"]), weight]
    names += ["C_d", "C_ax"]
    values += [cfg.environment.drag_coefficient, cfg.environment.axial_drag_coefficient]
    return tuple(names), np.asarray(values, dtype=float)


def _split_theta(theta: Any, sections: int) -> dict[str, Any]:
    """Per-section slices of Θ (SX or DM): inertia, stiffness, viscosity (6), weight (1)."""
    per = 19
    out: dict[str, Any] = {"inertia": [], "stiffness": [], "viscosity": [], "weight": []}
    for i in range(sections):
        base = per * i
        out["inertia"].append(theta[base : base + 6])
        out["stiffness"].append(theta[base + 6 : base + 12])
        out["viscosity"].append(theta[base + 12 : base + 18])
        out["weight"].append(theta[base + 18])
    out["C_d"] = theta[per * sections]
    out["C_ax"] = theta[per * sections + 1]
    return out


def _elastic_matrices(rod: Any, basis: StrainBasis, par: dict[str, Any]) -> tuple[Any, Any]:
    """K = blockdiag(ℓ_i B_iᵀ Σ_i B_i), V = blockdiag(ℓ_i B_iᵀ Υ_i B_i) from Θ's slices."""
    n = basis.n
    K = ca.SX(n, n)
    V = ca.SX(n, n)
    lengths = rod.section_lengths
    for i, (B_i, sl) in enumerate(zip(basis.B, basis.slices, strict=True)):
        B_dm = ca.DM(B_i)
        K[sl, sl] = lengths[i] * ca.mtimes(B_dm.T, ca.mtimes(ca.diag(par["stiffness"][i]), B_dm))
        V[sl, sl] = lengths[i] * ca.mtimes(B_dm.T, ca.mtimes(ca.diag(par["viscosity"][i]), B_dm))
    return K, V


def _assemble(
    cfg: RobotConfig,
    basis: StrainBasis,
    q: Any,
    dq: Any,
    points: list[PointKinematics],
    weights: np.ndarray,
    theta: Any,
) -> dict[str, Any]:
    """M, C̄, C₁+C₂, C q̇, D, G, U_g, K, V as expressions of (q, q̇, Θ); Θ SX or DM."""
    rod, env = cfg.rod, cfg.environment
    n = basis.n
    par = _split_theta(theta, rod.sections)
    R_r = np.asarray(cfg.base.rotation, dtype=float)
    a_base = ca.DM(R_r.T @ np.asarray(env.gravity, dtype=float))  # linear part of Ad⁻¹_{g_r} 𝒢
    c_drag = 0.5 * env.fluid_density * 2 * rod.radius * par["C_d"]
    c_axial = 0.5 * env.fluid_density * np.pi * 2 * rod.radius * par["C_ax"]
    drag_on = env.fluid_density > 0

    M = ca.SX(n, n)
    C_bar = ca.SX(n, n)
    C_paper = ca.SX(n, n)
    bias = ca.SX(n, 1)
    D = ca.SX(n, n)
    G = ca.SX(n, 1)
    U_gravity = ca.SX(0)
    for p, w in zip(points, weights, strict=True):
        J, Jdot, eta = p.J, p.Jdot, p.eta
        Ma = ca.diag(par["inertia"][p.section])
        JT = J.T
        M += w * ca.mtimes(JT, ca.mtimes(Ma, J))
        coad_Ma = ca.mtimes(lie.coad(eta), Ma)
        common = ca.mtimes(JT, ca.mtimes(Ma, Jdot))
        C_paper += w * (ca.mtimes(JT, ca.mtimes(coad_Ma, J)) + common)
        C_bar += w * (ca.mtimes(JT, ca.mtimes(coad_Ma + ca.mtimes(Ma, lie.ad(eta)), J)) + common)
        bias += w * ca.mtimes(JT, ca.mtimes(Ma, p.Jdot_dq) + ca.mtimes(coad_Ma, eta))
        # gravity/buoyancy: body-frame force w_i Rᵀ a on every point (= N Ad⁻¹_{g_r} 𝒢)
        R = p.g[0:3, 0:3]
        weight = par["weight"][p.section]
        G += w * weight * ca.mtimes(JT[:, 3:6], ca.mtimes(R.T, a_base))
        U_gravity -= w * weight * ca.dot(p.g[0:3, 3], a_base)
        if drag_on:
            v = eta[3:6]
            vn = _safe_norm(v[1:3])
            drag = ca.vertcat(0, 0, 0, c_axial * _safe_norm(v[0]), c_drag * vn, c_drag * vn)
            D += w * ca.mtimes(JT, ca.mtimes(ca.diag(drag), J))

    K, V = _elastic_matrices(rod, basis, par)
    return {
        "M": M,
        "C_bar": C_bar,
        "C_paper": C_paper,
        "bias": bias,
        "D": D,
        "G": G,
        "U_gravity": U_gravity,
        "K": K,
        "V": V,
    }


def _direct_expressions(
    cfg: RobotConfig,
    basis: StrainBasis,
    q: Any,
    dq: Any,
    points: list[PointKinematics],
    weights: np.ndarray,
    theta: Any,
) -> dict[str, Any]:
    """The direct assembly (reference path): :func:`_assemble` plus N, F and the potentials."""
    rod, env = cfg.rod, cfg.environment
    n = basis.n
    mats = cross_section_matrices(cfg)
    R_r = np.asarray(cfg.base.rotation, dtype=float)
    ex = _assemble(cfg, basis, q, dq, points, weights, theta)

    # N(q) = (1 − ρ_f/ρ) Σ w Jᵀ 𝕄 Ad⁻¹_g (n × 6), the paper's gravity matrix
    Mcal = ca.DM(mats["inertia"])
    buoyancy = 1.0 - env.fluid_density / rod.density
    N = ca.SX(n, 6)
    for p, w in zip(points, weights, strict=True):
        N += w * buoyancy * ca.mtimes(p.J.T, ca.mtimes(Mcal, lie.Ad_inv(p.g)))

    # Point loads: F = Σ J(X̄)ᵀ ℱ_body; dead forces also have a potential −f·p.
    F = ca.SX(n, 1)
    U_load = ca.SX(0)
    if cfg.loads:
        load_X = sorted({ld.at for ld in cfg.loads})
        load_pts = rod_kinematics(rod, basis, q, dq, load_X, with_rates=False)
        for ld in cfg.loads:
            p = min(load_pts, key=lambda pt, x=ld.at: abs(pt.X - x))  # type: ignore[misc]
            F += ca.mtimes(p.J.T, _load_wrench_body(ld, p.g[0:3, 0:3], R_r))
            if ld.frame != "body":
                f = np.asarray(ld.force, dtype=float)
                f_base = f if ld.frame == "base" else R_r.T @ f
                U_load -= ca.dot(ca.DM(f_base), p.g[0:3, 3])

    ex["N"], ex["F"], ex["U_load"] = N, F, U_load
    ex["kinetic"] = 0.5 * ca.dot(dq, ca.mtimes(ex["M"], dq))
    return ex


def _recursive_expressions(
    cfg: RobotConfig,
    basis: StrainBasis,
    q: Any,
    dq: Any,
    ddq: Any,
    theta: Any,
) -> dict[str, Any]:
    """M, C̄, C₁+C₂, C q̇, D, G, N, F, K, V, the potentials and the RNEA forces.

    The same equations as :func:`_direct_expressions` by the recursions of
    :mod:`pcs_sym.recursive`: ``rnea`` = C q̇ + D q̇ − G − F and ``rnea_acc`` =
    M q̈ + C q̇ + D q̇ − G − F, one backward pass each.
    """
    from .recursive import Recursion

    rec = Recursion(cfg, basis, theta)
    full = rec.rnea(q, dq)
    M, _ = rec.mass(q)
    M_fd, rnea_fd = rec.forward_dynamics_terms(q, dq)
    K, V = _elastic_matrices(cfg.rod, basis, _split_theta(ca.DM(theta), cfg.rod.sections))
    return {
        "K": K,
        "V": V,
        "M": M,
        "C_bar": rec.coriolis(q, dq, skew=True),
        "C_paper": rec.coriolis(q, dq, skew=False),
        "bias": rec.rnea(q, dq, gravity=False, drag=False, loads=False)["tau"],
        "D": rec.drag_matrix(q, dq),
        "G": rec.gravity_force(q),
        "N": rec.gravity_matrix(q),
        "F": rec.load_force(q)[0],
        "U_gravity": full["U_gravity"],
        "U_load": full["U_load"],
        "kinetic": full["kinetic"],
        "rnea": rnea_fd,
        "M_fd": M_fd,
        "rnea_acc": rec.rnea(q, dq, ddq)["tau"],
        "recursion": rec,
    }


def _quadrature_points(rod: Any) -> tuple[np.ndarray, np.ndarray]:
    """Abscissae X and weights w of the quadrature over the whole rod (section by section)."""
    nodes, wts = quadrature_rule(rod.quadrature, rod.quadrature_points)
    lengths = np.asarray(rod.section_lengths, dtype=float)
    starts = np.cumsum(lengths) - lengths
    X_quad = np.concatenate([s + ell * nodes for s, ell in zip(starts, lengths, strict=True)])
    return X_quad, np.concatenate([ell * wts for ell in lengths])


def _contact(
    cfg: RobotConfig, basis: StrainBasis, q: Any, dq: Any, X_quad: Any, length: float
) -> ContactTerms:
    """Contact terms of ``cfg.obstacles`` at the quadrature points and the tip (world frame)."""
    if not cfg.obstacles:
        n = basis.n
        zero = ca.SX.zeros(0, 0)
        return ContactTerms(ca.SX.zeros(n, 1), ca.SX(0.0), zero, zero, zero, zero, ())
    X_c = contact_abscissae(X_quad, length)
    R_r = ca.DM(np.asarray(cfg.base.rotation, dtype=float))
    p_r = ca.DM(np.asarray(cfg.base.position, dtype=float))
    p_W = [ca.mtimes(R_r, g[0:3, 3]) + p_r for g in rod_poses(cfg.rod, basis, q, X_c)]
    return contact_terms(cfg, p_W, q, dq, cfg.rod.radius)


def build_model(cfg: RobotConfig, *, algorithm: str = "recursive") -> PCSModel:
    """Build the symbolic PCS model of ``cfg`` (SX expressions, named Functions).

    Parameters
    ----------
    cfg : RobotConfig
        The robot, e.g. :func:`pcs_sym.octopus_arm`.
    algorithm : str
        ``"recursive"`` (default): M by composite inertias (CRBA), C q̇, G, F and the
        inverse dynamics by one backward pass (RNEA), the C matrices and D by composite
        assemblies (:mod:`pcs_sym.recursive`); ``"direct"``: the straightforward sums
        Σ_p w Jᵀ(…)J over the quadrature points (the reference; same equations, larger
        expressions).

    Returns
    -------
    PCSModel
        With Functions ``M``, ``C``, ``N``, ``G``, ``K``, ``fd``, ``id``, ``energy``, …

    Examples
    --------
    >>> import pcs_sym
    >>> model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))
    >>> model.n
    6
    """
    rod = cfg.rod
    basis = strain_basis(rod)
    n = basis.n
    q = ca.SX.sym("q", n)
    dq = ca.SX.sym("dq", n)
    mats = cross_section_matrices(cfg)
    R_r = np.asarray(cfg.base.rotation, dtype=float)
    p_r = np.asarray(cfg.base.position, dtype=float)
    g_r = np.eye(4)
    g_r[:3, :3], g_r[:3, 3] = R_r, p_r

    X_quad, w_quad = _quadrature_points(rod)
    lengths = np.asarray(rod.section_lengths, dtype=float)
    starts = np.cumsum(lengths) - lengths
    theta_names, theta_nominal = theta_layout(cfg)
    ddq = ca.SX.sym("ddq", n)
    if algorithm == "recursive":
        points: list[PointKinematics] = []
        ex = _recursive_expressions(cfg, basis, q, dq, ddq, theta_nominal)
    elif algorithm == "direct":
        points = rod_kinematics(rod, basis, q, dq, X_quad)
        ex = _direct_expressions(cfg, basis, q, dq, points, w_quad, ca.DM(theta_nominal))
    else:
        raise ValueError(f"algorithm: expected 'recursive' or 'direct', got {algorithm!r}")
    M, bias, D, G, N, F = ex["M"], ex["bias"], ex["D"], ex["G"], ex["N"], ex["F"]
    U_gravity, U_load, kinetic = ex["U_gravity"], ex["U_load"], ex["kinetic"]
    K = np.asarray(ca.evalf(ex["K"]))
    V = np.asarray(ca.evalf(ex["V"]))

    cols = _actuation_columns(cfg, basis, q)
    n_u = len(cols)
    u = ca.SX.sym("u", n_u)
    B = ca.horzcat(*cols) if cols else ca.SX(n, 0)
    Bu = ca.mtimes(B, u) if n_u else ca.SX(n, 1)

    Kq = ca.mtimes(ca.DM(K), q)
    Vdq = ca.mtimes(ca.DM(V), dq)
    if algorithm == "recursive":
        # one backward pass gives C q̇ + D q̇ − G − F (and with q̈, M q̈ + … for id)
        forces = Bu - ex["rnea"] - Kq - Vdq
        tau = ex["rnea_acc"] + Kq + Vdq
        M_fd = ex["M_fd"]
    else:
        forces = Bu + F + G - bias - ca.mtimes(D, dq) - Kq - Vdq
        tau = ca.mtimes(M, ddq) + bias + ca.mtimes(D, dq) + Kq + Vdq - F - G
        M_fd = M
    ct = _contact(cfg, basis, q, dq, X_quad, float(lengths.sum()))
    forces = forces + ct.generalized_force
    tau = tau - ct.generalized_force
    D_ldl, LT, perm = ca.ldl(M_fd)
    ddq_expr = ca.ldl_solve(forces, D_ldl, LT, perm)

    # Tip kinematics and a backbone for plotting (world frame).
    L = float(lengths.sum())
    tip = rod_kinematics(rod, basis, q, dq, [L], with_rates=False)[0]
    tip_world = ca.mtimes(ca.DM(g_r), tip.g)
    per_section = 8
    X_backbone = np.unique(
        np.concatenate(
            [
                s + ell * np.linspace(0, 1, per_section + 1)
                for s, ell in zip(starts, lengths, strict=True)
            ]
        )
    )
    bb = rod_poses(rod, basis, q, X_backbone)
    backbone = ca.horzcat(*[ca.mtimes(ca.DM(R_r), g[0:3, 3]) + ca.DM(p_r) for g in bb])

    elastic = 0.5 * ca.dot(q, Kq)
    total = kinetic + elastic + U_gravity + U_load + ct.potential

    def fn(name: str, ins: list[Any], in_names: list[str], outs: list[Any], out_names: list[str]):
        return CheckedFunction(ca.Function(name, ins, outs, in_names, out_names))

    functions = {
        "M": fn("M", [q], ["q"], [M], ["M"]),
        "C": fn("C", [q, dq], ["q", "dq"], [ex["C_bar"]], ["C"]),
        "C_bar": fn("C_bar", [q, dq], ["q", "dq"], [ex["C_bar"]], ["C"]),
        "C_paper": fn("C_paper", [q, dq], ["q", "dq"], [ex["C_paper"]], ["C"]),
        "bias": fn("bias", [q, dq], ["q", "dq"], [bias], ["Cdq"]),
        "N": fn("N", [q], ["q"], [N], ["N"]),
        "G": fn("G", [q], ["q"], [G], ["G"]),
        "D": fn("D", [q, dq], ["q", "dq"], [D], ["D"]),
        "K": fn("K", [], [], [ca.DM(K)], ["K"]),
        "V": fn("V", [], [], [ca.DM(V)], ["V"]),
        "F": fn("F", [q], ["q"], [F], ["F"]),
        "B": fn("B", [q], ["q"], [B], ["B"]),
        "fd": fn("fd", [q, dq, u], ["q", "dq", "u"], [ddq_expr], ["ddq"]),
        "id": fn("id", [q, dq, ddq], ["q", "dq", "ddq"], [tau], ["tau"]),
        "energy": fn(
            "energy",
            [q, dq],
            ["q", "dq"],
            [total, kinetic, elastic, U_gravity, U_load, ct.potential],
            ["total", "kinetic", "elastic", "gravity", "load", "contact"],
        ),
        "contact": fn("contact", [q, dq], ["q", "dq"], [ct.generalized_force], ["Q_c"]),
        "contact_state": fn(
            "contact_state",
            [q, dq],
            ["q", "dq"],
            [ct.penetration, ct.normal_force, ct.normal_force_W, ct.force_W],
            ["penetration", "normal_force", "normal_force_W", "force_W"],
        ),
        "tip_pose": fn("tip_pose", [q], ["q"], [tip_world], ["g_WT"]),
        "tip_jacobian": fn("tip_jacobian", [q], ["q"], [tip.J], ["J"]),
        "backbone": fn("backbone", [q], ["q"], [backbone], ["p_W"]),
    }
    return PCSModel(
        config=cfg,
        basis=basis,
        n=n,
        n_u=n_u,
        q=q,
        dq=dq,
        u=u,
        matrices=mats,
        K_matrix=K,
        V_matrix=V,
        theta_names=theta_names,
        theta_nominal=theta_nominal,
        _functions=functions,
        _points=points,
        _weights=w_quad,
        _expr={
            "M": M,
            "bias": bias,
            "G": G,
            "F": F,
            "B": B,
            "D": D,
            "ddq": ddq,
            "recursion": ex.get("recursion"),
        },
    )
