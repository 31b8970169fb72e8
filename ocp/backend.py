"""The OCP back-end interface (rockit's pattern): build once, then solve → :class:`OCPSolution`.

A back-end is a class with a registry name (:mod:`ocp.backends`), built from a
:class:`~ocp.transcription.Transcription` and the shared :class:`BackendOptions`, with

- ``uses_qp``: whether it solves a QP per call (the real-time iteration) rather than the NLP;
- ``compile_by_default``: whether ``pcs-sym mpc`` compiles its Functions unless told not to;
- :meth:`Backend.available`: whether this CasADi build provides it;
- :meth:`Backend.compiled_library`: its Functions as one generated, compiled, cached library;
- :meth:`Backend.solve`: one solve from the parameters p and a primal guess.

:class:`NLPBackend` is the shared base of the ``nlpsol`` back-ends (IPOPT, fatrop, or any
other plugin): a subclass gives the plugin name, its options and, optionally, a row order of
the constraints; the base builds the solver, runs it, and certifies infeasibility by a
phase-1 problem when it fails.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from .compiled import OCP_FLAGS
from .transcription import Transcription

__all__ = ["Backend", "BackendOptions", "NLPBackend", "OCPSolution", "IPOPT_QUIET"]


@dataclass
class OCPSolution:
    """The result of one solve.

    Attributes
    ----------
    status : str
        The solver's own status ("Solve_Succeeded", "Maximum_Iterations_Exceeded", "1", …),
        or "infeasible" when a failed NLP solve's phase-1 problem certifies that no point
        satisfies the constraints (:meth:`NLPBackend.phase1`).
    success : bool
        Whether the solver reports success and the result is finite.
    w, lam_g, lam_w : ndarray
        Primal solution and multipliers (NLP layout).
    X, U : ndarray
        Node states (N+1, 2n) and physical inputs (N, n_u).
    cost : float
        Objective at w.
    nlp_violation : float
        Largest violation of the NLP's constraints and bounds at w (NLP units: scaled
        inputs, strains, states), not the physical input violation of a closed loop.
    iterations : int
        Solver iterations (1 for a real-time iteration).
    solve_time_s : float
        Wall time of the solve.
    """

    status: str
    success: bool
    w: np.ndarray
    lam_g: np.ndarray
    lam_w: np.ndarray
    X: np.ndarray
    U: np.ndarray
    cost: float
    nlp_violation: float
    iterations: int
    solve_time_s: float
    solver: str
    extras: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class BackendOptions:
    """The options every back-end receives (see :class:`ocp.OCPSolver` for their meaning)."""

    qpsol: str = "daqp"
    max_iter: int = 100
    tol: float = 1e-8
    warm_start: bool = False
    options: dict[str, Any] = field(default_factory=dict)
    check_feasibility: bool = True
    feasibility_tol: float = 1e-6
    compiled: bool = False
    compile_flags: tuple[str, ...] = OCP_FLAGS
    #: Compiling is the default, not a demand: a library whose generated C is too large
    #: (:class:`ocp.compiled.SourceTooLarge`) is skipped and the VM used instead.
    compile_fallback: bool = False


IPOPT_QUIET = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}


class Backend(ABC):
    """One solver of a transcribed OCP, built once and called per MPC step.

    Attributes
    ----------
    name : str
        The registry name (:data:`ocp.backends.BACKENDS`), also ``OCPSolution.solver``.
    uses_qp : bool
        One QP per call (a real-time iteration) instead of an NLP solve.
    compile_by_default : bool
        ``pcs-sym mpc`` compiles :meth:`compiled_library` unless ``--no-codegen``.
    qpsol : str or None
        The QP solver, if ``uses_qp``.
    compile_facts : dict or None
        Build facts of the compiled library (``compiled=True``), else None.
    """

    name: ClassVar[str]
    uses_qp: ClassVar[bool] = False
    compile_by_default: ClassVar[bool] = False

    def __init__(self, transcription: Transcription, opts: BackendOptions) -> None:
        self.tr = transcription
        self.opts = opts
        self.qpsol: str | None = None
        self.compile_facts: dict[str, Any] | None = None
        #: Certify infeasibility by :meth:`NLPBackend.phase1` when an NLP solve fails.
        self.check_feasibility = bool(opts.check_feasibility) and not self.uses_qp
        self.build()

    @classmethod
    def available(cls) -> bool:
        """Whether this CasADi build provides the back-end."""
        return True

    @abstractmethod
    def build(self) -> None:
        """Build the solver of ``self.tr`` (called once by the constructor)."""

    def compiled_library(self) -> Any:
        """Build (or find in the cache) the compiled library; sets :attr:`compile_facts`."""
        raise NotImplementedError(f"{self.name}: no compiled library")

    @abstractmethod
    def solve(
        self, p: np.ndarray, guess: np.ndarray, lam_g: Any, lam_w: Any, v_first: Any
    ) -> OCPSolution:
        """One solve at parameters ``p`` from ``guess`` (``v_first``: fixed first scaled input)."""

    def failed(self, guess: np.ndarray, status: str, elapsed: float) -> OCPSolution:
        """The solution of a solve that raised: the guess, NaN cost, zero multipliers."""
        X, U = self.tr.unpack(guess)
        nan = float("nan")
        return OCPSolution(
            status=status,
            success=False,
            w=guess,
            lam_g=np.zeros(self.tr.n_g),
            lam_w=np.zeros(self.tr.n_w),
            X=X,
            U=U,
            cost=nan,
            nlp_violation=nan,
            iterations=0,
            solve_time_s=elapsed,
            solver=self.name,
        )


class NLPBackend(Backend):
    """An ``nlpsol`` back-end: a subclass gives :attr:`plugin`, :meth:`nlp_options`, the NLP.

    ``perm`` (None: the transcription's order) reorders the constraints g, their bounds and
    multipliers λ_g for the solver; solutions come back in the transcription's order.
    """

    plugin: ClassVar[str]

    @classmethod
    def available(cls) -> bool:
        return bool(ca.has_nlpsol(cls.plugin))

    def build(self) -> None:
        self.perm: np.ndarray | None = self.row_order()
        self._phase1: Any = None
        o = {**self.nlp_options(), **self.opts.options}
        if self.opts.compiled:
            nlp: Any = str(self.compiled_library())
            for key in self.library_replaces():
                del o[key]
        else:
            nlp = self.nlp()
        self._nlp = ca.nlpsol(f"ocp_{self.plugin}", self.plugin, nlp, o)

    def row_order(self) -> np.ndarray | None:
        """The solver's order of the constraints (None: the transcription's)."""
        return None

    def nlp(self) -> dict[str, Any]:
        """The NLP handed to ``nlpsol`` (rows in :meth:`row_order`)."""
        if self.perm is None:
            return self.tr.nlp
        nlp = dict(self.tr.nlp)
        nlp["g"] = self.tr.nlp["g"][self.perm.tolist()]
        return nlp

    @abstractmethod
    def nlp_options(self) -> dict[str, Any]:
        """The plugin's options (before the user's ``options``)."""

    def library_replaces(self) -> tuple[str, ...]:
        """Options that the compiled library's Functions replace."""
        return ()

    def solve(
        self, p: np.ndarray, guess: np.ndarray, lam_g: Any, lam_w: Any, v_first: Any
    ) -> OCPSolution:
        tr, pr = self.tr, self.tr.problem
        lbw, ubw = tr.lbw, tr.ubw
        if v_first is not None:
            lbw, ubw = lbw.copy(), ubw.copy()
            lbw[pr.nx : pr.nx + pr.nu] = ubw[pr.nx : pr.nx + pr.nu] = v_first
            guess = guess.copy()
            guess[pr.nx : pr.nx + pr.nu] = v_first
        perm = self.perm
        args: dict[str, Any] = {
            "x0": guess,
            "p": p,
            "lbx": lbw,
            "ubx": ubw,
            "lbg": tr.lbg if perm is None else tr.lbg[perm],
            "ubg": tr.ubg if perm is None else tr.ubg[perm],
        }
        if lam_g is not None:
            lam = np.asarray(lam_g, dtype=float)
            args["lam_g0"] = lam if perm is None else lam[perm]
        if lam_w is not None:
            args["lam_x0"] = np.asarray(lam_w, dtype=float)
        start = time.perf_counter()
        try:
            res = self._nlp(**args)
            stats = self._nlp.stats()
            status = str(stats.get("return_status", "unknown"))
            ok = bool(stats.get("success", False))
        except RuntimeError as exc:  # an evaluation error inside the solver
            elapsed = time.perf_counter() - start
            return self.failed(guess, f"error: {last_line(exc, 'solver error')}", elapsed)
        w = np.asarray(res["x"]).ravel()
        ok = ok and bool(np.all(np.isfinite(w)))
        X, U = tr.unpack(w)
        lam_out = np.asarray(res["lam_g"]).ravel()
        if perm is not None:
            lam_out = lam_out[np.argsort(perm)]
        elapsed = time.perf_counter() - start  # diagnostics below are not part of the solve
        iters = stats.get("iter_count", stats.get("iterations", -1))
        if isinstance(iters, dict):
            iters = len(iters.get("obj", []))
        extras: dict[str, Any] = {}
        if not ok and self.check_feasibility:
            # Is the problem infeasible, or did the solver fail on a feasible one?
            min_violation, _ = self.phase1(p, w if np.all(np.isfinite(w)) else guess)
            extras = {"solver_status": status, "min_violation": min_violation}
            if min_violation > self.opts.feasibility_tol:
                status = "infeasible"
        return OCPSolution(
            status=status,
            success=ok,
            w=w,
            lam_g=lam_out,
            lam_w=np.asarray(res["lam_x"]).ravel(),
            X=X,
            U=U,
            cost=float(res["f"]),
            nlp_violation=tr.nlp_violation(w, p),
            iterations=int(iters),
            solve_time_s=elapsed,
            solver=self.name,
            extras=extras,
        )

    def phase1(self, p: np.ndarray, guess: np.ndarray) -> tuple[float, np.ndarray]:
        """Phase-1 problem: the smallest ℓ1 violation of g(w, p) = 0 within the bounds on w.

        min Σ (s⁺ + s⁻)  s.t.  g(w, p) − s⁺ + s⁻ = 0,  lbw ≤ w ≤ ubw,  s± ≥ 0, by IPOPT
        (exact Hessian from the transcription's blocks), from ``guess``. A minimum above
        zero certifies (locally) that no point satisfies the constraints: infeasible.

        Returns
        -------
        min_violation : float
            The minimal Σ |g| found.
        w : ndarray
            Its point.
        """
        tr = self.tr
        if self._phase1 is None:
            w, pp = tr.nlp["x"], tr.nlp["p"]
            sp, sn = ca.MX.sym("s_plus", tr.n_g), ca.MX.sym("s_minus", tr.n_g)
            nlp = {
                "x": ca.vertcat(w, sp, sn),
                "p": pp,
                "f": ca.sum1(sp) + ca.sum1(sn),
                "g": tr.nlp["g"] - sp + sn,
            }
            # Exact derivatives from the transcription's blocks: the phase-1 Lagrangian's
            # Hessian is the NLP's with λ_f = 0 (the slacks enter linearly).
            n_w, n_g = tr.n_w, tr.n_g
            xe, lf, lg = ca.MX.sym("x", n_w + 2 * n_g), ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_g)
            g, J = tr.function("jac_g")(xe[:n_w], pp)
            eye = ca.MX.eye(n_g)
            jac = ca.Function(
                "phase1_jac_g",
                [xe, pp],
                [g - xe[n_w : n_w + n_g] + xe[n_w + n_g :], ca.horzcat(J, -eye, eye)],
                ["x", "p"],
                ["g", "jac_g_x"],
            )
            H = tr.function("hess_exact")(xe[:n_w], pp, 0.0, lg)
            hess = ca.Function(
                "phase1_hess_l",
                [xe, pp, lf, lg],
                [ca.triu(ca.diagcat(H, ca.MX(2 * n_g, 2 * n_g)))],
                ["x", "p", "lam_f", "lam_g"],
                ["triu_hess_gamma_x_x"],
            )
            opts: dict[str, Any] = {
                **IPOPT_QUIET,
                "jac_g": jac,
                "hess_lag": hess,
                "ipopt.max_iter": 300,
                "ipopt.tol": 1e-10,
                "error_on_fail": False,
            }
            self._phase1 = ca.nlpsol("ocp_phase1", "ipopt", nlp, opts)
        g0 = np.asarray(tr.function("g")(guess, p)).ravel()
        x0 = np.concatenate([guess, np.maximum(g0, 0.0), np.maximum(-g0, 0.0)])
        zeros, inf = np.zeros(tr.n_g), np.full(tr.n_g, np.inf)
        res = self._phase1(
            x0=x0,
            p=p,
            lbx=np.concatenate([tr.lbw, zeros, zeros]),
            ubx=np.concatenate([tr.ubw, inf, inf]),
            lbg=tr.lbg,
            ubg=tr.ubg,
        )
        w = np.asarray(res["x"]).ravel()[: tr.n_w]
        g_end = np.asarray(tr.function("g")(w, p)).ravel()
        return float(np.sum(np.abs(g_end))), w


@contextlib.contextmanager
def c_stdout_silenced() -> Iterator[None]:
    """Redirect file descriptor 1 (C-level stdout) to /dev/null inside the block."""
    import ctypes

    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    libc.fflush(None)
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            try:
                yield
            finally:
                libc.fflush(None)  # C stdio buffers what it printed: drop it here
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def last_line(exc: BaseException, default: str) -> str:
    """The last line of an exception's message (CasADi's errors end with the cause)."""
    text = str(exc).strip()
    return text.splitlines()[-1] if text else default
