"""Linearization about an equilibrium and natural modes.

About q*: M(q*) δq̈ + V δq̇ + K_t δq = 0 with the tangent stiffness
K_t = K − ∂(F + G + B u)/∂q at q* (geometric stiffness of the loads included).
Undamped natural frequencies solve the generalized eigenproblem K_t φ = ω² M φ
(scipy ``eigh`` when K_t is symmetric, as for conservative loads; ``eig`` else). A closed
chain's modes are those on its constraint manifold, φ = Z ψ with A Z = 0 and K_t plus the
multipliers' geometric stiffness ∂²(λᵀΦ)/∂q²
(:func:`pcs_sym.constraint_analysis.reduce_to_manifold`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg

from .errors import SolverError, UsageError
from .functions import PCSModel
from .mass_check import require_positive_mass
from .statics import solve_statics, statics_residual
from .validate import vector

__all__ = ["ModesResult", "tangent_stiffness", "natural_modes", "linearize"]


@dataclass
class ModesResult:
    """Natural frequencies (Hz, ascending), mode shapes (columns), and the linearization point."""

    frequencies_hz: np.ndarray
    eigenvalues: np.ndarray
    shapes: np.ndarray
    q: np.ndarray
    stable: bool
    about: str = "the given q"


def tangent_stiffness(model: PCSModel, q: Any, u: Any = None) -> np.ndarray:
    """K_t(q) = −∂r/∂q of the static residual r = F + G + B u − K q."""
    r = statics_residual(model)
    qs = ca.SX.sym("q", model.n)
    us = ca.SX.sym("u", model.n_u)
    jac = ca.Function("Kt", [qs, us], [-ca.jacobian(r(qs, 1.0, us, ca.DM.zeros(6)), qs)])
    u_val = np.zeros(model.n_u) if u is None else vector(u, model.n_u, "u")
    return np.asarray(jac(vector(q, model.n, "q"), u_val))


def linearize(model: PCSModel, q: Any, u: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of ẋ = f(x, u), x = (q, q̇), at (q, 0, u), by exact CasADi Jacobians of fd
    (M(q) must be positive definite: :func:`pcs_sym.mass_check.require_positive_mass`)."""
    require_positive_mass(model, vector(q, model.n, "q"))
    qs, dqs, us = ca.SX.sym("q", model.n), ca.SX.sym("dq", model.n), ca.SX.sym("u", model.n_u)
    x = ca.vertcat(qs, dqs)
    f = ca.vertcat(dqs, model.fd(qs, dqs, us))
    AB = ca.Function("AB", [qs, dqs, us], [ca.jacobian(f, x), ca.jacobian(f, us)])
    u_val = np.zeros(model.n_u) if u is None else vector(u, model.n_u, "u")
    A, B = AB(vector(q, model.n, "q"), np.zeros(model.n), u_val)
    return np.asarray(A), np.asarray(B)


def _has_loads(model: PCSModel) -> bool:
    cfg = model.config
    return bool(cfg.loads) or bool(np.any(np.asarray(cfg.environment.gravity) != 0))


def natural_modes(
    model: PCSModel, q: Any = None, count: int | None = None, u: Any = None
) -> ModesResult:
    """Undamped natural modes about q (default: the equilibrium under the config's loads;
    on a closed chain always the solved equilibrium, where its loop is closed).

    ``count`` (a positive integer) keeps the lowest modes, at most n. When q is not given
    and the equilibrium does not converge, :class:`SolverError` is raised (its ``state``
    holds the statics result) rather than linearizing about a point that is not one.

    Examples
    --------
    >>> import pcs_sym
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 2}, environment={"gravity": [0, 0, 0]}, loads=[])
    >>> md = pcs_sym.natural_modes(pcs_sym.build_model(cfg), count=2)
    >>> md.frequencies_hz.shape
    (2,)
    """
    if count is not None and (
        isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1
    ):
        raise UsageError(f"count: expected a positive integer, got {count!r}")
    if q is not None:
        q, about = vector(q, model.n, "q"), "the given q"
    elif (
        _has_loads(model)
        or (u is not None and np.any(np.asarray(u) != 0))
        or model.n_lambda  # a closed chain: its loop need not close at q = 0
    ):
        st = solve_statics(model, u=u)
        if not st.converged:
            raise SolverError(
                f"no static equilibrium to linearize about: {st.message}", state=st.as_dict()
            )
        q, about = st.q, "static equilibrium under the config's loads"
    else:
        q, about = model.zeros(), "straight rod (the config has no loads and no gravity)"
    Kt = tangent_stiffness(model, q, u)
    M = require_positive_mass(model, q)
    Z = None
    if model.n_lambda:  # closed chains: the modes on the constraint manifold
        from .constraint_analysis import reduce_to_manifold

        Kt, M, Z = reduce_to_manifold(model, q, u, Kt, M)
    asym = float(np.linalg.norm(Kt - Kt.T)) / max(float(np.linalg.norm(Kt)), 1e-300)
    if asym < 1e-8:
        lam, vec = scipy.linalg.eigh(0.5 * (Kt + Kt.T), M)
    else:
        lam, vec = scipy.linalg.eig(Kt, M)
        order = np.argsort(lam.real)
        lam, vec = lam.real[order], vec[:, order].real
    stable = bool(np.all(lam > -1e-9 * np.max(np.abs(lam))))
    freqs = np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)
    k = len(freqs) if count is None else min(int(count), len(freqs))
    if Z is not None:
        vec = Z @ vec
    return ModesResult(
        frequencies_hz=freqs[:k],
        eigenvalues=lam[:k],
        shapes=vec[:, :k],
        q=q,
        stable=stable,
        about=about,
    )
