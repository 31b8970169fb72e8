"""Linearity in the parameters: the regressor Y (identification: :mod:`pcs_sym.identification`).

The PCS dynamics are linear in the parameter vector Θ of
:class:`pcs_sym.model.ThetaLayout` (paper, Property 4; Slotine & Li 1987 for
the reference form):

    Y(q, q̇, q̈) Θ   = M q̈ + C q̇ + D q̇ + K q + V q̇ − G          (= B u + F)
    Y_r(q, q̇, q̇_r, q̈_r) Θ = M q̈_r + C̄(q, q̇) q̇_r + D(q, q̇) q̇_r + K q + V q̇_r − G

Θ per section i (names ``s{i}.…``): the diagonal of 𝕄_a = 𝕄 + 𝕄_f
(ρIx, ρIy, ρIz, ρA three times, with the added mass when submerged), of Σ
(G Ix, E Iy, E Iz, E A, G A, G A), of Υ (μ Ix, 3μ Iy, 3μ Iz, 3μ A, μ A, μ A),
and the buoyant weight per length w = (ρ − ρ_f) A; then the drag coefficients
C_d, C_ax. The applied loads F and the actuation B u are known inputs, not
parameters. Y and Y_r are the model's (``model.Y``, ``model.Y_r``, by the
recursive algorithms of :mod:`pcs_sym.algorithms.regressor`), so there is no
second implementation of the dynamics.

Base parameters and identification from sampled data live in
:mod:`pcs_sym.identification`, which builds on the regressors here.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .algorithms.regressor import jacobian_in_theta
from .functions import PCSModel

__all__ = [
    "regressor_function",
    "slotine_li_regressor_function",
    "slotine_li_regressor",
    "applied_force",
    "stack_regressor",
    "random_states",
]


# ---------------------------------------------------------------- regressors


def _jacobian_in_theta(tau: ca.SX, theta: ca.SX, what: str) -> ca.SX:
    return jacobian_in_theta(tau, theta, what)


def regressor_function(model: PCSModel) -> ca.Function:
    """The regressor Y(q, q̇, q̈) (n × len Θ), with Y Θ = M q̈ + C q̇ + D q̇ + K q + V q̇ − G.

    ``model.Y``: the recursion of :func:`pcs_sym.algorithms.regressor.regressor` (the
    wrench columns ∂f/∂Θ through the RNEA's backward pass), built once per model.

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
    return model.Y


def slotine_li_regressor_function(model: PCSModel) -> ca.Function:
    """The Slotine–Li regressor Y_r(q, q̇, q̇_r, q̈_r) for adaptive control (``model.Y_r``).

    Y_r Θ = M(q) q̈_r + C̄(q, q̇) q̇_r + D(q, q̇) q̇_r + K q + V q̇_r − G(q), with C̄
    the skew form (Ṁ − 2C̄ skew-symmetric, which the adaptive-control
    Lyapunov argument needs). Y_r(q, q̇, q̇, q̈) = Y(q, q̇, q̈).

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
    >>> Yr = pcs_sym.regressor.slotine_li_regressor_function(model)
    >>> x = 0.1 * np.arange(6)
    >>> bool(np.allclose(np.asarray(Yr(x, x, x, x)), np.asarray(model.Y(x, x, x))))
    True
    """
    return model.Y_r


slotine_li_regressor = slotine_li_regressor_function
"""Deprecated name of :func:`slotine_li_regressor_function`; the expression by the recursion
is :func:`pcs_sym.algorithms.regressor.slotine_li_regressor`."""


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
