"""The model in other tools: python-control, do-mpc, serialized CasADi Functions."""

from .control import OUTPUTS, io_functions, linearize_ss, to_nlsys
from .dompc import actuator_bounds, apply_actuator_bounds, to_do_mpc
from .export import export_functions

__all__ = [
    "OUTPUTS",
    "actuator_bounds",
    "apply_actuator_bounds",
    "export_functions",
    "io_functions",
    "linearize_ss",
    "to_do_mpc",
    "to_nlsys",
]
