"""Rigid bodies on the rod: a lumped spatial inertia at one point of the sweeps.

A rigid body fixed at abscissa X (section l, local s) moves with the rod's frame there:
η_X = J(X) q̇ and η̇_X from the section-start state exactly as a quadrature point
(:mod:`pcs_sym.algorithms.kernels`, Renda et al. 2018 eq. 20). Its spatial inertia in its
own frame B (Featherstone 2008, eq. 2.63, angular first), from the ten parameters
π = (m, h = m c, I_O) (:data:`pcs_sym.model.BODY_PARAMETERS`),

    𝕄_B = [[I_O, ĥ], [ĥᵀ, m 1]],

is moved to the rod's frame at X by the fixed offset g_XB: 𝕄_X = Ad_{g_XB⁻¹}ᵀ 𝕄_B
Ad_{g_XB⁻¹}. Then the body is one more point of every pass, with weight 1 and a full
(not diagonal) 𝕄_X:

- RNEA: f = 𝕄_X (η̇ − (0, Rᵀ a)) + ad*_η 𝕄_X η (gravity as an acceleration of the base,
  Featherstone §5.3; no buoyancy), moved to the section start by (Sᵀ f, Pᵀ f);
- CRBA: (Sᵀ 𝕄_X S, Pᵀ 𝕄_X S, Pᵀ 𝕄_X P); N: the same with 𝕄_X;
- Coriolis: X = ad*_η 𝕄_X + skew 𝕄_X ad_η, Y = 𝕄_X in the composite assembly;
- regressor: f is linear in π, its columns ∂f/∂π go through the backward pass;
- energy: ½ ηᵀ 𝕄_X η and −a · (m p_X + R_X h_X).

Ṡ of the point is the exact time derivative of S(q) along q̇ (``jtimes``), so J̇ is that
of the rod's own points.
"""

from __future__ import annotations

from functools import cached_property, lru_cache
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from .. import lie
from .kernels import _composite_terms, _reference_state
from .kinematics import LocalPoint

if TYPE_CHECKING:
    from ..model import RigidBody
    from .kernels import SectionKernels

__all__ = ["spatial_inertia", "BodyKernels", "body_kernels", "adjoint_inverse"]


def adjoint_inverse(g: np.ndarray) -> np.ndarray:
    """Ad_{g⁻¹} = [[Rᵀ, 0], [−Rᵀ p̂, Rᵀ]] of a numeric 4 × 4 pose."""
    R, p = np.asarray(g)[:3, :3], np.asarray(g)[:3, 3]
    p_hat = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
    out = np.zeros((6, 6))
    out[:3, :3], out[3:, 3:], out[3:, :3] = R.T, R.T, -R.T @ p_hat
    return out


def spatial_inertia(pi: Any) -> Any:
    """𝕄_B = [[I_O, ĥ], [ĥᵀ, m 1]] of π = (m, h, Ixx, Iyy, Izz, Ixy, Ixz, Iyz) (body frame)."""
    m, h = pi[0], pi[1:4]
    I_O = ca.vertcat(
        ca.horzcat(pi[4], pi[7], pi[8]),
        ca.horzcat(pi[7], pi[5], pi[9]),
        ca.horzcat(pi[8], pi[9], pi[6]),
    )
    h_hat = lie.hat3(h)
    return ca.vertcat(ca.horzcat(I_O, h_hat), ca.horzcat(h_hat.T, m * ca.SX.eye(3)))


def _Ad_inv(R: Any, t: Any) -> Any:
    Rt = R.T
    return ca.vertcat(ca.horzcat(Rt, ca.SX(3, 3)), ca.horzcat(-ca.mtimes(Rt, lie.hat3(t)), Rt))


class BodyKernels:
    """The SX Functions of one rigid body on one section (its s, ℓ and offset are constants).

    - ``rnea(q, dq, ddq, eta0, eta_dot0, a0, pi)`` → ``tau`` (Sᵀ f), ``W`` (Pᵀ f),
      ``kinetic``, ``U_gravity`` (−a0 · (m t + R h_X)), ``mass`` and the composite terms
      ``diag``, ``Wm``, ``Xc`` of M;
    - ``wrench``: ``rnea``'s ``tau`` and ``W`` alone (for the derivative passes);
    - ``gravity(q, a0, pi)`` → ``G``, ``W`` of the weight 𝕄_X (0, Rᵀ a0);
    - ``mass(q, pi)`` → ``diag``, ``W``, ``Xc``;
    - ``coriolis(q, dq, eta0, pi, skew)`` → ``diag``, ``W``, ``V``, ``U``, ``Xc``, ``Yc``;
    - ``regressor(q, dq, ddq, eta0, eta_dot0, a0)`` → ``SF``, ``PF`` (6 × 10 columns ∂/∂π);
    - ``regressor_r(q, dq, eta0, eta_r0, alpha_r0, dq_r, ddq_r, a0)`` → ``SF``, ``PF``.
    """

    def __init__(self, kernels: SectionKernels, s: float, ell: float, offset: np.ndarray):
        self.kernels, self.s, self.ell = kernels, float(s), float(ell)
        self.A = ca.DM(adjoint_inverse(offset))
        m = kernels.m
        sym = ca.SX.sym
        self.q, self.dq, self.ddq = sym("q", m), sym("dq", m), sym("ddq", m)
        self.eta0, self.eta_dot0, self.a0 = sym("eta0", 6), sym("eta_dot0", 6), sym("a0", 3)
        self.pi = sym("pi", 10)
        R, t, S = kernels.point(self.q, self.s, self.ell)
        S_dot = ca.reshape(ca.jtimes(ca.vec(S), self.q, self.dq), S.shape)
        self.lp = LocalPoint(s=self.s, R=R, t=t, S=S, d_eta=ca.mtimes(S, self.dq), S_dot=S_dot)
        self.lp.Sdot_dq = ca.mtimes(S_dot, self.dq)
        self.P = _Ad_inv(R, t)
        self.M_X = ca.mtimes(self.A.T, ca.mtimes(spatial_inertia(self.pi), self.A))
        self.eta = ca.mtimes(self.P, self.eta0) + self.lp.d_eta
        self.weight_twist = ca.vertcat(0, 0, 0, ca.mtimes(R.T, self.a0))

    def _f(self, name: str, ins: dict[str, Any], outs: dict[str, Any]) -> ca.Function:
        return ca.Function(
            name, list(ins.values()), list(outs.values()), list(ins), list(outs), {"cse": True}
        )

    def _moved(self, f: Any) -> dict[str, Any]:
        return {"S": ca.mtimes(self.lp.S.T, f), "P": ca.mtimes(self.P.T, f)}

    def _wrench(self) -> Any:
        lp, M = self.lp, self.M_X
        eta_dot = (
            ca.mtimes(self.P, self.eta_dot0)
            - ca.mtimes(lie.ad(lp.d_eta), ca.mtimes(self.P, self.eta0))
            + ca.mtimes(lp.S, self.ddq)
            + lp.Sdot_dq
        )
        return ca.mtimes(M, eta_dot - self.weight_twist) + ca.mtimes(
            lie.coad(self.eta), ca.mtimes(M, self.eta)
        )

    def _state_inputs(self) -> dict[str, Any]:
        """The inputs of the RNEA-like Functions: q, q̇, q̈, the section-start state, π."""
        return {
            "q": self.q,
            "dq": self.dq,
            "ddq": self.ddq,
            "eta0": self.eta0,
            "eta_dot0": self.eta_dot0,
            "a0": self.a0,
            "pi": self.pi,
        }

    def _mass_terms(self) -> tuple[Any, Any, Any]:
        S, P, M = self.lp.S, self.P, self.M_X
        return (
            ca.mtimes(S.T, ca.mtimes(M, S)),
            ca.mtimes(P.T, ca.mtimes(M, S)),
            ca.mtimes(P.T, ca.mtimes(M, P)),
        )

    @cached_property
    def rnea(self) -> ca.Function:
        f = self._wrench()
        M, lp = self.M_X, self.lp
        h_X = lie.vee3(M[0:3, 3:6])
        U = -ca.dot(self.a0, M[3, 3] * lp.t + ca.mtimes(lp.R, h_X))
        diag, Wm, Xc = self._mass_terms()
        moved = self._moved(f)
        return self._f(
            "pcs_body_rnea",
            self._state_inputs(),
            {
                "tau": moved["S"],
                "W": moved["P"],
                "kinetic": 0.5 * ca.dot(self.eta, ca.mtimes(M, self.eta)),
                "U_gravity": U,
                "mass": M[3, 3],
                "diag": diag,
                "Wm": Wm,
                "Xc": Xc,
            },
        )

    @cached_property
    def wrench(self) -> ca.Function:
        """``rnea``'s ``tau`` and ``W`` only (the derivative passes differentiate these)."""
        moved = self._moved(self._wrench())
        return self._f(
            "pcs_body_wrench",
            self._state_inputs(),
            {"tau": moved["S"], "W": moved["P"]},
        )

    @cached_property
    def gravity(self) -> ca.Function:
        moved = self._moved(ca.mtimes(self.M_X, self.weight_twist))
        return self._f(
            "pcs_body_gravity",
            {"q": self.q, "a0": self.a0, "pi": self.pi},
            {"G": moved["S"], "W": moved["P"]},
        )

    @cached_property
    def mass(self) -> ca.Function:
        diag, W, Xc = self._mass_terms()
        return self._f(
            "pcs_body_mass", {"q": self.q, "pi": self.pi}, {"diag": diag, "W": W, "Xc": Xc}
        )

    @cached_property
    def coriolis(self) -> ca.Function:
        skew = ca.SX.sym("skew")
        M = self.M_X
        X = ca.mtimes(lie.coad(self.eta), M) + skew * ca.mtimes(M, lie.ad(self.eta))
        names = ("diag", "W", "V", "U", "Xc", "Yc")
        terms = _composite_terms(self.lp, X, M)
        return self._f(
            "pcs_body_coriolis",
            {"q": self.q, "dq": self.dq, "eta0": self.eta0, "pi": self.pi, "skew": skew},
            dict(zip(names, terms, strict=True)),
        )

    def _columns(self, f: Any) -> dict[str, Any]:
        moved = self._moved(f)
        return {"SF": ca.jacobian(moved["S"], self.pi), "PF": ca.jacobian(moved["P"], self.pi)}

    @cached_property
    def regressor(self) -> ca.Function:
        return self._f(
            "pcs_body_regressor",
            {k: v for k, v in self._state_inputs().items() if k != "pi"},
            self._columns(self._wrench()),
        )

    @cached_property
    def regressor_r(self) -> ca.Function:
        sym, m = ca.SX.sym, self.kernels.m
        eta_r0, alpha_r0 = sym("eta_r0", 6), sym("alpha_r0", 6)
        dq_r, ddq_r = sym("dq_r", m), sym("ddq_r", m)
        eta_r, alpha_r = _reference_state(self.lp, eta_r0, alpha_r0, dq_r, ddq_r)
        M = self.M_X
        acc = alpha_r + ca.mtimes(lie.ad(self.eta), eta_r)
        f_r = ca.mtimes(M, acc - self.weight_twist) + ca.mtimes(
            lie.coad(self.eta), ca.mtimes(M, eta_r)
        )
        return self._f(
            "pcs_body_regressor_r",
            {
                "q": self.q,
                "dq": self.dq,
                "eta0": self.eta0,
                "eta_r0": eta_r0,
                "alpha_r0": alpha_r0,
                "dq_r": dq_r,
                "ddq_r": ddq_r,
                "a0": self.a0,
            },
            self._columns(f_r),
        )


@lru_cache(maxsize=256)
def _cached(
    kernels: SectionKernels, s: float, ell: float, offset: tuple[float, ...]
) -> BodyKernels:
    return BodyKernels(kernels, s, ell, np.array(offset).reshape(4, 4))


def body_kernels(kernels: SectionKernels, body: RigidBody, ell: float) -> BodyKernels:
    """The (cached) kernels of ``body`` on its section (kernels of that section, length ℓ)."""
    offset = tuple(float(x) for x in np.asarray(body.offset).reshape(-1))
    return _cached(kernels, float(body.s), float(ell), offset)
