"""Shampine's Rosenbrock 4(3) with error control, the whole step loop in generated C (``ros4``).

A linearly implicit (Rosenbrock) method: each stage solves one linear system with the
matrix W = I / (γh) − J, J = ∂f/∂x at the step's start (the exact Jacobian, compiled), so
the step is bounded by accuracy, not by the fastest mode as an explicit pair's is. In the
form of Hairer and Wanner, *Solving ODEs II*, IV.7, eq. (7.4'), with u_i the stages:

    W u_i = f(t + α_i h, x + Σ_{j<i} a_ij u_j) + Σ_{j<i} (c_ij / h) u_j + γ_i h ∂f/∂t,
    x₁ = x + Σ m_i u_i,   e = Σ e_i u_i  (the 4th- minus the 3rd-order solution),

four stages and three evaluations of f per step (stage 4 is evaluated where stage 3 is),
order 4 with an embedded order 3: the coefficients of L. F. Shampine, "Implementation of
Rosenbrock methods", *ACM TOMS* 8 (1982) 93–113 (γ = 1/2; the "SHAMPINE" set of Hairer
and Wanner's code ROS4), A-stable: its stability function R(z) has |R(iy)| ≤ 1 on the
whole imaginary axis, where an undamped rod's eigenvalues lie, and |R(∞)| = 1/3, so the
unresolved axial and shear modes are damped, never amplified. Convergence order, R on the
imaginary axis and energy on an undamped rod: ``tests/test_rosenbrock.py``.

The error test is on the configuration: the norm of eq. (4.11) of Hairer, Nørsett,
Wanner I, II.4 over q (and the law's states z), not q̇. On an undamped rod the axial and
shear modes, released from rest, move q by less than atol but q̇ by ω times that (ω up to
5·10³ rad/s on the PyElastica bench rod): a test on q̇ makes the step resolve them (1955
steps at rtol 1e-3 there, more than dopri5's 837), the test on q lets it step over them
(207 steps, the tip 8e-5 L from a tight CVODES run, the rod's own discretization error
9e-3 L); the velocities of the resolved modes follow from their positions' accuracy. The
step control and the output are those of :mod:`pcs_sym.embedded_rk`: the PI controller of
:func:`~pcs_sym.embedded_rk.step_control` with the exponent of an O(h⁴) estimate, FSAL
(f at the new state starts the next step), samples from the cubic Hermite interpolant of
(x₀, f₀, x₁, f₁) (error O(h⁴)). One generated function, ``ros4_<CHUNK>(y, p) → (Y, D)``,
makes :data:`ATTEMPTS` attempts from y = (t, h, ‖e_old‖, rejected,
x, f(t, x)), p = (t_end, rtol, atol, h_max).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .embedded_rk import HEAD, EmbeddedPair, chain, step_control

__all__ = [
    "GAMMA",
    "A",
    "C",
    "ALPHA",
    "GAMMAS",
    "M",
    "E",
    "ROS4",
    "ATTEMPTS",
    "stability_function",
    "jacobian_function",
    "controlled",
    "attempt_function",
    "chunk_function",
    "hermite_samples",
]

#: Step attempts per C call (as dopri5's: those past t_end are a switch to the identity,
#: :func:`pcs_sym.embedded_rk.chain`, so a long chunk costs no Jacobian past the horizon).
ATTEMPTS = 100
#: Shampine's coefficients (ACM TOMS 8, 1982; Hairer–Wanner's ROS4, "SHAMPINE"): γ, …
GAMMA = 0.5
#: … a_ij (the stage arguments), …
A: list[list[float]] = [[], [2.0], [48 / 25, 6 / 25], [48 / 25, 6 / 25, 0.0]]
#: … c_ij (the stage couplings, over h), …
C: list[list[float]] = [[], [-8.0], [372 / 25, 12 / 5], [-112 / 125, -54 / 125, -2 / 5]]
#: … the nodes α_i and the time-derivative weights γ_i, …
ALPHA = [0.0, 1.0, 3 / 5, 3 / 5]
GAMMAS = [1 / 2, -3 / 2, 121 / 50, 29 / 250]
#: … the weights of the 4th-order solution and of the error estimate.
M = [19 / 9, 1 / 2, 25 / 108, 125 / 108]
E = [17 / 54, 7 / 36, 0.0, 125 / 108]


def stability_function(z: np.ndarray) -> np.ndarray:
    """R(z): one step of the method on x' = λx from x = 1, z = hλ (W = 1/(γh) − λ)."""
    z = np.asarray(z, dtype=complex)
    u: list[np.ndarray] = []
    w = 1.0 / GAMMA - z  # h W
    for i in range(4):
        arg = 1.0 + sum(a * uj for a, uj in zip(A[i], u, strict=False))
        rhs = z * arg + sum(c * uj for c, uj in zip(C[i], u, strict=False))
        u.append(rhs / w)
    return np.asarray(1.0 + sum(m * ui for m, ui in zip(M, u, strict=True)))


def jacobian_function(f: ca.Function, nx: int) -> ca.Function:
    """``ros4_jac(t, x) → (∂f/∂t, ∂f/∂x)`` of a flat SX ``f(t, x)`` (CSE, dense)."""
    t, x = ca.SX.sym("t"), ca.SX.sym("x", nx)
    xdot = f(t, x)
    J_t, J_x = ca.densify(ca.jacobian(xdot, t)), ca.densify(ca.jacobian(xdot, x))
    return ca.Function("ros4_jac", [t, x], [J_t, J_x], ["t", "x"], ["J_t", "J_x"], {"cse": True})


def controlled(nx: int, n: int | None) -> list[int]:
    """The components of x = (q, q̇, z) in the error test: q and z (all of x if n is None)."""
    return list(range(nx)) if n is None else [*range(n), *range(2 * n, nx)]


def _inverse(n: int) -> ca.Function:
    """``ros4_inv(S) → S⁻¹`` (n × n, dense) by CasADi's symbolic QR in SX."""
    S = ca.SX.sym("S", n, n)
    return ca.Function("ros4_inv", [S], [ca.solve(S, ca.SX.eye(n))], {"cse": True})


def _w_solver(J_x: Any, gh: Any, nx: int, n: int | None) -> Any:
    """r ↦ W⁻¹ r, W = I / (γh) − J (``gh`` = γh), with W inverted once per step.

    Without controller states (nx = 2n) J = [[0, I], [A_q, A_v]] (q's rows are q̇ = q̇), and
    W u = r reduces to the n × n system of the velocities: S u_v = r_v + γh A_q r_q with
    S = I / (γh) − A_v − γh A_q, then u_q = γh (r_q + u_v); else the nx × nx W. The
    inverse is CasADi's symbolic QR in SX (dense, unrolled: 2 µs for n = 12 where the MX
    linear solver "qr" took 27 µs, both compiled with gcc -O2).
    """
    if n is None or nx != 2 * n:
        W_inv = _inverse(nx)(ca.MX.eye(nx) / gh - J_x)
        return lambda r: ca.mtimes(W_inv, r)
    A_q, A_v = J_x[n:, :n], J_x[n:, n:]
    S_inv = _inverse(n)(ca.MX.eye(n) / gh - A_v - gh * A_q)

    def solve(r: Any) -> Any:
        u_v = ca.mtimes(S_inv, r[n:] + gh * ca.mtimes(A_q, r[:n]))
        return ca.vertcat(gh * (r[:n] + u_v), u_v)

    return solve


def attempt_function(
    f: ca.Function, jac: ca.Function, nx: int, n: int | None = None
) -> ca.Function:
    """``ros4_attempt(y, p) → (y⁺, d)``: one step attempt (the layout of
    :func:`pcs_sym.embedded_rk.attempt_function`: y = (t, h, ‖e_old‖, rejected, x, f₀),
    p = (t_end, rtol, atol, h_max)); W is inverted once (:func:`_w_solver`) and the
    four stages are its products; d = (accepted, step taken, ‖e‖). With ``n`` (the number
    of generalized coordinates of x = (q, q̇, z)) the error test is on q and z only (module
    docstring)."""
    y, p = ca.MX.sym("y", HEAD + 2 * nx), ca.MX.sym("p", 4)
    t, h, e_old, rej = y[0], y[1], y[2], y[3]
    x, f0 = y[HEAD : HEAD + nx], y[HEAD + nx :]
    t_end, rtol, atol, h_max = p[0], p[1], p[2], p[3]
    hs = ca.fmax(ca.fmin(h, t_end - t), 0.0)
    hw = ca.if_else(hs > 0, hs, 1.0)  # past t_end (hs = 0) the attempt changes nothing
    J_t, J_x = jac(t, x)
    solve = _w_solver(J_x, GAMMA * hw, nx, n)
    u: list[Any] = []
    fi = f0
    for i in range(4):
        if i in (1, 2):  # stage 4 is evaluated where stage 3 is (a_4j = a_3j, α₄ = α₃)
            arg = x + sum(a * uj for a, uj in zip(A[i], u, strict=False) if a != 0.0)
            fi = f(t + ALPHA[i] * hw, arg)
        rhs = fi + GAMMAS[i] * hw * J_t
        if i:
            rhs = rhs + sum(c * uj for c, uj in zip(C[i], u, strict=False)) / hw
        u.append(solve(rhs))
    x1 = x + sum(m * ui for m, ui in zip(M, u, strict=True))
    e: Any = sum(ei * ui for ei, ui in zip(E, u, strict=True) if ei != 0.0)
    k = controlled(nx, n)
    sc = atol + rtol * ca.fmax(ca.fabs(x[k]), ca.fabs(x1[k]))
    err = ca.if_else(hs > 0, ca.sqrt(ca.sumsqr(e[k] / sc) / len(k)), 0.0)
    accepted, h_next, t_next, e_next = step_control(err, e_old, rej, hs, h, t, t_end, h_max, 4)
    x_next = ca.if_else(accepted * (hs > 0), x1, x)
    f1 = f(t_next, x_next)  # FSAL: f at the new state, the next attempt's f₀ and the output's
    y_next = ca.vertcat(t_next, h_next, e_next, 1 - accepted, x_next, ca.if_else(accepted, f1, f0))
    d = ca.vertcat(accepted, hs, err)
    return ca.Function("ros4_attempt", [y, p], [y_next, d], ["y", "p"], ["y_next", "d"])


def chunk_function(
    f: ca.Function, jac: ca.Function, nx: int, n: int | None, attempts: int = ATTEMPTS
) -> ca.Function:
    """``ros4_<attempts>(y, p) → (Y, D)``: ``attempts`` attempts of :func:`attempt_function`."""
    return chain(attempt_function(f, jac, nx, n), nx, "ros4", attempts)


def hermite_samples(
    t_grid: np.ndarray,
    t0: np.ndarray,
    h: np.ndarray,
    x0: np.ndarray,
    f0: np.ndarray,
    x1: np.ndarray,
    f1: np.ndarray,
    extra: np.ndarray,
) -> np.ndarray:
    """The states at ``t_grid`` from the cubic Hermite interpolant of (x₀, f₀) and (x₁, f₁)
    on each step (rows per sample; ``extra`` unused): θ = (t − t₀)/h,
    x = (1 − θ)² (1 + 2θ) x₀ + θ² (3 − 2θ) x₁ + h θ (1 − θ)² f₀ − h θ² (1 − θ) f₁."""
    del extra
    th = ((t_grid - t0) / np.where(h > 0, h, 1.0))[:, None]
    hh = h[:, None]
    one = 1.0 - th
    return (
        one**2 * (1 + 2 * th) * x0
        + th**2 * (3 - 2 * th) * x1
        + hh * th * one**2 * f0
        - hh * th**2 * one * f1
    )


#: What :func:`pcs_sym.embedded_rk.integrate` needs of ros4: three evaluations per attempt
#: (two stages and the new state's), the Hermite output, a starting step of order 4.
ROS4 = EmbeddedPair("ros4", 4, 3, hermite_samples)
