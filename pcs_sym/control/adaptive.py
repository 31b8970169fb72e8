"""Slotine–Li adaptive control with the PCS regressor (Slotine & Li 1987).

It uses exactly the two properties the paper proves: Ṁ − 2C̄ skew-symmetric
and linearity in the parameters. With q̃ = q − q_d, q̇_r = q̇_d − Λ q̃,
q̈_r = q̈_d − Λ (q̇ − q̇_d) and s = q̇ − q̇_r,

    u   = Y_r(q, q̇, q̇_r, q̈_r) Θ̂ − K_D s − F(q)
    Θ̂̇  = −Γ Y_rᵀ s

and W = ½ sᵀ M s + ½ Θ̃ᵀ Γ⁻¹ Θ̃ has Ẇ = −sᵀ (K_D + D + V) s ≤ 0 for the
physical plant (elastic, viscous, drag and gravity forces acting, B = I).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..errors import ShapeError
from ..functions import PCSModel
from .laws import Reference, _gain, _require_generalized

__all__ = ["SlotineLiController", "adaptive_lyapunov_function"]


@dataclass
class SlotineLiController:
    """Adaptive tracking of a :class:`Reference`; the state z is the estimate Θ̂."""

    Lambda: Any
    K_D: Any
    Gamma: Any
    reference: Reference
    theta0: np.ndarray
    cancel_load: bool = True
    name: str = "Slotine-Li"

    @classmethod
    def scaled(
        cls,
        model: PCSModel,
        reference: Reference,
        theta0: Any,
        *,
        gamma: float = 1.0,
        Lambda: Any = 5.0,
        K_D: Any = 20.0,
    ) -> SlotineLiController:
        """Γ = γ diag(Θ_nominal²): every parameter adapts at the same relative rate."""
        scale = np.maximum(np.asarray(model.theta_nominal, dtype=float) ** 2, 1e-6)
        return cls(
            Lambda=Lambda,
            K_D=K_D,
            Gamma=gamma * scale,
            reference=reference,
            theta0=np.asarray(theta0, dtype=float),
        )

    @property
    def n_z(self) -> int:
        return len(self.theta0)

    @property
    def z0(self) -> np.ndarray:
        return np.asarray(self.theta0, dtype=float)

    def expressions(self, model: PCSModel, t: Any, q: Any, dq: Any, z: Any) -> tuple[Any, Any]:
        from ..regressor import slotine_li_regressor_function

        _require_generalized(model, self.name)
        n, p = model.n, len(model.theta_nominal)
        if self.n_z != p:
            raise ShapeError(f"theta0: expected {p} parameters, got {self.n_z}")
        Lam = ca.DM(_gain(self.Lambda, n, "Lambda"))
        K_D = ca.DM(_gain(self.K_D, n, "K_D"))
        Gamma = ca.DM(_gain(self.Gamma, p, "Gamma"))
        q_d, dq_d = self.reference.at(t)
        dq_r = dq_d - ca.mtimes(Lam, q - q_d)
        ddq_r = -ca.mtimes(Lam, dq - dq_d)  # q̈_d = 0 for setpoints and constant rates
        s = dq - dq_r
        Y_r = slotine_li_regressor_function(model)(q, dq, dq_r, ddq_r)
        u = ca.mtimes(Y_r, z) - ca.mtimes(K_D, s)
        if self.cancel_load:
            u -= model.F(q)
        return u, -ca.mtimes(Gamma, ca.mtimes(Y_r.T, s))


def adaptive_lyapunov_function(model: PCSModel, ctrl: SlotineLiController) -> ca.Function:
    """W(t, q, q̇, Θ̂) = ½ sᵀ M s + ½ (Θ̂ − Θ)ᵀ Γ⁻¹ (Θ̂ − Θ), Θ the model's true parameters."""
    t = ca.SX.sym("t")
    q, dq = ca.SX.sym("q", model.n), ca.SX.sym("dq", model.n)
    theta_hat = ca.SX.sym("theta_hat", ctrl.n_z)
    q_d, dq_d = ctrl.reference.at(t)
    s = dq - (dq_d - ca.mtimes(ca.DM(_gain(ctrl.Lambda, model.n, "Lambda")), q - q_d))
    err = theta_hat - ca.DM(model.theta_nominal)
    Gamma_inv = np.linalg.inv(_gain(ctrl.Gamma, ctrl.n_z, "Gamma"))
    W = 0.5 * ca.dot(s, ca.mtimes(model.M(q), s)) + 0.5 * ca.dot(
        err, ca.mtimes(ca.DM(Gamma_inv), err)
    )
    return ca.Function("W", [t, q, dq, theta_hat], [W], ["t", "q", "dq", "theta_hat"], ["W"])
