"""PD / PID, gravity/buoyancy compensation and LQR (paper eqs. pd_controller_no_grav,
pd_controller_fluidic, control_grav_buoy, cable_control_grav_all).

The paper's theorems regard the generalized force τ(q) — internal elastic and
viscous forces plus actuation — as the control input. Two readings:

- ``reading="paper"``: the commanded u replaces τ(q); the actuator applies
  B u_applied = u + K q + V q̇, implicitly cancelling the internal forces.
- ``reading="physical"``: elastic and viscous forces act and the actuator adds u
  (optionally with ``compensate_elastic``, which adds K q).

Both need generalized actuation (B = I) for the cancellation terms.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..errors import ConfigError, ShapeError, UsageError
from ..functions import PCSModel
from ..validate import finite_array, vector

__all__ = [
    "READINGS",
    "Reference",
    "PDController",
    "LQRController",
    "lqr_controller",
    "lyapunov_function",
    "actuator_input",
]

READINGS = ("paper", "physical")


@dataclass(frozen=True)
class Reference:
    """q_d(t) = q_d + q̇_d t (a setpoint when q̇_d = 0, a strain-rate setpoint otherwise)."""

    q_d: np.ndarray
    dq_d: np.ndarray

    @classmethod
    def setpoint(cls, q_d: Any) -> Reference:
        q_d = np.asarray(q_d, dtype=float).ravel()
        return cls(q_d, np.zeros_like(q_d))

    @classmethod
    def rate(cls, dq_d: Any, q0: Any = None) -> Reference:
        dq_d = np.asarray(dq_d, dtype=float).ravel()
        q0 = np.zeros_like(dq_d) if q0 is None else np.asarray(q0, dtype=float).ravel()
        return cls(q0, dq_d)

    @property
    def is_rate(self) -> bool:
        return bool(np.any(self.dq_d != 0))

    def at(self, t: Any) -> tuple[Any, Any]:
        return ca.DM(self.q_d) + ca.DM(self.dq_d) * t, ca.DM(self.dq_d)


def _gain(value: Any, n: int, name: str) -> np.ndarray:
    arr = finite_array(value, name)
    if arr.ndim == 0:
        return float(arr) * np.eye(n)
    if arr.shape == (n,):
        return np.diag(arr)
    if arr.shape == (n, n):
        return arr
    raise ShapeError(f"{name}: expected a scalar, ({n},) or ({n}, {n}), got shape {arr.shape}")


def actuator_input(
    model: PCSModel, u_cmd: Any, q: Any, dq: Any, reading: str, compensate_elastic: bool = False
) -> Any:
    """The input applied to the plant for a commanded generalized force u_cmd."""
    if reading not in READINGS:
        raise UsageError(f"reading: expected one of {READINGS}, got {reading!r}")
    extra = 0
    if reading == "paper":
        extra = ca.mtimes(ca.DM(model.K_matrix), q) + ca.mtimes(ca.DM(model.V_matrix), dq)
    elif compensate_elastic:
        extra = ca.mtimes(ca.DM(model.K_matrix), q)
    return u_cmd + extra


def _require_generalized(model: PCSModel, what: str) -> None:
    if model.n_u != model.n:
        raise ConfigError(
            f"{what}: needs generalized actuation (B = I, n_u = n = {model.n}), "
            f"got n_u = {model.n_u}"
        )


@dataclass
class PDController:
    """u = −Kp q̃ − Kd (q̇ − q̇_d) − Ki ∫q̃ [− F(q)] [− N Ad⁻¹_{g_r} 𝒢] [+ D q̇].

    ``cancel_load`` subtracts F(q) (cable-driven law, eq. pd_controller_no_grav);
    without it the law is the fluid-driven one (eq. pd_controller_fluidic).
    ``compensate_gravity`` subtracts G(q) = N Ad⁻¹_{g_r} 𝒢 (eq. control_grav_buoy);
    ``Ki`` > 0 adds the integral action of eq. cable_control_grav_all (state z = ∫ q̃ dt).
    """

    Kp: Any
    Kd: Any
    reference: Reference
    Ki: Any = 0.0
    cancel_load: bool = True
    compensate_gravity: bool = False
    compensate_drag: bool = False
    reading: str = "paper"
    compensate_elastic: bool = False
    name: str = "PD"
    _n_z: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        if self.reading not in READINGS:
            raise UsageError(f"reading: expected one of {READINGS}, got {self.reading!r}")
        self._n_z = len(self.reference.q_d) if np.any(np.asarray(self.Ki) != 0) else 0

    @property
    def n_z(self) -> int:
        return self._n_z

    def expressions(self, model: PCSModel, t: Any, q: Any, dq: Any, z: Any) -> tuple[Any, Any]:
        _require_generalized(model, self.name)
        n = model.n
        if len(self.reference.q_d) != n:
            raise ShapeError(f"reference: expected {n} strains, got {len(self.reference.q_d)}")
        finite_array(self.reference.q_d, "reference.q_d")
        finite_array(self.reference.dq_d, "reference.dq_d")
        Kp, Kd = ca.DM(_gain(self.Kp, n, "Kp")), ca.DM(_gain(self.Kd, n, "Kd"))
        q_d, dq_d = self.reference.at(t)
        q_err = q - q_d
        u = -ca.mtimes(Kp, q_err) - ca.mtimes(Kd, dq - dq_d)
        z_dot = ca.SX(0, 1)
        if self.n_z:
            Ki = ca.DM(_gain(self.Ki, n, "Ki"))
            u -= ca.mtimes(Ki, z)
            z_dot = q_err
        if self.cancel_load:
            u -= model.F(q)
        if self.compensate_gravity:
            u -= model.G(q)
        if self.compensate_drag:
            u += ca.mtimes(model.D(q, dq), dq)
        return actuator_input(model, u, q, dq, self.reading, self.compensate_elastic), z_dot


def lyapunov_function(model: PCSModel, Kp: Any, q_d: Any) -> ca.Function:
    """V(q, q̇) = ½ q̇ᵀ M q̇ + ½ q̃ᵀ Kp q̃ (paper eq. lyap_candidate)."""
    q, dq = ca.SX.sym("q", model.n), ca.SX.sym("dq", model.n)
    e = q - ca.DM(np.asarray(q_d, dtype=float))
    Kp_m = ca.DM(_gain(Kp, model.n, "Kp"))
    V = 0.5 * ca.dot(dq, ca.mtimes(model.M(q), dq)) + 0.5 * ca.dot(e, ca.mtimes(Kp_m, e))
    return ca.Function("V", [q, dq], [V], ["q", "dq"], ["V"])


@dataclass
class LQRController:
    """u = u_eq − K (x − x_eq) about an equilibrium (q_eq, 0, u_eq) (no integrator states)."""

    K: np.ndarray
    q_eq: np.ndarray
    u_eq: np.ndarray
    name: str = "LQR"
    n_z: int = 0

    def expressions(self, model: PCSModel, t: Any, q: Any, dq: Any, z: Any) -> tuple[Any, Any]:
        x = ca.vertcat(q - ca.DM(self.q_eq), dq)
        return ca.DM(self.u_eq) - ca.mtimes(ca.DM(self.K), x), ca.SX(0, 1)


def lqr_controller(model: PCSModel, q_d: Any, Q: Any = None, R: Any = None) -> LQRController:
    """LQR about the equilibrium that holds q_d with a constant input.

    The input u_eq solves B(q_d) u_eq = K q_d − F(q_d) − G(q_d) in least squares;
    the gain comes from python-control's ``lqr`` on the CasADi linearization.
    """
    import control

    from ..modal import linearize

    q_d = vector(q_d, model.n, "q_d")
    B = np.asarray(model.B(q_d))
    need = (
        model.K_matrix @ q_d - np.asarray(model.F(q_d)).ravel() - np.asarray(model.G(q_d)).ravel()
    )
    u_eq = np.linalg.lstsq(B, need, rcond=None)[0]
    A, Bl = linearize(model, q_d, u_eq)
    nx = 2 * model.n
    Q = np.eye(nx) if Q is None else np.asarray(Q, dtype=float)
    R = np.eye(model.n_u) if R is None else np.asarray(R, dtype=float)
    K, _, _ = control.lqr(A, Bl, Q, R)
    return LQRController(K=np.asarray(K), q_eq=q_d, u_eq=u_eq)
