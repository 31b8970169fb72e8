"""Identification of the parameters Θ from measured data (paper, Property 4: Y Θ = τ).

The way it is done on real robots (Gautier & Khalil; Swevers et al. 1997): from a
sampled trajectory (t, q, u) — q only, no measured q̇ or q̈ —

1. q̇ and q̈ are estimated from q by Savitzky–Golay differentiation (scipy);
2. the regressor Y(q, q̇, q̈) and the known generalized force τ = B(q) u + F(q)
   (+ Q_c(q, q̇) of the obstacles: a function of the state, not linear in Θ)
   are low-pass filtered by the same zero-phase Butterworth filter (``filtfilt``)
   on both sides, so that Y_f Θ = τ_f still holds (the filter is linear) while the
   noise amplified by the differentiation is cut above the excitation band;
3. the samples near the ends (filter transients) are dropped;
4. Θ is estimated on the base parameters (QR with column pivoting of Y stacked
   over random states, as Pinocchio does for rigid robots) by weighted least
   squares, each coordinate's equations weighted by the inverse RMS of its
   ordinary-least-squares residual, with standard errors from the weighted
   residual (they assume uncorrelated residuals; the filtered residuals are
   correlated over about a filter time constant, so read them as a lower bound).

On a closed chain (``[[constraints]]``) Y and τ of every sample are first projected onto
the motions the constraints allow, P(q) = I − A⁺A (:mod:`pcs_sym.constraint_projection`),
which removes the unknown constraint forces Aᵀλ: P Y Θ = P τ; the base parameters are
those of the projected regressor.

A regressor that is rank-deficient on the base parameters (a too-short or
constant trajectory) is an error, never an estimate. The built-in demo
(:func:`simulate_excitation`) integrates the closed loop with the model's
integrator and returns q (and u) only; noise is added to q only.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg
import scipy.signal

from .config_motors import input_widths
from .constraint_projection import constraint_projectors
from .errors import UsageError
from .functions import PCSModel
from .regressor import random_states, stack_regressor

__all__ = [
    "BaseParameters",
    "base_parameters",
    "structural_zeros",
    "base_parameters_from_matrix",
    "ExcitationData",
    "sum_of_sines",
    "simulate_excitation",
    "IdentificationResult",
    "identify",
    "validate",
    "check_data",
    "estimate_derivatives",
    "identified_dynamics",
]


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
    fixed : ndarray of bool, shape (len Θ,)
        Entries known by the structure (held at the prior, not estimated).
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
    fixed: np.ndarray | None = field(default=None, repr=False)

    def values(self, theta: Any) -> np.ndarray:
        """Base parameters θ_b = θ_I + β θ_D of a full parameter vector."""
        theta = np.asarray(theta, dtype=float)
        return theta[self.independent] + self.beta @ theta[self.dependent]

    @property
    def fixed_mask(self) -> np.ndarray:
        """The ``fixed`` entries as a boolean mask (none fixed by default)."""
        if self.fixed is None:
            return np.zeros(len(self.theta_names), dtype=bool)
        return np.asarray(self.fixed, dtype=bool)

    @property
    def unidentifiable(self) -> list[str]:
        """Names of the parameters that are not identifiable on their own (fixed ones aside)."""
        free = ~self.identifiable & ~self.fixed_mask
        return [n for n, bad in zip(self.theta_names, free, strict=True) if bad]

    @property
    def fixed_names(self) -> list[str]:
        """Names of the entries known by the structure (:func:`structural_zeros`)."""
        return [n for n, f in zip(self.theta_names, self.fixed_mask, strict=True) if f]

    @property
    def condition(self) -> float:
        """Condition number of the column-scaled independent columns."""
        s = self.singular_values[: self.rank]
        return float(s[0] / s[-1]) if self.rank else float("inf")


def base_parameters_from_matrix(
    A: Any, theta_names: tuple[str, ...] | list[str], rtol: float = 1e-9, fixed: Any = None
) -> BaseParameters:
    """Base parameters of a stacked regressor matrix A (rows: equations, columns: Θ).

    Parameters
    ----------
    A : array_like, shape (m, p)
    theta_names : sequence of p names
    rtol : float
        A pivot |R_kk| ≤ rtol |R_00| of the column-normalized A counts as zero.
    fixed : array_like of bool (p,), optional
        Columns of known entries: set aside as zero columns, never independent.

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
    if not np.all(np.isfinite(A)):
        raise UsageError("identify: the stacked regressor has non-finite entries")
    known = np.zeros(len(names), dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool)
    norms = np.where(known, 0.0, np.linalg.norm(A, axis=0))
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
        fixed=known,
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
    A = stack_regressor(model, q, dq, ddq)
    if model.n_lambda:  # a closed chain: the equations free of the constraint forces
        n = model.n
        A = (constraint_projectors(model, q) @ A.reshape(samples, n, -1)).reshape(samples * n, -1)
    return base_parameters_from_matrix(A, model.theta_names, rtol, structural_zeros(model))


def structural_zeros(model: PCSModel) -> np.ndarray:
    """Θ entries that the structure fixes at zero: those of a joint's section.

    A joint with a degree of freedom is a massless section (docs/bodies.md, joints):
    its inertia and weight entries and its stiffness and damping off the joint's
    modes are zero by construction (a point mass "on the joint" would otherwise
    be a combination with its child's mass), so identification holds them at the
    prior; only the joint's k and c (its modes' Σ and Υ entries) are estimated.

    Returns
    -------
    ndarray of bool, shape (len Θ,)
    """
    layout = model.model.theta
    fixed = np.zeros(layout.size, dtype=bool)
    for joint in model.model.joints:
        for kind in ("inertia", "stiffness", "viscosity", "weight"):
            block = np.arange(layout.size)[layout.block(kind, joint.section)]
            if kind in ("stiffness", "viscosity"):
                block = np.delete(block, list(joint.modes))
            fixed[block] = True
    return fixed


# ---------------------------------------------------------------- excitation (the demo's data)


@dataclass
class ExcitationData:
    """A sampled trajectory: times t (T,), strains q (T, n), inputs u (T, n_u).

    ``q_true`` is the noise-free q of a simulated run (None for measured data).
    """

    t: np.ndarray
    q: np.ndarray
    u: np.ndarray
    success: bool = True
    message: str = ""
    rhs_evaluations: int = 0
    q_true: np.ndarray | None = None


def sum_of_sines(
    model: PCSModel,
    seed: int = 0,
    *,
    frequencies: Any = (0.35, 0.8, 1.45, 2.3, 3.7, 5.9, 9.1),
    curvature_amplitude: float = 1.0,
    strain_amplitude: float = 0.05,
    input_amplitude: float = 1.0,
) -> Callable[[Any], Any]:
    """A persistently exciting input u(t) = a ⊙ Σ_k sin(2π f_k t + φ_k) / √(#f).

    Random phases φ (seeded) per input and frequency. For generalized-force
    actuation (B = I) the amplitude of each coordinate is K_jj times the
    target strain (``curvature_amplitude`` in 1/m for kx, ky, kz,
    ``strain_amplitude`` for ex, ey, ez), so every mode moves by a comparable
    strain; other actuators get ``input_amplitude`` (N, or Pa). The returned
    function accepts a float (→ ndarray) or a CasADi symbol (→ expression).
    """
    freqs = np.asarray(frequencies, dtype=float)
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0.0, 2.0 * np.pi, (model.n_u, freqs.size))
    amplitude = np.full(model.n_u, float(input_amplitude))
    col = 0
    stiffness = np.diag(model.K_matrix)
    for act, width in zip(model.config.actuators, input_widths(model.config, model.n), strict=True):
        if act.kind == "generalized":
            target = np.array(
                [
                    curvature_amplitude if mode.startswith("k") else strain_amplitude
                    for mode in model.basis.coordinate_modes
                ]
            )
            amplitude[col : col + model.n] = stiffness * target
            col += model.n
        else:
            col += width
    norm = np.sqrt(freqs.size)

    def u(t: Any) -> Any:
        if isinstance(t, (ca.SX, ca.MX)):
            w = ca.DM(2.0 * np.pi * freqs).T
            rows: list[Any] = [
                ca.sum2(ca.sin(t * w + ca.DM(phases[j]).T)) for j in range(model.n_u)
            ]
            return ca.DM(amplitude / norm) * ca.vertcat(*rows)
        return amplitude * np.sin(2.0 * np.pi * freqs * t + phases).sum(axis=1) / norm

    return u


@dataclass
class _OpenLoop:
    """An input u(t) as a 'controller' of :func:`pcs_sym.simulate.closed_loop`."""

    u: Callable[[Any], Any]
    n_z: int = 0

    def expressions(self, model: PCSModel, t: Any, q: Any, dq: Any, z: Any) -> tuple[Any, Any]:
        return self.u(t), ca.SX(0, 1)


def simulate_excitation(
    model: PCSModel,
    time: float = 1.0,
    samples: int = 1000,
    seed: int = 0,
    *,
    u: Callable[[Any], Any] | None = None,
    q0: Any = None,
    noise: float = 0.0,
    noise_seed: int | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> ExcitationData:
    """A simulated measurement: integrate the model under u(t), sample q, add noise to q.

    The model's own integrator (:func:`pcs_sym.simulate.simulate`, CVODES with
    the exact Jacobian) from rest at ``q0`` (default: the static equilibrium under the
    config's loads); ``samples + 1`` samples on [0, time] (q and u only: q̇ and q̈
    are left to the estimator, as on a robot). ``noise``: Gaussian, standard
    deviation ``noise`` in q's units (1/m for curvatures, 1 for stretch and shear).
    """
    from .simulate import simulate

    if not (np.isfinite(time) and time > 0):
        raise UsageError(f"time: expected a positive number of seconds, got {time}")
    if samples < 1:
        raise UsageError(f"samples: expected a positive integer, got {samples}")
    if not (np.isfinite(noise) and noise >= 0):
        raise UsageError(f"noise: expected a non-negative number, got {noise}")
    n = model.n
    if u is None and model.n_u == 0:
        raise UsageError(
            "identify: the demo excites the config's actuators and it has none: expected "
            '[[actuators]] (e.g. kind = "generalized"), or measured data (--data)'
        )
    u_fn = u if u is not None else sum_of_sines(model, seed)
    if q0 is None:
        from .statics import solve_statics

        q0 = solve_statics(model).q
    x0 = np.concatenate([np.asarray(q0, dtype=float).reshape(n), np.zeros(n)])
    dt = time / samples
    traj = simulate(
        model,
        time,
        x0,
        controller=_OpenLoop(u_fn),
        method="cvodes",
        rtol=rtol,
        atol=atol,
        dt_out=dt,
    )
    t = traj.t
    q_true = traj.q
    us = np.array([np.asarray(u_fn(tk), dtype=float).ravel() for tk in t]).reshape(t.size, -1)
    rng = np.random.default_rng(seed + 7919 if noise_seed is None else noise_seed)
    q = q_true + noise * rng.standard_normal(q_true.shape) if noise > 0 else q_true.copy()
    return ExcitationData(
        t=t,
        q=q,
        u=us,
        success=bool(traj.success),
        message=str(traj.message),
        rhs_evaluations=int(traj.n_rhs),
        q_true=q_true,
    )


# ---------------------------------------------------------------- signal processing


def _numeric(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array; text or booleans are a one-line UsageError."""
    try:
        a = np.asarray(value)
        if a.dtype.kind == "O":  # numbers held as Python objects convert; anything else not
            a = a.astype(float)
    except (ValueError, TypeError):  # ragged nested lists, objects that are not numbers
        raise UsageError(f"{name}: expected a rectangular array of numbers") from None
    if a.dtype.kind not in "iuf":
        raise UsageError(
            f"{name}: expected an array of numbers, got dtype {a.dtype}, shape {a.shape}"
        )
    return a.astype(float)


def check_data(model: PCSModel, t: Any, q: Any, u: Any) -> tuple[np.ndarray, ...]:
    """(t, q, u) as float arrays of shapes (T,), (T, n), (T, n_u), finite, t uniform.

    Raises
    ------
    UsageError
        One line naming the array and the shape or type expected.
    """
    t, q, u = _numeric("t", t), _numeric("q", q), _numeric("u", u)
    if t.ndim != 1 or t.size < 2:
        raise UsageError(f"t: expected shape (T,) with T >= 2, got {t.shape}")
    T = t.size
    if q.shape != (T, model.n):
        raise UsageError(f"q: expected shape ({T}, {model.n}), got {q.shape}")
    if u.ndim == 1 and model.n_u == 1:
        u = u.reshape(T, 1)
    if u.shape != (T, model.n_u):
        raise UsageError(
            f"u: expected shape ({T}, {model.n_u}) (the model's actuators), got {u.shape}"
        )
    for name, a in (("t", t), ("q", q), ("u", u)):
        if not np.all(np.isfinite(a)):
            raise UsageError(f"{name}: expected finite numbers")
    dt = np.diff(t)
    if not np.all(dt > 0) or np.ptp(dt) > 1e-6 * dt.mean():
        raise UsageError("t: expected uniformly sampled, increasing times")
    return t, q, u


def _window(T: int, window: int | None, polyorder: int, dt: float) -> int:
    w = window if window is not None else max(polyorder + 3, 2 * round(0.005 / dt) + 1)
    w = int(w) + (1 - int(w) % 2)  # odd
    if w <= polyorder:
        raise UsageError(f"window: expected an odd length > polyorder = {polyorder}, got {w}")
    if T < 3 * w:
        raise UsageError(
            f"identify: {T} samples are too few for the derivative window of {w} "
            "(rank-deficient: the trajectory is too short)"
        )
    return w


def estimate_derivatives(
    t: Any, q: Any, *, window: int | None = None, polyorder: int = 5
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q̇, q̈ by Savitzky–Golay filtering of uniformly sampled q (scipy ``savgol_filter``).

    Parameters
    ----------
    t : array_like (T,)
    q : array_like (T, n)
    window : int, optional
        Odd number of samples (default: about 10 ms, at least polyorder + 3).
    polyorder : int

    Returns
    -------
    q_s, dq, ddq : ndarray, each (T, n)
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    dt = float(np.mean(np.diff(t)))
    w = _window(t.size, window, polyorder, dt)
    kw: dict[str, Any] = {"window_length": w, "polyorder": polyorder, "axis": 0, "mode": "interp"}
    return (
        scipy.signal.savgol_filter(q, deriv=0, **kw),
        scipy.signal.savgol_filter(q, deriv=1, delta=dt, **kw),
        scipy.signal.savgol_filter(q, deriv=2, delta=dt, **kw),
    )


def _regression_data(
    model: PCSModel,
    t: np.ndarray,
    q: np.ndarray,
    u: np.ndarray,
    window: int | None,
    polyorder: int,
    cutoff_hz: float,
    filter_order: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
    """Filtered, trimmed (Y, τ) from (t, q, u): Y (K, n, p), τ (K, n), and the kept indices."""
    T = t.size
    dt = float(np.mean(np.diff(t)))
    fs = 1.0 / dt
    w = _window(T, window, polyorder, dt)
    q_s, dq, ddq = estimate_derivatives(t, q, window=w, polyorder=polyorder)
    Y = np.asarray(model.Y.map(T)(q_s.T, dq.T, ddq.T), dtype=float)  # n × (p T)
    p = Y.shape[1] // T
    Y = Y.reshape(model.n, T, p).transpose(1, 0, 2)
    tau = np.asarray(model.F.map(T)(q_s.T), dtype=float).T
    if model.n_u:
        B = np.asarray(model.B.map(T)(q_s.T), dtype=float).reshape(model.n, T, model.n_u)
        tau = tau + np.einsum("ntu,tu->tn", B, u)
    if model.has_state_force:  # contact, joint limits: known forces of the state, not in Θ
        tau = tau + np.asarray(model.state_force.map(T)(q_s.T, dq.T), dtype=float).T
    rank = float(model.n)  # independent equations per sample
    if model.n_lambda:  # a closed chain: P Y Θ = P τ, free of λ (module docstring)
        P = constraint_projectors(model, q_s)
        Y, tau = P @ Y, (P @ tau[:, :, None])[:, :, 0]
        rank = float(np.mean(np.trace(P, axis1=1, axis2=2)))  # rank of a projector
    if not (np.isfinite(cutoff_hz) and 0 < cutoff_hz < fs / 2):
        raise UsageError(
            f"cutoff_hz: expected 0 < cutoff < {fs / 2:g} Hz (Nyquist), got {cutoff_hz}"
        )
    b, a = scipy.signal.butter(filter_order, cutoff_hz / (fs / 2))
    pad = min(3 * max(len(a), len(b)), T - 1)
    Yf = scipy.signal.filtfilt(b, a, Y, axis=0, padlen=pad)
    tauf = scipy.signal.filtfilt(b, a, tau, axis=0, padlen=pad)
    # drop the ends: Savitzky–Golay edge fits and the filter's transients (≈ 2 / cutoff)
    trim = max(w, int(np.ceil(2.0 * fs / cutoff_hz)))
    keep = np.arange(trim, T - trim)
    if keep.size < 1:
        raise UsageError(
            f"identify: {T} samples leave none after trimming {trim} at each end "
            "(rank-deficient: the trajectory is too short)"
        )
    info = {"window": w, "polyorder": polyorder, "cutoff_hz": cutoff_hz, "trimmed": trim}
    info["equations_per_sample"] = round(rank, 6)
    return Yf[keep], tauf[keep], keep, info


# ---------------------------------------------------------------- identification


@dataclass
class IdentificationResult:
    """Weighted least-squares estimate of the base parameters and the Θ it implies.

    ``base_estimate`` (with ``standard_errors``) are the identifiable
    combinations ``base.names``; ``theta_estimate`` is the full Θ closest (in
    column-scaled coordinates) to ``theta_prior`` with those base values — it
    gives the same dynamics as any other such Θ. With ``theta_true`` (simulated
    data), ``relative_errors`` are |θ̂_j − θ_j| / |θ_j| and ``relative_error`` their
    maximum over the parameters identifiable on their own; ``base_error`` the same
    over the base parameters.
    """

    theta_names: tuple[str, ...]
    theta_estimate: np.ndarray
    theta_prior: np.ndarray
    base: BaseParameters
    base_estimate: np.ndarray
    standard_errors: np.ndarray
    condition_number: float
    equations: int
    residual: float
    weights: np.ndarray
    settings: dict[str, Any]
    theta_true: np.ndarray | None = None
    relative_errors: np.ndarray | None = None
    relative_error: float | None = None
    base_error: float | None = None
    extras: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        se = self.standard_errors
        out: dict[str, Any] = {
            "theta_names": list(self.theta_names),
            "theta_estimate": self.theta_estimate.tolist(),
            "base_names": list(self.base.names),
            "base_estimate": self.base_estimate.tolist(),
            "standard_errors": se.tolist(),
            "relative_standard_errors": (se / np.maximum(np.abs(self.base_estimate), 1e-300))
            .astype(float)
            .tolist(),
            "rank": self.base.rank,
            "unidentifiable": self.base.unidentifiable,
            "fixed": self.base.fixed_names,
            "condition_number": self.condition_number,
            "equations": self.equations,
            "residual": self.residual,
            **self.settings,
            "warnings": list(self.warnings),
        }
        if self.theta_true is not None:
            out["theta_true"] = self.theta_true.tolist()
            out["relative_error"] = self.relative_error
            out["base_error"] = self.base_error
            assert self.relative_errors is not None
            ident = self.base.identifiable
            out["median_relative_error"] = (
                float(np.median(self.relative_errors[ident])) if ident.any() else None
            )
        return out


def _taper_warning(model: PCSModel) -> list[str]:
    """The limit of Θ on sections that vary along their length (one line, or none)."""
    profile = np.asarray(model.model.theta_profile)
    varying = sorted({int(i) for i in model.model.section[np.any(profile != 1.0, axis=1)]})
    if not varying:
        return []
    names = ", ".join(f"s{i + 1}" for i in varying)
    return [
        f"sections {names} vary along their length: Θ holds their means with the config's "
        "taper profile fixed, so a rod tapered otherwise is fitted only approximately "
        "(more sections refine it)"
    ]


def _relative_errors(estimate: np.ndarray, true: np.ndarray) -> np.ndarray:
    denom = np.where(true != 0, np.abs(true), 1.0)
    return np.abs(estimate - true) / denom


def _whitened_solve(
    A: np.ndarray, b: np.ndarray, n: int, weighted: bool, rank_per_sample: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray, float]:
    """(Weighted) least squares A z ≈ b with rows cycling over n coordinates, of which
    ``rank_per_sample`` (default n) are independent (the residual's degrees of freedom).

    Returns z, its standard errors, the per-coordinate weights, the condition number
    of the weighted, column-scaled A, the weighted residual and its relative norm.
    """
    K = A.shape[0] // n
    scale = np.linalg.norm(A, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    weights = np.ones(n)
    for _ in range(2 if weighted else 1):
        w_rows = np.tile(weights, K)
        As = A * w_rows[:, None] / scale
        bw = b * w_rows
        Q, R = np.linalg.qr(As)
        s = np.linalg.svd(R, compute_uv=False)
        cond = float(s[0] / s[-1]) if s.size and s[-1] > 0 else float("inf")
        if not np.isfinite(cond):
            return np.zeros(A.shape[1]), np.full(A.shape[1], np.inf), weights, cond, bw, 1.0
        z = scipy.linalg.solve_triangular(R, Q.T @ bw)
        r = (As @ z - bw).reshape(K, n) / weights  # unweighted residual per coordinate
        sigma = np.sqrt(np.mean(r**2, axis=0))
        tau_rms = np.sqrt(np.mean(b.reshape(K, n) ** 2, axis=0))
        floor = 1e-12 * max(float(tau_rms.max()), 1e-300)
        weights = 1.0 / np.maximum(sigma, np.maximum(1e-6 * tau_rms, floor))
    rw = As @ z - bw
    rows = As.shape[0] if rank_per_sample is None else K * rank_per_sample
    dof = max(rows - As.shape[1], 1.0)
    s2 = float(rw @ rw) / dof
    Rinv = scipy.linalg.solve_triangular(R, np.eye(R.shape[0]))
    se = np.sqrt(s2 * np.sum(Rinv**2, axis=1)) / scale
    rel = float(np.linalg.norm(rw)) / max(float(np.linalg.norm(bw)), 1e-300)
    return z / scale, se, weights, cond, rw, rel


def identify(
    model: PCSModel,
    t: Any,
    q: Any,
    u: Any,
    *,
    window: int | None = None,
    polyorder: int = 6,
    cutoff_hz: float | None = None,
    filter_order: int = 4,
    weighted: bool = True,
    base: BaseParameters | None = None,
    theta_prior: Any = None,
    theta_true: Any = None,
    max_condition: float = 1e6,
) -> IdentificationResult:
    """Estimate Θ from a sampled trajectory (t, q, u) by filtered, weighted least squares.

    Y(q, q̇, q̈) Θ = B(q) u + F(q) + Q_c(q, q̇) with q̇, q̈ estimated from q
    (:func:`estimate_derivatives`), both sides low-pass filtered alike, on the
    base parameters (module docstring).

    Parameters
    ----------
    model : PCSModel
        Its configuration fixes the structure, the actuators (u's columns) and the
        known loads F; its Θ is used only as ``theta_prior`` (default).
    t : array_like (T,)
        Uniformly sampled times, s.
    q : array_like (T, n)
        Measured strains (the model's coordinates).
    u : array_like (T, n_u)
        Actuator inputs in the model's actuator space.
    window, polyorder : int
        Savitzky–Golay window (odd, samples; default ≈ 10 ms) and degree.
    cutoff_hz : float, optional
        Cut-off of the zero-phase Butterworth filter applied to Y and τ (default:
        a fifth of the sampling rate, at most 20 Hz: set it just above the
        excitation band).
    filter_order : int
    weighted : bool
        Weight each coordinate's equations by the inverse RMS of its residual.
    base : BaseParameters, optional
        Default: :func:`base_parameters` of the model (random states).
    theta_prior : array_like, optional
        Values for the directions of Θ the data cannot see (default: the model's).
    theta_true : array_like, optional
        For the error report of simulated data.
    max_condition : float
        A weighted, column-scaled base regressor worse conditioned than this is
        rank-deficient: :class:`UsageError`.

    Returns
    -------
    IdentificationResult

    Raises
    ------
    UsageError
        Bad shapes, non-uniform times, or data that do not excite every base
        parameter (too short, constant, or not rich enough).

    Examples
    --------
    >>> import pcs_sym
    >>> from pcs_sym.identification import simulate_excitation
    >>> model = pcs_sym.build_model(pcs_sym.octopus_arm(
    ...     rod={"sections": 1, "strain_modes": "planar"}))
    >>> d = simulate_excitation(model, time=0.5, samples=500)
    >>> r = identify(model, d.t, d.q, d.u, theta_true=model.theta_nominal)
    >>> bool(r.base_error < 1e-4)
    True
    """
    t, q, u = check_data(model, t, q, u)
    fs = 1.0 / float(np.mean(np.diff(t)))
    cutoff = min(fs / 5.0, 20.0) if cutoff_hz is None else float(cutoff_hz)
    if base is None:
        base = base_parameters(model)
    Yf, tauf, keep, info = _regression_data(model, t, q, u, window, polyorder, cutoff, filter_order)
    n, p = model.n, Yf.shape[2]
    prior = np.asarray(
        model.theta_nominal if theta_prior is None else theta_prior, dtype=float
    ).reshape(p)
    fixed = base.fixed_mask
    if fixed.any():  # known entries: their (prior) force moves to the right-hand side
        tauf = tauf - Yf[:, :, fixed] @ prior[fixed]
    if not np.any(tauf):
        raise UsageError(
            "identify: the known generalized force B u + F is zero on every sample (no "
            "actuator input and no [[loads]]): Y Θ = 0 fixes Θ only up to a common factor; "
            "expected data with a known excitation (the config's actuators)"
        )
    A = Yf[:, :, base.independent].reshape(-1, base.rank)
    b = tauf.reshape(-1)
    if A.shape[0] < base.rank:
        raise UsageError(
            f"identify: {A.shape[0]} equations for {base.rank} base parameters "
            "(rank-deficient: the trajectory is too short)"
        )
    z, se, weights, cond, _, rel = _whitened_solve(A, b, n, weighted, info["equations_per_sample"])
    if not cond <= max_condition:
        raise UsageError(
            f"identify: the regressor is rank-deficient on the {base.rank} base parameters "
            f"(condition number {cond:.3g} > {max_condition:.3g}): the trajectory is too "
            "short, constant or not exciting enough"
        )
    # Θ closest to the prior (column-scaled) with base values z: θ_I + β θ_D = z
    c = np.where(base.column_scale > 0, base.column_scale, 1.0)
    E = np.zeros((base.rank, p))
    E[np.arange(base.rank), base.independent] = 1.0
    if base.dependent.size:
        E[:, base.dependent] = base.beta
    dphi, *_ = np.linalg.lstsq(E / c, z - E @ prior, rcond=None)
    theta_estimate = prior + dphi / c
    result = IdentificationResult(
        theta_names=tuple(model.theta_names),
        theta_estimate=theta_estimate,
        theta_prior=prior,
        base=base,
        base_estimate=z,
        standard_errors=se,
        condition_number=cond,
        equations=int(A.shape[0]),
        residual=rel,
        weights=weights,
        settings={**info, "filter_order": filter_order, "samples_used": int(keep.size)},
        warnings=_taper_warning(model),
    )
    if theta_true is not None:
        true = np.asarray(theta_true, dtype=float).reshape(p)
        errors = _relative_errors(theta_estimate, true)
        ident = base.identifiable
        result.theta_true = true
        result.relative_errors = errors
        result.relative_error = float(errors[ident].max()) if ident.any() else float("nan")
        result.base_error = float(_relative_errors(z, base.values(true)).max())
    return result


# ---------------------------------------------------------------- validation


def _known_force(model: PCSModel, q: Any, dq: Any, u: Any) -> Any:
    """τ = F(q) + B(q) u + Q_c(q, q̇) + Q_l(q, q̇): the generalized force not in Y Θ."""
    known = model.F(q)
    if model.n_u:
        known = known + ca.mtimes(model.B(q), u)
    if model.has_state_force:
        known = known + model.state_force(q, dq)
    return known


def _identified_terms(model: PCSModel, theta: Any) -> tuple[ca.Function, ca.Function]:
    """``terms(q, dq, u) -> (M̂, rhs)`` with M̂ q̈ = rhs, and ``rjac(q, dq, ddq, u) -> (r_q, r_dq)``.

    r = Y(q, q̇, q̈) Θ̂ − F(q) − B(q) u − Q_c(q, q̇) is zero along the identified dynamics, so
    ∂q̈/∂(q, q̇) = −M̂⁻¹ ∂r/∂(q, q̇) at q̈ = fd̂ (one Jacobian of r, no derivative of M̂⁻¹).
    """
    theta = ca.DM(np.asarray(theta, dtype=float))
    qs, dqs = ca.SX.sym("q", model.n), ca.SX.sym("dq", model.n)
    ddqs, us = ca.SX.sym("ddq", model.n), ca.SX.sym("u", model.n_u)
    r = ca.mtimes(model.Y(qs, dqs, ddqs), theta) - _known_force(model, qs, dqs, us)
    M_hat = ca.jacobian(r, ddqs)
    rhs = -ca.substitute(r, ddqs, ca.DM.zeros(model.n))
    terms = ca.Function("terms", [qs, dqs, us], [M_hat, rhs])
    rjac = ca.Function("rjac", [qs, dqs, ddqs, us], [ca.jacobian(r, qs), ca.jacobian(r, dqs)])
    return terms, rjac


def identified_dynamics(model: PCSModel, theta: Any) -> ca.Function:
    """Forward dynamics q̈ = M̂⁻¹(B u + F + Q_c − ĥ) of the model with parameters Θ̂.

    From the regressor alone: τ̂(q, q̇, q̈) = Y(q, q̇, q̈) Θ̂ is affine in q̈, so
    M̂ = ∂τ̂/∂q̈ and ĥ = τ̂(q, q̇, 0). Returns ``fd_hat(q, dq, u) -> ddq``.
    """
    theta = ca.DM(np.asarray(theta, dtype=float))
    qs, dqs = ca.SX.sym("q", model.n), ca.SX.sym("dq", model.n)
    ddqs, us = ca.SX.sym("ddq", model.n), ca.SX.sym("u", model.n_u)
    tau = ca.mtimes(model.Y(qs, dqs, ddqs), theta)
    M_hat = ca.jacobian(tau, ddqs)
    rhs = _known_force(model, qs, dqs, us) - ca.substitute(tau, ddqs, ca.DM.zeros(model.n))
    terms = ca.Function("terms", [qs, dqs, us], [M_hat, rhs])
    # the solve as an MX node (numeric LDL at evaluation), not a symbolic factorization
    qm, dqm, um = ca.MX.sym("q", model.n), ca.MX.sym("dq", model.n), ca.MX.sym("u", model.n_u)
    M_m, rhs_m = terms(qm, dqm, um)
    ddq = ca.solve(M_m, rhs_m, "ldl")
    return ca.Function("fd_hat", [qm, dqm, um], [ddq], ["q", "dq", "u"], ["ddq"])


def _constrained_identified(model: PCSModel, theta: Any) -> ca.Function:
    """``f(x, u) -> ẋ`` of a closed chain with parameters Θ̂: M̂ and ĥ from the regressor
    (:func:`identified_dynamics`), then the model's Baumgarte KKT rows
    (:func:`pcs_sym.constraint_terms.constrained_acceleration`) with M̂ in their solve."""
    from .constraint_terms import constrained_acceleration

    q, dq, u = model.q, model.dq, model.u  # the symbols of the model's constraint terms
    ddqs = ca.SX.sym("ddq", model.n)
    tau = ca.mtimes(model.Y(q, dq, ddqs), ca.DM(np.asarray(theta, dtype=float)))
    M_hat = ca.jacobian(tau, ddqs)
    rhs = _known_force(model, q, dq, u) - ca.substitute(tau, ddqs, ca.DM.zeros(model.n))
    ldl = ca.ldl(M_hat)
    ddq = constrained_acceleration(model.constraint_terms, ca.ldl_solve(rhs, *ldl), ldl)[0]
    return ca.Function("f_hat", [ca.vertcat(q, dq), u], [ca.vertcat(dq, ddq)])


def _simulate_constrained(
    model: PCSModel, theta: Any, t: np.ndarray, u: np.ndarray, x0: np.ndarray
) -> tuple[bool, str, np.ndarray]:
    """(success, message, q on t) of the identified closed chain from x0 under u, linear
    between samples: CasADi's CVODES (rtol 1e-8, atol 1e-10) on its Baumgarte ODE, one
    call per sample interval (the input's corners are the intervals' ends)."""
    f_hat = _constrained_identified(model, theta)
    x, s, h = ca.SX.sym("x", 2 * model.n), ca.SX.sym("s"), ca.SX.sym("h")
    ua, ub = ca.SX.sym("ua", model.n_u), ca.SX.sym("ub", model.n_u)
    ode = {"x": x, "t": s, "p": ca.vertcat(ua, ub, h), "ode": f_hat(x, ua + s / h * (ub - ua))}
    opts = {"abstol": 1e-10, "reltol": 1e-8}
    dt = float(t[1] - t[0])
    X = np.zeros((t.size, 2 * model.n))
    X[0] = x0
    try:
        step = ca.integrator("validate", "cvodes", ode, 0.0, dt, opts)
        for k in range(t.size - 1):
            p = np.concatenate([u[k], u[k + 1], [dt]])
            X[k + 1] = np.asarray(step(x0=X[k], p=p)["xf"], dtype=float).ravel()
    except RuntimeError as exc:
        return False, str(exc).strip().splitlines()[-1], X[:, : model.n]
    ok = bool(np.all(np.isfinite(X)))
    return ok, "CVODES reached the end" if ok else "non-finite state", X[:, : model.n]


def validate(
    model: PCSModel,
    result: IdentificationResult,
    t: Any,
    q: Any,
    u: Any,
    *,
    simulate: bool = True,
) -> dict[str, Any]:
    """Errors of the identified model on a held-out trajectory (t, q, u).

    ``torque_nrmse``: RMS of τ_f − Y_f Θ̂ over RMS of τ_f (τ = B u + F + Q_c; both
    filtered and trimmed as in :func:`identify`, with its settings).
    ``simulation_nrmse``: the identified model (:func:`identified_dynamics`)
    integrated (scipy BDF with the Jacobian −M̂⁻¹ ∂r/∂x; on a closed chain CasADi's CVODES
    with M̂ in the model's Baumgarte KKT rows) under the held-out u (linear between
    samples) from the held-out initial state (q[0], and q̇[0] from the
    Savitzky–Golay estimate); RMS of q_sim − q over RMS of q.
    """
    t, q, u = check_data(model, t, q, u)
    st = result.settings
    Yf, tauf, _, _ = _regression_data(
        model, t, q, u, st["window"], st["polyorder"], st["cutoff_hz"], st["filter_order"]
    )
    pred = Yf @ result.theta_estimate
    out: dict[str, Any] = {
        "torque_nrmse": float(np.sqrt(np.mean((tauf - pred) ** 2)) / np.sqrt(np.mean(tauf**2)))
    }
    if not simulate:
        return out
    from scipy.integrate import solve_ivp

    n, nu = model.n, model.n_u
    terms, rjac = _identified_terms(model, result.theta_estimate)

    def u_at(tk: float) -> np.ndarray:
        return np.array([np.interp(tk, t, u[:, j]) for j in range(nu)])

    def accel(tk: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        uk = u_at(tk)
        M, rhs = terms(x[:n], x[n:], uk)
        M = np.asarray(M, dtype=float)
        return np.linalg.solve(M, np.asarray(rhs, dtype=float).ravel()), M, uk

    def f(tk: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[n:], accel(tk, x)[0]])

    def jac(tk: float, x: np.ndarray) -> np.ndarray:
        ddq, M, uk = accel(tk, x)
        r_q, r_dq = rjac(x[:n], x[n:], ddq, uk)
        J = np.zeros((2 * n, 2 * n))
        J[:n, n:] = np.eye(n)
        J[n:] = -np.linalg.solve(M, np.hstack([np.asarray(r_q), np.asarray(r_dq)]))
        return J

    _, dq0, _ = estimate_derivatives(t, q, window=st["window"], polyorder=st["polyorder"])
    x0 = np.concatenate([q[0], dq0[0]])
    if model.n_lambda:  # a closed chain: the identified M̂ in the model's KKT rows
        ok, message, q_sim = _simulate_constrained(model, result.theta_estimate, t, u, x0)
    else:
        sol = solve_ivp(
            f, (t[0], t[-1]), x0, method="BDF", t_eval=t, rtol=1e-8, atol=1e-10, jac=jac
        )
        ok = bool(sol.success) and sol.y.shape[1] == t.size and bool(np.all(np.isfinite(sol.y)))
        message = str(sol.message)
        q_sim = sol.y[:n].T if ok else q
    out["simulation_success"] = ok
    if ok:
        out["simulation_nrmse"] = float(np.sqrt(np.mean((q_sim - q) ** 2)) / np.sqrt(np.mean(q**2)))
    else:
        out["simulation_nrmse"] = None
        out["simulation_message"] = message
    return out
