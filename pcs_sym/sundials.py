"""CasADi/SUNDIALS integration of a closed loop over an output grid, failure-tolerant.

Shared by :mod:`pcs_sym.simulate` (symbolic or compiled-fd loops) and
:mod:`pcs_sym.integrators` (compiled closed loops), so a failing run is located the same way:
after a failure, one output interval at a time, then with halving sub-intervals, so that the
samples up to the failure and the last state reached are returned.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["DIVERGENCE", "MAX_ADAPTIVE_STEPS", "run_casadi"]

#: |x| beyond which a run counts as diverged (and the state is frozen).
DIVERGENCE = 1e8
#: Most steps of one adaptive run (scipy's; CVODES's and dopri5's ``max_num_steps``):
#: beyond it the run stops with success False and the state reached (exit 1), a bound on
#: a run that cannot end (RK45 on the paper's stiff arm takes about 8·10³ steps per
#: simulated second). A 1e6 N follower load on a 2-section rod spins it ever faster: RK45
#: took 1480 steps for its first 10 ms and would not end.
MAX_ADAPTIVE_STEPS = 10**6


def run_casadi(  # noqa: C901 (one linear recovery procedure)
    loop, t_grid, x0, method, rtol, atol
):
    """A CasADi/SUNDIALS integrator over the whole grid; after a failure, the run is repeated
    one output interval at a time so that the samples up to the failure are returned."""
    sym = ca.MX if loop.compiled is not None else ca.SX
    t, x = sym.sym("t"), sym.sym("x", loop.nx)
    # idas keeps its default calc_ic: without it IDAS starts from ẋ(0) = 0, an inconsistent
    # initial derivative, and fails its error test at t = 0 on any nonzero ẋ(0)
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 100000}
    # past |x| > DIVERGENCE the state is frozen (ẋ = 0): below it the ODE is unchanged, and a
    # blow-up ends in one cheap call instead of max_num_steps per output interval
    ode = ca.if_else(ca.mmax(ca.fabs(x)) > DIVERGENCE, sym.zeros(loop.nx), loop.f(t, x))
    integ = ca.integrator("sim", method, {"t": t, "x": x, "ode": ode}, 0.0, t_grid[1:], opts)
    try:
        res = integ(x0=x0)
        X = np.hstack([x0.reshape(-1, 1), np.asarray(res["xf"])]).T
        stats = integ.stats()
        n_rhs, n_steps = int(stats.get("nfevals", 0)), int(stats.get("nsteps", 0))
        bad = ~np.all(np.isfinite(X), axis=1) | (np.max(np.abs(X), axis=1) > DIVERGENCE)
        if bool(stats.get("success", True)) and not np.any(bad):
            return t_grid, X, n_rhs, n_steps, True, "reached the final time"
        if np.any(bad) and np.all(np.isfinite(X)):  # keep the first sample beyond the bound
            k = int(np.argmax(bad))
            msg = f"state diverged (|x| > {DIVERGENCE:g}) by t = {t_grid[k]:.6g} s"
            return t_grid[: k + 1], X[: k + 1], n_rhs, n_steps, False, msg
        first = f"{method} failed"
    except RuntimeError as exc:
        text = str(exc).strip()
        first = f"{method} failed: {text.splitlines()[-1] if text else 'integrator error'}"
    # again one output interval at a time (s ∈ [0, 1] maps to [t0, t0 + h], p = (t0, h)), and
    # inside the failing interval with halving sub-intervals, to return the last state reached
    s, p = sym.sym("s"), sym.sym("p", 2)
    dae = {"t": s, "x": x, "p": p, "ode": p[1] * loop.f(p[0] + p[1] * s, x)}
    # fewer steps per attempt: a stiff blow-up otherwise costs max_num_steps per bisection
    step = ca.integrator("sim_step", method, dae, 0.0, [1.0], {**opts, "max_num_steps": 2000})
    t_list, X_list, n_rhs, n_steps, msg = [0.0], [x0.copy()], 0, 0, first

    def advance(t0: float, h: float) -> np.ndarray | None:
        nonlocal n_rhs, n_steps
        try:
            x_next = np.asarray(step(x0=X_list[-1], p=[t0, h])["xf"]).reshape(-1)
        except RuntimeError:
            return None
        stats = step.stats()
        n_rhs += int(stats.get("nfevals", 0))
        n_steps += int(stats.get("nsteps", 0))
        return x_next if np.all(np.isfinite(x_next)) else None

    for k in range(len(t_grid) - 1):
        x_next = advance(float(t_grid[k]), float(t_grid[k + 1] - t_grid[k]))
        if x_next is None:
            t_cur, h = float(t_grid[k]), 0.5 * float(t_grid[k + 1] - t_grid[k])
            for _ in range(40):  # advance while it works, halve the step when it fails
                x_sub = advance(t_cur, h)
                if x_sub is None:
                    h *= 0.5
                    continue
                t_cur += h
                t_list.append(t_cur)
                X_list.append(x_sub)
                if np.max(np.abs(x_sub)) > DIVERGENCE or t_cur + h >= t_grid[k + 1]:
                    break
            msg = f"{first} (last state reached at t = {t_list[-1]:.6g} s)"
            break
        t_list.append(float(t_grid[k + 1]))
        X_list.append(x_next)
        if np.max(np.abs(x_next)) > DIVERGENCE:
            msg = f"state diverged (|x| > {DIVERGENCE:g}) by t = {t_grid[k + 1]:.6g} s"
            break
    return np.asarray(t_list), np.asarray(X_list), n_rhs, n_steps, False, msg
