"""Linearity in the parameters: the regressor Y, base parameters and identification.

The PCS dynamics are linear in the parameter vector Θ of
:func:`pcs_sym.dynamics.theta_layout` (paper, Property 4; Slotine & Li 1987 for
the reference form):

    Y(q, q̇, q̈) Θ   = M q̈ + C q̇ + D q̇ + K q + V q̇ − G          (= B u + F)
    Y_r(q, q̇, q̇_r, q̈_r) Θ = M q̈_r + C̄(q, q̇) q̇_r + D(q, q̇) q̇_r + K q + V q̇_r − G

Θ per section i (names ``s{i}.…``): the diagonal of 𝕄_a = 𝕄 + 𝕄_f
(ρIx, ρIy, ρIz, ρA three times, with the added mass when submerged), of Σ
(G Ix, E Iy, E Iz, E A, G A, G A), of Υ (μ Ix, 3μ Iy, 3μ Iz, 3μ A, μ A, μ A),
and the buoyant weight per length w = (ρ − ρ_f) A; then the drag coefficients
C_d, C_ax. The applied loads F and the actuation B u are known inputs, not
parameters. Y = ∂τ/∂Θ is taken symbolically from the same assembly that
builds the model (:meth:`PCSModel.assemble`), so there is no second
implementation of the dynamics, and Y is checked not to depend on Θ.

Base parameters (the identifiable combinations) come from a QR decomposition
with column pivoting of regressors stacked over random states, as Pinocchio
does for rigid robots; identification solves a weighted least-squares
problem on a simulated, persistently exciting trajectory.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .dynamics import CheckedFunction, PCSModel

__all__ = [
    "regressor_function",
    "slotine_li_regressor",
    "applied_force",
    "stack_regressor",
    "random_states",
]


# ---------------------------------------------------------------- regressors


def _theta_assembly(model: PCSModel) -> tuple[ca.SX, dict[str, Any]]:
    """Θ as an SX symbol and the model's dynamics assembled in it (cached on the model)."""
    cached = model._expr.get("theta_assembly")
    if cached is None:
        theta = ca.SX.sym("theta", len(model.theta_nominal))
        cached = (theta, model.assemble(theta))
        model._expr["theta_assembly"] = cached
    return cached


def _jacobian_in_theta(tau: ca.SX, theta: ca.SX, what: str) -> ca.SX:
    Y = ca.jacobian(tau, theta)
    if ca.depends_on(Y, theta):
        raise RuntimeError(f"{what}: the dynamics are not linear in Θ (Y depends on Θ)")
    return Y


def regressor_function(model: PCSModel) -> ca.Function:
    """The regressor Y(q, q̇, q̈) (n × len Θ), with Y Θ = M q̈ + C q̇ + D q̇ + K q + V q̇ − G.

    Built as ``jacobian(τ(Θ), Θ)`` of the model's own assembly; raises
    ``RuntimeError`` if the result depends on Θ (the dynamics would not be
    linear in the parameters). ``model.Y`` calls this once and caches it.

    Parameters
    ----------
    model : PCSModel

    Returns
    -------
    casadi.Function
        ``Y(q, dq, ddq) -> Y``, numeric calls shape-checked.

    Examples
    --------
    >>> import numpy as np, pcs_sym
    >>> model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))
    >>> q, dq, ddq = 0.1 * np.ones(6), np.ones(6), np.ones(6)
    >>> tau = np.asarray(model.id(q, dq, ddq) + model.F(q)).ravel()
    >>> Y = np.asarray(model.Y(q, dq, ddq))
    >>> bool(np.allclose(Y @ model.theta_nominal, tau, rtol=1e-12))
    True
    """
    theta, ex = _theta_assembly(model)
    q, dq = model.q, model.dq
    ddq = ca.SX.sym("ddq", model.n)
    tau = (
        ca.mtimes(ex["M"], ddq)
        + ex["bias"]
        + ca.mtimes(ex["D"], dq)
        + ca.mtimes(ex["K"], q)
        + ca.mtimes(ex["V"], dq)
        - ex["G"]
    )
    Y = _jacobian_in_theta(tau, theta, "Y")
    return CheckedFunction(ca.Function("Y", [q, dq, ddq], [Y], ["q", "dq", "ddq"], ["Y"]))


def slotine_li_regressor(model: PCSModel) -> ca.Function:
    """The Slotine–Li regressor Y_r(q, q̇, q̇_r, q̈_r) for adaptive control.

    Y_r Θ = M(q) q̈_r + C̄(q, q̇) q̇_r + D(q, q̇) q̇_r + K q + V q̇_r − G(q), with C̄
    the skew form (Ṁ − 2C̄ skew-symmetric, which the adaptive-control
    Lyapunov argument needs). Y_r(q, q̇, q̇, q̈) = Y(q, q̇, q̈). Cached on the model.

    Parameters
    ----------
    model : PCSModel

    Returns
    -------
    casadi.Function
        ``Y_r(q, dq, dq_r, ddq_r) -> Y_r``.

    Examples
    --------
    >>> import numpy as np, pcs_sym
    >>> model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))
    >>> Yr = pcs_sym.regressor.slotine_li_regressor(model)
    >>> x = 0.1 * np.arange(6)
    >>> bool(np.allclose(np.asarray(Yr(x, x, x, x)), np.asarray(model.Y(x, x, x))))
    True
    """
    cached = model._expr.get("Y_r")
    if cached is not None:
        return cached
    theta, ex = _theta_assembly(model)
    q, dq = model.q, model.dq
    dq_r = ca.SX.sym("dq_r", model.n)
    ddq_r = ca.SX.sym("ddq_r", model.n)
    tau = (
        ca.mtimes(ex["M"], ddq_r)
        + ca.mtimes(ex["C_bar"], dq_r)
        + ca.mtimes(ex["D"], dq_r)
        + ca.mtimes(ex["K"], q)
        + ca.mtimes(ex["V"], dq_r)
        - ex["G"]
    )
    Y_r = _jacobian_in_theta(tau, theta, "Y_r")
    fn = CheckedFunction(
        ca.Function("Y_r", [q, dq, dq_r, ddq_r], [Y_r], ["q", "dq", "dq_r", "ddq_r"], ["Y_r"])
    )
    model._expr["Y_r"] = fn
    return fn


def applied_force(model: PCSModel, q: Any, u: Any) -> np.ndarray:
    """The known right-hand side τ = B(q) u + F(q) that Y Θ equals (generalized forces)."""
    q = np.asarray(q, dtype=float).reshape(model.n)
    u = np.asarray(u, dtype=float).reshape(model.n_u)
    force = np.asarray(model.F(q), dtype=float).ravel()
    if model.n_u:
        force = force + np.asarray(model.B(q), dtype=float) @ u
    return force


def stack_regressor(model: PCSModel, q: Any, dq: Any, ddq: Any) -> np.ndarray:
    """Y evaluated at K states (arrays K × n) and stacked into a (K n) × len Θ matrix."""
    q, dq, ddq = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, dq, ddq))
    Y = model.Y
    return np.vstack(
        [np.asarray(Y(a, b, c), dtype=float) for a, b, c in zip(q, dq, ddq, strict=True)]
    )


def random_states(
    model: PCSModel,
    samples: int,
    seed: int = 0,
    *,
    strain_range: float = 0.5,
    rate_range: float = 1.0,
    accel_range: float = 10.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seeded uniform samples q ∈ [−R, R]ⁿ, q̇ ∈ [−R_v, R_v]ⁿ, q̈ ∈ [−R_a, R_a]ⁿ.

    Each coordinate in its own unit (1/m for curvatures, 1 for stretch and
    shear; per second and per second squared for rates).

    Returns
    -------
    q, dq, ddq : ndarray, each (samples, n)
    """
    if samples <= 0:
        raise ValueError(f"samples: expected a positive integer, got {samples}")
    for name, value in (
        ("strain_range", strain_range),
        ("rate_range", rate_range),
        ("accel_range", accel_range),
    ):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name}: expected a positive finite number, got {value}")
    rng = np.random.default_rng(seed)
    shape = (samples, model.n)
    return (
        rng.uniform(-strain_range, strain_range, shape),
        rng.uniform(-rate_range, rate_range, shape),
        rng.uniform(-accel_range, accel_range, shape),
    )


# ---------------------------------------------------------------- moved to identification.py

_MOVED = (
    "BaseParameters",
    "base_parameters",
    "base_parameters_from_matrix",
    "ExcitationData",
    "sum_of_sines",
    "simulate_excitation",
    "IdentificationResult",
    "identify",
)


def __getattr__(name: str) -> Any:
    """Thin re-export of what moved to :mod:`pcs_sym.identification` (lazy: no import cycle)."""
    if name in _MOVED:
        from . import identification

        return getattr(identification, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
