"""Feedback laws for PCS arms (paper § Multivariable Control), as CasADi expressions.

A controller has ``n_z`` integrator states and
``expressions(model, t, q, dq, z) -> (u, z_dot)``, so the same law serves
simulation, linearization, code generation and MPC comparisons; the named laws of the
CLI and the sweeps are in :mod:`pcs_sym.control.registry`.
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
from .registry import Controller, ControllerEntry, ControllerOptions, make_controller, register

__all__ = [
    "READINGS",
    "Controller",
    "ControllerEntry",
    "ControllerOptions",
    "register",
    "make_controller",
    "LQRController",
    "PDController",
    "SlotineLiController",
    "adaptive_lyapunov_function",
    "Reference",
    "actuator_input",
    "lqr_controller",
    "lyapunov_function",
]
