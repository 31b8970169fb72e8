"""Batched open-loop rollouts: many initial states, input sequences and parameter sets in one call.

Each rollout integrates ẋ = (q̇, fd(q, q̇, u)) (eq. (14): M q̈ = −bias + B u) from its own
x0 under its own input, held constant over each output interval (zero-order hold), with
its own parameter vector Θ if given (:attr:`pcs_sym.functions.PCSModel.fd_theta`), by a
fixed-step explicit Runge–Kutta scheme (:data:`pcs_sym.integrators.RK_METHODS`, S steps
per interval, S and h as ``simulate(method="rk4")`` chooses them). One output interval is
a CasADi ``fold`` of S steps, the horizon its ``mapaccum``, and the batch a ``map`` over
the rollouts evaluated on ``threads`` threads in CasADi's virtual machine (a ``map`` of
B over T threads runs B / T rollouts per thread, so the work is split evenly). The
symbolic and compiled intervals are memoized on the model. On a closed chain
(``[[constraints]]``) fd is the Baumgarte-stabilized q̈ of the KKT solve, the ODE
``simulate`` integrates (docs/constraints.md), and each rollout's drift max |Φ| over its
samples is :attr:`Rollouts.constraint_drift`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .cache import cache_root
from .errors import ShapeError, UsageError
from .integrators import (
    RK_FLAGS,
    RK_METHODS,
    SAFETY,
    _compiled,
    _fixed_steps,
    rk_step,
    stability_limit,
)
from .mass_check import RELATIVE_EIGENVALUE_MIN, require_positive_mass
from .simulate import output_grid
from .sundials import DIVERGENCE
from .validate import finite_array, finite_scalar

__all__ = ["Rollouts", "rollouts"]


@dataclass
class Rollouts:
    """B rollouts on one output grid t (K + 1 samples): arrays indexed [rollout, sample]."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    u: np.ndarray
    tip_position: np.ndarray
    success: np.ndarray
    dt: float
    steps_per_sample: int
    wall_time_s: float
    build_s: float = 0.0
    params: np.ndarray | None = None
    #: CPU seconds of this process (all its threads) over ``wall_time_s``
    cpu_time_s: float = 0.0
    #: on a closed chain, each rollout's drift: max |Φ| over its samples (m, rad); else None
    constraint_drift: np.ndarray | None = None

    @property
    def x(self) -> np.ndarray:
        return np.concatenate([self.q, self.dq], axis=2)


def _inputs(inputs: Any, B: int, K: int, n_u: int) -> np.ndarray:
    """``inputs`` as (B, K, n_u): None → 0, (n_u,) or (B, n_u) held over the whole horizon."""
    if inputs is None:
        return np.zeros((B, K, n_u))
    U = finite_array(inputs, "inputs")
    shapes = f"({n_u},), ({B}, {n_u}) or ({B}, {K}, {n_u})"
    if U.shape == (n_u,):
        U = np.broadcast_to(U, (B, n_u))
    if U.shape == (B, n_u):
        return np.repeat(U[:, None, :], K, axis=1)
    if U.shape != (B, K, n_u):
        raise ShapeError(f"inputs: expected shape {shapes}, got {U.shape}")
    return U


def _params(params: Any, B: int, names: tuple[str, ...]) -> np.ndarray | None:
    """``params`` as (B, p): None stays None, (p,) is the same Θ for every rollout."""
    if params is None:
        return None
    P = finite_array(params, "params")
    p = len(names)
    if P.shape == (p,):
        P = np.broadcast_to(P, (B, p))
    if P.shape != (B, p):
        raise ShapeError(
            f"params: expected shape ({p},) or ({B}, {p}) (Θ, model.theta_names), got {P.shape}"
        )
    return np.array(P, dtype=float)


def _memo(model: Any) -> dict[Any, Any]:
    """The rollouts' builds memoized on ``model`` (symbolic Functions, compiled intervals)."""
    memo = getattr(model, "_rollouts_memo", None)
    if memo is None:
        memo = {}
        object.__setattr__(model, "_rollouts_memo", memo)
    return memo


def _rhs(model: Any, parametric: bool) -> tuple[ca.Function, ca.Function]:
    """(f(x, u[, θ]) → ẋ, its Jacobian ∂f/∂x), memoized."""
    memo = _memo(model)
    if ("rhs", parametric) not in memo:
        n = model.n
        x, u = ca.SX.sym("x", 2 * n), ca.SX.sym("u", model.n_u)
        th = [ca.SX.sym("theta", len(model.theta_names))] if parametric else []
        fd = model.fd_theta if parametric else model.fd
        xdot = ca.vertcat(x[n:], fd(x[:n], x[n:], u, *th))
        memo[("rhs", parametric)] = (
            ca.Function("f", [x, u, *th], [xdot]),
            ca.Function("A", [x, u, *th], [ca.jacobian(xdot, x)]),
        )
    return memo[("rhs", parametric)]


def _interval(
    model: Any, f: ca.Function, scheme: str, S: int, parametric: bool, compiled: bool
) -> tuple[ca.Function, float]:
    """(S steps of ``scheme`` under one held u (and θ), seconds to build it), memoized:
    compiled with the fixed-step flags and cached under ``$PCS_SYM_CACHE/loops``."""
    memo = _memo(model)
    key = ("interval", scheme, S, parametric, compiled and str(cache_root()))
    if key in memo:
        return memo[key], 0.0
    start = time.perf_counter()
    n2, n_u = 2 * model.n, model.n_u
    xs, us, hs = ca.SX.sym("x", n2), ca.SX.sym("u", n_u), ca.SX.sym("h")
    ths = [ca.SX.sym("theta", f.size1_in(2))] if parametric else []
    step = ca.Function(
        "step", [xs, us, hs, *ths], [rk_step(lambda _t, z: f(z, us, *ths), 0.0, xs, hs, scheme)]
    )
    xm, um, hm = ca.MX.sym("x", n2), ca.MX.sym("u", n_u), ca.MX.sym("h")
    thm = [ca.MX.sym("theta", f.size1_in(2))] if parametric else []
    steps = step.fold(S)(
        xm, ca.repmat(um, 1, S), ca.repmat(hm, 1, S), *[ca.repmat(t, 1, S) for t in thm]
    )
    interval = ca.Function("rollout_interval", [xm, um, hm, *thm], [steps])
    if compiled:
        interval = _compiled({"rollout_interval": interval}, None, RK_FLAGS)[0]["rollout_interval"]
    memo[key] = interval
    return interval, time.perf_counter() - start


def _batch(model: Any, interval: ca.Function, K: int, B: int, threads: int) -> ca.Function:
    """The horizon (``interval``'s ``mapaccum`` over K samples: (x0, U n_u×K, h 1×K[, Θ
    p×K]) → X 2n×K) mapped over B rollouts on ``threads`` threads, memoized: a new map's
    first evaluation sets up its threads' memory (a few ms, as long as a short batch)."""
    memo = _memo(model)
    key = ("batch", id(interval), K, B, threads)
    if key not in memo:
        memo[key] = (interval, interval.mapaccum(K).map(B, "thread", threads))
    return memo[key][1]


def _require_positive_masses(model: Any, Q: np.ndarray) -> None:
    """:func:`require_positive_mass` at every row of Q, the matrices in one mapped call."""
    B, n = Q.shape
    Ms = np.asarray(model.M.map(B)(Q.T)).reshape(n, B, n).transpose(1, 0, 2)
    with np.errstate(invalid="ignore"):
        ok = np.all(np.isfinite(Ms), axis=(1, 2))
        sym = np.where(ok[:, None, None], 0.5 * (Ms + Ms.transpose(0, 2, 1)), np.eye(n))
        lam = np.linalg.eigvalsh(sym)
        ok &= lam[:, 0] > RELATIVE_EIGENVALUE_MIN * np.max(np.abs(lam), axis=1)
    for b in np.flatnonzero(~ok)[:1]:  # the first failure, with its message
        require_positive_mass(model, Q[b], f"x0s[{b}]")


def rollouts(
    model: Any,
    x0s: Any,
    inputs: Any,
    T: float,
    *,
    dt_out: float = 1e-2,
    dt: float | None = None,
    scheme: str = "rk4",
    threads: int = 1,
    compiled: bool = False,
    params: Any = None,
) -> Rollouts:
    """Integrate B rollouts of ``model`` over [0, T], sampled every ``dt_out``.

    Parameters
    ----------
    x0s : (B, 2n) array
        Initial states (q, q̇), one row per rollout.
    inputs : None, (n_u,), (B, n_u) or (B, K, n_u) array
        Actuator inputs u: zero, one for all, one per rollout, or one per rollout and output
        interval (K = number of intervals of the grid, held over each).
    dt : float, optional
        Step (default 0.9 × the smallest RK4 stability limit of the linearizations at the
        x0s, u of the first interval), rounded down to divide ``dt_out``.
    scheme : str
        "rk4" or "rk38".
    threads : int
        Threads of the batch ``map`` (the results do not depend on it).
    compiled : bool
        Evaluate each output interval (S steps) in generated C, compiled with the fixed-step
        flags of :mod:`pcs_sym.integrators` and cached under ``$PCS_SYM_CACHE/loops``
        (``build_s``: generate and compile, not in ``wall_time_s``); else in the VM.
    params : None, (p,) or (B, p) array
        Parameter vectors Θ (layout ``model.theta_names``, nominal ``model.theta_nominal``):
        one for all or one per rollout (``fd_theta``; every entry independent); None: the
        model's own.

    Returns
    -------
    Rollouts
        ``success[b]``: rollout b stayed finite with |x| ≤ DIVERGENCE (its samples after a
        divergence are not meaningful).

    Examples
    --------
    >>> import numpy as np, pcs_sym
    >>> m = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": ["kz"]}))
    >>> r = rollouts(m, np.array([[0.0, 0.0], [1.0, 0.0]]), None, 0.05)
    >>> r.q.shape, bool(r.success.all())
    ((2, 6, 1), True)
    """
    if scheme not in RK_METHODS:
        raise UsageError(f"scheme: expected one of {', '.join(RK_METHODS)}, got {scheme!r}")
    if not (isinstance(threads, int) and threads >= 1):
        raise UsageError(f"threads: expected a positive integer, got {threads!r}")
    T = finite_scalar(T, "T")
    if not T > 0:
        raise UsageError(f"T: expected a positive duration (s), got {T}")
    if not finite_scalar(dt_out, "dt_out") > 0:
        raise UsageError(f"dt_out: expected a positive period (s), got {dt_out}")
    n, n_u = model.n, model.n_u
    X0 = finite_array(x0s, "x0s")
    if X0.ndim != 2 or X0.shape[1] != 2 * n or X0.shape[0] < 1:
        raise ShapeError(f"x0s: expected shape (B, {2 * n}), got {X0.shape}")
    B = X0.shape[0]
    t_grid = output_grid(T, dt_out)
    K = len(t_grid) - 1
    U = _inputs(inputs, B, K, n_u)
    P = _params(params, B, model.theta_names)
    _require_positive_masses(model, X0[:, :n])
    parametric = P is not None
    f, A = _rhs(model, parametric)
    if dt is None:  # the smallest limit over the rollouts: that of all their eigenvalues
        # A in the VM, on the threads (compiled it would take ~20 s to build for ~0.4 ms each)
        args = [X0.T, U[:, 0].T, *([] if P is None else [P.T])]
        As = np.asarray(A.map(B, "thread", threads)(*args))
        As = As.reshape(2 * n, B, 2 * n).transpose(1, 0, 2)
        limit = stability_limit(np.linalg.eigvals(As))["dt_limit_s"]
        target = min(SAFETY * limit, dt_out)
    else:
        target = finite_scalar(dt, "dt")
        if not target > 0:
            raise UsageError(f"dt: expected a positive step (s), got {dt}")
    S, h, per_sample, _ = _fixed_steps(t_grid, target)
    interval, build_s = _interval(model, f, scheme, S, parametric, compiled)
    batch = _batch(model, interval, K, B, threads)
    widths = np.tile(per_sample, B).reshape(1, -1)  # the step of each interval
    args = [X0.T, U.reshape(B * K, n_u).T, widths]
    if P is not None:
        args.append(np.repeat(P, K, axis=0).T)  # Θ_b over each of rollout b's intervals
    # through Function.buffer: NumPy memory in and out, no DM conversions (serial work
    # beside the threads: ~7% of a 256-rollout, 0.1 s batch)
    ins = [np.asarray(a, dtype=float).reshape(-1, order="F") for a in args]
    out = np.empty(batch.nnz_out(0))
    buf, trigger = batch.buffer()
    for i, a in enumerate(ins):
        buf.set_arg(i, memoryview(a))  # type: ignore[call-arg, arg-type]
    buf.set_res(0, memoryview(out))  # type: ignore[call-arg, arg-type]
    start, cpu = time.perf_counter(), time.process_time()
    trigger()
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    X = out.reshape(2 * n, B * K, order="F")
    traj = np.concatenate([X0[:, :, None], X.reshape(2 * n, B, K).transpose(1, 0, 2)], axis=2)
    traj = traj.transpose(0, 2, 1)  # (B, K + 1, 2n)
    tip_map = model.tip_pose.map(B * (K + 1))
    G = np.asarray(tip_map(traj[:, :, :n].reshape(-1, n).T))
    tips = G[:3, 3::4].T.reshape(B, K + 1, 3)
    with np.errstate(invalid="ignore"):  # NaN compares False: not a success
        success = np.max(np.abs(traj), axis=(1, 2)) <= DIVERGENCE
    drift = _constraint_drift(model, traj) if model.n_lambda else None
    return Rollouts(
        t=t_grid,
        q=traj[:, :, :n],
        dq=traj[:, :, n:],
        u=U,
        tip_position=tips,
        success=success,
        dt=float(h),
        steps_per_sample=S,
        wall_time_s=wall,
        build_s=build_s,
        params=P,
        cpu_time_s=cpu,
        constraint_drift=drift,
    )


def _constraint_drift(model: Any, traj: np.ndarray) -> np.ndarray:
    """Each rollout's max |Φ| over its samples (``traj`` B × (K + 1) × 2n), one mapped call."""
    B, k1, n2 = traj.shape
    n = n2 // 2
    X = traj.reshape(B * k1, n2).T
    phi = np.asarray(model.constraint_state.map(B * k1)(X[:n], X[n:])[0])
    if not phi.size:
        return np.zeros(B)
    with np.errstate(invalid="ignore"):
        return np.max(np.abs(phi).reshape(-1, B, k1), axis=(0, 2))
