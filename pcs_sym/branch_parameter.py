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
  R(q, p) = r(q) + (1 − p / p₀) K q;
- ``rod.rest_strain[j]`` (component j of ξ* in every section; a modelled mode of a
  constant-strain basis): with q measured from the config's rest strain ξ*₀ (so the
  kinematics ξ = ξ*₀ + B q do not change), the elastic force is K (q − Bᵀ Δξ*), and
  R(q, p) = r(q) + (p − p₀) K d, d_i = B_iᵀ e_j. The points' q are then deviations from ξ*₀;
- ``tip_position[j]`` with ``free = k`` (the tip held, an input solved for): the unknowns are
  x = (q, u_k) and R(x, p) = (r(q, u), p_tip,j(q) − p), p_tip the world tip position. A fold
  of this branch in p is a tip coordinate that no u_k reaches beyond: an extreme point of the
  workspace along the edge of the input box where the other inputs are held (docs/branches.md).

Other paths (a radius, a density) change the cross-section integrals and are refused
with the list above.

On a closed chain (``[[constraints]]``) the multipliers μ of the rows kept are unknowns as
well (:func:`pcs_sym.statics.constrained_residual`): x = (q, [u_k,] μ) and
R(x, p) = (R_q − Aᵀμ, [the held tip,] Φ(q)), A = ∂Φ/∂q (docs/constraints.md).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .errors import UsageError
from .functions import PCSModel
from .statics import constraint_equations, statics_residual
from .validate import vector

__all__ = ["BranchParameter", "branch_parameter", "check_path", "PARAMETER_PATHS"]

#: The paths a branch can follow (one line, for error messages and docs).
PARAMETER_PATHS = (
    "loads[i].force[j] or loads[i].moment[j] (a tip load), u[k] (actuator input), "
    "environment.gravity[j], rod.youngs_modulus, rod.rest_strain[j] (a modelled mode, "
    "every section), tip_position[j] (the world tip coordinate held, with --free k)"
)

_LOAD = re.compile(r"loads\[(\d+)\]\.(force|moment)\[([0-2])\]")
_INPUT = re.compile(r"u\[(\d+)\]")
_GRAVITY = re.compile(r"environment\.gravity\[([0-2])\]")
_REST = re.compile(r"rod\.rest_strain\[([0-5])\]")
_TIP = re.compile(r"tip_position\[([0-2])\]")


@dataclass(frozen=True)
class BranchParameter:
    """The parameter p of a branch: its path, unit, value in the config, and R(q, p)."""

    path: str
    unit: str
    nominal: float
    residual: ca.Function  # (x, p) -> r; x = q, or (q, u_k) with ``free``
    u: np.ndarray  # the actuator inputs held fixed (u[k] itself replaced by p)
    free: int | None = None  # the input solved for (tip_position[j] only)
    multipliers: int = 0  # the constraint rows kept, whose μ are the last unknowns

    def unknowns(self, q: np.ndarray, mu: Any = None) -> np.ndarray:
        """x of the equilibrium q at the held inputs u (and multipliers μ of a closed chain)."""
        x = q if self.free is None else np.concatenate([q, [self.u[self.free]]])
        if not self.multipliers:
            return x
        return np.concatenate([x, np.zeros(self.multipliers) if mu is None else mu])

    def inputs(self, x: np.ndarray, n: int, p: float) -> np.ndarray:
        """The actuator inputs at the point (x, p) of a model with n strain coordinates."""
        u = self.u.copy()
        if self.free is not None:
            u[self.free] = x[n]
        elif m := _INPUT.fullmatch(self.path):
            u[int(m.group(1))] = p
        return u


def check_path(path: Any) -> str:
    """``path`` if it has one of the forms of :data:`PARAMETER_PATHS` (else UsageError);
    cheap: no model needed, so the CLI checks it before building one."""
    forms = (_LOAD, _INPUT, _GRAVITY, _REST, _TIP)
    if not isinstance(path, str) or not (
        path == "rod.youngs_modulus" or any(f.fullmatch(path) for f in forms)
    ):
        raise UsageError(f"--param: expected one of {PARAMETER_PATHS}; got {path!r}")
    return path


def branch_parameter(
    model: PCSModel, path: str, u: Any = None, free: int | None = None
) -> BranchParameter:
    """R(q, p) for the config path ``path`` (see the module docstring for the paths);
    ``free``: the input solved for when the path is ``tip_position[j]``.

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
    return _closed(model, _open_chain(model, path, u0, free))


def _closed(model: PCSModel, bp: BranchParameter) -> BranchParameter:
    """``bp`` with the multipliers μ of the kept rows as unknowns (module docstring)."""
    if not model.n_lambda:
        return bp
    m = len(model.constraint_terms.keep)
    x = ca.SX.sym("x", int(bp.residual.size1_in(0)) + m)
    p = ca.SX.sym("p")
    q, mu = x[: model.n], x[x.shape[0] - m :]
    R = bp.residual(x[: x.shape[0] - m], p)
    phi, A = constraint_equations(model)(q)
    R = ca.vertcat(R[: model.n] - ca.mtimes(A.T, mu), R[model.n :], phi)
    fn = ca.Function("branch_residual", [x, p], [R], ["x", "p"], ["r"])
    return BranchParameter(bp.path, bp.unit, bp.nominal, fn, bp.u, bp.free, m)


def _open_chain(model: PCSModel, path: str, u0: np.ndarray, free: int | None) -> BranchParameter:
    """R(x, p) of the path without the constraints' terms."""
    if m := _TIP.fullmatch(path):
        return _held_tip(model, path, int(m.group(1)), u0, free)
    if free is not None:
        raise UsageError(f"--free: expected only with --param tip_position[j], got {path}")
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
        if ld.rod != "rod":  # the held parameter enters at the [rod]'s tip (tip_jacobian)
            raise UsageError(
                f"--param: {path}: expected a tip load on [rod], got a load on {ld.rod!r}"
            )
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
        unit = {"cable": "N", "tendon": "N", "chamber": "Pa"}.get(
            _actuator_kind(cfg, k), "N or N·m"
        )
    elif m := _GRAVITY.fullmatch(path):
        j = int(m.group(1))
        nominal = float(cfg.environment.gravity[j])
        e = np.zeros(3)
        e[j] = 1.0
        twist = np.concatenate([np.zeros(3), np.asarray(cfg.base.rotation, dtype=float).T @ e])
        R = r(q, 1.0, u0, zero_w) + (p - nominal) * ca.mtimes(model.N(q), ca.DM(twist))
        unit = "m/s^2"
    elif m := _REST.fullmatch(path):
        R, nominal = _rest_strain_residual(model, int(m.group(1)), q, p, r(q, 1.0, u0, zero_w))
        unit = "1/m" if int(m.group(1)) < 3 else "1"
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


def _held_tip(
    model: PCSModel, path: str, j: int, u0: np.ndarray, free: int | None
) -> BranchParameter:
    """R(x, p) = (r(q, u), p_tip,j(q) − p), x = (q, u_k) (module docstring)."""
    from .statics import solve_statics

    if free is None or not isinstance(free, int) or isinstance(free, bool):
        raise UsageError(f"--free: {path} needs the input solved for (--free k), got {free!r}")
    if not 0 <= free < model.n_u:
        raise UsageError(f"--free: expected an input index below {model.n_u}, got {free}")
    x = ca.SX.sym("x", model.n + 1)
    q, p = x[: model.n], ca.SX.sym("p")
    us = ca.vertcat(*[x[model.n] if i == free else float(u0[i]) for i in range(model.n_u)])
    tip = model.tip_pose(q)[j, 3]
    R = ca.vertcat(statics_residual(model)(q, 1.0, us, ca.DM.zeros(6)), tip - p)
    st = solve_statics(model, u=u0)
    nominal = float(st.tip_position[j]) if st.converged else float("nan")
    fn = ca.Function("branch_residual", [x, p], [R], ["x", "p"], ["r"])
    return BranchParameter(path=path, unit="m", nominal=nominal, residual=fn, u=u0, free=free)


def _rest_strain_residual(model: PCSModel, j: int, q: Any, p: Any, r0: Any) -> tuple[Any, float]:
    """R(q, p) and p₀ for component j of the rest strain (module docstring)."""
    path = f"rod.rest_strain[{j}]"
    basis = model.basis
    if basis.variable:
        raise UsageError(f"--param: {path}: expected a constant-strain (PCS) basis")
    rests = {float(model.model.section_rest(i)[j]) for i in range(len(basis.slices))}
    if len(rests) != 1:
        raise UsageError(f"--param: {path}: expected the same rest strain in every section")
    d = np.zeros(model.n)
    for B, sl in zip(basis.B, basis.slices, strict=True):
        if not np.any(B[j, :]):
            names = ("kx", "ky", "kz", "ex", "ey", "ez")
            raise UsageError(f"--param: {path}: {names[j]} is not among the strain modes")
        d[sl] = B[j, :]
    nominal = rests.pop()
    return r0 + (p - nominal) * ca.mtimes(ca.DM(model.K_matrix), ca.DM(d)), nominal


def _actuator_kind(cfg: Any, k: int) -> str:
    kinds = [a.kind for a in cfg.actuators]
    return kinds[k] if k < len(kinds) else "generalized"
