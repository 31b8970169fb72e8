"""Shared pieces of the command line: the config and model of ``--config``, JSON output."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..config import RobotConfig, load_config, octopus_arm
from ..errors import UsageError
from ..functions import build_model
from ..mass_check import require_positive_mass
from ..rest_shape import rest_shape_warnings

__all__ = [
    "UsageError",
    "cli_config",
    "cli_model",
    "check_writable_dir",
    "estimate_build_seconds",
    "BUILD_WARN_S",
    "BUILD_LIMIT_S",
    "to_jsonable",
    "print_table",
]

#: Estimated model-build times above which the CLI warns (with the estimate) on stderr ...
BUILD_WARN_S = 30.0
#: ... and refuses unless ``--force`` (documented in each command's ``--force`` help).
BUILD_LIMIT_S = 600.0


def cli_config(args: argparse.Namespace) -> RobotConfig:
    """The configuration of ``--config`` (default: the paper's arm), read once per command.

    The file is read a single time and the result kept on ``args``, so that a pipe or a
    process substitution (``--config /dev/stdin``, ``--config <(...)``) gives one config.
    """
    cached = getattr(args, "_config", None)
    if cached is not None:
        return cached
    path = getattr(args, "config", None)
    if path is not None and not str(path).strip():
        raise UsageError("--config: expected a TOML file, got an empty path")
    cfg = load_config(path) if path is not None else octopus_arm()
    args._config = cfg
    return cfg


def estimate_build_seconds(cfg: RobotConfig) -> float:
    """Estimated wall time of ``build_model(cfg)``, s: c0 + c1·P·n + c2·P·n².

    P is the number of quadrature points (sections × points per section), n the number of
    strain coordinates: the expression graphs grow with P·n and the symbolic factorizations
    of M with one more factor n. The constants are a non-negative least-squares fit to
    ``build_model`` wall times measured on the development machine (2 shared cores, loaded)
    for the octopus arm with 1–32 sections, planar and all six modes, 5 and 10 Gauss
    points: 17 s for 32 sections × 6 modes (n = 192, estimate 17 s), 2.8 s for 16 (estimate
    4.5 s). Expect a factor of about 3 either way; refit when the build changes.

    A variable strain basis of degree p has d = p + 1 functions per mode (n grows d-fold)
    and needs at least d Gauss points per section to integrate M (P counts
    max(quadrature_points, d) per section); its graphs cost more per point and coordinate,
    the term c3·P·n·(1 − 1/d) (zero for the constant basis). c3 from ``build_model`` of one
    planar section, monomial basis, d Gauss points: 4.1 s at p = 10 (estimate 4.6 s),
    20 s at p = 20 (16 s), 30 s at p = 30 (35 s).
    """
    rod = cfg.rod
    d = basis_functions_per_mode(cfg)
    n = rod.sections * len(rod.strain_modes) * d
    points = rod.sections * max(rod.quadrature_points, d)
    basis = _BUILD_C3 * points * n * (1.0 - 1.0 / d)
    return _BUILD_C0 + _BUILD_C1 * points * n + _BUILD_C2 * points * n**2 + basis


_BUILD_C0, _BUILD_C1, _BUILD_C2, _BUILD_C3 = 0.5, 2.4e-4, 1.3e-6, 1.2e-2


def basis_functions_per_mode(cfg: RobotConfig) -> int:
    """d = degree + 1 strain functions per mode and section (1: piecewise constant)."""
    return int(cfg.rod.strain_basis[1]) + 1


#: The commands that carry ``[[constraints]]`` (docs/constraints.md); the others refuse a
#: closed chain with exit 2 rather than ignore it.
CONSTRAINED_COMMANDS = (
    "info",
    "statics",
    "modes",
    "check",
    "simulate",
    "render",
    "reach",
    "workspace",
    "export",
    "branches",
    "codegen",
    "identify",
)


def _refuse_constraints(cfg: Any, args: argparse.Namespace) -> None:
    from ..constraints import require_unconstrained

    command = getattr(args, "command", None)
    if command not in CONSTRAINED_COMMANDS:
        require_unconstrained(cfg, f"pcs-sym {command}")


def cli_model(args: argparse.Namespace, *, positive_mass: bool = True) -> Any:
    """The model of ``--config``, behind the size guard.

    Builds estimated above :data:`BUILD_WARN_S` print the estimate on stderr; above
    :data:`BUILD_LIMIT_S` they are refused unless ``--force``. A rest shape that folds
    through itself (:func:`pcs_sym.rest_shape.rest_shape_warnings`) is a warning on stderr.
    A mass matrix M(0) that is not positive definite is refused (ConfigError naming the
    quadrature, :func:`pcs_sym.mass_check.require_positive_mass`) unless ``positive_mass`` is
    False (``info``, and ``check``, which measures it).
    """
    cached = getattr(args, "_model", None)
    if cached is not None:
        if positive_mass:
            require_positive_mass(cached, cached.zeros(), "q = 0")
        return cached
    cfg = cli_config(args)
    _refuse_constraints(cfg, args)
    estimate = estimate_build_seconds(cfg)
    d = basis_functions_per_mode(cfg)
    size = f"n = {cfg.rod.sections * len(cfg.rod.strain_modes) * d}, " + (
        f"{cfg.rod.sections} x {max(cfg.rod.quadrature_points, d)} quadrature points"
    )
    if estimate > BUILD_LIMIT_S and not getattr(args, "force", False):
        raise UsageError(
            f"--config: building this model ({size}) is estimated at {estimate:.0f} s, "
            f"above the {BUILD_LIMIT_S:.0f} s limit; pass --force to build it anyway"
        )
    if estimate > BUILD_WARN_S:
        sys.stderr.write(
            f"pcs-sym: warning: building the model ({size}) is estimated at {estimate:.0f} s\n"
        )
    model = build_model(cfg)
    for warning in rest_shape_warnings(model):  # a possible model of an impossible rod
        sys.stderr.write(f"pcs-sym: warning: {warning}\n")
    args._model = model
    if positive_mass:  # every factorization of M fails on it, some only after a long run
        require_positive_mass(model, model.zeros(), "q = 0")
    return model


def check_writable_dir(path: Any, option: str) -> Path:
    """``path`` as a folder that exists and is writable, or can be created (else UsageError).

    Checks only: nothing is left behind (an empty probe folder is made and removed). Call it
    before any computation, so that an unwritable ``--out`` costs nothing.
    """
    if path is None or not str(path).strip():
        raise UsageError(f"{option}: expected a folder, got an empty path")
    folder = Path(path)
    probe = folder
    while not probe.exists():  # the deepest existing ancestor must be a writable folder
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        what = "is a file, not a directory" if probe == folder else f"{probe} is not a directory"
        raise UsageError(f"{option}: cannot write to {folder}: {what}")
    try:  # a real attempt (os.access does not see read-only mounts or /proc for root)
        os.rmdir(tempfile.mkdtemp(prefix=".pcs-sym-probe-", dir=probe))
    except OSError:
        raise UsageError(f"{option}: cannot write to {folder}: {probe} is not writable") from None
    return folder


def to_jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return value if np.isfinite(value) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, float) for v in value):
        return "[" + ", ".join(f"{v:.6g}" for v in value) + "]"
    return str(value)


def print_table(result: dict[str, Any]) -> None:
    width = max((len(k) for k in result), default=0)
    for key, value in result.items():
        if isinstance(value, dict):
            print(f"{key}:")
            for k2, v2 in value.items():
                print(f"  {k2:<{width}}  {_fmt(v2)}")
        else:
            print(f"{key:<{width}}  {_fmt(value)}")
