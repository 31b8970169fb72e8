"""Per-section SX kernels shared by every recursion (one kernel per basis and quadrature).

The recursive algorithms (Featherstone 2008, ch. 5–6, for PCS rods: Renda et al. 2018)
do, per quadrature point p of section l at local abscissa s, with P_p = Ad_{h_p⁻¹},
h_p = exp(s ξ̂_l), S_p = s T(s ξ_l) B_l (Renda et al. 2018, eq. 20):

    η_p = P_p η_{l−1} + S_p q̇_l,
    η̇_p = P_p η̇_{l−1} − ad_{S_p q̇_l} P_p η_{l−1} + S_p q̈_l + Ṡ_p q̇_l,

and the composite terms of a matrix Σ_p J_pᵀ (X_p J_p + Y_p J̇_p) (see
:mod:`pcs_sym.algorithms.crba` and :mod:`pcs_sym.algorithms.coriolis`).

Point-level kernels are SX Functions; section-level Functions (MX) call them over the
section's points (``map`` with summed outputs) and take the section's length ``ell`` and
parameters as inputs, so one set serves every section. Called with SX arguments they are
inlined (the model's flat SX Functions); called with MX arguments they stay calls, so
generated C code holds each kernel once, whatever the number of sections.
"""

from __future__ import annotations

from functools import cached_property, lru_cache
from typing import Any

import casadi as ca
import numpy as np

from .. import lie
from ..bases import mode_selection, strain_basis
from ..model import XI0, quadrature_rule
from . import gvs
from .drag import drag_diagonal, drag_force, safe_norm
from .kinematics import (
    LocalPoint,
    SectionPowers,
    point_from_powers,
    section_points,
    section_powers,
)

__all__ = ["SectionKernels", "section_kernels", "symmetric_congruence", "safe_norm"]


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


def _reference_state(
    lp: LocalPoint, eta_r0: Any, alpha_r0: Any, dq_r: Any, ddq_r: Any
) -> tuple[Any, Any]:
    """η_r = J q̇_r and α_r = J q̈_r + J̇ q̇_r of a point (J̇ along the actual q̇, lp.d_eta)."""
    moved = _adinv_twist(lp.R, lp.t, eta_r0)
    eta_r = moved + ca.mtimes(lp.S, dq_r)
    alpha_r = (
        _adinv_twist(lp.R, lp.t, alpha_r0)
        - ca.mtimes(lie.ad(lp.d_eta), moved)
        + ca.mtimes(lp.S_dot, dq_r)
        + ca.mtimes(lp.S, ddq_r)
    )
    return eta_r, alpha_r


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
        self,
        modes: tuple[int, ...],
        quadrature: str,
        points: int,
        granularity: str = "point",
        xi0: Any = XI0,
        basis: tuple[str, int] = ("constant", 0),
    ) -> None:
        if granularity not in ("point", "section", "hybrid"):
            raise ValueError(
                f"granularity: expected 'point', 'section' or 'hybrid', got {granularity!r}"
            )
        self.granularity = granularity
        self.xi0 = np.asarray(xi0, dtype=float)
        self.modes = list(modes)
        self.B = mode_selection(self.modes)
        #: the strain basis of the section (constant: PCS, closed-form kinematics)
        self.basis = strain_basis(*basis)
        self.gvs = self.basis.variable
        self.m = self.basis.dof(self.B.shape[1])
        self.nodes, self.weights = quadrature_rule(quadrature, points)
        self.P = len(self.nodes)
        self.opts = {"cse": True}
        self._force_back: dict[int, ca.Function] = {}
        self._rows_back: dict[int, ca.Function] = {}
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
        """(q, dq) → the section's :class:`SectionPowers` (``level``: pose, rates, full);
        for a variable-strain basis the Magnus kinematics :meth:`gvs_kin` instead."""
        if self.gvs:
            return self.gvs_kin(level)
        if level not in self._pre:
            q, dq, _ = self._sym()
            pw = section_powers(
                self.B, q, dq, rates=level != "pose", S_dot=level == "full", xi0=self.xi0
            )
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
        """Powers and s → (R, t, S[, d_eta, Sdot_dq[, S_dot]]) at one point (variable-strain
        basis: :meth:`gvs_kin`, all points at once)."""
        if self.gvs:
            return self.gvs_kin(level)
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
        f = f + w * drag_force(eta, drag)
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
            return w * ca.diag(drag_diagonal(eta, drag))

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

    def gvs_kin(self, level: str) -> ca.Function:
        """(q, dq, ell) → the points' and the end's (R, t, S[, d_eta, Sdot_dq[, S_dot]]),
        each concatenated over the P + 1 abscissae, by the Magnus march (GVS sections)."""
        key = f"gvs_{level}"
        if key not in self._kin:
            q, dq, ell = self._sym()
            fractions = [float(x) for x in np.append(self.nodes, 1.0)]
            pts = gvs.march(
                self.basis, self.modes, self.xi0, q, dq, ell, fractions, rates=level != "pose"
            )
            cols: list[list[Any]] = [[] for _ in range(6)]
            for g, S, Sd in pts:
                vals = [g[:3, :3], g[:3, 3], S]
                if level != "pose":
                    vals += [ca.mtimes(S, dq), ca.mtimes(Sd, dq)]
                if level == "full":
                    vals.append(Sd)
                for j, v in enumerate(vals):
                    cols[j].append(v)
            outs = [ca.horzcat(*c) for c in cols if c]
            names = ["R", "t", "S", "d_eta", "Sdot_dq", "S_dot"][: len(outs)]
            self._kin[key] = ca.Function(
                f"pcs_gvs_kin_{level}", [q, dq, ell], outs, ["q", "dq", "ell"], names, self.opts
            )
        return self._kin[key]

    def _section_kinematics(self, q: Any, dq: Any, ell: Any, level: str) -> tuple[Any, Any]:
        """Kinematics of the quadrature points (concatenated) and of the end, MX."""
        P = self.P
        if self.gvs:
            outs = self.gvs_kin(level)(q, dq, ell)
        else:
            powers = self.pre(level)(q, dq)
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
        P = self.P
        inertia, weight, drag = sym("inertia", 6, P), sym("weight", 1, P), sym("drag", 2, P)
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
        a0, weight = ca.MX.sym("a0", 3), ca.MX.sym("weight", 1, self.P)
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
        inertia = ca.MX.sym("inertia", 6, self.P)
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
        eta0, drag = ca.MX.sym("eta0", 6), ca.MX.sym("drag", 2, self.P)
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
        eta0, inertia, skew = sym("eta0", 6), sym("inertia", 6, self.P), sym("skew")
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
        w, drag_scale, prof = sym("w"), sym("drag_scale", 2), sym("profile", 7)
        eta, eta_dot = _point_state(lp, eta0, eta_dot0, ddq)
        coad = lie.coad(eta)
        cols = []
        for c in range(6):  # ∂/∂θ_c of w (𝕄 η̇ + ad*_η 𝕄 η), 𝕄 = diag(θ ⊙ profile)
            e_c = ca.DM.eye(6)[:, c]
            cols.append((w * prof[c]) * (e_c * eta_dot[c] + eta[c] * ca.mtimes(coad, e_c)))
        cols.append(-(w * prof[6]) * ca.vertcat(0, 0, 0, ca.mtimes(lp.R.T, a0)))
        # 𝒟(η) η is linear in (C_d, C_ax): its columns are the force per unit coefficient
        cols.append(w * drag_force(eta, ca.vertcat(drag_scale[0], 0)))
        cols.append(w * drag_force(eta, ca.vertcat(0, drag_scale[1])))
        F = ca.horzcat(*cols)
        moved = ca.horzcat(*[_adinv_T_wrench(lp.R, lp.t, F[:, j]) for j in range(F.shape[1])])
        return ca.Function(
            "pcs_point_regressor",
            [*ins, eta0, eta_dot0, ddq, a0, w, drag_scale, prof],
            [ca.mtimes(lp.S.T, F), moved],
            [*names, "eta0", "eta_dot0", "ddq", "a0", "w", "drag_scale", "profile"],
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
            sym("drag_scale", 2, self.P),
        )
        prof = sym("profile", 7, self.P)
        quad, end = self._section_kinematics(q, dq, ell, "rates")
        w = ell * ca.DM(self.weights).T
        SF, PF = self._reduced(self.point_regressor, 2)(
            *quad, eta0, eta_dot0, ddq, a0, w, drag_scale, prof
        )
        eta_E, eta_dot_E = self.point_state(*end, eta0, eta_dot0, ddq)
        R_E, t_E, S_E = end[0], end[1], end[2]
        return self._finish(
            "pcs_regressor",
            [q, dq, ddq, eta0, eta_dot0, a0, ell, drag_scale, prof],
            [SF, PF, eta_E, eta_dot_E, ca.mtimes(R_E.T, a0), R_E, t_E, S_E],
            ["q", "dq", "ddq", "eta0", "eta_dot0", "a0", "ell", "drag_scale", "profile"],
            ["SF", "PF", "eta_E", "eta_dot_E", "a_E", "R_E", "t_E", "S_E"],
        )

    def _reference_symbols(self) -> tuple[list[Any], list[str]]:
        sym, m = ca.SX.sym, self.m
        ins = [sym("eta0", 6), sym("eta_r0", 6), sym("alpha_r0", 6), sym("dq_r", m)]
        ins.append(sym("ddq_r", m))
        return ins, ["eta0", "eta_r0", "alpha_r0", "dq_r", "ddq_r"]

    @cached_property
    def point_reference_state(self) -> ca.Function:
        """A point's (η, η_r, α_r) from the section-start state (Slotine–Li reference)."""
        ins, names, lp = self._point_symbols("full")
        ref, ref_names = self._reference_symbols()
        eta0, eta_r0, alpha_r0, dq_r, ddq_r = ref
        eta = _adinv_twist(lp.R, lp.t, eta0) + lp.d_eta
        eta_r, alpha_r = _reference_state(lp, eta_r0, alpha_r0, dq_r, ddq_r)
        return ca.Function(
            "pcs_point_reference_state",
            [*ins, *ref],
            [eta, eta_r, alpha_r],
            [*names, *ref_names],
            ["eta", "eta_r", "alpha_r"],
            self.opts,
        )

    @cached_property
    def point_regressor_r(self) -> ca.Function:
        """One point's Slotine–Li wrench columns ∂f_r/∂Θ → (Sᵀ F, Pᵀ F).

        f_r = w (𝕄 (α_r + ad_η η_r) + ad*_η 𝕄 η_r + 𝒟(η) η_r − w_g (0, Rᵀ a)), the wrench
        whose backward pass is M q̈_r + C̄ q̇_r + D q̇_r − G (C̄ the skew form).
        """
        ins, names, lp = self._point_symbols("full")
        ref, ref_names = self._reference_symbols()
        eta0, eta_r0, alpha_r0, dq_r, ddq_r = ref
        sym = ca.SX.sym
        a0, w, drag_scale, prof = sym("a0", 3), sym("w"), sym("drag_scale", 2), sym("profile", 7)
        eta = _adinv_twist(lp.R, lp.t, eta0) + lp.d_eta
        eta_r, alpha_r = _reference_state(lp, eta_r0, alpha_r0, dq_r, ddq_r)
        acc = alpha_r + ca.mtimes(lie.ad(eta), eta_r)
        coad = lie.coad(eta)
        cols = []
        for c in range(6):  # ∂/∂θ_c of w (𝕄 acc + ad*_η 𝕄 η_r), 𝕄 = diag(θ ⊙ profile)
            e_c = ca.DM.eye(6)[:, c]
            cols.append((w * prof[c]) * (e_c * acc[c] + eta_r[c] * ca.mtimes(coad, e_c)))
        cols.append(-(w * prof[6]) * ca.vertcat(0, 0, 0, ca.mtimes(lp.R.T, a0)))
        # 𝒟(η) η_r is linear in (C_d, C_ax): its columns are the force per unit coefficient
        cols.append(w * drag_diagonal(eta, ca.vertcat(drag_scale[0], 0)) * eta_r)
        cols.append(w * drag_diagonal(eta, ca.vertcat(0, drag_scale[1])) * eta_r)
        F = ca.horzcat(*cols)
        moved = ca.horzcat(*[_adinv_T_wrench(lp.R, lp.t, F[:, j]) for j in range(F.shape[1])])
        return ca.Function(
            "pcs_point_regressor_r",
            [*ins, *ref, a0, w, drag_scale, prof],
            [ca.mtimes(lp.S.T, F), moved],
            [*names, *ref_names, "a0", "w", "drag_scale", "profile"],
            ["SF", "PF"],
            self.opts,
        )

    @cached_property
    def regressor_r(self) -> ca.Function:
        """The section's Σ Sᵀ F, Σ Pᵀ F of :attr:`point_regressor_r` and its end state."""
        q, dq, ell = self._mx()
        sym, m = ca.MX.sym, self.m
        ref = [sym("eta0", 6), sym("eta_r0", 6), sym("alpha_r0", 6), sym("dq_r", m)]
        ref.append(sym("ddq_r", m))
        a0, drag_scale, prof = sym("a0", 3), sym("drag_scale", 2, self.P), sym("profile", 7, self.P)
        quad, end = self._section_kinematics(q, dq, ell, "full")
        w = ell * ca.DM(self.weights).T
        SF, PF = self._reduced(self.point_regressor_r, 2)(*quad, *ref, a0, w, drag_scale, prof)
        eta_E, eta_r_E, alpha_r_E = self.point_reference_state(*end, *ref)
        R_E, t_E, S_E = end[0], end[1], end[2]
        return self._finish(
            "pcs_regressor_r",
            [q, dq, *ref, a0, ell, drag_scale, prof],
            [SF, PF, eta_E, eta_r_E, alpha_r_E, ca.mtimes(R_E.T, a0), R_E, t_E, S_E],
            ["q", "dq", "eta0", "eta_r0", "alpha_r0", "dq_r", "ddq_r", "a0", "ell"]
            + ["drag_scale", "profile"],
            ["SF", "PF", "eta_E", "eta_r_E", "alpha_r_E", "a_E", "R_E", "t_E", "S_E"],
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
        return self.rows_back_of(self.m)

    def rows_back_of(self, rows: int) -> ca.Function:
        """``rows_back`` for ``rows`` × 6 row matrices V, U (a descendant section's
        coordinates, which may differ from this section's m on a tree with joints)."""
        if rows not in self._rows_back:
            self._rows_back[rows] = self._make_rows_back(rows)
        return self._rows_back[rows]

    def _make_rows_back(self, m: int) -> ca.Function:
        ins, lp = self._end_symbols()
        V, U = ca.SX.sym("V", m, 6), ca.SX.sym("U", m, 6)
        block = ca.mtimes(V, lp.S) + ca.mtimes(U, lp.S_dot)
        P = lp.Ad_inv
        V_next = ca.mtimes(V - ca.mtimes(U, lie.ad(lp.d_eta)), P)
        return ca.Function(
            "pcs_rows_back" if m == self.m else f"pcs_rows_back_{m}",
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
        """(q, s, ell) → (R, t, S) at the local abscissa s of a section of length ell."""
        q, dq, ell = self._sym()
        s = ca.SX.sym("s")
        if self.gvs:
            g, S = gvs.march_symbolic(self.basis, self.modes, self.xi0, q, ell, s / ell)
            R, t = g[:3, :3], g[:3, 3]
        else:
            (lp,) = section_points(self.B, q, dq, [s], rates=False, xi0=self.xi0)
            R, t, S = lp.R, lp.t, lp.S
        return ca.Function(
            "pcs_point", [q, s, ell], [R, t, S], ["q", "s", "ell"], ["R", "t", "S"], self.opts
        )

    def all(self) -> list[ca.Function]:
        """Every kernel (for code generation)."""
        out = [self.rnea, self.dynamics, self.gravity, self.mass, self.mass_end, self.drag]
        out.append(self.coriolis)
        out += [self.coriolis_end, self.rows_back, self.point, self.force_back(1)]
        return [*out, self.force_back(self.m)]


@lru_cache(maxsize=32)
def _kernels(
    modes: tuple[int, ...],
    quadrature: str,
    points: int,
    granularity: str,
    xi0: tuple[float, ...] = tuple(XI0),
    basis: tuple[str, int] = ("constant", 0),
) -> SectionKernels:
    return SectionKernels(modes, quadrature, points, granularity, xi0, basis)


def section_kernels(
    modes: tuple[int, ...],
    quadrature: str,
    points: int,
    granularity: str = "point",
    xi0: Any = XI0,
    basis: tuple[str, int] = ("constant", 0),
) -> SectionKernels:
    """The (shared, cached) kernels of the strain modes (indices into ξ), quadrature, rest
    strain ξ* and basis (kind, degree): ξ = ξ* + B Φ(s) q_i (one kernel set per distinct ξ*)."""
    modes = tuple(int(j) for j in modes)
    rest = tuple(float(x) for x in np.asarray(xi0, dtype=float))
    return _kernels(modes, quadrature, points, granularity, rest, (basis[0], int(basis[1])))
