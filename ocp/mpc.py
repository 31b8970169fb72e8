"""Receding-horizon control: the MPC law, the simulated plant, and the sampled-data loop.

Every sample the controller measures x = (q, q̇), solves the OCP from there (warm-started
from the previous plan shifted by one interval, multipliers too), and applies the first
input until the next sample. The plant is the full PCS model integrated by
:func:`pcs_sym.simulate` (BDF with the exact Jacobian) with the input held (zero-order
hold) — optionally a *different* model than the controller's (``model mismatch``, e.g. a
10 % stiffer rod).

A step whose solver does not report success is never applied as if it had: its status
is recorded, and the controller falls back to the last successful plan (its input for the
current time, held at the last one once the plan runs out). The compute time of a step is
the wall time of the whole law call (references, solve, shift and bookkeeping), measured by
:func:`run_sampled`; :attr:`ClosedLoopRun.compute_time_ms` summarizes it.

**Computation delay.** A step takes time, so its input cannot be applied at the instant
its state was measured. ``run_sampled(..., delay=True)`` applies each input one sample
late (the input computed from x(t_k) is held over [t_{k+1}, t_{k+2})), and an
:class:`MPCController` with ``delay=True`` plans for it: the first interval's input is
fixed to the one already sent for [t_k, t_{k+1}), so the prediction from the measurement
runs through it, and the plan's *second* input is the one sent for the next sample.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from pcs_sym.errors import UsageError
from pcs_sym.functions import PCSModel
from pcs_sym.simulate import closed_loop, simulate

from .problem import OCP
from .solve import OCPSolution, OCPSolver
from .transcription import transcribe

__all__ = [
    "HeldInput",
    "plant_method",
    "Plant",
    "StepInfo",
    "ClosedLoopRun",
    "MPCController",
    "CLIP_TOL",
    "bound_excess",
    "run_sampled",
    "run_mpc",
]

#: A reference: t ↦ (q_ref, p_ref, u_ref), or None for the OCP's own default.
ReferenceFn = Callable[[float], np.ndarray]


class HeldInput:
    """A "controller" for :func:`pcs_sym.closed_loop` whose input is its own state: u = z, ż = 0.

    Simulating with x0 = (q, q̇, u) holds u over the run: one closed-loop Function serves
    every sample of a sampled-data loop.
    """

    name = "zero-order hold"

    def __init__(self, n_u: int) -> None:
        self.n_z = int(n_u)

    def expressions(self, model: PCSModel, t: Any, q: Any, dq: Any, z: Any) -> tuple[Any, Any]:
        return z, ca.SX.zeros(self.n_z)


def plant_method(model: PCSModel) -> str:
    """The plant's integrator: "BDF" (scipy, exact Jacobian) for a single rod; on a closed
    chain or a tree of bodies "cvodes" (CVODES's BDF in CasADi's VM, on a closed chain the
    integrator ``simulate``'s "auto" picks for the Baumgarte ODE). Development runs of
    2026-12-22: one 0.1 s sample of examples/parallel_robot.toml (|λ| up to 2.6e3 s⁻¹,
    lightly damped) 0.9 s against scipy's 1.5 s; of examples/gripper.toml 3 s against more
    than 30 s."""
    return "cvodes" if model.n_lambda or model.config.bodies else "BDF"


class Plant:
    """The simulated arm: :func:`pcs_sym.simulate` over one sample with the input held.

    Parameters
    ----------
    model : PCSModel
        The true arm (may differ from the controller's model).
    method : str, optional
        Integrator of :func:`pcs_sym.simulate` (default :func:`plant_method`: scipy's BDF
        with the exact Jacobian, or on a closed chain or a tree CVODES's BDF in the VM).
    rtol, atol : float
        Integrator tolerances.
    """

    def __init__(
        self, model: PCSModel, method: str | None = None, rtol: float = 1e-7, atol: float = 1e-9
    ) -> None:
        self.model = model
        self.method = plant_method(model) if method is None else method
        self.rtol, self.atol = rtol, atol
        self.loop = closed_loop(model, HeldInput(model.n_u))
        self.n_rhs = 0

    def step(self, x: np.ndarray, u: np.ndarray, dt: float, outputs: int = 1):
        """Integrate from state x (2n,) over dt with input u held.

        Returns
        -------
        t : ndarray
            Output times in (0, dt] (``outputs`` of them, uniform).
        X : ndarray
            States (outputs, 2n) at those times.
        ok : bool
        message : str
        """
        n = self.model.n
        x_aug = np.concatenate([np.asarray(x, dtype=float), np.asarray(u, dtype=float)])
        tr = simulate(
            self.loop,
            dt,
            x_aug,
            method=self.method,
            rtol=self.rtol,
            atol=self.atol,
            dt_out=dt / outputs,
        )
        self.n_rhs += tr.n_rhs
        X = np.hstack([tr.q, tr.dq])[1:]
        t = tr.t[1:]
        ok = tr.success and len(t) == outputs and np.all(np.isfinite(X))
        if not ok and len(t) == 0:
            t, X = np.array([0.0]), np.asarray(x, dtype=float).reshape(1, 2 * n)
        return t, X, bool(ok), tr.message


@dataclass
class StepInfo:
    """One sample of a sampled-data law: what was applied and how it was computed."""

    t: float
    u: np.ndarray
    u_planned: np.ndarray
    status: str
    success: bool
    fallback: bool
    solve_time_s: float
    iterations: int = 0
    nlp_violation: float = 0.0
    message: str = ""
    call_time_s: float = float("nan")
    call_cpu_s: float = float("nan")  # CPU time of the calling thread during the call
    extras: dict[str, Any] = field(default_factory=dict)


def bound_excess(u: Any, u_min: Any, u_max: Any) -> np.ndarray:
    """Per-sample bound violation max(u_min − u, u − u_max, 0) of inputs u (T, n_u) → (T,)."""
    u = np.atleast_2d(np.asarray(u, dtype=float))
    lo, hi = np.asarray(u_min, dtype=float), np.asarray(u_max, dtype=float)
    if u.size == 0:
        return np.zeros(len(u))
    return np.maximum(np.max(np.maximum(lo - u, u - hi), axis=1), 0.0)


#: Requested inputs farther than this outside their bounds count as clipped (N, Pa or N·m).
CLIP_TOL = 1e-9


@dataclass
class ClosedLoopRun:
    """A sampled-data closed-loop run: fine plant samples and one record per control sample."""

    name: str
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    u: np.ndarray
    tip_position: np.ndarray
    steps: list[StepInfo]
    sample_time: float
    u_min: np.ndarray
    u_max: np.ndarray
    success: bool
    message: str
    wall_time_s: float
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def solve_times_s(self) -> np.ndarray:
        """The solver's own time per step (s): part of :attr:`call_times_s`."""
        return np.array([s.solve_time_s for s in self.steps])

    @property
    def call_times_s(self) -> np.ndarray:
        """Wall time of the whole law call per step (s)."""
        return np.array([s.call_time_s for s in self.steps])

    @property
    def compute_time_ms(self) -> dict[str, float]:
        """Median and max wall time of the whole law call per step (ms)."""
        return _median_max_ms(self.call_times_s)

    @property
    def compute_cpu_ms(self) -> dict[str, float]:
        """Median and max CPU time of the calling thread per law call (ms): the wall time
        less the time the thread waited for a core (on a shared machine)."""
        return _median_max_ms(np.array([s.call_cpu_s for s in self.steps]))

    @property
    def requested_inputs(self) -> np.ndarray:
        """The inputs the law asked for, before the projection onto the bounds (steps, n_u)."""
        return np.array([s.u_planned for s in self.steps]).reshape(len(self.steps), -1)

    @property
    def failed_steps(self) -> int:
        return int(sum(not s.success for s in self.steps))

    @property
    def statuses(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for s in self.steps:
            out[s.status] = out.get(s.status, 0) + 1
        return out

    @property
    def requested_violation(self) -> float:
        """Largest bound violation of the inputs the law asked for (before any projection)."""
        return float(np.max(bound_excess(self.requested_inputs, self.u_min, self.u_max), initial=0))

    @property
    def clipped_fraction(self) -> float:
        """Fraction of steps whose requested input was outside its bounds (> CLIP_TOL)."""
        if not self.steps:
            return 0.0
        v = bound_excess(self.requested_inputs, self.u_min, self.u_max)
        return float(np.mean(v > CLIP_TOL))


def _median_max_ms(seconds: np.ndarray) -> dict[str, float]:
    st = 1e3 * np.asarray(seconds, dtype=float)
    if not len(st):
        return {"median": float("nan"), "max": float("nan")}
    return {"median": float(np.median(st)), "max": float(np.max(st))}


class MPCController:
    """Nonlinear MPC of an :class:`OCP` (a sampled-data law for :func:`run_sampled`).

    Parameters
    ----------
    problem : OCP
        Prediction model, horizon, sample time, costs and bounds.
    method : str
        Transcription: "collocation" (default) or "multiple_shooting".
    solver : str
        Per-step solver: "rti" (real-time iteration, default), "ipopt" or "fatrop".
    degree, elements, rk4_steps : int
        Transcription options (:func:`ocp.transcribe`).
    qpsol : str
        QP solver of the real-time iteration.
    initial_solver : str
        Solver of the first, converged solve made by :meth:`reset` (default "ipopt").
    reference : callable, optional
        t ↦ stage reference (q_ref, p_ref, u_ref) (``OCP.reference``); evaluated at
        t, t + h, …, t + N h each step. Default: the OCP's zero reference.
    delay : bool
        Plan for an input applied one sample late (module docstring): the first interval's
        input is the committed one, the step returns the second (use with
        ``run_sampled(..., delay=True)``; needs a horizon ≥ 2).
    compiled : bool or "auto"
        The step solver's functions as generated C (``OCPSolver(compiled=True)``): the
        RTI's linearization and expansion, or IPOPT's and fatrop's NLP library. The
        first, converged solve of :meth:`reset` by another solver stays in the VM.
    """

    def __init__(
        self,
        problem: OCP,
        *,
        method: str = "collocation",
        solver: str = "rti",
        degree: int = 2,
        elements: int = 1,
        rk4_steps: int | None = None,
        qpsol: str | None = None,
        initial_solver: str = "ipopt",
        reference: ReferenceFn | None = None,
        max_iter: int = 100,
        delay: bool = False,
        compiled: bool | str = False,
    ) -> None:
        self.problem = problem
        start = time.perf_counter()
        self.tr = transcribe(problem, method, degree=degree, elements=elements, rk4_steps=rk4_steps)
        # Per step, a failure is recorded and the loop falls back; no phase-1 solve.
        self.solver = OCPSolver(
            self.tr,
            solver,
            qpsol=qpsol,
            warm_start=True,
            max_iter=max_iter,
            check_feasibility=False,
            compiled=compiled,
        )
        self.initial = (
            self.solver
            if solver == initial_solver
            else OCPSolver(self.tr, initial_solver, max_iter=max(max_iter, 200))
        )
        self.delay = bool(delay)
        if self.delay and problem.horizon < 2:
            raise UsageError("delay: planning past a committed input needs a horizon ≥ 2")
        self.committed: np.ndarray | None = None  # input already sent for [t, t + h)
        self.build_time_s = time.perf_counter() - start
        self.reference = reference
        self._ref_cache: dict[int, np.ndarray] = {}  # grid index → stage reference
        self.name = f"MPC ({solver}, {method}{', delay' if self.delay else ''})"
        self.plan: OCPSolution | None = None
        self._plan_age = 0
        self._guess: np.ndarray | None = None
        self._lam: np.ndarray | None = None
        self._lam_w: np.ndarray | None = None
        self.initial_solution: OCPSolution | None = None

    def references(self, t: float) -> np.ndarray:
        """Stage references (N+1, n_ref) for the horizon starting at t.

        Stage k is at t + k h. When t is on the sample grid (t = j h to 1e-9 h, as in
        :func:`run_sampled`) it is evaluated at (j + k) h and kept: the next step's
        horizon shares all but one of these times, so a step evaluates the reference once.
        """
        pr = self.problem
        if self.reference is None:
            return np.tile(pr.reference(), (pr.horizon + 1, 1))
        h, ks = pr.sample_time, range(pr.horizon + 1)
        j = round(t / h)
        if abs(t / h - j) > 1e-9:  # off the grid: no reuse
            return np.vstack([self.reference(t + k * h) for k in ks])
        old = self._ref_cache
        new = {
            j + k: old[j + k] if j + k in old else np.array(self.reference((j + k) * h), float)
            for k in ks
        }
        self._ref_cache = new
        return np.vstack(list(new.values()))

    def reset(self, x0: Any, t0: float = 0.0, u_guess: Any = None) -> OCPSolution:
        """Solve the first OCP to convergence (before the loop starts) and keep it as the plan.

        Parameters
        ----------
        x0 : array_like
            Initial state.
        t0 : float
            Initial time (for the reference).
        u_guess : array_like, optional
            Input of the cold initial guess (default: the reference input).

        Returns
        -------
        OCPSolution
            The initial solve (its status says whether the plan is usable).
        """
        refs = self.references(t0)
        pr = self.problem
        if u_guess is None:
            u_guess = refs[0, pr.n + 3 :]
        x0 = np.asarray(x0, dtype=float)
        guess = self.tr.initial_guess(x0, u_guess)
        sol = self.initial.solve(x0, refs, guess)
        self.initial_solution = sol
        self.plan = sol if sol.success else None
        self._plan_age = -1  # the plan starts at t0, the time of the first step
        self._lam = sol.lam_g.copy() if sol.success else None
        self._lam_w = sol.lam_w.copy() if sol.success else None
        # The first step is taken at the same time and state: warm start from the
        # converged plan itself (not shifted), so every step is a regular, timed solve.
        self._guess = sol.w.copy() if sol.success else None
        if self.delay:
            # The plan's first input is sent for [t0, t0 + h) before the loop starts.
            self.committed = np.clip(sol.U[0] if sol.success else u_guess, pr.u_min, pr.u_max)
        if sol.success and self.solver is not self.initial:
            # One untimed call of the step solver from the converged plan, so the first
            # timed step does not include one-off allocations (the result is discarded).
            self.solver.solve(
                x0, refs, self._guess, lam_g=self._lam, lam_w=self._lam_w, u_first=self.committed
            )
        return sol

    def __call__(self, t: float, x: np.ndarray) -> StepInfo:
        """One MPC step at time t from state x: solve (or fall back) and return the input.

        With ``delay`` the input is for the next sample: the plan's first input is fixed to
        the committed one and its second input is returned.
        """
        pr, tr = self.problem, self.tr
        if self.delay and self.committed is None:
            raise RuntimeError("MPCController(delay=True): call reset() before the loop")
        first = 1 if self.delay else 0
        refs = self.references(t)
        guess = self._guess if self._guess is not None else tr.initial_guess(x, refs[0, pr.n + 3 :])
        sol = self.solver.solve(
            x, refs, guess, lam_g=self._lam, lam_w=self._lam_w, u_first=self.committed
        )
        if sol.success:
            self.plan, self._plan_age = sol, 0
            u_plan = sol.U[first]
            fallback, message = False, ""
            self._guess = tr.shift(sol.w)
            self._lam = tr.shift_duals(sol.lam_g)
            self._lam_w = tr.shift(sol.lam_w)
        else:
            # Fall back to the last successful plan at the current time (never silently).
            self._plan_age += 1
            if self.plan is not None:
                k = min(self._plan_age + first, pr.horizon - 1)
                u_plan = self.plan.U[k]
                message = f"solver failed ({sol.status}): applying the previous plan's input {k}"
            else:
                u_plan = np.clip(refs[0, pr.n + 3 :], pr.u_min, pr.u_max)
                message = f"solver failed ({sol.status}) and no plan yet: applying u_ref"
            fallback = True
            self._guess = tr.shift(guess)
            self._lam = self._lam_w = None
        u_applied = np.clip(u_plan, pr.u_min, pr.u_max)
        if self.delay:
            self.committed = u_applied
        return StepInfo(
            t=t,
            u=u_applied,
            u_planned=np.asarray(u_plan, dtype=float),
            status=sol.status,
            success=sol.success,
            fallback=fallback,
            solve_time_s=sol.solve_time_s,
            iterations=sol.iterations,
            nlp_violation=sol.nlp_violation,
            message=message,
            extras=sol.extras,
        )


def run_sampled(
    law: Callable[[float, np.ndarray], StepInfo],
    plant: Plant,
    x0: Any,
    duration: float,
    sample_time: float,
    *,
    u_min: Any,
    u_max: Any,
    name: str = "law",
    outputs_per_sample: int = 1,
    progress: bool = False,
    delay: bool = False,
    u0: Any = None,
) -> ClosedLoopRun:
    """Run a sampled-data law on the plant from x0 for ``duration`` seconds.

    Each law call is timed as a whole (:attr:`StepInfo.call_time_s`, wall; and
    :attr:`StepInfo.call_cpu_s`, the calling thread's CPU time).

    Parameters
    ----------
    law : callable
        (t, x) ↦ :class:`StepInfo` (its ``u`` is held until the next sample, or with
        ``delay`` over the sample after).
    plant : Plant
    x0 : array_like
        Initial state (2n,).
    duration, sample_time : float
        Run length and control period (s).
    u_min, u_max : array_like
        Input bounds (for the violation statistics).
    outputs_per_sample : int
        Plant samples recorded per control period.
    delay : bool
        Apply each input one sample late (computation delay); ``u0`` is held over the
        first sample.
    u0 : array_like, optional
        The input sent before the loop starts (needed with ``delay``).

    Returns
    -------
    ClosedLoopRun
        ``success`` is False (with the message) if the plant integration fails;
        ``extras["constraint_violation_max"]``: on a closed chain the largest |Φ| (m, rad)
        over the plant samples, else None.
    """
    model = plant.model
    n = model.n
    x = np.asarray(x0, dtype=float).reshape(2 * n).copy()
    if delay and u0 is None:
        raise UsageError("u0: a delayed loop needs the input held over the first sample")
    u_held = None if u0 is None else np.asarray(u0, dtype=float).reshape(model.n_u)
    steps_total = int(round(duration / sample_time))
    ts, Xs, Us = [0.0], [x.copy()], []
    steps: list[StepInfo] = []
    ok, message = True, "reached the final time"
    start = time.perf_counter()
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=steps_total, desc=name, unit="step", leave=False)
    for k in range(steps_total):
        t = k * sample_time
        call_start, cpu_start = time.perf_counter(), time.thread_time()
        info = law(t, x)
        info.call_time_s = time.perf_counter() - call_start
        info.call_cpu_s = time.thread_time() - cpu_start
        steps.append(info)
        u_apply = u_held if delay else info.u
        assert u_apply is not None
        t_seg, X_seg, seg_ok, seg_msg = plant.step(x, u_apply, sample_time, outputs_per_sample)
        if not seg_ok:
            ok, message = False, f"plant integration failed at t = {t:.3g} s: {seg_msg}"
            break
        ts.extend((t + t_seg).tolist())
        Xs.extend(X_seg)
        Us.extend([u_apply] * len(t_seg))
        u_held = info.u
        x = X_seg[-1].copy()
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - start
    X = np.asarray(Xs)
    U = np.vstack([Us[0] if Us else np.zeros(model.n_u), *Us]) if Us else np.zeros((1, model.n_u))
    tips = np.asarray(model.tip_pose.map(len(X))(X[:, :n].T))[:3, 3::4].T
    violation = None  # a closed chain's largest |Φ| over the samples (m, rad)
    if model.n_lambda:
        phi = np.asarray(model.constraint_state.map(len(X))(X[:, :n].T, X[:, n:].T)[0])
        violation = float(np.max(np.abs(phi), initial=0.0))
    return ClosedLoopRun(
        name=name,
        t=np.asarray(ts),
        q=X[:, :n],
        dq=X[:, n:],
        u=U,
        tip_position=tips,
        steps=steps,
        sample_time=sample_time,
        u_min=np.asarray(u_min, dtype=float),
        u_max=np.asarray(u_max, dtype=float),
        success=ok,
        message=message,
        wall_time_s=wall,
        extras={
            "delay_s": sample_time if delay else 0.0,
            "constraint_violation_max": violation,
        },
    )


def run_mpc(
    controller: MPCController,
    plant: Plant,
    x0: Any,
    duration: float,
    *,
    outputs_per_sample: int = 1,
    progress: bool = False,
) -> ClosedLoopRun:
    """Reset the MPC at x0 (converged first solve), then run it on the plant.

    Parameters
    ----------
    controller : MPCController
    plant : Plant
    x0 : array_like
        Initial state (2n,).
    duration : float
        Run length (s).

    Returns
    -------
    ClosedLoopRun
        With ``extras``: initial solve (status, time), build time, solver names.
    """
    pr = controller.problem
    init = controller.reset(x0)
    run = run_sampled(
        controller,
        plant,
        x0,
        duration,
        pr.sample_time,
        u_min=pr.u_min,
        u_max=pr.u_max,
        name=controller.name,
        outputs_per_sample=outputs_per_sample,
        progress=progress,
        delay=controller.delay,
        u0=controller.committed,
    )
    run.extras.update(
        {
            "initial_status": init.status,
            "initial_solve_time_s": init.solve_time_s,
            "initial_iterations": init.iterations,
            "build_time_s": controller.build_time_s,
            "solver": controller.solver.name,
            "compiled": controller.solver.compiled,
            "compile_facts": controller.solver.compile_facts,
            "qpsol": controller.solver.qpsol,  # None unless the back-end uses a QP
            "method": controller.tr.method,
            "horizon": pr.horizon,
        }
    )
    return run
