"""pcs-sym: symbolic piecewise-constant-strain (discrete Cosserat) soft-robot models in CasADi.

Build a model with :func:`build_model` from a :class:`RobotConfig`
(:func:`octopus_arm`, :func:`load_config`, :func:`config_from_dict`): the
configuration is resolved once into an immutable numeric :class:`Model`
(:func:`resolve`), the algorithms of :mod:`pcs_sym.algorithms` read it, and every
quantity of the dynamics is a named ``casadi.Function`` on the returned
:class:`PCSModel`.
"""

from . import sweep  # the package, callable: pcs_sym.sweep(spec, out, ...) runs a sweep
from .batch_rollouts import Rollouts, rollouts
from .branches import ContinuationResult, continuation
from .config import (
    PLANAR_MODES,
    STRAIN_NAMES,
    ActuatorConfig,
    BaseConfig,
    ConfigError,
    EnvironmentConfig,
    LoadConfig,
    RobotConfig,
    RodConfig,
    config_from_dict,
    config_hash,
    load_config,
    octopus_arm,
)
from .errors import ShapeError, UsageError
from .functions import CheckedFunction, Functions, PCSModel, build_model
from .identification import identify
from .interop import export_functions, to_do_mpc, to_nlsys
from .interop.control import linearize_ss as linearize  # contract: a control.StateSpace
from .inverse_statics import InverseStaticsResult, inverse_statics
from .modal import ModesResult, natural_modes, tangent_stiffness
from .model import Model, cross_section_matrices, resolve
from .statics import StaticsResult, solve_statics

__version__ = "0.1.0"

_RENDER = ("animate", "export_vtk")


def __getattr__(name: str) -> object:
    """``pcs_sym.animate``, ``pcs_sym.export_vtk`` from :mod:`pcs_sym.render`, imported (with
    matplotlib) only when asked; the package itself is ``pcs_sym.render``."""
    if name in _RENDER:
        import importlib

        return getattr(importlib.import_module("pcs_sym.render"), name)
    raise AttributeError(f"module 'pcs_sym' has no attribute {name!r}")


__all__ = [
    "PLANAR_MODES",
    "STRAIN_NAMES",
    "ActuatorConfig",
    "BaseConfig",
    "CheckedFunction",
    "ConfigError",
    "ContinuationResult",
    "EnvironmentConfig",
    "InverseStaticsResult",
    "LoadConfig",
    "Model",
    "ModesResult",
    "Functions",
    "PCSModel",
    "RobotConfig",
    "RodConfig",
    "Rollouts",
    "ShapeError",
    "StaticsResult",
    "UsageError",
    "build_model",
    "config_from_dict",
    "config_hash",
    "continuation",
    "export_functions",
    "to_do_mpc",
    "to_nlsys",
    "animate",
    "export_vtk",
    "inverse_statics",
    "cross_section_matrices",
    "identify",
    "linearize",
    "load_config",
    "natural_modes",
    "octopus_arm",
    "resolve",
    "rollouts",
    "solve_statics",
    "sweep",
    "tangent_stiffness",
    "__version__",
]
