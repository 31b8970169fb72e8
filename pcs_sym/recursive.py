"""Recursive PCS dynamics: per-section SX kernels and the recursions that chain them.

The same equations as the direct assembly of :mod:`pcs_sym.dynamics` (which stays the
reference), organised like rigid-body algorithms (Featherstone 2008, ch. 5–6) so that the
work per quadrature point is a few 6 × 6 products instead of products of 6 × n
Jacobians. For a point p of section l at local abscissa s, with P_p = Ad_{h_p⁻¹},
h_p = exp(s ξ̂_l), S_p = s T(s ξ_l) B_l (Renda et al. 2018, eq. 20):

    η_p = P_p η_{l−1} + S_p q̇_l,
    η̇_p = P_p η̇_{l−1} − ad_{S_p q̇_l} P_p η_{l−1} + S_p q̈_l + Ṡ_p q̇_l,

η_{l−1} being the twist at the end E_{l−1} of the previous section. A generalized force
Σ_p J_pᵀ f_p is one backward pass (RNEA):

    τ_l = Σ_{p∈l} S_pᵀ f_p + S_Eᵀ W_l,    W_{l−1} = Σ_{p∈l} P_pᵀ f_p + P_Eᵀ W_l.

A matrix Σ_p J_pᵀ (X_p J_p + Y_p J̇_p) — M: X = w 𝕄_a, Y = 0 (CRBA); C̄: X = w(ad*_η 𝕄_a
+ 𝕄_a ad_η), Y = w 𝕄_a; C₁+C₂: X = w ad*_η 𝕄_a, Y = w 𝕄_a; D: X = w 𝒟(η), Y = 0 — is
assembled from composites carried by the section ends,

    X^c_{l−1} = Σ_b P_bᵀ (X_b − Y_b ad_{Δη_b}) P_b,    Y^c_{l−1} = Σ_b P_bᵀ Y_b P_b,

b running over the points of section l and its end E_l (which carries X^c_l, Y^c_l):
the diagonal block is Σ_b S_bᵀ (X_b S_b + Y_b Ṡ_b); the blocks above it come from the
force matrix W_l = Σ_b P_bᵀ (X_b S_b + Y_b Ṡ_b) moved towards the base (W ← P_Eᵀ W, block
(a, l) = S_{E_a}ᵀ W), those left of it from the row matrices V_l = Σ_b S_bᵀ (X_b − Y_b
ad_{Δη_b}) P_b, U_l = Σ_b S_bᵀ Y_b P_b moved the same way (V ← (V − U ad_{Δη_E}) P_E,
U ← U P_E; block (l, a) = V S_{E_a} + U Ṡ_{E_a}).

Everything that happens inside a section is an SX kernel (:class:`SectionKernels`)
whose inputs include the section's length and parameters, so one kernel serves every
section; :class:`Recursion` chains the kernels. Called with SX arguments the kernels
are inlined (the model's flat SX Functions); called with MX arguments they stay calls,
so generated C code holds each kernel once, whatever the number of sections.
"""

from __future__ import annotations

from functools import cached_property, lru_cache
from typing import Any

import casadi as ca
import numpy as np

from . import lie
from .kinematics import (
    LocalPoint,
    SectionPowers,
    StrainBasis,
    point_from_powers,
    quadrature_rule,
    section_points,
    section_powers,
)

__all__ = [
    "SectionKernels",
    "Recursion",
    "section_kernels",
    "safe_norm",
    "symmetric_congruence",
]


def safe_norm(v: Any) -> Any:
    """‖v‖ with derivative 0 (not NaN) at v = 0, as d(‖v‖ v)/dv is there."""
    t = ca.dot(v, v)
    positive = t > 0
    return ca.if_else(positive, ca.sqrt(ca.if_else(positive, t, 1.0)), 0.0)


def symmetric_congruence(A: Any, X: Any) -> Any:
    """Aᵀ X A for symmetric X, forming only the upper triangle (the lower is its mirror)."""
    XA = ca.mtimes(X, A)
    m = A.shape[1]
    out = ca.SX(m, m)
    for i in range(m):
        for j in range(i, m):
            out[i, j] = ca.dot(A[:, i], XA[:, j])
            if j != i:
                out[j, i] = out[i, j]
    return out


def _adinv_twist(R: Any, t: Any, eta: Any) -> Any:
    """Ad_{h⁻¹} η = (Rᵀ ω, Rᵀ (v − t × ω)) for h = (R, t)."""
    w = eta[0:3]
    return ca.vertcat(ca.mtimes(R.T, w), ca.mtimes(R.T, eta[3:6] - ca.cross(t, w)))


def _adinv_T_wrench(R: Any, t: Any, f: Any) -> Any:
    """Ad_{h⁻¹}ᵀ (m, f) = (R m + t × R f, R f): a wrench moved from the point to the start."""
    Rf = ca.mtimes(R, f[3:6])
    return ca.vertcat(ca.mtimes(R, f[0:3]) + ca.cross(t, Rf), Rf)


def _point_state(lp: LocalPoint, eta0: Any, eta_dot0: Any, ddq_i: Any) -> tuple[Any, Any]:
    """η and η̇ of a point from the twist and acceleration at its section start."""
    moved = _adinv_twist(lp.R, lp.t, eta0)
    eta = moved + lp.d_eta
    eta_dot = (
        _adinv_twist(lp.R, lp.t, eta_dot0)
        - ca.mtimes(lie.ad(lp.d_eta), moved)
        + lp.Sdot_dq
        + ca.mtimes(lp.S, ddq_i)
    )
    return eta, eta_dot


def _drag_diagonal(eta: Any, drag: Any) -> Any:
    """𝒟(η) = (0, 0, 0, c_ax |v_x|, c ‖v⊥‖, c ‖v⊥‖), drag = (c, c_ax) per unit length."""
    v = eta[3:6]
    vn = safe_norm(v[1:3])
    return ca.vertcat(0, 0, 0, drag[1] * safe_norm(v[0]), drag[0] * vn, drag[0] * vn)


def _composite_terms(lp: LocalPoint, X: Any, Y: Any) -> tuple[Any, Any, Any, Any, Any, Any]:
    """One body's share of (diag, W, V, U, X^c, Y^c) (module docstring); Y may be None."""
    P = lp.Ad_inv
    XS = ca.mtimes(X, lp.S)
    Xt = X
    U = Yc = None
    if Y is not None:
        XS = XS + ca.mtimes(Y, lp.S_dot)
        Xt = X - ca.mtimes(Y, lie.ad(lp.d_eta))
        YP = ca.mtimes(Y, P)
        U = ca.mtimes(lp.S.T, YP)
        Yc = ca.mtimes(P.T, YP)
    XtP = ca.mtimes(Xt, P)
    return (
        ca.mtimes(lp.S.T, XS),
        ca.mtimes(P.T, XS),
        ca.mtimes(lp.S.T, XtP),
        U,
        ca.mtimes(P.T, XtP),
        Yc,
    )


#: Section Functions expanded into one SX kernel under ``granularity="hybrid"``: the ones
#: on the forward-dynamics path (faster in C); the Coriolis matrix stays point-level.
_EXPANDED_IN_HYBRID = frozenset(
    {"pcs_rnea", "pcs_dynamics", "pcs_mass", "pcs_gravity", "pcs_drag", "pcs_regressor"}
)


def _split4(P: Any, m: int) -> list[Any]:
    """The four 6 × m blocks of a 6 × 4m matrix."""
    return [P[:, j * m : (j + 1) * m] for j in range(4)]


class SectionKernels:
    """The kernels of one strain basis and quadrature rule, shared by every section.

    Point-level SX kernels do the work of one quadrature point; section-level Functions
    (MX) call them over the section's points (``map`` with summed outputs) and take the
    section's length ``ell`` and parameters as inputs, so one set serves every section and
    generated code holds each point kernel once. Section level:

    - ``rnea(q, dq, ddq, eta0, eta_dot0, a0, ell, inertia, weight, drag)`` → local
      generalized force ``tau`` = Σ S_pᵀ f_p, wrench ``W`` = Σ P_pᵀ f_p at the start, the
      end state (``eta_E``, ``eta_dot_E``, ``a_E`` = R_Eᵀ a0), the end pose (``R_E``,
      ``t_E``) and ``S_E``, ``kinetic``, ``U_gravity`` (−Σ w w_g t_p · a0) and ``weight_sum``
      (Σ w w_g), with f_p = w (𝕄 η̇ + ad*_η 𝕄 η + 𝒟(η) η − w_g (0, R_pᵀ a0));
    - ``dynamics``: ``rnea`` plus the points' (diag, Wm, Xc) of M (one kinematics pass);
    - ``mass(q, ell, inertia)`` → the points' (diag, W, Xc) of M and the end data;
    - ``drag(q, dq, eta0, ell, drag)`` → as ``mass`` for D, plus ``eta_E``;
    - ``coriolis(q, dq, eta0, ell, inertia, skew)`` → the points' (diag, W, V, U, Xc, Yc)
      of C̄ (``skew`` = 1) or C₁+C₂ (``skew`` = 0) and the end data;

    and the SX kernels ``mass_end(R_E, t_E, S_E, Xc)``, ``coriolis_end``, ``rows_back``,
    ``force_back(cols)`` (Sᵀ W, Pᵀ W for a 6 × cols W) and ``point(q, s)`` → (R, t, S).
    """

    def __init__(
        self, B: np.ndarray, quadrature: str, points: int, granularity: str = "point"
    ) -> None:
        if granularity not in ("point", "section", "hybrid"):
            raise ValueError(
                f"granularity: expected 'point', 'section' or 'hybrid', got {granularity!r}"
            )
        self.granularity = granularity
        self.B = np.asarray(B, dtype=float)
        self.m = self.B.shape[1]
        self.nodes, self.weights = quadrature_rule(quadrature, points)
        self.P = len(self.nodes)
        self.opts = {"cse": True}
        self._force_back: dict[int, ca.Function] = {}
        self._pre: dict[str, ca.Function] = {}
        self._kin: dict[str, ca.Function] = {}

    # ---------------------------------------------------------------- point level (SX)

    def _powers_symbols(self, level: str) -> tuple[list[Any], list[str], SectionPowers]:
        """Symbols of a SectionPowers (the inputs of a point kernel) at a rate ``level``."""
        m = self.m
        sym = ca.SX.sym
        k, e = sym("k", 3), sym("e", 3)
        K, K2, Ke, K2e = sym("K", 3, 3), sym("K2", 3, 3), sym("Ke", 3), sym("K2e", 3)
        P = sym("P", 6, 4 * m)
        pw = SectionPowers(B=ca.DM(self.B), k=k, e=e, K=K, K2=K2, Ke=Ke, K2e=K2e, P=_split4(P, m))
        ins, names = [k, e, K, K2, Ke, K2e, P], ["k", "e", "K", "K2", "Ke", "K2e", "P"]
        if level in ("rates", "full"):
            dxi, v, w = sym("dxi", 6), sym("v", 6, 4), sym("w", 6, 4)
            pw.dxi, pw.kdot = dxi, dxi[0:3]
            pw.v = [v[:, j] for j in range(4)]
            pw.w = [w[:, j] for j in range(4)]
            ins += [dxi, v, w]
            names += ["dxi", "v", "w"]
        if level == "full":
            dP = sym("dP", 6, 4 * m)
            pw.dP = _split4(dP, m)
            ins.append(dP)
            names.append("dP")
        return ins, names, pw

    def pre(self, level: str) -> ca.Function:
        """(q, dq) → the section's :class:`SectionPowers` (``level``: pose, rates, full)."""
        if level not in self._pre:
            q, dq, _ = self._sym()
            pw = section_powers(self.B, q, dq, rates=level != "pose", S_dot=level == "full")
            _, names, _ = self._powers_symbols(level)
            outs = [pw.k, pw.e, pw.K, pw.K2, pw.Ke, pw.K2e, ca.horzcat(*pw.P)]
            if level != "pose":
                outs += [pw.dxi, ca.horzcat(*(pw.v or [])), ca.horzcat(*(pw.w or []))]
            if level == "full":
                outs.append(ca.horzcat(*(pw.dP or [])))
            self._pre[level] = ca.Function(
                f"pcs_pre_{level}", [q, dq], outs, ["q", "dq"], names, self.opts
            )
        return self._pre[level]

    def kin(self, level: str) -> ca.Function:
        """Powers and s → (R, t, S[, d_eta, Sdot_dq[, S_dot]]) at one point."""
        if level not in self._kin:
            ins, names, pw = self._powers_symbols(level)
            s = ca.SX.sym("s")
            lp = point_from_powers(pw, s, pw.k, pw.kdot)
            outs, out_names = [lp.R, lp.t, lp.S], ["R", "t", "S"]
            if level != "pose":
                outs += [lp.d_eta, lp.Sdot_dq]
                out_names += ["d_eta", "Sdot_dq"]
            if level == "full":
                outs.append(lp.S_dot)
                out_names.append("S_dot")
            self._kin[level] = ca.Function(
                f"pcs_kin_{level}", [*ins, s], outs, [*names, "s"], out_names, self.opts
            )
        return self._kin[level]

    def _point_symbols(self, level: str) -> tuple[list[Any], list[str], LocalPoint]:
        m = self.m
        sym = ca.SX.sym
        R, t, S = sym("R", 3, 3), sym("t", 3), sym("S", 6, m)
        lp = LocalPoint(s=0, R=R, t=t, S=S)
        ins, names = [R, t, S], ["R", "t", "S"]
        if level != "pose":
            lp.d_eta, lp.Sdot_dq = sym("d_eta", 6), sym("Sdot_dq", 6)
            ins += [lp.d_eta, lp.Sdot_dq]
            names += ["d_eta", "Sdot_dq"]
        if level == "full":
            lp.S_dot = sym("S_dot", 6, m)
            ins.append(lp.S_dot)
            names.append("S_dot")
        return ins, names, lp

    @cached_property
    def point_state(self) -> ca.Function:
        """A point's (η, η̇) from its kinematics and the state at the section start."""
        ins, names, lp = self._point_symbols("rates")
        eta0, eta_dot0, ddq = (
            ca.SX.sym("eta0", 6),
            ca.SX.sym("eta_dot0", 6),
            ca.SX.sym("ddq", self.m),
        )
        eta, eta_dot = _point_state(lp, eta0, eta_dot0, ddq)
        return ca.Function(
            "pcs_point_state",
            [*ins, eta0, eta_dot0, ddq],
            [eta, eta_dot],
            [*names, "eta0", "eta_dot0", "ddq"],
            ["eta", "eta_dot"],
            self.opts,
        )

    @cached_property
    def point_rnea(self) -> ca.Function:
        """One quadrature point's (Sᵀ f, Pᵀ f, kinetic, U_gravity, w w_g)."""
        ins, names, lp = self._point_symbols("rates")
        sym = ca.SX.sym
        eta0, eta_dot0, ddq, a0 = (
            sym("eta0", 6),
            sym("eta_dot0", 6),
            sym("ddq", self.m),
            sym("a0", 3),
        )
        w, inertia, weight, drag = sym("w"), sym("inertia", 6), sym("weight"), sym("drag", 2)
        Mp = ca.diag(inertia)
        eta, eta_dot = _point_state(lp, eta0, eta_dot0, ddq)
        Meta = ca.mtimes(Mp, eta)
        f = w * (ca.mtimes(Mp, eta_dot) + ca.mtimes(lie.coad(eta), Meta))
        f = f - (w * weight) * ca.vertcat(0, 0, 0, ca.mtimes(lp.R.T, a0))
        f = f + w * _drag_diagonal(eta, drag) * eta
        outs = [ca.mtimes(lp.S.T, f), _adinv_T_wrench(lp.R, lp.t, f)]
        outs += [0.5 * w * ca.dot(eta, Meta), -w * weight * ca.dot(lp.t, a0), w * weight]
        return ca.Function(
            "pcs_point_rnea",
            [*ins, eta0, eta_dot0, ddq, a0, w, inertia, weight, drag],
            outs,
            [*names, "eta0", "eta_dot0", "ddq", "a0", "w", "inertia", "weight", "drag"],
            ["tau", "W", "kinetic", "U_gravity", "weight_sum"],
            self.opts,
        )

    def _symmetric_point(
        self, name: str, level: str, X_of: Any, extra: dict[str, Any]
    ) -> ca.Function:
        ins, names, lp = self._point_symbols(level)
        w = ca.SX.sym("w")
        X = X_of(lp, w, *extra.values())
        outs = [symmetric_congruence(lp.S, X), ca.mtimes(lp.Ad_inv.T, ca.mtimes(X, lp.S))]
        outs.append(symmetric_congruence(lp.Ad_inv, X))
        return ca.Function(
            name,
            [*ins, w, *extra.values()],
            outs,
            [*names, "w", *extra],
            ["diag", "W", "Xc"],
            self.opts,
        )

    @cached_property
    def point_mass(self) -> ca.Function:
        return self._symmetric_point(
            "pcs_point_mass",
            "pose",
            lambda lp, w, i: w * ca.diag(i),
            {"inertia": ca.SX.sym("inertia", 6)},
        )

    @cached_property
    def point_drag(self) -> ca.Function:
        def X_of(lp: LocalPoint, w: Any, eta0: Any, drag: Any) -> Any:
            eta = _adinv_twist(lp.R, lp.t, eta0) + lp.d_eta
            return w * ca.diag(_drag_diagonal(eta, drag))

        return self._symmetric_point(
            "pcs_point_drag",
            "rates",
            X_of,
            {"eta0": ca.SX.sym("eta0", 6), "drag": ca.SX.sym("drag", 2)},
        )

    @cached_property
    def point_coriolis(self) -> ca.Function:
        ins, names, lp = self._point_symbols("full")
        sym = ca.SX.sym
        eta0, w, inertia, skew = sym("eta0", 6), sym("w"), sym("inertia", 6), sym("skew")
        Mp = ca.diag(inertia)
        eta = _adinv_twist(lp.R, lp.t, eta0) + lp.d_eta
        X = w * (ca.mtimes(lie.coad(eta), Mp) + skew * ca.mtimes(Mp, lie.ad(eta)))
        return ca.Function(
            "pcs_point_coriolis",
            [*ins, eta0, w, inertia, skew],
            list(_composite_terms(lp, X, w * Mp)),
            [*names, "eta0", "w", "inertia", "skew"],
            ["diag", "W", "V", "U", "Xc", "Yc"],
            self.opts,
        )

    # ---------------------------------------------------------------- section level (MX)

    def _sym(self) -> tuple[Any, Any, Any]:
        m = self.m
        return ca.SX.sym("q", m), ca.SX.sym("dq", m), ca.SX.sym("ell")

    def _section_kinematics(self, q: Any, dq: Any, ell: Any, level: str) -> tuple[Any, Any]:
        """Kinematics of the quadrature points (concatenated) and of the end, MX."""
        powers = self.pre(level)(q, dq)
        P = self.P
        s = ell * ca.DM(np.append(self.nodes, 1.0)).T
        kin = self.kin(level).map(P + 1, "serial")
        outs = kin(*powers, s)
        outs = outs if isinstance(outs, (list, tuple)) else [outs]
        quad, end = [], []
        for o in outs:
            width = o.shape[1] // (P + 1)
            quad.append(o[:, : P * width])
            end.append(o[:, P * width :])
        return quad, end

    def _reduced(self, f: ca.Function, n_out: int) -> ca.Function:
        return f.map(f"{f.name()}_sum", "serial", self.P, [], list(range(n_out)))

    def _finish(
        self, name: str, ins: list[Any], outs: list[Any], in_names: list[str], out_names: list[str]
    ) -> ca.Function:
        """A section Function: MX calling point kernels, or (``section``) expanded to SX."""
        f = ca.Function(name, ins, outs, in_names, out_names)
        if self.granularity == "section" or (
            self.granularity == "hybrid" and name in _EXPANDED_IN_HYBRID
        ):
            f = f.expand(name, self.opts)
        return f

    def _mx(self) -> tuple[Any, ...]:
        m = self.m
        sym = ca.MX.sym
        return sym("q", m), sym("dq", m), sym("ell")

    @cached_property
    def rnea(self) -> ca.Function:
        return self._rnea(with_mass=False)

    @cached_property
    def dynamics(self) -> ca.Function:
        """``rnea`` and ``mass`` in one section Function (one kinematics pass)."""
        return self._rnea(with_mass=True)

    def _rnea(self, *, with_mass: bool) -> ca.Function:
        q, dq, ell = self._mx()
        sym = ca.MX.sym
        ddq = sym("ddq", self.m)
        eta0, eta_dot0, a0 = sym("eta0", 6), sym("eta_dot0", 6), sym("a0", 3)
        inertia, weight, drag = sym("inertia", 6), sym("weight"), sym("drag", 2)
        quad, end = self._section_kinematics(q, dq, ell, "rates")
        w = ell * ca.DM(self.weights).T
        tau, W, kinetic, U_gravity, weight_sum = self._reduced(self.point_rnea, 5)(
            *quad, eta0, eta_dot0, ddq, a0, w, inertia, weight, drag
        )
        eta_E, eta_dot_E = self.point_state(*end, eta0, eta_dot0, ddq)
        R_E, t_E, S_E = end[0], end[1], end[2]
        outs = [tau, W, eta_E, eta_dot_E, ca.mtimes(R_E.T, a0), R_E, t_E, S_E]
        outs += [kinetic, U_gravity, weight_sum]
        out_names = ["tau", "W", "eta_E", "eta_dot_E", "a_E", "R_E", "t_E", "S_E"]
        out_names += ["kinetic", "U_gravity", "weight_sum"]
        if with_mass:
            outs += list(self._reduced(self.point_mass, 3)(*quad[:3], w, inertia))
            out_names += ["diag", "Wm", "Xc"]
        return self._finish(
            "pcs_dynamics" if with_mass else "pcs_rnea",
            [q, dq, ddq, eta0, eta_dot0, a0, ell, inertia, weight, drag],
            outs,
            ["q", "dq", "ddq", "eta0", "eta_dot0", "a0", "ell", "inertia", "weight", "drag"],
            out_names,
        )

    @cached_property
    def point_gravity(self) -> ca.Function:
        """One quadrature point's (Sᵀ f, Pᵀ f) of its weight f = w w_g (0, Rᵀ a0)."""
        ins, names, lp = self._point_symbols("pose")
        a0, w, weight = ca.SX.sym("a0", 3), ca.SX.sym("w"), ca.SX.sym("weight")
        f = (w * weight) * ca.vertcat(0, 0, 0, ca.mtimes(lp.R.T, a0))
        return ca.Function(
            "pcs_point_gravity",
            [*ins, a0, w, weight],
            [ca.mtimes(lp.S.T, f), _adinv_T_wrench(lp.R, lp.t, f)],
            [*names, "a0", "w", "weight"],
            ["G", "W"],
            self.opts,
        )

    @cached_property
    def gravity(self) -> ca.Function:
        """(q, a0, ell, weight) → the section's Σ Sᵀ f, Σ Pᵀ f of its weight, end data."""
        q, dq, ell = self._mx()
        a0, weight = ca.MX.sym("a0", 3), ca.MX.sym("weight")
        quad, end = self._section_kinematics(q, ca.MX(self.m, 1), ell, "pose")
        w = ell * ca.DM(self.weights).T
        G, W = self._reduced(self.point_gravity, 2)(*quad, a0, w, weight)
        R_E, t_E, S_E = end
        return self._finish(
            "pcs_gravity",
            [q, a0, ell, weight],
            [G, W, ca.mtimes(R_E.T, a0), R_E, t_E, S_E],
            ["q", "a0", "ell", "weight"],
            ["G", "W", "a_E", "R_E", "t_E", "S_E"],
        )

    @cached_property
    def mass(self) -> ca.Function:
        q, dq, ell = self._mx()
        inertia = ca.MX.sym("inertia", 6)
        quad, end = self._section_kinematics(q, ca.MX(self.m, 1), ell, "pose")
        w = ell * ca.DM(self.weights).T
        diag, W, Xc = self._reduced(self.point_mass, 3)(*quad, w, inertia)
        return self._finish(
            "pcs_mass",
            [q, ell, inertia],
            [diag, W, Xc, *end],
            ["q", "ell", "inertia"],
            ["diag", "W", "Xc", "R_E", "t_E", "S_E"],
        )

    @cached_property
    def drag(self) -> ca.Function:
        q, dq, ell = self._mx()
        eta0, drag = ca.MX.sym("eta0", 6), ca.MX.sym("drag", 2)
        quad, end = self._section_kinematics(q, dq, ell, "rates")
        w = ell * ca.DM(self.weights).T
        diag, W, Xc = self._reduced(self.point_drag, 3)(*quad, w, eta0, drag)
        eta_E, _ = self.point_state(*end, eta0, ca.MX(6, 1), ca.MX(self.m, 1))
        return self._finish(
            "pcs_drag",
            [q, dq, eta0, ell, drag],
            [diag, W, Xc, end[0], end[1], end[2], eta_E],
            ["q", "dq", "eta0", "ell", "drag"],
            ["diag", "W", "Xc", "R_E", "t_E", "S_E", "eta_E"],
        )

    @cached_property
    def coriolis(self) -> ca.Function:
        q, dq, ell = self._mx()
        sym = ca.MX.sym
        eta0, inertia, skew = sym("eta0", 6), sym("inertia", 6), sym("skew")
        quad, end = self._section_kinematics(q, dq, ell, "full")
        w = ell * ca.DM(self.weights).T
        sums = self._reduced(self.point_coriolis, 6)(*quad, eta0, w, inertia, skew)
        eta_E, _ = self.point_state(*end[:5], eta0, ca.MX(6, 1), ca.MX(self.m, 1))
        R_E, t_E, S_E, d_eta_E, _, Sdot_E = end
        return self._finish(
            "pcs_coriolis",
            [q, dq, eta0, ell, inertia, skew],
            [*sums, R_E, t_E, S_E, Sdot_E, d_eta_E, eta_E],
            ["q", "dq", "eta0", "ell", "inertia", "skew"],
            ["diag", "W", "V", "U", "Xc", "Yc", "R_E", "t_E", "S_E", "Sdot_E", "deta_E"]
            + ["eta_E"],
        )

    @cached_property
    def point_regressor(self) -> ca.Function:
        """One point's wrench columns ∂f/∂Θ: inertia (6), weight, C_d, C_ax → (Sᵀ F, Pᵀ F)."""
        ins, names, lp = self._point_symbols("rates")
        sym = ca.SX.sym
        eta0, eta_dot0, ddq, a0 = (
            sym("eta0", 6),
            sym("eta_dot0", 6),
            sym("ddq", self.m),
            sym("a0", 3),
        )
        w, drag_scale = sym("w"), sym("drag_scale", 2)
        eta, eta_dot = _point_state(lp, eta0, eta_dot0, ddq)
        coad = lie.coad(eta)
        cols = []
        for c in range(6):  # ∂/∂θ_c of w (𝕄 η̇ + ad*_η 𝕄 η), 𝕄 = diag(θ)
            e_c = ca.DM.eye(6)[:, c]
            cols.append(w * (e_c * eta_dot[c] + eta[c] * ca.mtimes(coad, e_c)))
        cols.append(-w * ca.vertcat(0, 0, 0, ca.mtimes(lp.R.T, a0)))  # −G per unit weight
        v = eta[3:6]
        vn = safe_norm(v[1:3])
        cols.append(w * drag_scale[0] * vn * ca.vertcat(0, 0, 0, 0, v[1], v[2]))
        cols.append(w * drag_scale[1] * ca.vertcat(0, 0, 0, safe_norm(v[0]) * v[0], 0, 0))
        F = ca.horzcat(*cols)
        moved = ca.horzcat(*[_adinv_T_wrench(lp.R, lp.t, F[:, j]) for j in range(F.shape[1])])
        return ca.Function(
            "pcs_point_regressor",
            [*ins, eta0, eta_dot0, ddq, a0, w, drag_scale],
            [ca.mtimes(lp.S.T, F), moved],
            [*names, "eta0", "eta_dot0", "ddq", "a0", "w", "drag_scale"],
            ["SF", "PF"],
            self.opts,
        )

    @cached_property
    def regressor(self) -> ca.Function:
        """The section's Σ Sᵀ F, Σ Pᵀ F of :attr:`point_regressor` and its end state."""
        q, dq, ell = self._mx()
        sym = ca.MX.sym
        ddq = sym("ddq", self.m)
        eta0, eta_dot0, a0, drag_scale = (
            sym("eta0", 6),
            sym("eta_dot0", 6),
            sym("a0", 3),
            sym("drag_scale", 2),
        )
        quad, end = self._section_kinematics(q, dq, ell, "rates")
        w = ell * ca.DM(self.weights).T
        SF, PF = self._reduced(self.point_regressor, 2)(
            *quad, eta0, eta_dot0, ddq, a0, w, drag_scale
        )
        eta_E, eta_dot_E = self.point_state(*end, eta0, eta_dot0, ddq)
        R_E, t_E, S_E = end[0], end[1], end[2]
        return self._finish(
            "pcs_regressor",
            [q, dq, ddq, eta0, eta_dot0, a0, ell, drag_scale],
            [SF, PF, eta_E, eta_dot_E, ca.mtimes(R_E.T, a0), R_E, t_E, S_E],
            ["q", "dq", "ddq", "eta0", "eta_dot0", "a0", "ell", "drag_scale"],
            ["SF", "PF", "eta_E", "eta_dot_E", "a_E", "R_E", "t_E", "S_E"],
        )

    # ---------------------------------------------------------------- end bodies (SX)

    @cached_property
    def mass_end(self) -> ca.Function:
        R, t, S = ca.SX.sym("R_E", 3, 3), ca.SX.sym("t_E", 3), ca.SX.sym("S_E", 6, self.m)
        Xc = ca.SX.sym("Xc", 6, 6)
        lp = LocalPoint(s=0, R=R, t=t, S=S)
        P = lp.Ad_inv
        outs = [symmetric_congruence(S, Xc), ca.mtimes(P.T, ca.mtimes(Xc, S))]
        outs.append(symmetric_congruence(P, Xc))
        return ca.Function(
            "pcs_mass_end",
            [R, t, S, Xc],
            outs,
            ["R_E", "t_E", "S_E", "Xc"],
            ["diag", "W", "Xc_start"],
            self.opts,
        )

    def _end_symbols(self) -> tuple[list[Any], LocalPoint]:
        m = self.m
        R, t = ca.SX.sym("R_E", 3, 3), ca.SX.sym("t_E", 3)
        S, Sd, de = ca.SX.sym("S_E", 6, m), ca.SX.sym("Sdot_E", 6, m), ca.SX.sym("deta_E", 6)
        return [R, t, S, Sd, de], LocalPoint(s=0, R=R, t=t, S=S, d_eta=de, S_dot=Sd)

    @cached_property
    def coriolis_end(self) -> ca.Function:
        ins, lp = self._end_symbols()
        Xc, Yc = ca.SX.sym("Xc", 6, 6), ca.SX.sym("Yc", 6, 6)
        return ca.Function(
            "pcs_coriolis_end",
            [*ins, Xc, Yc],
            list(_composite_terms(lp, Xc, Yc)),
            ["R_E", "t_E", "S_E", "Sdot_E", "deta_E", "Xc", "Yc"],
            ["diag", "W", "V", "U", "Xc_start", "Yc_start"],
            self.opts,
        )

    @cached_property
    def rows_back(self) -> ca.Function:
        ins, lp = self._end_symbols()
        m = self.m
        V, U = ca.SX.sym("V", m, 6), ca.SX.sym("U", m, 6)
        block = ca.mtimes(V, lp.S) + ca.mtimes(U, lp.S_dot)
        P = lp.Ad_inv
        V_next = ca.mtimes(V - ca.mtimes(U, lie.ad(lp.d_eta)), P)
        return ca.Function(
            "pcs_rows_back",
            [*ins, V, U],
            [block, V_next, ca.mtimes(U, P)],
            ["R_E", "t_E", "S_E", "Sdot_E", "deta_E", "V", "U"],
            ["block", "V_next", "U_next"],
            self.opts,
        )

    def force_back(self, cols: int) -> ca.Function:
        """(R, t, S, W) → (Sᵀ W, Pᵀ W) for a 6 × ``cols`` force matrix W."""
        if cols not in self._force_back:
            self._force_back[cols] = self._make_force(cols)
        return self._force_back[cols]

    def _make_force(self, cols: int) -> ca.Function:
        R, t = ca.SX.sym("R", 3, 3), ca.SX.sym("t", 3)
        S, W = ca.SX.sym("S", 6, self.m), ca.SX.sym("W", 6, cols)
        moved = ca.horzcat(*[_adinv_T_wrench(R, t, W[:, j]) for j in range(cols)])
        return ca.Function(
            f"pcs_force_back{cols}",
            [R, t, S, W],
            [ca.mtimes(S.T, W), moved],
            ["R", "t", "S", "W"],
            ["SW", "PW"],
            self.opts,
        )

    @cached_property
    def point(self) -> ca.Function:
        q, dq, _ = self._sym()
        s = ca.SX.sym("s")
        (lp,) = section_points(self.B, q, dq, [s], rates=False)
        return ca.Function(
            "pcs_point", [q, s], [lp.R, lp.t, lp.S], ["q", "s"], ["R", "t", "S"], self.opts
        )

    def all(self) -> list[ca.Function]:
        """Every kernel (for code generation)."""
        out = [self.rnea, self.dynamics, self.gravity, self.mass, self.mass_end, self.drag]
        out.append(self.coriolis)
        out += [self.coriolis_end, self.rows_back, self.point, self.force_back(1)]
        return [*out, self.force_back(self.m)]


@lru_cache(maxsize=32)
def _kernels(
    modes: tuple[int, ...], quadrature: str, points: int, granularity: str
) -> SectionKernels:
    return SectionKernels(np.eye(6)[:, list(modes)], quadrature, points, granularity)


def section_kernels(
    B: np.ndarray, quadrature: str, points: int, granularity: str = "point"
) -> SectionKernels:
    """The (shared, cached) kernels of a strain basis B (columns of I6) and quadrature."""
    modes = tuple(int(np.flatnonzero(B[:, j])[0]) for j in range(B.shape[1]))
    return _kernels(modes, quadrature, points, granularity)


class Recursion:
    """The recursions over the sections of one model, for SX (inlined) or MX (calls).

    Parameters
    ----------
    cfg : RobotConfig
    basis : StrainBasis
    theta : array_like
        The parameter vector Θ (numbers) of :func:`pcs_sym.dynamics.theta_layout`.
    granularity : str
        ``"point"``: section Functions are MX calling point kernels (smallest code);
        ``"section"``: each section Function expanded into one SX kernel (fastest);
        ``"hybrid"``: expanded on the forward-dynamics path, point-level elsewhere.
    """

    def __init__(
        self, cfg: Any, basis: StrainBasis, theta: Any, granularity: str = "point"
    ) -> None:
        rod, env = cfg.rod, cfg.environment
        B0 = basis.B[0]
        if any(not np.array_equal(B, B0) for B in basis.B):
            raise ValueError("strain_modes: the recursion needs the same modes in every section")
        self.cfg, self.basis, self.N, self.n = cfg, basis, rod.sections, basis.n
        self.kernels = section_kernels(B0, rod.quadrature, rod.quadrature_points, granularity)
        theta = np.asarray(theta, dtype=float).ravel()
        per = 19
        self.inertia = [theta[per * i : per * i + 6] for i in range(self.N)]
        self.weight = [float(theta[per * i + 18]) for i in range(self.N)]
        C_d, C_ax = float(theta[per * self.N]), float(theta[per * self.N + 1])
        rho_f = env.fluid_density
        self.drag_on = rho_f > 0
        self.drag = np.array(
            [0.5 * rho_f * 2 * rod.radius * C_d, 0.5 * rho_f * np.pi * 2 * rod.radius * C_ax]
        )
        self.lengths = [float(x) for x in rod.section_lengths]
        starts = np.cumsum(self.lengths) - np.asarray(self.lengths)
        R_r = np.asarray(cfg.base.rotation, dtype=float)
        self.gravity = R_r.T @ np.asarray(env.gravity, dtype=float)
        self.buoyancy = 1.0 - rho_f / rod.density
        self.plain_inertia = np.diag(_cross_inertia(cfg))
        self.added_mass = bool(env.added_mass)
        # loads: (section, local s, body wrench or None, base-frame moment, base-frame force)
        self.loads: list[tuple[int, float, Any, Any, Any]] = []
        ends = np.cumsum(self.lengths)
        for ld in cfg.loads:
            i = _section_index(ld.at, ends)
            m, f = np.asarray(ld.moment, dtype=float), np.asarray(ld.force, dtype=float)
            s = float(ld.at - starts[i])
            if ld.frame == "body":
                self.loads.append((i, s, np.concatenate([m, f]), None, None))
            else:
                if ld.frame == "world":
                    m, f = R_r.T @ m, R_r.T @ f
                self.loads.append((i, s, None, m, f))

    # ------------------------------------------------------------------ helpers

    @staticmethod
    def _zeros(like: Any, rows: int, cols: int = 1) -> Any:
        return (ca.MX if isinstance(like, ca.MX) else ca.SX)(rows, cols)

    def _part(self, v: Any, i: int) -> Any:
        return v[self.basis.slices[i]]

    def _blocks(self, like: Any, blocks: dict[tuple[int, int], Any]) -> Any:
        rows = []
        for a in range(self.N):
            row = []
            for b in range(self.N):
                blk = blocks.get((a, b))
                if blk is None:
                    blk = blocks[(b, a)].T
                row.append(blk)
            rows.append(ca.horzcat(*row))
        return ca.vertcat(*rows)

    # ------------------------------------------------------------------ RNEA

    def rnea(
        self,
        q: Any,
        dq: Any = None,
        ddq: Any = None,
        *,
        gravity: bool = True,
        drag: bool = True,
        loads: bool = True,
    ) -> dict[str, Any]:
        """τ = M q̈ + C q̇ + D q̇ − G − F (the terms switched on), kinetic and potential energy.

        ``dq``/``ddq`` None means zero. Returns ``tau``, ``kinetic``, ``U_gravity``,
        ``U_load``.
        """
        return self._rnea_pass(self.kernels.rnea, q, dq, ddq, gravity, drag, loads)[0]

    def forward_dynamics_terms(self, q: Any, dq: Any) -> tuple[Any, Any]:
        """(M, C q̇ + D q̇ − G − F) from one kernel per section (shared kinematics)."""
        out, local = self._rnea_pass(self.kernels.dynamics, q, dq, None, True, True, True)
        return self._symmetric(q, local, force_key="Wm")[0], out["tau"]

    def _rnea_pass(
        self,
        k: ca.Function,
        q: Any,
        dq: Any,
        ddq: Any,
        gravity: bool,
        drag: bool,
        loads: bool,
    ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        z = self._zeros(q, self.n)
        dq = z if dq is None else dq
        ddq = z if ddq is None else ddq
        zero6 = self._zeros(q, 6)
        eta0, eta_dot0 = zero6, zero6
        a0 = ca.DM(self.gravity) if gravity else ca.DM.zeros(3)
        drag_c = ca.DM(self.drag) if (drag and self.drag_on) else ca.DM.zeros(2)
        height: Any = 0.0
        outs: list[dict[str, Any]] = []
        kinetic: Any = 0.0
        U_gravity: Any = 0.0
        for i in range(self.N):
            o = k.call(
                {
                    "q": self._part(q, i),
                    "dq": self._part(dq, i),
                    "ddq": self._part(ddq, i),
                    "eta0": eta0,
                    "eta_dot0": eta_dot0,
                    "a0": a0,
                    "ell": self.lengths[i],
                    "inertia": ca.DM(self.inertia[i]),
                    "weight": self.weight[i],
                    "drag": drag_c,
                }
            )
            outs.append(o)
            kinetic = kinetic + o["kinetic"]
            if gravity:
                U_gravity = U_gravity + o["U_gravity"] - o["weight_sum"] * height
                height = height + ca.dot(o["t_E"], a0)
            eta0, eta_dot0, a0 = o["eta_E"], o["eta_dot_E"], o["a_E"]
        load_terms, U_load = self._load_terms(q, outs) if loads else ({}, 0.0)
        result = {
            "tau": self._backward(outs, "tau", load_terms),
            "kinetic": kinetic,
            "U_gravity": U_gravity,
            "U_load": U_load,
        }
        return result, outs

    def gravity_force(self, q: Any) -> Any:
        """G(q) = Σ w w_g Jᵀ (0, Rᵀ a): one backward pass over the weights (poses only)."""
        k = self.kernels.gravity
        a0: Any = ca.DM(self.gravity)
        outs = []
        for i in range(self.N):
            o = k.call(
                {"q": self._part(q, i), "a0": a0, "ell": self.lengths[i]}
                | {"weight": self.weight[i]}
            )
            outs.append(o)
            a0 = o["a_E"]
        return self._backward(outs, "G", {})

    def load_force(self, q: Any) -> tuple[Any, Any]:
        """F(q) = Σ J(X̄)ᵀ ℱ of the point loads and their potential −Σ f · p (end poses only)."""
        if not self.loads:
            return self._zeros(q, self.n), 0.0
        point = self.kernels.point
        outs = []
        for i in range(self.N):
            R, t, S = point(self._part(q, i), self.lengths[i])
            outs.append({"R_E": R, "t_E": t, "S_E": S})
        terms, U_load = self._load_terms(q, outs)
        return -self._backward(outs, None, terms), U_load

    def _backward(
        self,
        outs: list[dict[str, Any]],
        tau_key: str | None,
        terms: dict[int, Any],
        cols: int = 1,
    ) -> Any:
        """The backward pass: τ_l = τ_l^loc + S_Eᵀ W_l, W_{l−1} = W_l^loc + P_Eᵀ W_l."""
        back = self.kernels.force_back(cols)
        parts: list[Any] = [None] * self.N
        W: Any = None
        for i in range(self.N - 1, -1, -1):
            o = outs[i]
            tau_i = o[tau_key] if tau_key else self._zeros(o["S_E"], self.kernels.m, cols)
            W_i = o["W"] if tau_key else self._zeros(o["S_E"], 6, cols)
            if W is not None:
                SW, PW = back(o["R_E"], o["t_E"], o["S_E"], W)
                tau_i, W_i = tau_i + SW, W_i + PW
            for SW, PW in terms.get(i, []):
                tau_i, W_i = tau_i - SW, W_i - PW
            parts[i] = tau_i
            W = W_i
        return ca.vertcat(*parts)

    def _load_terms(self, q: Any, outs: list[dict[str, Any]]) -> tuple[dict[int, Any], Any]:
        """Per section, (Sᵀ f, Pᵀ f) of its point loads (body wrenches), and −Σ f · p."""
        terms: dict[int, list[Any]] = {}
        U_load: Any = 0.0
        if not self.loads:
            return terms, U_load
        back = self.kernels.force_back(1)
        # base-frame vectors and their heights, carried from section start to section start
        for i_load, s, body, m_b, f_b in self.loads:
            R, t, S = self.kernels.point(self._part(q, i_load), s)
            if body is not None:
                f = ca.DM(body)
            else:
                m_i, f_i = ca.DM(m_b), ca.DM(f_b)
                height: Any = 0.0
                for i in range(i_load):
                    height = height + ca.dot(outs[i]["t_E"], f_i)
                    m_i = ca.mtimes(outs[i]["R_E"].T, m_i)
                    f_i = ca.mtimes(outs[i]["R_E"].T, f_i)
                U_load = U_load - (height + ca.dot(t, f_i))
                f = ca.vertcat(ca.mtimes(R.T, m_i), ca.mtimes(R.T, f_i))
            terms.setdefault(i_load, []).append(back(R, t, S, f))
        return terms, U_load

    # ------------------------------------------------------------------ matrices

    def _symmetric(
        self, q: Any, local: list[dict[str, Any]], force_key: str = "W"
    ) -> tuple[Any, list[Any]]:
        """M-like symmetric assembly from per-section (diag, W, Xc, R_E, t_E, S_E)."""
        end = self.kernels.mass_end
        back = self.kernels.force_back(self.kernels.m)
        blocks: dict[tuple[int, int], Any] = {}
        forces: list[Any] = [None] * self.N
        Xc: Any = None
        for i in range(self.N - 1, -1, -1):
            o = local[i]
            diag, W, Xc_i = o["diag"], o[force_key], o["Xc"]
            if Xc is not None:
                d2, W2, X2 = end(o["R_E"], o["t_E"], o["S_E"], Xc)
                diag, W, Xc_i = diag + d2, W + W2, Xc_i + X2
            blocks[(i, i)] = diag
            forces[i] = W
            Xc = Xc_i
            for a in range(i - 1, -1, -1):
                e = local[a]
                SW, PW = back(e["R_E"], e["t_E"], e["S_E"], W)
                blocks[(a, i)] = SW
                W = PW
        return self._blocks(q, blocks), forces

    def mass(self, q: Any, inertia: list[Any] | None = None) -> tuple[Any, list[Any]]:
        """M (CRBA) and the force matrices W_l at the section starts (for N)."""
        inertia = self.inertia if inertia is None else inertia
        k = self.kernels.mass
        local = [
            k.call({"q": self._part(q, i), "ell": self.lengths[i], "inertia": ca.DM(inertia[i])})
            for i in range(self.N)
        ]
        return self._symmetric(q, local)

    def drag_matrix(self, q: Any, dq: Any) -> Any:
        """D(q, q̇) = Σ w Jᵀ 𝒟(η) J."""
        if not self.drag_on:
            return self._zeros(q, self.n, self.n)
        k = self.kernels.drag
        eta0 = self._zeros(q, 6)
        local = []
        for i in range(self.N):
            o = k.call(
                {
                    "q": self._part(q, i),
                    "dq": self._part(dq, i),
                    "eta0": eta0,
                    "ell": self.lengths[i],
                    "drag": ca.DM(self.drag),
                }
            )
            local.append(o)
            eta0 = o["eta_E"]
        return self._symmetric(q, local)[0]

    def gravity_matrix(self, q: Any) -> Any:
        """N(q) = (1 − ρ_f/ρ) Σ w Jᵀ 𝕄 Ad⁻¹_g: rows of section l are W_lᵀ Ad⁻¹_{g(L_{l−1})}."""
        inertia = [self.plain_inertia] * self.N if self.added_mass else None
        k = self.kernels.mass
        local = [
            k.call(
                {
                    "q": self._part(q, i),
                    "ell": self.lengths[i],
                    "inertia": ca.DM((inertia or self.inertia)[i]),
                }
            )
            for i in range(self.N)
        ]
        _, forces = self._symmetric(q, local)
        R: Any = ca.DM.eye(3)
        p: Any = ca.DM.zeros(3)
        rows = []
        for i in range(self.N):
            Rt = R.T
            Ad_inv = ca.vertcat(
                ca.horzcat(Rt, ca.DM.zeros(3, 3)), ca.horzcat(-ca.mtimes(Rt, lie.hat3(p)), Rt)
            )
            rows.append(self.buoyancy * ca.mtimes(forces[i].T, Ad_inv))
            p = p + ca.mtimes(R, local[i]["t_E"])
            R = ca.mtimes(R, local[i]["R_E"])
        return ca.vertcat(*rows)

    def regressor(self, q: Any, dq: Any, ddq: Any) -> Any:
        """Y(q, q̇, q̈) = ∂τ/∂Θ (n × (19 N + 2)) in the layout of ``theta_layout``.

        Inertia and weight columns of section l: the section's wrench columns moved towards
        the base; stiffness and viscosity: ℓ_l B_lᵀ diag(B_l q_l) and diag(B_l q̇_l);
        drag: one backward pass over all sections. With Gauss quadrature this is the
        direct assembly's regressor; endpoint rules (``uniform``) attribute a boundary
        node to the section it starts rather than the one it ends (equal Y Θ).
        """
        k = self.kernels.regressor
        m, N = self.kernels.m, self.N
        rod = self.cfg.rod
        rho_f = self.cfg.environment.fluid_density
        scale = ca.DM([rho_f * rod.radius, rho_f * np.pi * rod.radius])
        zero6 = self._zeros(q, 6)
        eta0, eta_dot0, a0 = zero6, zero6, ca.DM(self.gravity)
        outs = []
        for i in range(N):
            o = k.call(
                {
                    "q": self._part(q, i),
                    "dq": self._part(dq, i),
                    "ddq": self._part(ddq, i),
                    "eta0": eta0,
                    "eta_dot0": eta_dot0,
                    "a0": a0,
                    "ell": self.lengths[i],
                    "drag_scale": scale,
                }
            )
            outs.append(o)
            eta0, eta_dot0, a0 = o["eta_E"], o["eta_dot_E"], o["a_E"]
        back = self.kernels.force_back(7)
        rows: list[list[Any]] = [[self._zeros(q, m, 19) for _ in range(N)] for _ in range(N)]
        for i in range(N):
            SF, PF = outs[i]["SF"], outs[i]["PF"]
            inertia_cols = [*range(6), 18]
            blk = SF[:, :7]
            W = PF[:, :7]
            rows[i][i] = self._place(q, blk, inertia_cols, 19)
            for a in range(i - 1, -1, -1):
                e = outs[a]
                SW, W = back(e["R_E"], e["t_E"], e["S_E"], W)
                rows[a][i] = self._place(q, SW, inertia_cols, 19)
            B = ca.DM(self.basis.B[i])
            ell = self.lengths[i]
            stiff = ell * ca.mtimes(B.T, ca.diag(ca.mtimes(B, self._part(q, i))))
            visc = ell * ca.mtimes(B.T, ca.diag(ca.mtimes(B, self._part(dq, i))))
            rows[i][i] = rows[i][i] + self._place(q, ca.horzcat(stiff, visc), range(6, 18), 19)
        drag = self._backward(
            [
                {"tau": o["SF"][:, 7:9], "W": o["PF"][:, 7:9]}
                | {"R_E": o["R_E"], "t_E": o["t_E"], "S_E": o["S_E"]}
                for o in outs
            ],
            "tau",
            {},
            cols=2,
        )
        Y = ca.vertcat(*[ca.horzcat(*row) for row in rows])
        return ca.horzcat(Y, drag)

    @staticmethod
    def _place(like: Any, block: Any, cols: Any, width: int) -> Any:
        """``block`` in the columns ``cols`` of a zero matrix with ``width`` columns."""
        cols = list(cols)
        pieces = []
        j = 0
        for c in range(width):
            if j < len(cols) and cols[j] == c:
                pieces.append(block[:, j])
                j += 1
            else:
                pieces.append((ca.MX if isinstance(like, ca.MX) else ca.SX)(block.shape[0], 1))
        return ca.horzcat(*pieces)

    def coriolis(self, q: Any, dq: Any, *, skew: bool = True) -> Any:
        """C̄ (``skew``) or the paper's C₁+C₂ by the composite assembly."""
        k = self.kernels.coriolis
        eta0 = self._zeros(q, 6)
        local = []
        for i in range(self.N):
            o = k.call(
                {
                    "q": self._part(q, i),
                    "dq": self._part(dq, i),
                    "eta0": eta0,
                    "ell": self.lengths[i],
                    "inertia": ca.DM(self.inertia[i]),
                    "skew": 1.0 if skew else 0.0,
                }
            )
            local.append(o)
            eta0 = o["eta_E"]
        end, rows_back = self.kernels.coriolis_end, self.kernels.rows_back
        back = self.kernels.force_back(self.kernels.m)
        names = ("diag", "W", "V", "U", "Xc", "Yc")
        blocks: dict[tuple[int, int], Any] = {}
        comp: Any = None
        for i in range(self.N - 1, -1, -1):
            o = local[i]
            acc = [o[k2] for k2 in names]
            edata = [o["R_E"], o["t_E"], o["S_E"], o["Sdot_E"], o["deta_E"]]
            if comp is not None:
                extra = end(*edata, *comp)
                acc = [a + b for a, b in zip(acc, extra, strict=True)]
            diag, W, V, U, Xc, Yc = acc
            blocks[(i, i)] = diag
            comp = (Xc, Yc)
            for a in range(i - 1, -1, -1):
                e = local[a]
                ed = [e["R_E"], e["t_E"], e["S_E"], e["Sdot_E"], e["deta_E"]]
                SW, W = back(e["R_E"], e["t_E"], e["S_E"], W)
                blocks[(a, i)] = SW
                low, V, U = rows_back(*ed, V, U)
                blocks[(i, a)] = low
        return self._blocks(q, blocks)


def _section_index(X: float, ends: np.ndarray) -> int:
    """The section holding X (a boundary belongs to the section it ends)."""
    i = int(np.searchsorted(ends, X - 1e-12 * ends[-1], side="left"))
    return min(i, len(ends) - 1)


def _cross_inertia(cfg: Any) -> np.ndarray:
    """𝕄 = ρ diag(Ix, Iy, Iz, A, A, A) (without added mass)."""
    rod = cfg.rod
    return rod.density * np.diag([rod.Ix, rod.Iy, rod.Iz, rod.area, rod.area, rod.area])
