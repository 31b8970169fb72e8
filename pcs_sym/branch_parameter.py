"""A numeric config value as a CasADi symbol of the static residual: R(q, p).

Continuation (:mod:`pcs_sym.branches`) needs ∂R/∂p exactly, so the parameter p enters the
residual r(q) = F + G + B u + J_tipᵀ ℱ − K q of :func:`pcs_sym.statics.statics_residual`
as a symbol, never through a rebuilt model:

- ``loads[i].force[j]``, ``loads[i].moment[j]`` of a tip load: the residual is linear in
  the wrench, R(q, p) = r(q) + (p − p₀) J_tipᵀ ℱ(e_j), ℱ(e_j) the unit wrench of that
  component as the load applies it (base or world frame: dead; body: follower);
- ``u[k]``: actuator input k (cable tension N, pressure Pa, generalized force);
- ``environment.gravity[j]``: R(q, p) = r(q) + (p − p₀) N(q) (0, R_rᵀ e_j);
- ``rod.youngs_modulus`` of a one-material rod (G = E / (2(1 + ν)), so K ∝ E):
  R(q, p) = r(q) + (1 − p / p₀) K q.

Other paths (a rest strain, a radius) change the kinematics or the cross-section
integrals and are refused with the list above.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .dynamics import PCSModel
from .errors import UsageError
from .statics import statics_residual
from .validate import vector

__all__ = ["BranchParameter", "branch_parameter", "check_path", "PARAMETER_PATHS"]

#: The paths a branch can follow (one line, for error messages and docs).
PARAMETER_PATHS = (
    "loads[i].force[j] or loads[i].moment[j] (a tip load), u[k] (actuator input), "
    "environment.gravity[j], rod.youngs_modulus"
)

_LOAD = re.compile(r"loads\[(\d+)\]\.(force|moment)\[([0-2])\]")
_INPUT = re.compile(r"u\[(\d+)\]")
_GRAVITY = re.compile(r"environment\.gravity\[([0-2])\]")


@dataclass(frozen=True)
class BranchParameter:
    """The parameter p of a branch: its path, unit, value in the config, and R(q, p)."""

    path: str
    unit: str
    nominal: float
    residual: ca.Function  # (q, p) -> r
    u: np.ndarray  # the actuator inputs held fixed (u[k] itself replaced by p)


def check_path(path: Any) -> str:
    """``path`` if it has one of the forms of :data:`PARAMETER_PATHS` (else UsageError);
    cheap: no model needed, so the CLI checks it before building one."""
    forms = (_LOAD, _INPUT, _GRAVITY)
    if not isinstance(path, str) or not (
        path == "rod.youngs_modulus" or any(f.fullmatch(path) for f in forms)
    ):
        raise UsageError(f"--param: expected one of {PARAMETER_PATHS}; got {path!r}")
    return path


def branch_parameter(model: PCSModel, path: str, u: Any = None) -> BranchParameter:
    """R(q, p) for the config path ``path`` (see the module docstring for the paths).

    Examples
    --------
    >>> import pcs_sym
    >>> from pcs_sym.branch_parameter import branch_parameter
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 1})
    >>> bp = branch_parameter(pcs_sym.build_model(cfg), "loads[0].force[1]")
    >>> bp.nominal, bp.unit
    (10.0, 'N')
    """
    check_path(path)
    u0 = np.zeros(model.n_u) if u is None else vector(u, model.n_u, "u")
    q = ca.SX.sym("q", model.n)
    p = ca.SX.sym("p")
    r = statics_residual(model)
    zero_w = ca.DM.zeros(6)
    cfg = model.config
    if m := _LOAD.fullmatch(path):
        i, what, j = int(m.group(1)), m.group(2), int(m.group(3))
        if i >= len(cfg.loads):
            raise UsageError(f"--param: {path}: the config has {len(cfg.loads)} load(s)")
        ld = cfg.loads[i]
        if abs(ld.at - cfg.rod.length) > 1e-12 * max(1.0, cfg.rod.length):
            raise UsageError(
                f"--param: {path}: expected a tip load (kind tip_wrench), got a load at {ld.at:g} m"
            )
        nominal = float((ld.force if what == "force" else ld.moment)[j])
        e = np.zeros(3)
        e[j] = 1.0
        offset = 3 if what == "force" else 0
        if ld.frame == "body":  # follower: the body wrench itself
            unit_wrench = np.zeros(6)
            unit_wrench[offset + j] = 1.0
            extra = ca.mtimes(model.tip_jacobian(q).T, ca.DM(unit_wrench))
            R = r(q, 1.0, u0, zero_w) + (p - nominal) * extra
        else:
            if ld.frame == "world":
                e = np.asarray(cfg.base.rotation, dtype=float).T @ e
            w = np.zeros(6)
            w[offset : offset + 3] = e
            R = r(q, 1.0, u0, (p - nominal) * ca.DM(w))
        unit = "N" if what == "force" else "N·m"
    elif m := _INPUT.fullmatch(path):
        k = int(m.group(1))
        if k >= model.n_u:
            raise UsageError(f"--param: {path}: the model has {model.n_u} actuator input(s)")
        nominal = float(u0[k])
        us = ca.vertcat(*[p if i == k else float(u0[i]) for i in range(model.n_u)])
        R = r(q, 1.0, us, zero_w)
        unit = {"cable": "N", "chamber": "Pa"}.get(_actuator_kind(cfg, k), "N or N·m")
    elif m := _GRAVITY.fullmatch(path):
        j = int(m.group(1))
        nominal = float(cfg.environment.gravity[j])
        e = np.zeros(3)
        e[j] = 1.0
        twist = np.concatenate([np.zeros(3), np.asarray(cfg.base.rotation, dtype=float).T @ e])
        R = r(q, 1.0, u0, zero_w) + (p - nominal) * ca.mtimes(model.N(q), ca.DM(twist))
        unit = "m/s^2"
    else:  # rod.youngs_modulus (check_path admits nothing else)
        moduli = {seg.youngs_modulus for seg in cfg.rod.segment_configs}
        if len(moduli) != 1:
            raise UsageError(
                f"--param: {path}: expected a rod of one material, got {len(moduli)} moduli"
            )
        nominal = float(cfg.rod.youngs_modulus)
        K = ca.DM(model.K_matrix)
        R = r(q, 1.0, u0, zero_w) + (1.0 - p / nominal) * ca.mtimes(K, q)
        unit = "Pa"
    fn = ca.Function("branch_residual", [q, p], [R], ["q", "p"], ["r"])
    return BranchParameter(path=path, unit=unit, nominal=nominal, residual=fn, u=u0)


def _actuator_kind(cfg: Any, k: int) -> str:
    kinds = [a.kind for a in cfg.actuators]
    return kinds[k] if k < len(kinds) else "generalized"
