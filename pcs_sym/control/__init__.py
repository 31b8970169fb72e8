"""Feedback laws for PCS arms (paper § Multivariable Control), as CasADi expressions.

A controller has ``n_z`` integrator states and
``expressions(model, t, q, dq, z) -> (u, z_dot)``, so the same law serves
simulation, linearization, code generation and MPC comparisons.
"""

from .adaptive import SlotineLiController, adaptive_lyapunov_function
from .laws import (
    READINGS,
    LQRController,
    PDController,
    Reference,
    actuator_input,
    lqr_controller,
    lyapunov_function,
)

__all__ = [
    "READINGS",
    "LQRController",
    "PDController",
    "SlotineLiController",
    "adaptive_lyapunov_function",
    "Reference",
    "actuator_input",
    "lqr_controller",
    "lyapunov_function",
]
