"""The model in other tools: python-control, do-mpc, serialized CasADi Functions."""

from .export import export_functions

__all__ = ["export_functions"]
