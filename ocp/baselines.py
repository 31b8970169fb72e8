"""The paper's PD / PID and an LQR on a cable-driven arm, as continuous-time laws.

The paper's laws (``pcs_sym.control.PDController``: gravity-compensated PD, eq.
control_grav_buoy, and PID, eq. cable_control_grav_all, in the *paper reading*, where
the command replaces the internal force τ(q) and so includes K q + V q̇) produce a
generalized force u_PD ∈ ℝⁿ. A cable arm can only produce B(q) T with 0 ≤ T ≤ T_max —
n_u ≪ n directions, pulling only — so the command is mapped to tensions by least
squares and clipped to the bounds:

    T = clip((BᵀB)⁻¹ Bᵀ u_PD, u_min, u_max),   B = B(q).

The LQR is python-control's ``lqr`` on the linearization about the target
(``pcs_sym.control.lqr_controller``), its tension command u_ff − K (x − x_d) clipped the
same way. All three are CasADi expressions, so :func:`pcs_sym.simulate` integrates them in
continuous time (BDF with the exact Jacobian) — which the PD needs: sampled with a
zero-order hold it is unstable at every period we tried (1 ms to 100 ms), because the
paper reading's V q̇ term cancels the fast viscous modes' damping in the actuated
directions (closed-loop |λ| ≈ 1e4 s⁻¹ on the default task; notebooks/mpc_vs_pd.py).

References are t ↦ (q_d(t), q̇_d(t), u_ff(t)) given as CasADi expressions of t
(:class:`StrainReference`), so setpoints and smooth trajectories are both possible. The
laws are affine in (q_d, q̇_d), so the paper's PD is built once with a zero reference and
shifted: u(q, q̇; q_d, q̇_d) = u(q, q̇; 0, 0) + Kp q_d + Kd q̇_d.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from pcs_sym.config import config_from_dict
from pcs_sym.control import PDController, Reference, lqr_controller
from pcs_sym.functions import PCSModel, build_model

__all__ = [
    "StrainReference",
    "generalized_twin",
    "least_squares_tensions",
    "clip",
    "CableMappedPD",
    "ClippedLQR",
]


@dataclass(frozen=True)
class StrainReference:
    """q_d(t) = q0 + Σ_k (a_k cos kωt + b_k sin kωt), and a feedforward input of the same form.

    A setpoint has no harmonics. ``expressions(t)`` gives (q_d, q̇_d, u_ff) as CasADi
    expressions, ``__call__(t)`` the numbers.
    """

    q0: np.ndarray
    u0: np.ndarray
    omega: float = 0.0
    q_cos: np.ndarray | None = None
    q_sin: np.ndarray | None = None
    u_cos: np.ndarray | None = None
    u_sin: np.ndarray | None = None

    @classmethod
    def setpoint(cls, q: Any, u: Any) -> StrainReference:
        return cls(np.asarray(q, dtype=float), np.asarray(u, dtype=float))

    def _series(self, t: Any, c0: np.ndarray, cc: Any, cs: Any, symbolic: bool):
        """c0 + Σ_k (cc_k cos kωt + cs_k sin kωt) and its time derivative."""
        if not symbolic:
            if cc is None or self.omega == 0:
                return c0.copy(), np.zeros_like(c0)
            w = self.omega * np.arange(1, cc.shape[0] + 1)
            cos_t, sin_t = np.cos(w * t), np.sin(w * t)
            return c0 + cos_t @ cc + sin_t @ cs, (w * cos_t) @ cs - (w * sin_t) @ cc
        cos, sin = ca.cos, ca.sin
        value: Any = ca.DM(c0)
        rate: Any = ca.DM.zeros(len(c0))
        if cc is None or self.omega == 0:
            return value, rate
        for k in range(cc.shape[0]):
            wk = (k + 1) * self.omega
            ck, sk = ca.DM(cc[k]), ca.DM(cs[k])
            value = value + ck * cos(wk * t) + sk * sin(wk * t)
            rate = rate + wk * (sk * cos(wk * t) - ck * sin(wk * t))
        return value, rate

    def expressions(self, t: Any) -> tuple[Any, Any, Any]:
        """(q_d, q̇_d, u_ff) as CasADi expressions of t."""
        q, dq = self._series(t, self.q0, self.q_cos, self.q_sin, True)
        u, _ = self._series(t, self.u0, self.u_cos, self.u_sin, True)
        return q, dq, u

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q̇_d, u_ff) at time t (numbers)."""
        q, dq = self._series(t, self.q0, self.q_cos, self.q_sin, False)
        u, _ = self._series(t, self.u0, self.u_cos, self.u_sin, False)
        return np.asarray(q), np.asarray(dq), np.asarray(u)


def generalized_twin(model: PCSModel) -> PCSModel:
    """The same arm with generalized actuation (B = I), on which the paper's laws are written."""
    cfg = config_from_dict({"actuators": [{"kind": "generalized"}]}, base=model.config)
    return build_model(cfg)


def least_squares_tensions(B: Any, u_gen: Any) -> Any:
    """(BᵀB)⁻¹ Bᵀ u_gen as a CasADi expression (B of full column rank): the requested tensions."""
    return ca.solve(ca.mtimes(B.T, B), ca.mtimes(B.T, u_gen))


def clip(u: Any, u_min: Any, u_max: Any) -> Any:
    """min(max(u, u_min), u_max) as a CasADi expression."""
    return ca.fmin(ca.fmax(u, ca.DM(u_min)), ca.DM(u_max))


class CableMappedPD:
    """The paper's gravity-compensated PD (Ki = 0) or PID, mapped to cable tensions.

    A controller for :func:`pcs_sym.closed_loop` (``n_z``, ``expressions``).

    Parameters
    ----------
    model : PCSModel
        The controller's (nominal) cable-driven model: B(q).
    twin : PCSModel
        Its generalized-actuation twin (:func:`generalized_twin`), on which the law is built.
    Kp, Kd, Ki : float
        The paper's scalar gains × I.
    reference : StrainReference
        q_d(t) and q̇_d(t); the integral state is z = ∫ (q − q_d) dt.
    u_min, u_max : array_like
        Tension bounds.
    reading : str
        "paper" (default) or "physical" (see ``pcs_sym.control``).
    """

    def __init__(
        self,
        model: PCSModel,
        twin: PCSModel,
        *,
        Kp: float,
        Kd: float,
        reference: StrainReference,
        u_min: Any,
        u_max: Any,
        Ki: float = 0.0,
        reading: str = "paper",
        name: str | None = None,
    ) -> None:
        self.model, self.twin = model, twin
        self.reference = reference
        self.u_min = np.asarray(u_min, dtype=float)
        self.u_max = np.asarray(u_max, dtype=float)
        self.Kp, self.Kd, self.Ki = float(Kp), float(Kd), float(Ki)
        self.name = name or ("PID" if Ki else "PD")
        self.law = PDController(
            Kp=Kp,
            Kd=Kd,
            Ki=Ki,
            reference=Reference.setpoint(np.zeros(model.n)),
            cancel_load=True,
            compensate_gravity=True,
            reading=reading,
            name=self.name,
        )

    @property
    def n_z(self) -> int:
        return self.law.n_z

    def generalized_command(self, t: Any, q: Any, dq: Any, z: Any) -> tuple[Any, Any]:
        """The paper's u_PD (generalized force) and ż, as CasADi expressions."""
        u, _ = self.law.expressions(self.twin, t, q, dq, z)
        q_d, dq_d, _ = self.reference.expressions(t)
        u = u + self.Kp * q_d + self.Kd * dq_d
        z_dot = q - q_d if self.n_z else ca.SX(0, 1)
        return u, z_dot

    def requested(self, t: Any, q: Any, dq: Any, z: Any) -> Any:
        """The tensions the law asks for, before the clip: (BᵀB)⁻¹ Bᵀ u_PD."""
        u, _ = self.generalized_command(t, q, dq, z)
        return least_squares_tensions(self.model.B(q), u)

    def expressions(self, model: PCSModel, t: Any, q: Any, dq: Any, z: Any) -> tuple[Any, Any]:
        u, z_dot = self.generalized_command(t, q, dq, z)
        T = least_squares_tensions(self.model.B(q), u)
        return clip(T, self.u_min, self.u_max), z_dot


class ClippedLQR:
    """LQR on the linearization about q_lin (python-control ``lqr``), tensions clipped.

    u = clip(u_ff(t) − K (x − x_d(t)), u_min, u_max), K from
    ``pcs_sym.control.lqr_controller`` with the given weights. A controller for
    :func:`pcs_sym.closed_loop`.

    Parameters
    ----------
    model : PCSModel
        The controller's cable-driven model.
    q_lin : array_like
        Linearization strains (the setpoint, or a point of the trajectory).
    Q, R : array_like
        State (2n × 2n) and input (n_u × n_u) weights.
    reference : StrainReference
        x_d(t) = (q_d, q̇_d) and the feedforward u_ff(t).
    u_min, u_max : array_like
        Tension bounds.
    """

    n_z = 0

    def __init__(
        self,
        model: PCSModel,
        q_lin: Any,
        *,
        Q: Any,
        R: Any,
        reference: StrainReference,
        u_min: Any,
        u_max: Any,
        name: str = "LQR",
    ) -> None:
        self.model = model
        self.lqr = lqr_controller(model, q_lin, Q=Q, R=R)
        self.reference = reference
        self.u_min = np.asarray(u_min, dtype=float)
        self.u_max = np.asarray(u_max, dtype=float)
        self.name = name

    def requested(self, t: Any, q: Any, dq: Any, z: Any) -> Any:
        """The tensions the law asks for, before the clip: u_ff − K (x − x_d)."""
        q_d, dq_d, u_ff = self.reference.expressions(t)
        x_err = ca.vertcat(q - q_d, dq - dq_d)
        return u_ff - ca.mtimes(ca.DM(self.lqr.K), x_err)

    def expressions(self, model: PCSModel, t: Any, q: Any, dq: Any, z: Any) -> tuple[Any, Any]:
        return clip(self.requested(t, q, dq, z), self.u_min, self.u_max), ca.SX(0, 1)
