"""Dormand–Prince 5(4) with error control, the whole step loop in generated C (``dopri5``).

The pair RK5(4)7M of J. R. Dormand and P. J. Prince, "A family of embedded Runge–Kutta
formulae", *J. Comput. Appl. Math.* 6 (1980) 19–26 (Table 2): seven stages, the fifth-order
solution propagated (local extrapolation), the fourth-order one only for the error estimate,
and the last stage evaluated at the new state (FSAL: six evaluations per step). Step-size
control as in Hairer, Nørsett and Wanner, *Solving Ordinary Differential Equations I*,
II.4: the error ‖e‖ = √(mean((e_i / sc_i)²)), sc_i = atol + rtol max(|x_i|, |x̂_i|), eq.
(4.11); a step is accepted when ‖e‖ ≤ 1 and the next is h min(FAC_MAX, max(FAC_MIN,
SAFETY ‖e‖^(−1/5))), eq. (4.13) with q = 4; the starting step by their algorithm of the
same section. Output samples come from the pair's continuous extension of order 4 (the
same book, II.6, the coefficients of its code DOPRI5), evaluated in NumPy from the stages
the C function returns: the steps are never shortened to land on a sample.

One generated function, ``dopri5_<CHUNK>(y, p) → (Y, D)``, makes :data:`ATTEMPTS` step
attempts (``mapaccum``: no data-dependent loop) from y = (t, h, x, k₁); p = (t_end, rtol,
atol, h_max) are inputs, so one compiled library serves every tolerance and horizon. The
last step is clipped to t_end; past it the attempts leave y unchanged and evaluate nothing
(a switch to the identity: :func:`chain`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .buffered_call import BufferedCall

__all__ = [
    "A",
    "B",
    "B_HAT",
    "C",
    "DENSE",
    "ATTEMPTS",
    "step_control",
    "attempt_function",
    "chunk_function",
    "chain",
    "starting_step",
    "dense_samples",
    "integrate",
    "EmbeddedPair",
    "DOPRI5",
]

#: The Butcher tableau of RK5(4)7M (Dormand & Prince 1980, Table 2): a_ij, …
A: list[list[float]] = [
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
]
#: … the fifth-order weights (= the last row of A: FSAL), …
B = [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0]
#: … the embedded fourth-order weights and the nodes.
B_HAT = [5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40]
C = [0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0]
#: Dense output of order 4 (Hairer, Nørsett, Wanner I, II.6; their DOPRI5): the weights d_i
#: of the fifth term r₅ = h Σ d_i k_i of x(t₀ + θh) = r₁ + θ(r₂ + (1 − θ)(r₃ + θ(r₄ + (1 − θ)
#: r₅))), r₁ = x₀, r₂ = x₁ − x₀, r₃ = h k₁ − r₂, r₄ = r₂ − h k₇ − r₃.
DENSE = [
    -12715105075 / 11282082432,
    0.0,
    87487479700 / 32700410799,
    -10690763975 / 1880347072,
    701980252875 / 199316789632,
    -1453857185 / 822651844,
    69997945 / 29380423,
]
#: Step control (Hairer, Nørsett, Wanner I, II.4): safety factor and the bounds of the change …
SAFETY, FAC_MIN, FAC_MAX = 0.9, 0.2, 10.0
#: … and the PI controller of their code DOPRI5 (Gustafsson's; Hairer & Wanner II, IV.2,
#: "step size control at the stability boundary"): h_new = h ‖e‖^(−ALPHA) ‖e_old‖^BETA on
#: an accepted step, ‖e‖^(−1/5) after a rejected one, and no growth on the step after a
#: rejection; ALPHA = 1/5 − 0.75 BETA as in DOPRI5. At the stability limit of the undamped
#: PyElastica bench rod (rtol 1e-3, atol 1e-5) the I controller alone rejected 26 % of the
#: attempts, BETA = 0.04 (DOPRI5's default) 19 %, 0.06 12 % (6 % fewer evaluations; at rtol
#: 1e-7 1.6 % more), 0.08 with ALPHA = 0.14 (Hairer & Wanner's) 0.5 % but 10 % more steps.
BETA = 0.06
ALPHA = 0.2 - 0.75 * BETA
#: ‖e_old‖ of the first step, and its floor.
ERR_OLD = 1e-4
#: y = (t, h, ‖e_old‖, rejected, x, k₁): the scalars ahead of x.
HEAD = 4
#: Step attempts per C call.
ATTEMPTS = 100
#: The error norm is floored here (a zero error would ask for an infinite step).
ERR_FLOOR = 1e-10


def step_control(
    err: Any, e_old: Any, rej: Any, hs: Any, h: Any, t: Any, t_end: Any, h_max: Any, p: int
) -> tuple[Any, Any, Any, Any]:
    """(accepted, next proposal, next t, next ‖e_old‖) of one attempt whose error norm is
    ``err`` (module docstring: eq. (4.13) of Hairer, Nørsett, Wanner I with the PI controller
    of :data:`BETA`), for a pair whose error estimate is O(h^p) (p = 5 for RK5(4), 4 for a
    4(3) pair): the exponents are 1/p − 0.75 β on an accepted step, 1/p after a rejected one.
    ``hs`` is the step taken, ``h`` the proposal, ``t`` its start."""
    accepted = err <= 1.0
    e = ca.fmax(err, ERR_FLOOR)
    alpha = 1.0 / p - 0.75 * BETA
    grow = ca.fmin(FAC_MAX, ca.fmax(FAC_MIN, SAFETY * e ** (-alpha) * e_old**BETA))
    grow = ca.if_else(rej, ca.fmin(grow, 1.0), grow)  # no growth right after a rejection
    shrink = ca.fmax(FAC_MIN, SAFETY * e ** (-1.0 / p))
    fac = ca.if_else(accepted, grow, shrink)
    clipped = hs < h
    # a step shortened to reach t_end and accepted keeps the proposal for the next one
    h_next = ca.if_else(accepted * clipped, h, ca.fmin(h_max, hs * fac))
    last = accepted * (h >= t_end - t)
    t_next = ca.if_else(last, t_end, ca.if_else(accepted, t + hs, t))
    e_next = ca.if_else(accepted, ca.fmax(err, ERR_OLD), e_old)
    return accepted, h_next, t_next, e_next


def attempt_function(f: ca.Function, nx: int) -> ca.Function:
    """``dopri5_attempt(y, p) → (y⁺, d)``: one step attempt of RK5(4)7M.

    y = (t, h, ‖e_old‖, rejected, x, k₁) with h the proposed step, ‖e_old‖ the last
    accepted step's error, ``rejected`` 1 after a rejected attempt and k₁ = f(t, x); p =
    (t_end, rtol, atol, h_max). The step taken is min(h, t_end − t) (0 once t = t_end:
    nothing changes). An accepted step gives y⁺ = (t + h, h_next, ‖e‖, 0, x₅, k₇), a
    rejected one (t, h_next, ‖e_old‖, 1, x, k₁); d = (accepted, step taken, ‖e‖, r₅) with
    r₅ the dense-output term of :data:`DENSE`.
    """
    y, p = ca.MX.sym("y", HEAD + 2 * nx), ca.MX.sym("p", 4)
    t, h, e_old, rej = y[0], y[1], y[2], y[3]
    x, k1 = y[HEAD : HEAD + nx], y[HEAD + nx :]
    t_end, rtol, atol, h_max = p[0], p[1], p[2], p[3]
    hs = ca.fmax(ca.fmin(h, t_end - t), 0.0)
    ks = [k1]
    for i in range(1, 7):  # k₂ … k₆ at the stages, k₇ = f(t + h, x₅) at the new state
        xi = x + hs * sum(a * k for a, k in zip(A[i], ks, strict=True) if a != 0.0)
        ks.append(f(t + C[i] * hs, xi))
    x5 = xi
    e = hs * sum((B[i] - B_HAT[i]) * ks[i] for i in range(7) if B[i] != B_HAT[i])
    sc = atol + rtol * ca.fmax(ca.fabs(x), ca.fabs(x5))
    err = ca.sqrt(ca.sumsqr(e / sc) / nx)
    accepted, h_next, t_next, e_next = step_control(err, e_old, rej, hs, h, t, t_end, h_max, 5)
    y_next = ca.vertcat(
        t_next,
        h_next,
        e_next,
        1 - accepted,
        ca.if_else(accepted, x5, x),
        ca.if_else(accepted, ks[6], k1),
    )
    r5 = hs * sum(DENSE[i] * ks[i] for i in range(7) if DENSE[i] != 0.0)
    d = ca.vertcat(accepted, hs, err, r5)
    return ca.Function("dopri5_attempt", [y, p], [y_next, d], ["y", "p"], ["y_next", "d"])


def chunk_function(f: ca.Function, nx: int, attempts: int = ATTEMPTS) -> ca.Function:
    """``dopri5_<attempts>(y, p) → (Y, D)``: ``attempts`` attempts of :func:`attempt_function`
    from y, column j of Y and D the state and facts after attempt j + 1."""
    return chain(attempt_function(f, nx), nx, "dopri5", attempts)


def chain(step: ca.Function, nx: int, name: str, attempts: int) -> ca.Function:
    """``<name>_<attempts>(y, p) → (Y, D)``: ``attempts`` calls of an attempt function
    ``step(y, p) → (y⁺, d)`` of this module's layout (``mapaccum``: no data-dependent loop).

    An attempt at t ≥ t_end (the horizon reached within the chunk) is a switch
    (``Function.conditional``) to the identity, y⁺ = y and d = 0, so the chunk's remaining
    attempts evaluate no right-hand side (a pair's attempt changes nothing there either)."""
    y, p = ca.MX.sym("y", HEAD + 2 * nx), ca.MX.sym("p", 4)
    done = ca.Function("done", [y, p], [y, ca.MX.zeros(step.size1_out(1))])
    switch = ca.Function.conditional(f"{step.name()}_switch", [step], done)
    # case 0 (t < t_end) the attempt, else the identity
    y_next, d = switch(y[0] >= p[0], y, p)
    live = ca.Function(f"{step.name()}_live", [y, p], [y_next, d])
    chained = live.mapaccum(attempts)
    Y, D = chained(y, ca.repmat(p, 1, attempts))
    return ca.Function(f"{name}_{attempts}", [y, p], [Y, D], ["y", "p"], ["Y", "D"])


def _rms(v: np.ndarray, sc: np.ndarray) -> float:
    return float(np.sqrt(np.mean((v / sc) ** 2)))


def starting_step(
    f: Any,
    t0: float,
    x0: np.ndarray,
    f0: np.ndarray,
    rtol: float,
    atol: float,
    h_max: float,
    order: int = 5,
) -> float:
    """The first step (Hairer, Nørsett, Wanner I, II.4, "Starting step size", of ``order``):
    h₀ = 0.01 ‖x₀‖ / ‖f₀‖, one Euler step to estimate ‖x''‖, then h₁ = (0.01 / max(‖f₀‖,
    ‖x''‖ h₀))^(1/order); the smaller of 100 h₀ and h₁ (norms scaled by atol + rtol |x₀|)."""
    sc = atol + rtol * np.abs(x0)
    d0, d1 = _rms(x0, sc), _rms(f0, sc)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, h_max)
    f1 = np.asarray(f(t0 + h0, x0 + h0 * f0), dtype=float).ravel()
    d2 = _rms(f1 - f0, sc) / h0
    top = max(d1, d2)
    h1 = max(1e-6, h0 * 1e-3) if top <= 1e-15 else (0.01 / top) ** (1.0 / order)
    return float(min(100 * h0, h1, h_max))


def dense_samples(
    t_grid: np.ndarray,
    t0: np.ndarray,
    h: np.ndarray,
    x0: np.ndarray,
    k1: np.ndarray,
    x1: np.ndarray,
    k7: np.ndarray,
    r5: np.ndarray,
) -> np.ndarray:
    """The states at ``t_grid`` (each inside its step [t0_j, t0_j + h_j]) from the continuous
    extension of :data:`DENSE`; the step arrays are per sample (rows)."""
    theta = ((t_grid - t0) / np.where(h > 0, h, 1.0))[:, None]
    r2 = x1 - x0
    r3 = h[:, None] * k1 - r2
    r4 = r2 - h[:, None] * k7 - r3
    one = 1.0 - theta
    return x0 + theta * (r2 + one * (r3 + theta * (r4 + one * r5)))


@dataclass(frozen=True)
class EmbeddedPair:
    """What :func:`integrate` needs of a pair whose chunk function follows this module's
    layout (y = (t, h, ‖e_old‖, rejected, x, k₁), d = (accepted, step, ‖e‖, extra…)): its
    name, the order of its starting step, right-hand-side evaluations per attempt and its
    dense output ``dense(t_grid, t0, h, x0, k1, x1, k_new, extra)``."""

    name: str
    order: int
    evaluations: int
    dense: Callable[..., np.ndarray]


#: Dormand–Prince 5(4): six evaluations per attempt (FSAL), the dense output of :data:`DENSE`.
DOPRI5 = EmbeddedPair("dopri5", 5, 6, dense_samples)


def _buffered_rhs(f: ca.Function) -> Callable[[float, np.ndarray], np.ndarray]:
    """``f(t, x)`` as a NumPy array through the Function's buffers."""
    call = BufferedCall(f)
    return lambda t, x: call(np.array([t]), x)[0].ravel().copy()


def integrate(
    fn: ca.Function,
    f: Any,
    t_grid: np.ndarray,
    x0: np.ndarray,
    rtol: float,
    atol: float,
    *,
    divergence: float,
    max_attempts: int,
    h_max: float | None = None,
    pair: EmbeddedPair | None = None,
) -> tuple[np.ndarray, np.ndarray, int, int, bool, str, dict[str, Any]]:
    """Run the chunk function ``fn`` of ``pair`` (default :data:`DOPRI5`) over ``t_grid``
    (ascending, t_grid[0] the start).

    ``f(t, x)`` (any evaluation of the same right-hand side) gives k₁ and the starting
    step. Stops at a non-finite state or one beyond ``divergence``, a step below 1e-12 of
    the time reached, or after ``max_attempts`` attempts; the samples up to there and the
    last accepted state are kept. Returns (t, X, rhs evaluations, accepted steps, success,
    message, facts: ``rejected_steps``, ``h_first``, ``h_last``).
    """
    pair = DOPRI5 if pair is None else pair
    nx = len(x0)
    t_start, t_end = float(t_grid[0]), float(t_grid[-1])
    h_max = t_end - t_start if h_max is None else float(h_max)
    # compiled Functions through their buffers (no DM conversion per call: 0.1 ms each)
    chunk = BufferedCall(fn)
    rhs = _buffered_rhs(f) if isinstance(f, ca.Function) else f
    f0 = np.asarray(rhs(t_start, x0), dtype=float).ravel()
    h = starting_step(rhs, t_start, x0, f0, rtol, atol, h_max, pair.order)
    y = np.concatenate([[t_start, h, ERR_OLD, 0.0], x0, f0])
    p = np.array([t_end, rtol, atol, h_max])
    t_out, X = [t_start], [np.asarray(x0, dtype=float).copy()]
    k = 1  # the next sample to fill
    accepted = rejected = attempts = 0
    ok, msg = True, "reached the final time"
    while k < len(t_grid):
        Y, D = chunk(y, p)  # views of the call's buffers: y is copied below
        prev = np.hstack([y[:, None], Y[:, :-1]])
        acc = (D[0] > 0.5) & (D[1] > 0)
        bad = ~np.all(np.isfinite(Y[HEAD : HEAD + nx]), axis=0) | (
            np.max(np.abs(Y[HEAD : HEAD + nx]), axis=0) > divergence
        )
        nan = ~np.isfinite(D[2])
        tiny = ~acc & (D[1] < 1e-12 * max(1.0, abs(float(y[0])))) & (Y[0] < t_end)
        live = Y[0] > prev[0]  # accepted columns that moved (past t_end nothing moves)
        stop = np.nonzero(bad | tiny | nan)[0]
        m = int(stop[0]) if len(stop) else Y.shape[1]
        attempts += int(np.sum(D[1, :m] > 0))  # past t_end the columns take no step
        rejected += int(np.sum(~acc[:m] & (D[1, :m] > 0)))
        cols = np.nonzero(acc[:m] & live[:m])[0]
        accepted += len(cols)
        if len(cols):
            t1 = Y[0, cols]
            last_sample = int(np.searchsorted(t_grid, t1[-1], side="right"))
            ks = np.arange(k, last_sample)
            if len(ks):
                j = cols[np.searchsorted(t1, t_grid[ks], side="left")]
                Xs = pair.dense(
                    t_grid[ks],
                    prev[0, j],
                    D[1, j],
                    prev[HEAD : HEAD + nx, j].T,
                    prev[HEAD + nx :, j].T,
                    Y[HEAD : HEAD + nx, j].T,
                    Y[HEAD + nx :, j].T,
                    D[3:, j].T,
                )
                t_out.extend(t_grid[ks].tolist())
                X.extend(Xs)
                k = last_sample
        if m < Y.shape[1]:
            ok = False
            t_bad = float(prev[0, m])
            last_x = prev[HEAD : HEAD + nx, m]
            if t_bad > t_out[-1]:
                t_out.append(t_bad)
                X.append(last_x.copy())
            if bad[m] or nan[m]:
                why = f"state diverged (|x| > {divergence:g} or not finite)"
            else:
                why = f"step size below 1e-12 of the time (h = {D[1, m]:.3g} s)"
            msg = f"{pair.name}: {why} by t = {t_bad:.6g} s"
            break
        y = Y[:, -1].copy()
        if attempts >= max_attempts and k < len(t_grid):
            ok, msg = False, f"{pair.name}: {max_attempts} step attempts by t = {y[0]:.6g} s"
            if y[0] > t_out[-1]:
                t_out.append(float(y[0]))
                X.append(y[HEAD : HEAD + nx].copy())
            break
    facts = {"rejected_steps": rejected, "h_first": float(h), "h_last": float(y[1])}
    # k₁ and the starting step's evaluation, then the pair's per attempt
    n_rhs = 2 + pair.evaluations * attempts
    return np.asarray(t_out), np.asarray(X), n_rhs, accepted, ok, msg, facts
