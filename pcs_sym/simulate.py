"""Closed-loop integration of x = (q, q̇, z): scipy ``solve_ivp`` solvers and CasADi integrators.

The closed loop is one CasADi Function f(t, x) (plant ``fd`` with the
controller inlined), so every right-hand-side evaluation is a single call
and implicit solvers get its exact Jacobian. Tolerances default to the
paper's (rtol 1e-7, atol 1e-9). scipy methods run through ``solve_ivp`` (output
grid as ``t_eval``, divergence |x| > 1e8 as a terminal event); the CasADi
integrators run over the whole grid. A failed run (step-size underflow, a
non-finite or diverging state) returns ``success=False`` with the reason and
the trajectory up to the failure — never a silent truncation.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK45, Radau, solve_ivp

from .control.loop import loop_symbols
from .errors import UsageError
from .functions import PCSModel
from .mass_check import require_positive_mass
from .sundials import DIVERGENCE, MAX_ADAPTIVE_STEPS
from .sundials import run_casadi as _run_casadi
from .validate import finite_scalar, vector

__all__ = [
    "ClosedLoop",
    "Trajectory",
    "closed_loop",
    "simulate",
    "SCIPY_METHODS",
    "CASADI_METHODS",
    "COMPILED_METHODS",
    "FIXED_STEP_METHODS",
    "METHODS",
    "DEFAULT_METHOD",
    "CONSTRAINT_METHODS",
    "DIVERGENCE",
    "MAX_SAMPLES",
    "MAX_ADAPTIVE_STEPS",
    "RTOL",
    "ATOL",
]

SCIPY_METHODS = {"RK45": RK45, "DOP853": DOP853, "Radau": Radau, "BDF": BDF, "LSODA": LSODA}
CASADI_METHODS = ("cvodes", "idas")
#: Compiled closed loop (:mod:`pcs_sym.integrators`): fixed-step "rk4", "rk38" (one C call
#: per 100 output samples), "gauss" (2-stage Gauss–Legendre, order 4, symplectic, in
#: canonical coordinates (q, p)), CVODES "adams" / "bdf" with the compiled RHS and
#: Jacobian, IDAS "idas-dae" on the implicit form with the compiled residual and Jacobian,
#: "dopri5" (Dormand–Prince 5(4) with error control, the step loop in C,
#: :mod:`pcs_sym.embedded_rk`), "ros4" (Shampine's Rosenbrock 4(3), linearly implicit with
#: the compiled Jacobian, A-stable: :mod:`pcs_sym.rosenbrock`) and "auto" (the cheapest of
#: the VM's cvodes, adams, bdf, dopri5 and ros4 by :mod:`pcs_sym.method_cost`).
COMPILED_METHODS = (
    "rk4",
    "rk38",
    "gauss",
    "adams",
    "bdf",
    "idas-dae",
    "dopri5",
    "ros4",
    "auto",
)
#: ``pcs-sym simulate``'s default method (the cost model's choice, :mod:`pcs_sym.method_cost`).
DEFAULT_METHOD = "auto"
#: Methods that take a fixed step ``dt``.
FIXED_STEP_METHODS = ("rk4", "rk38", "gauss")
METHODS = (*SCIPY_METHODS, *CASADI_METHODS, *COMPILED_METHODS)
#: How a closed chain is integrated (docs/constraints.md): the Baumgarte ODE or IDAS's DAE.
CONSTRAINT_METHODS = ("baumgarte", "dae")
#: Default tolerances of the adaptive methods (the paper's): relative and absolute.
RTOL, ATOL = 1e-7, 1e-9
#: |x| above this counts as divergence.
#: Most output samples of one run (T / dt_out + 1): 10⁷ samples of a 24-coordinate arm
#: already take 4 GB.
MAX_SAMPLES = 10**7
#: Without a progress bar, a scipy run still says where it is on stderr this often (wall s).
HEARTBEAT_S = 30.0


@dataclass
class ClosedLoop:
    """f(t, x) → ẋ and u(t, x) of a plant with a controller (x = (q, q̇, z)).

    ``jac`` (∂f/∂x, CasADi's AD of ``f``) is built on first use: only the scipy methods
    and the spectrum estimates read it, and for a flat symbolic loop it is the costly part
    of the build (tens of seconds at 16 sections).
    """

    model: PCSModel
    f: ca.Function
    u: ca.Function
    n_z: int
    controller: Any = None
    compiled: Any = None  # the CompiledModel whose fd the loop calls (None: symbolic fd)
    _jac: ca.Function | None = field(default=None, repr=False, compare=False)

    @property
    def nx(self) -> int:
        return 2 * self.model.n + self.n_z

    @property
    def jac(self) -> ca.Function:
        """``closed_loop_jac(t, x) → J`` = ∂f/∂x."""
        if self._jac is None:
            sym: Any = ca.SX.sym if self.f.is_a("SXFunction") else ca.MX.sym
            t, x = sym("t"), sym("x", self.nx)
            J = ca.jacobian(self.f(t, x), x)
            self._jac = ca.Function("closed_loop_jac", [t, x], [J], ["t", "x"], ["J"])
        return self._jac


@dataclass
class Trajectory:
    """A simulated run, sampled on a uniform output grid.

    After a failure (``success`` False) the samples stop at the failure and the last one is
    the last state reached (the located divergence event, or the solver's last accepted
    step), so ``q[-1]`` is never a stale sample.
    """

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
    #: R_WT of the tip at each sample (k × 3 × 3), the rotation of ``model.tip_pose``.
    tip_rotation: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 3)))

    @property
    def x(self) -> np.ndarray:
        return np.hstack([self.q, self.dq, self.z])

    def summary(self) -> dict[str, Any]:
        chosen: dict[str, Any] = {
            k: self.extras[k]
            for k in (
                *("method_chosen", "method_reason", "method_estimates_s", "decision_s"),
                *("dt", "stability", "newton_residual", "rejected_steps"),
                *("warnings", "cached", "rebuilt", "loop_fallback", "background_build"),
                "constraint_drift",
            )
            if k in self.extras
        }
        if "constraint_forces" in self.extras:  # λ at the last sample (docs/constraints.md)
            chosen["constraint_forces"] = self.extras["constraint_forces"][-1].tolist()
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
            **chosen,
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
    t, q, dq, z, x, u, z_dot = loop_symbols(model, controller)
    uf = ca.Function("u", [t, x], [u], ["t", "x"], ["u"])
    if compiled is not False and compiled is not None:
        return _compiled_loop(
            model, controller, compiled, uf, ca.Function("z_dot", [t, x], [z_dot])
        )
    ddq = model.fd(q, dq, u)
    xdot = ca.vertcat(dq, ddq, z_dot)
    f = ca.Function("closed_loop", [t, x], [xdot], ["t", "x"], ["xdot"])
    return ClosedLoop(model=model, f=f, u=uf, n_z=z.shape[0], controller=controller)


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
    return ClosedLoop(model=model, f=f, u=uf, n_z=n_z, controller=controller, compiled=cm)


def output_grid(T: float, dt_out: float) -> np.ndarray:
    """0, dt_out, 2 dt_out, … and T itself as the last sample (a shorter last interval when
    T is not a multiple of dt_out, one interval [0, T] when T < dt_out)."""
    k = int(np.floor(T / dt_out + 1e-9))
    t_grid = dt_out * np.arange(k + 1, dtype=float)
    if T - t_grid[-1] > 1e-9 * dt_out:
        return np.append(t_grid, T)
    t_grid[-1] = T
    return t_grid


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
    rtol: float = RTOL,
    atol: float = ATOL,
    dt_out: float = 1e-3,
    max_step: float = np.inf,
    progress: bool = False,
    compiled: Any = False,
    dt: float | None = None,
    max_steps: float | None = None,
    constraints: str = "baumgarte",
    background_build: bool = False,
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
        "Radau", "BDF", "LSODA" (scipy), "cvodes", "idas" (CasADi/SUNDIALS), or the
        compiled closed loop (:mod:`pcs_sym.integrators`, plant and law in generated C):
        "rk4", "rk38" (fixed step, whole horizons in C), "gauss" (2-stage Gauss–Legendre
        collocation, order 4, symplectic and A-stable, on (q, p = M q̇); simplified Newton
        iterations in C), "adams", "bdf" (CVODES with the compiled RHS and Jacobian),
        "idas-dae" (IDAS on M q̈ + bias − B u = 0, x = (q, q̇, z), algebraic q̈, with the
        compiled residual from ``id`` and its Jacobian from ``jac_id``), "dopri5"
        (Dormand–Prince 5(4) with error control at ``rtol``/``atol``, the step loop in C,
        samples by its continuous extension: :mod:`pcs_sym.embedded_rk`), "auto"
        (the candidate of least estimated wall time, build included, among "cvodes" in the
        VM and the compiled "adams", "bdf", "dopri5": :mod:`pcs_sym.method_cost`, from the
        spectrum at x0, T, ``rtol`` and the cache; ``extras["method_chosen"]``,
        ``["method_reason"]`` and ``["method_estimates_s"]`` say which and why; the decision
        is part of ``wall_time_s``). On a closed chain every method integrates the
        Baumgarte fd ("gauss" in (q, p), "idas-dae" with q̈ and λ algebraic).
    dt_out : float
        Output sampling period (the paper: 1 ms).
    compiled : bool or CompiledModel
        Use the compiled C fd (see :func:`closed_loop`); ignored for a prebuilt loop.
    dt : float, optional
        Step of "rk4"/"rk38"/"gauss" (default min(0.9 × RK4's stability limit, ``dt_out``)),
        rounded down to divide ``dt_out``; for "rk4"/"rk38" above the limit estimated from
        the linearization at x0: :class:`UsageError` with the estimate ("gauss" is A-stable:
        any step). The compiled methods' ``wall_time_s`` leaves
        out generating and compiling the loop (``extras["build_s"]``).
    max_steps : float, optional
        The step budget of "rk4"/"rk38"/"gauss": more steps than this (T / dt) raise
        :class:`UsageError` with the count and an estimated time before anything runs.
        Default :data:`pcs_sym.integrators.MAX_FIXED_STEPS` (10⁷); ``float("inf")`` lifts
        it (the CLI's ``--force``). Memory does not grow with the step count: only the
        output samples are kept.
                *("warnings", "cached", "rebuilt", "loop_fallback", "background_build"),
                "constraint_drift",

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
    T = finite_scalar(T, "T")
    if not T > 0:
        raise UsageError(f"T: expected a positive duration (s), got {T}")
    if not finite_scalar(dt_out, "dt_out") > 0:
        raise UsageError(f"dt_out: expected a positive period (s), got {dt_out}")
    samples = T / dt_out + 1
    if samples > MAX_SAMPLES:
        raise UsageError(
            f"T: {T:g} s at dt_out = {dt_out:g} s would be {samples:.3g} samples, above "
            f"{MAX_SAMPLES:.0e}; use a shorter horizon or a longer dt_out"
        )
    for name, tol in (("rtol", rtol), ("atol", atol)):
        if not finite_scalar(tol, name) > 0:
            raise UsageError(f"{name}: expected a positive tolerance, got {tol}")
    nx = loop.nx
    if x0 is None:  # at rest at the straight rod, controller states at their initial value
        x0 = np.zeros(nx)
        z0 = getattr(loop.controller, "z0", None)
        if z0 is not None:
            x0[2 * model.n :] = z0
    x0 = vector(x0, nx, "x0")
    require_positive_mass(model, x0[: model.n], "x0")  # a singular M: no solver would end
    t_grid = output_grid(T, dt_out)
    if dt is not None and method not in FIXED_STEP_METHODS:
        raise UsageError(f"dt: a fixed step is for method rk4, rk38 or gauss, not {method!r}")
    if method in FIXED_STEP_METHODS:
        from .integrators import MAX_FIXED_STEPS, check_step_budget, step_cost

        max_steps = MAX_FIXED_STEPS if max_steps is None else max_steps
        if dt is not None:  # the budget before anything is built
            cost = step_cost(method, model.fd.n_instructions())
            check_step_budget(T, finite_scalar(dt, "dt"), method, max_steps, cost)
    if constraints not in CONSTRAINT_METHODS:
        raise UsageError(
            f"constraints: expected one of {', '.join(CONSTRAINT_METHODS)}, got {constraints!r}"
        )
    if method in SCIPY_METHODS:
        _ = loop.jac  # the symbolic Jacobian is built before the clock starts (not simulation)
    start = time.perf_counter()
    extras: dict[str, Any] = {}
    if loop.compiled is not None:  # the compiled fd (codegen cache): loaded or rebuilt
        extras.update(cached=loop.compiled.cached, rebuilt=loop.compiled.rebuilt)
    chosen = method
    lam_t = None
    if model.n_lambda and constraints == "dae":
        chosen = "idas-constrained"
        extras.update(
            method_chosen=chosen,
            method_reason="closed chains: the index-1 DAE with λ algebraic (IDAS)",
        )
    elif method == "auto":  # the cheapest candidate (pcs_sym.method_cost); the decision is timed
        from .integrators import choose_auto

        best, reason, costs = choose_auto(loop, x0, T, rtol)
        chosen = best.method
        if model.n_lambda:  # every candidate integrates the same Baumgarte ODE
            reason = (
                f"closed chains: the Baumgarte ODE, cvodes or compiled with its KKT rows; {reason}"
            )
        extras.update(
            method_chosen=chosen,
            method_reason=reason,
            method_estimates_s={c.method: c.total_s for c in costs if c.available},
            decision_s=time.perf_counter() - start,
        )
        if background_build:
            from . import background_build as bg
            from .integrators import loop_cached

            why = bg.worth_building(best, costs, loop_cached(loop))
            pid = bg.start(loop) if why is not None else None
            extras["background_build"] = None if pid is None else {"pid": pid, "reason": why}
    if chosen == "idas-constrained":
        from .constrained_dae import run_dae

        t_out, X, n_rhs, n_steps, ok, msg, lam_t = run_dae(loop, t_grid, x0, rtol, atol)
    elif chosen in COMPILED_METHODS:
        from . import integrators

        if chosen in FIXED_STEP_METHODS:
            run = _run_fixed_step(loop, t_grid, x0, chosen, dt, max_steps, progress)
        elif chosen in integrators.IDAS_METHODS:
            run = integrators.run_idas(loop, t_grid, x0, rtol, atol)
        elif chosen in integrators.EMBEDDED_METHODS:
            run = integrators.run_embedded(loop, t_grid, x0, rtol, atol, chosen)
        else:
            run = integrators.run_cvodes(loop, t_grid, x0, chosen, rtol, atol)
        t_out, X, n_rhs, n_steps, ok, msg, more = run
        extras.update(more)
        extras.setdefault("method_chosen", chosen)
        start += float(more.get("build_s", 0.0))  # generate + compile: not simulation time
    elif chosen in CASADI_METHODS:
        t_out, X, n_rhs, n_steps, ok, msg = _run_casadi(loop, t_grid, x0, chosen, rtol, atol)
    elif method in SCIPY_METHODS:
        t_out, X, n_rhs, n_steps, ok, msg = _run_scipy(
            loop, t_grid, x0, method, rtol, atol, max_step, progress
        )
    else:
        choices = ", ".join(METHODS)
        raise UsageError(f"method: expected one of {choices}, got {method!r}")
    wall = time.perf_counter() - start
    n = model.n
    X = np.asarray(X).reshape(len(t_out), nx)
    U = np.zeros((len(t_out), model.n_u))
    tips = np.zeros((len(t_out), 3))
    rotations = np.zeros((len(t_out), 3, 3))
    if len(t_out):
        u_map = loop.u.map(len(t_out))
        U = np.asarray(u_map(t_out.reshape(1, -1), X.T)).T.reshape(len(t_out), model.n_u)
        tip_map = model.tip_pose.map(len(t_out))
        G = np.asarray(tip_map(X[:, :n].T))
        tips = G[:3, 3::4].T
        rotations = G[:3, :].reshape(3, len(t_out), 4)[:, :, :3].transpose(1, 0, 2)
    extras["warnings"] = trajectory_warnings(model, t_out, X[:, :n])
    if model.n_lambda and len(t_out):
        extras.update(_constraint_samples(loop, t_out, X, lam_t))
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
        extras=extras,
        tip_rotation=np.ascontiguousarray(rotations),
    )


def _constraint_samples(
    loop: ClosedLoop, t: np.ndarray, X: np.ndarray, lam: np.ndarray | None
) -> dict[str, Any]:
    """λ at every sample (the KKT solve's unless the DAE gave them) and the drift max |Φ|."""
    model, n, k = loop.model, loop.model.n, len(t)
    if lam is None:
        U = np.asarray(loop.u.map(k)(t.reshape(1, -1), X.T))
        lam = np.asarray(model.constraint_forces.map(k)(X[:, :n].T, X[:, n : 2 * n].T, U)).T
    phi = np.asarray(model.constraint_state.map(k)(X[:, :n].T, X[:, n : 2 * n].T)[0])
    return {
        "constraint_forces": np.asarray(lam).reshape(k, model.n_lambda),
        "constraint_drift": float(np.max(np.abs(phi))) if phi.size else 0.0,
    }


def _run_scipy(loop, t_grid, x0, method, rtol, atol, max_step, progress):
    """``solve_ivp`` on the output grid (``t_eval``), divergence as a terminal event.

    The solver class is subclassed only to count steps, drive the progress bar and stop
    cleanly at a non-finite derivative; the stepping itself is ``solve_ivp``'s.
    """
    f, jac = loop.f, loop.jac
    count = [0]

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        count[0] += 1
        xd = np.asarray(f(t, x)).ravel()
        if not np.all(np.isfinite(xd)):
            raise _Diverged(f"non-finite state derivative at t = {t:.6g} s")
        return xd

    def diverged(t: float, x: np.ndarray) -> float:
        return DIVERGENCE - float(np.max(np.abs(x)))

    diverged.terminal = True  # type: ignore[attr-defined]
    diverged.direction = -1  # type: ignore[attr-defined]
    T = float(t_grid[-1])
    bar = _progress(progress, T)
    solvers: list[Any] = []
    steps = [0]
    beat = [time.perf_counter(), time.perf_counter()]  # start, last note

    def heartbeat(solver: Any) -> None:
        now = time.perf_counter()
        if bar is None and now - beat[1] > HEARTBEAT_S:
            beat[1] = now
            sys.stderr.write(
                f"pcs-sym: {method} at t = {solver.t:.4g} of {T:g} s after {now - beat[0]:.0f} s "
                f"({steps[0]} steps, last {solver.step_size:.3g} s; it stops after "
                f"{MAX_ADAPTIVE_STEPS:.0e} steps)\n"
            )

    class Stepper(SCIPY_METHODS[method]):  # type: ignore[misc, valid-type]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            solvers.append(self)

        def step(self) -> str | None:
            t_prev = self.t
            if steps[0] >= MAX_ADAPTIVE_STEPS:  # a bound, never a run without end
                self.status = "failed"
                return (
                    f"{MAX_ADAPTIVE_STEPS:.0e} steps taken (last step {self.step_size:.3g} s): "
                    "the problem is stiff or the state runs away; try BDF or a shorter --time"
                )
            try:
                message = super().step()
            except _Diverged as exc:
                self.status = "failed"
                return str(exc)
            steps[0] += 1
            if bar is not None:
                bar.update(self.t - t_prev)
            heartbeat(self)
            return message

    kwargs: dict[str, Any] = {"rtol": rtol, "atol": atol, "max_step": max_step}
    if method in ("Radau", "BDF", "LSODA"):
        kwargs["jac"] = lambda t, x: np.asarray(jac(t, x))
    try:
        sol = solve_ivp(rhs, (0.0, T), x0, method=Stepper, t_eval=t_grid, events=diverged, **kwargs)
    finally:
        if bar is not None:
            bar.close()
    out_t, out_x = list(sol.t), list(sol.y.T)
    if sol.status == 0:
        return (
            np.asarray(out_t),
            np.asarray(out_x),
            count[0],
            steps[0],
            True,
            "reached the final time",
        )
    if sol.status == 1:  # the divergence event: its located state is the last one reached
        t_end, x_end = float(sol.t_events[0][-1]), sol.y_events[0][-1]
        msg = f"state diverged (|x| > {DIVERGENCE:g}) at t = {t_end:.6g} s"
    else:  # a failed step: the solver still holds the last accepted state
        t_end, x_end = float(solvers[-1].t), solvers[-1].y
        msg = (
            sol.message
            if "non-finite" in sol.message
            else f"{method} failed at t = {t_end:.6g} s: {sol.message}"
        )
    if t_end > out_t[-1]:
        out_t.append(t_end)
        out_x.append(np.asarray(x_end, dtype=float).copy())
    return np.asarray(out_t), np.asarray(out_x), count[0], steps[0], False, msg


def _run_fixed_step(loop, t_grid, x0, method, dt, max_steps, progress):
    """rk4 / rk38 / gauss (:mod:`pcs_sym.integrators`), with a progress bar if asked."""
    from . import integrators

    bar = _progress(progress, float(t_grid[-1]))
    try:
        if method in integrators.RK_METHODS:
            return integrators.run_rk(loop, t_grid, x0, method, dt, max_steps, bar)
        stages = integrators.GAUSS_METHODS[method]
        return integrators.run_gauss(loop, t_grid, x0, dt, stages, max_steps, bar)
    finally:
        if bar is not None:
            bar.close()


#: The validity check of a trajectory looks at this many evenly spaced samples (and the last).
VALIDITY_SAMPLES = 200


def trajectory_warnings(model: PCSModel, t: np.ndarray, q: np.ndarray) -> list[str]:
    """:func:`pcs_sym.statics.validity_warnings` at the sample of the largest material strain
    (of :data:`VALIDITY_SAMPLES` evenly spaced ones and the last), with its time."""
    from .statics import material_strains, validity_warnings

    if not len(t) or model.n == 0:
        return []
    picks = np.unique(np.r_[np.linspace(0, len(t) - 1, VALIDITY_SAMPLES).astype(int), len(t) - 1])
    worst = np.max(material_strains(model, q[picks]), axis=(1, 2))
    k = int(picks[int(np.argmax(worst))])
    return [f"{w} (at t = {t[k]:.4g} s)" for w in validity_warnings(model, q[k])]
