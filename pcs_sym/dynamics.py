"""Compatibility names: the model bundle now lives in :mod:`pcs_sym.functions`.

``from pcs_sym.dynamics import PCSModel, build_model`` keeps working; the resolved
numeric model is :mod:`pcs_sym.model` and the algorithms are :mod:`pcs_sym.algorithms`.
"""

from __future__ import annotations

from .errors import ShapeError
from .functions import CheckedFunction, PCSModel, build_model
from .model import THETA_KINDS, cross_section_matrices

__all__ = [
    "ShapeError",
    "CheckedFunction",
    "PCSModel",
    "build_model",
    "cross_section_matrices",
    "THETA_KINDS",
]
