"""Closed-loop integration of x = (q, q̇, z): scipy ``solve_ivp`` solvers and CasADi integrators.

The closed loop is one CasADi Function f(t, x) (plant ``fd`` with the
controller inlined), so every right-hand-side evaluation is a single call
and implicit solvers get its exact Jacobian. Tolerances default to the
paper's (rtol 1e-7, atol 1e-9). A failed run (step-size underflow, a
non-finite or diverging state) returns ``success=False`` with the reason and
the trajectory up to the failure — never a silent truncation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK45, Radau

from .dynamics import PCSModel

__all__ = ["ClosedLoop", "Trajectory", "closed_loop", "simulate", "SCIPY_METHODS", "CASADI_METHODS"]

SCIPY_METHODS = {"RK45": RK45, "DOP853": DOP853, "Radau": Radau, "BDF": BDF, "LSODA": LSODA}
CASADI_METHODS = ("cvodes", "idas")
#: |x| above this counts as divergence.
DIVERGENCE = 1e8


@dataclass
class ClosedLoop:
    """f(t, x) → ẋ and u(t, x) of a plant with a controller (x = (q, q̇, z))."""

    model: PCSModel
    f: ca.Function
    u: ca.Function
    jac: ca.Function
    n_z: int
    controller: Any = None
    compiled: Any = None  # the CompiledModel whose fd the loop calls (None: symbolic fd)

    @property
    def nx(self) -> int:
        return 2 * self.model.n + self.n_z


@dataclass
class Trajectory:
    """A simulated run, sampled on a uniform output grid."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    z: np.ndarray
    u: np.ndarray
    tip_position: np.ndarray
    n_rhs: int
    n_steps: int
    wall_time_s: float
    success: bool
    message: str
    method: str
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def x(self) -> np.ndarray:
        return np.hstack([self.q, self.dq, self.z])

    def summary(self) -> dict[str, Any]:
        return {
            "t": self.t[-1] if len(self.t) else 0.0,
            "q_final": self.q[-1].tolist() if len(self.q) else [],
            "tip_position": self.tip_position[-1].tolist() if len(self.tip_position) else [],
            "wall_time_s": self.wall_time_s,
            "success": self.success,
            "message": self.message,
            "method": self.method,
            "rhs_evaluations": self.n_rhs,
            "steps": self.n_steps,
            "samples": len(self.t),
        }


def closed_loop(model: PCSModel, controller: Any = None, *, compiled: Any = False) -> ClosedLoop:
    """The closed loop of ``model`` with ``controller`` as CasADi Functions.

    ``controller`` has ``n_z`` (integrator states) and
    ``expressions(model, t, q, dq, z) -> (u, z_dot)`` returning CasADi
    expressions of the actuator input (length ``model.n_u``); ``None`` means
    u = 0. ``compiled=True`` (or a :class:`pcs_sym.codegen.CompiledModel`) swaps the
    plant's fd for the compiled C one (built or loaded from the cache by
    :func:`pcs_sym.codegen.compile_model`, with its exact Jacobian); the control law stays
    symbolic.
    """
    n = model.n
    n_z = int(getattr(controller, "n_z", 0)) if controller is not None else 0
    t = ca.SX.sym("t")
    q, dq, z = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("z", n_z)
    if controller is None:
        u, z_dot = ca.SX.zeros(model.n_u), ca.SX(0, 1)
    else:
        u, z_dot = controller.expressions(model, t, q, dq, z)
    x = ca.vertcat(q, dq, z)
    uf = ca.Function("u", [t, x], [u], ["t", "x"], ["u"])
    if compiled is not False and compiled is not None:
        return _compiled_loop(
            model, controller, compiled, uf, ca.Function("z_dot", [t, x], [z_dot])
        )
    ddq = model.fd(q, dq, u)
    xdot = ca.vertcat(dq, ddq, z_dot)
    f = ca.Function("closed_loop", [t, x], [xdot], ["t", "x"], ["xdot"])
    jac = ca.Function("closed_loop_jac", [t, x], [ca.jacobian(xdot, x)], ["t", "x"], ["J"])
    return ClosedLoop(model=model, f=f, u=uf, jac=jac, n_z=n_z, controller=controller)


def _compiled_loop(
    model: PCSModel, controller: Any, compiled: Any, uf: ca.Function, zf: ca.Function
) -> ClosedLoop:
    """The closed loop as MX: the compiled fd called with the symbolic law's u(t, x)."""
    from .codegen import compile_model

    cm = compiled if hasattr(compiled, "functions") else compile_model(model)
    n, n_z = model.n, zf.size1_out(0)
    t, x = ca.MX.sym("t"), ca.MX.sym("x", 2 * n + n_z)
    xdot = ca.vertcat(x[n : 2 * n], cm.fd(x[:n], x[n : 2 * n], uf(t, x)), zf(t, x))
    f = ca.Function("closed_loop", [t, x], [xdot], ["t", "x"], ["xdot"])
    jac = ca.Function("closed_loop_jac", [t, x], [ca.jacobian(xdot, x)], ["t", "x"], ["J"])
    return ClosedLoop(model=model, f=f, u=uf, jac=jac, n_z=n_z, controller=controller, compiled=cm)


class _Diverged(RuntimeError):
    pass


def _progress(enabled: bool, total: float):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(
        total=total, unit="sim s", bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}]"
    )


def simulate(
    model_or_loop: PCSModel | ClosedLoop,
    T: float,
    x0: Any = None,
    *,
    controller: Any = None,
    method: str = "RK45",
    rtol: float = 1e-7,
    atol: float = 1e-9,
    dt_out: float = 1e-3,
    max_step: float = np.inf,
    progress: bool = False,
    compiled: Any = False,
) -> Trajectory:
    """Integrate the closed loop from x0 (default: the straight rod at rest) over [0, T].

    Parameters
    ----------
    model_or_loop : PCSModel or ClosedLoop
        A model (with ``controller``) or a prebuilt :func:`closed_loop`.
    T : float
        Horizon, s.
    method : str
        "RK45" (the adaptive Runge–Kutta pair of the paper's family), "DOP853",
        "Radau", "BDF", "LSODA" (scipy) or "cvodes", "idas" (CasADi/SUNDIALS).
    dt_out : float
        Output sampling period (the paper: 1 ms).
    compiled : bool or CompiledModel
        Use the compiled C fd (see :func:`closed_loop`); ignored for a prebuilt loop.

    Returns
    -------
    Trajectory

    Examples
    --------
    >>> import pcs_sym
    >>> from pcs_sym.simulate import simulate
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 2, "strain_modes": "planar"})
    >>> tr = simulate(pcs_sym.build_model(cfg), 0.01, method="BDF")
    >>> bool(tr.success), tr.q.shape, float(tr.t[-1])
    (True, (11, 6), 0.01)
    """
    loop = (
        model_or_loop
        if isinstance(model_or_loop, ClosedLoop)
        else closed_loop(model_or_loop, controller, compiled=compiled)
    )
    model = loop.model
    if not (np.isfinite(T) and T > 0):
        raise ValueError(f"T: expected a positive duration (s), got {T}")
    if not dt_out > 0:
        raise ValueError(f"dt_out: expected a positive period (s), got {dt_out}")
    nx = loop.nx
    if x0 is None:  # at rest at the straight rod, controller states at their initial value
        x0 = np.zeros(nx)
        z0 = getattr(loop.controller, "z0", None)
        if z0 is not None:
            x0[2 * model.n :] = z0
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    if x0.shape != (nx,):
        raise ValueError(f"x0: expected shape ({nx},), got {x0.shape}")
    t_grid = np.arange(0.0, T + 0.5 * dt_out, dt_out)
    t_grid[-1] = min(t_grid[-1], T)
    start = time.perf_counter()
    if method in CASADI_METHODS:
        t_out, X, n_rhs, n_steps, ok, msg = _run_casadi(loop, t_grid, x0, method, rtol, atol)
    elif method in SCIPY_METHODS:
        t_out, X, n_rhs, n_steps, ok, msg = _run_scipy(
            loop, t_grid, x0, method, rtol, atol, max_step, progress
        )
    else:
        choices = ", ".join([*SCIPY_METHODS, *CASADI_METHODS])
        raise ValueError(f"method: expected one of {choices}, got {method!r}")
    wall = time.perf_counter() - start
    n = model.n
    X = np.asarray(X).reshape(len(t_out), nx)
    U = np.zeros((len(t_out), model.n_u))
    tips = np.zeros((len(t_out), 3))
    if len(t_out):
        u_map = loop.u.map(len(t_out))
        U = np.asarray(u_map(t_out.reshape(1, -1), X.T)).T.reshape(len(t_out), model.n_u)
        tip_map = model.tip_pose.map(len(t_out))
        G = np.asarray(tip_map(X[:, :n].T))
        tips = G[:3, 3::4].T
    return Trajectory(
        t=t_out,
        q=X[:, :n],
        dq=X[:, n : 2 * n],
        z=X[:, 2 * n :],
        u=U,
        tip_position=tips,
        n_rhs=n_rhs,
        n_steps=n_steps,
        wall_time_s=wall,
        success=ok,
        message=msg,
        method=method,
    )


def _run_scipy(loop, t_grid, x0, method, rtol, atol, max_step, progress):
    f, jac = loop.f, loop.jac
    count = [0]

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        count[0] += 1
        xd = np.asarray(f(t, x)).ravel()
        if not np.all(np.isfinite(xd)):
            raise _Diverged(f"non-finite state derivative at t = {t:.6g} s")
        return xd

    kwargs: dict[str, Any] = {"rtol": rtol, "atol": atol, "max_step": max_step}
    if method in ("Radau", "BDF", "LSODA"):
        kwargs["jac"] = lambda t, x: np.asarray(jac(t, x))
    T = float(t_grid[-1])
    solver = SCIPY_METHODS[method](rhs, 0.0, x0, T, **kwargs)
    out_t, out_x = [0.0], [x0.copy()]
    k = 1
    steps, ok, msg = 0, True, "reached the final time"
    bar = _progress(progress, T)
    try:
        while solver.status == "running":
            t_prev = solver.t
            status = solver.step()
            steps += 1
            if solver.status == "failed" or status is not None:
                ok, msg = (
                    False,
                    f"{method} failed at t = {solver.t:.6g} s: {status or 'step failed'}",
                )
                break
            if np.max(np.abs(solver.y)) > DIVERGENCE:
                raise _Diverged(f"state diverged (|x| > {DIVERGENCE:g}) at t = {solver.t:.6g} s")
            if k < len(t_grid) and t_grid[k] <= solver.t:
                dense = solver.dense_output()
                j = int(np.searchsorted(t_grid, solver.t, side="right"))
                ts = t_grid[k:j]
                out_t.extend(ts.tolist())
                out_x.extend(np.atleast_2d(dense(ts)).T if len(ts) else [])
                k = j
            if bar is not None:
                bar.update(solver.t - t_prev)
    except _Diverged as exc:
        ok, msg = False, str(exc)
    finally:
        if bar is not None:
            bar.close()
    if ok and k < len(t_grid):  # the final time itself
        out_t.append(float(solver.t))
        out_x.append(solver.y.copy())
    return np.asarray(out_t), np.asarray(out_x), count[0], steps, ok, msg


def _run_casadi(loop, t_grid, x0, method, rtol, atol):
    sym = ca.MX if loop.compiled is not None else ca.SX
    t, x = sym.sym("t"), sym.sym("x", loop.nx)
    dae = {"t": t, "x": x, "ode": loop.f(t, x)}
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 100000}
    if method == "idas":
        opts["calc_ic"] = False
    integ = ca.integrator("sim", method, dae, 0.0, t_grid[1:], opts)
    try:
        res = integ(x0=x0)
    except RuntimeError as exc:
        msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else "integrator error"
        return np.asarray([0.0]), x0.reshape(1, -1), 0, 0, False, f"{method} failed: {msg}"
    X = np.hstack([x0.reshape(-1, 1), np.asarray(res["xf"])]).T
    stats = integ.stats()
    n_rhs = int(stats.get("nfevals", 0))
    n_steps = int(stats.get("nsteps", 0))
    ok = bool(stats.get("success", True)) and np.all(np.isfinite(X))
    return t_grid, X, n_rhs, n_steps, ok, "reached the final time" if ok else f"{method} failed"
