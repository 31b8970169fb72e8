"""Linearity in the parameters: the regressor Y, base parameters and identification.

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

Base parameters (the identifiable combinations) come from a QR decomposition
with column pivoting of regressors stacked over random states, as Pinocchio
does for rigid robots; identification solves a weighted least-squares
problem on a simulated, persistently exciting trajectory.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg
from scipy.integrate import solve_ivp

from .algorithms.regressor import jacobian_in_theta
from .functions import PCSModel

__all__ = [
    "regressor_function",
    "slotine_li_regressor",
    "applied_force",
    "stack_regressor",
    "random_states",
    "BaseParameters",
    "base_parameters",
    "base_parameters_from_matrix",
    "ExcitationData",
    "sum_of_sines",
    "simulate_excitation",
    "IdentificationResult",
    "identify",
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


def slotine_li_regressor(model: PCSModel) -> ca.Function:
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
    >>> Yr = pcs_sym.regressor.slotine_li_regressor(model)
    >>> x = 0.1 * np.arange(6)
    >>> bool(np.allclose(np.asarray(Yr(x, x, x, x)), np.asarray(model.Y(x, x, x))))
    True
    """
    return model.Y_r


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


# ---------------------------------------------------------------- base parameters


@dataclass
class BaseParameters:
    """The identifiable combinations of Θ (QR with column pivoting of stacked Y).

    With the stacked regressor A (columns scaled to unit norm, a column that is
    identically zero set aside), A P = Q R gives the rank r, the independent
    columns I = P[:r] and the dependent ones D; the base parameters are
    θ_b = θ_I + β θ_D with β = R₁₁⁻¹ R₁₂ (here in the units of Θ), and
    A θ = A_I θ_b for every θ. A parameter is identifiable on its own when it
    is independent and its row of β is zero.

    Attributes
    ----------
    rank : int
    names : list of str
        One per base parameter, e.g. ``"s1.rho_Iz"`` or ``"s1.rho_Iz + 0.5 s2.rho_Iz"``.
    independent, dependent : ndarray of int
        Indices into Θ.
    beta : ndarray, shape (rank, len(dependent))
    identifiable : ndarray of bool, shape (len Θ,)
    theta_names : tuple of str
    singular_values : ndarray
        Of the column-scaled stacked regressor (descending).
    """

    rank: int
    names: list[str]
    independent: np.ndarray
    dependent: np.ndarray
    beta: np.ndarray
    identifiable: np.ndarray
    theta_names: tuple[str, ...]
    singular_values: np.ndarray
    column_scale: np.ndarray = field(repr=False)

    def values(self, theta: Any) -> np.ndarray:
        """Base parameters θ_b = θ_I + β θ_D of a full parameter vector."""
        theta = np.asarray(theta, dtype=float)
        return theta[self.independent] + self.beta @ theta[self.dependent]

    @property
    def unidentifiable(self) -> list[str]:
        """Names of the parameters that are not identifiable on their own."""
        return [n for n, ok in zip(self.theta_names, self.identifiable, strict=True) if not ok]

    @property
    def condition(self) -> float:
        """Condition number of the column-scaled independent columns."""
        s = self.singular_values[: self.rank]
        return float(s[0] / s[-1]) if self.rank else float("inf")


def base_parameters_from_matrix(
    A: Any, theta_names: tuple[str, ...] | list[str], rtol: float = 1e-9
) -> BaseParameters:
    """Base parameters of a stacked regressor matrix A (rows: equations, columns: Θ).

    Parameters
    ----------
    A : array_like, shape (m, p)
    theta_names : sequence of p names
    rtol : float
        A pivot |R_kk| ≤ rtol |R_00| of the column-normalized A counts as zero.

    Returns
    -------
    BaseParameters

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[1.0, 2.0, 0.0], [3.0, 6.0, 1.0], [0.0, 0.0, 1.0]])
    >>> bp = base_parameters_from_matrix(A, ["a", "b", "c"])
    >>> bp.rank, bp.unidentifiable
    (2, ['a', 'b'])
    """
    A = np.asarray(A, dtype=float)
    names = tuple(theta_names)
    if A.ndim != 2 or A.shape[1] != len(names):
        raise ValueError(f"A: expected shape (m, {len(names)}), got {A.shape}")
    norms = np.linalg.norm(A, axis=0)
    nonzero = np.flatnonzero(norms > 0)
    zero = np.flatnonzero(norms == 0)
    scale = np.where(norms > 0, norms, 1.0)
    As = A[:, nonzero] / scale[nonzero]
    if nonzero.size:
        _, R, perm = scipy.linalg.qr(As, mode="economic", pivoting=True)
        diag = np.abs(np.diag(R))
        rank = int(np.sum(diag > rtol * diag[0])) if diag.size and diag[0] > 0 else 0
        singular_values = np.linalg.svd(R, compute_uv=False)  # those of As, from the small R
    else:
        R, perm, rank, singular_values = np.zeros((0, 0)), np.zeros(0, int), 0, np.zeros(0)
    ind_s, dep_s = perm[:rank], perm[rank:]
    # β in scaled columns, then in the units of Θ: A_I θ_I + A_D θ_D = A_I (θ_I + β θ_D)
    independent = nonzero[ind_s]
    dependent = np.concatenate([nonzero[dep_s], zero]).astype(int)
    beta = np.zeros((rank, dependent.size))
    if dep_s.size and rank:
        beta_s = scipy.linalg.solve_triangular(R[:rank, :rank], R[:rank, rank:])
        beta_s[np.abs(beta_s) <= 1e-10] = 0.0
        beta[:, : dep_s.size] = beta_s * scale[nonzero[dep_s]] / scale[independent][:, None]
    order = np.argsort(independent)
    independent, beta = independent[order], beta[order]
    identifiable = np.zeros(len(names), dtype=bool)
    identifiable[independent[~np.any(beta != 0, axis=1)]] = True
    base_names = []
    for k, i in enumerate(independent):
        terms = [names[i]]
        terms += [f"{b:+.6g} {names[j]}" for b, j in zip(beta[k], dependent, strict=True) if b]
        base_names.append(" ".join(terms))
    return BaseParameters(
        rank=rank,
        names=base_names,
        independent=independent,
        dependent=dependent,
        beta=beta,
        identifiable=identifiable,
        theta_names=names,
        singular_values=singular_values,
        column_scale=norms,
    )


def base_parameters(
    model: PCSModel,
    samples: int | None = None,
    seed: int = 0,
    *,
    strain_range: float = 0.5,
    rtol: float = 1e-9,
) -> BaseParameters:
    """Base parameters of a model from Y stacked over seeded random states.

    Parameters
    ----------
    model : PCSModel
    samples : int, optional
        Number of random (q, q̇, q̈); default: enough for 4 × len Θ equations.
    seed : int
    strain_range : float
        q ∈ [−R, R]ⁿ (see :func:`random_states`).
    rtol : float
        Rank tolerance of :func:`base_parameters_from_matrix`.

    Returns
    -------
    BaseParameters

    Examples
    --------
    >>> import pcs_sym
    >>> model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))
    >>> bp = base_parameters(model)
    >>> bp.rank, bp.unidentifiable   # no fluid: the drag coefficients do not act
    (19, ['C_d', 'C_ax'])
    """
    p = len(model.theta_nominal)
    if samples is None:
        samples = max(8, int(np.ceil(4 * p / max(model.n, 1))))
    q, dq, ddq = random_states(model, samples, seed, strain_range=strain_range)
    return base_parameters_from_matrix(stack_regressor(model, q, dq, ddq), model.theta_names, rtol)


# ---------------------------------------------------------------- identification


@dataclass
class ExcitationData:
    """A sampled trajectory: times (K,), q, q̇, q̈ (K × n), inputs u (K × n_u)."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    u: np.ndarray
    success: bool
    message: str
    rhs_evaluations: int


def sum_of_sines(
    model: PCSModel,
    seed: int = 0,
    *,
    frequencies: Any = (0.35, 0.8, 1.45, 2.3, 3.7, 5.9, 9.1),
    curvature_amplitude: float = 1.0,
    strain_amplitude: float = 0.05,
    input_amplitude: float = 1.0,
) -> Callable[[float], np.ndarray]:
    """A persistently exciting input u(t) = a ⊙ Σ_k sin(2π f_k t + φ_k) / √(#f).

    Random phases φ (seeded) per input and frequency. For generalized-force
    actuation (B = I) the amplitude of each coordinate is K_jj times the
    target strain (``curvature_amplitude`` in 1/m for kx, ky, kz,
    ``strain_amplitude`` for ex, ey, ez), so every mode moves by a comparable
    strain; other actuators get ``input_amplitude`` (N, or Pa).
    """
    freqs = np.asarray(frequencies, dtype=float)
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0.0, 2.0 * np.pi, (model.n_u, freqs.size))
    amplitude = np.full(model.n_u, float(input_amplitude))
    col = 0
    stiffness = np.diag(model.K_matrix)
    for act in model.config.actuators:
        if act.kind == "generalized":
            target = np.array(
                [
                    curvature_amplitude if name.split(".")[-1].startswith("k") else strain_amplitude
                    for name in model.basis.names
                ]
            )
            amplitude[col : col + model.n] = stiffness * target
            col += model.n
        else:
            col += 1
    norm = np.sqrt(freqs.size)

    def u(t: float) -> np.ndarray:
        return amplitude * np.sin(2.0 * np.pi * freqs * t + phases).sum(axis=1) / norm

    return u


def simulate_excitation(
    model: PCSModel,
    time: float = 1.0,
    samples: int = 200,
    seed: int = 0,
    *,
    u: Callable[[float], np.ndarray] | None = None,
    q0: Any = None,
    rtol: float = 1e-7,
    atol: float = 1e-9,
) -> ExcitationData:
    """Integrate q̈ = fd(q, q̇, u(t)) with scipy ``solve_ivp`` (LSODA) and sample it.

    Starts at rest at ``q0`` (default: the static equilibrium under the
    config's loads). q̈ at the samples is ``model.fd`` at the sampled state,
    so (q, q̇, q̈, u) satisfy the dynamics to rounding whatever the
    integration error.
    """
    if not (np.isfinite(time) and time > 0):
        raise ValueError(f"time: expected a positive number of seconds, got {time}")
    if samples <= 0:
        raise ValueError(f"samples: expected a positive integer, got {samples}")
    n = model.n
    u_fn = u if u is not None else sum_of_sines(model, seed)
    if q0 is None:
        from .statics import solve_statics

        q0 = solve_statics(model).q
    x0 = np.concatenate([np.asarray(q0, dtype=float).reshape(n), np.zeros(n)])
    fd = model.fd
    count = [0]

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        count[0] += 1
        return np.concatenate([x[n:], np.asarray(fd(x[:n], x[n:], u_fn(t))).ravel()])

    t_eval = np.linspace(0.0, time, samples + 1)[1:]
    sol = solve_ivp(rhs, (0.0, time), x0, method="LSODA", t_eval=t_eval, rtol=rtol, atol=atol)
    t = sol.t
    q, dq = sol.y[:n].T, sol.y[n:].T
    us = np.array([u_fn(tk) for tk in t]).reshape(t.size, model.n_u)
    ddq = np.array([np.asarray(fd(a, b, c)).ravel() for a, b, c in zip(q, dq, us, strict=True)])
    return ExcitationData(
        t=t,
        q=q,
        dq=dq,
        ddq=ddq.reshape(t.size, n),
        u=us,
        success=bool(sol.success),
        message=str(sol.message),
        rhs_evaluations=count[0],
    )


@dataclass
class IdentificationResult:
    """Least-squares estimate of Θ and its errors.

    ``theta_estimate`` is the minimum-norm solution in column-scaled
    coordinates on the rank-r base subspace; only the parameters flagged in
    ``base.identifiable`` are determined by the data. Errors are relative,
    |θ̂_j − θ_j| / |θ_j| (absolute where θ_j = 0), maximized over the
    identifiable parameters; ``base_error`` is the same over the base
    parameters.
    """

    theta_names: tuple[str, ...]
    theta_true: np.ndarray
    theta_estimate: np.ndarray
    relative_errors: np.ndarray
    relative_error: float
    base: BaseParameters
    base_true: np.ndarray
    base_estimate: np.ndarray
    base_error: float
    condition_number: float
    equations: int
    residual: float
    noise: float

    def as_dict(self) -> dict[str, Any]:
        return {
            "theta_names": list(self.theta_names),
            "theta_true": self.theta_true.tolist(),
            "theta_estimate": self.theta_estimate.tolist(),
            "relative_error": self.relative_error,
            "base_error": self.base_error,
            "rank": self.base.rank,
            "unidentifiable": self.base.unidentifiable,
            "condition_number": self.condition_number,
            "equations": self.equations,
            "residual": self.residual,
            "noise": self.noise,
        }


def _relative_errors(estimate: np.ndarray, true: np.ndarray) -> np.ndarray:
    denom = np.where(true != 0, np.abs(true), 1.0)
    return np.abs(estimate - true) / denom


def identify(
    model: PCSModel,
    data: ExcitationData,
    *,
    theta_true: Any = None,
    noise: float = 0.0,
    seed: int = 0,
    weighted: bool = True,
    base: BaseParameters | None = None,
) -> IdentificationResult:
    """Estimate Θ by (weighted) least squares, Y(q, q̇, q̈) Θ = B(q) u + F(q), on sampled data.

    Parameters
    ----------
    model : PCSModel
    data : ExcitationData
        From :func:`simulate_excitation` (or measured).
    theta_true : array_like, optional
        For the error report (default: ``model.theta_nominal``, the values
        that generated the simulated data).
    noise : float
        Relative measurement noise: Gaussian with standard deviation
        ``noise`` × the RMS of each channel of q, q̇ and q̈ (0 = exact data).
    seed : int
        Of the noise.
    weighted : bool
        Weight the rows of coordinate j by 1 / RMS(τ_j), so that equations in
        N and in N·m count alike.
    base : BaseParameters, optional
        Default: from the data's own stacked regressor (exact data).

    Returns
    -------
    IdentificationResult

    Examples
    --------
    >>> import pcs_sym
    >>> model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))
    >>> data = simulate_excitation(model, time=0.3, samples=30)
    >>> bool(identify(model, data).relative_error < 1e-8)
    True
    """
    if not (np.isfinite(noise) and noise >= 0):
        raise ValueError(f"noise: expected a non-negative number, got {noise}")
    theta_true = (
        np.asarray(model.theta_nominal if theta_true is None else theta_true, dtype=float)
    ).reshape(-1)
    q, dq, ddq = data.q, data.dq, data.ddq
    if base is None:
        base = base_parameters_from_matrix(stack_regressor(model, q, dq, ddq), model.theta_names)
    if noise > 0:
        rng = np.random.default_rng(seed)

        def noisy(x: np.ndarray) -> np.ndarray:
            rms = np.sqrt(np.mean(x**2, axis=0))
            return x + noise * rms * rng.standard_normal(x.shape)

        q, dq, ddq = noisy(q), noisy(dq), noisy(ddq)
    A = stack_regressor(model, q, dq, ddq)
    b = np.concatenate([applied_force(model, qk, uk) for qk, uk in zip(q, data.u, strict=True)])
    n = model.n
    weights = np.ones(n)
    if weighted:
        rms = np.sqrt(np.mean(b.reshape(-1, n) ** 2, axis=0))
        weights = np.where(rms > 0, 1.0 / np.where(rms > 0, rms, 1.0), 1.0)
    w_rows = np.tile(weights, len(data.t))
    Aw, bw = A * w_rows[:, None], b * w_rows
    cols = base.independent
    scale = np.linalg.norm(Aw[:, cols], axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    A_base = Aw[:, cols] / scale
    # one QR of the tall matrix; the solve and the singular values use the small R
    Q, R = np.linalg.qr(A_base)
    s = np.linalg.svd(R, compute_uv=False)
    condition = float(s[0] / s[-1]) if s.size and s[-1] > 0 else float("inf")
    z = scipy.linalg.solve_triangular(R, Q.T @ bw) if s.size and s[-1] > 0 else np.zeros(0)
    if s.size and not s[-1] > 0:
        z, *_ = np.linalg.lstsq(A_base, bw, rcond=None)
    base_estimate = z / scale
    # minimum-norm Θ (column-scaled) consistent with the base estimate: θ_I + β θ_D = θ_b
    p = len(theta_true)
    c = np.where(base.column_scale > 0, base.column_scale, 1.0)
    E = np.zeros((base.rank, p))
    E[np.arange(base.rank), cols] = 1.0
    if base.dependent.size:
        E[:, base.dependent] = base.beta
    phi, *_ = np.linalg.lstsq(E / c, base_estimate, rcond=None)
    theta_estimate = phi / c
    errors = _relative_errors(theta_estimate, theta_true)
    ident = base.identifiable
    base_true = base.values(theta_true)
    residual = float(np.linalg.norm(A_base @ z - bw)) / max(float(np.linalg.norm(bw)), 1e-300)
    return IdentificationResult(
        theta_names=tuple(model.theta_names),
        theta_true=theta_true,
        theta_estimate=theta_estimate,
        relative_errors=errors,
        relative_error=float(errors[ident].max()) if ident.any() else float("nan"),
        base=base,
        base_true=base_true,
        base_estimate=base_estimate,
        base_error=float(_relative_errors(base_estimate, base_true).max()) if base.rank else 0.0,
        condition_number=condition,
        equations=int(A.shape[0]),
        residual=residual,
        noise=float(noise),
    )
