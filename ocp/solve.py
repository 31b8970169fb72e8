"""Solvers of a transcribed OCP: IPOPT and fatrop (exact Hessian), and a real-time iteration.

- ``"ipopt"``: interior point, exact block-diagonal Hessian of the Lagrangian.
- ``"fatrop"``: the structure-exploiting interior point method for OCPs (when CasADi
  was built with it), on the same NLP with its constraints reordered stage by stage
  (gap k, then interval k's path constraints), as fatrop's structure requires. Fatrop
  takes no user Hessian, so CasADi builds it by generic AD through the mapped
  intervals: on the default task it converges to IPOPT's optimum but each Hessian costs
  ≈ 0.7 s against 30 ms for the block-diagonal one IPOPT gets. A check, not a fast path.
  With ``compiled=True`` it takes the NLP library of :mod:`ocp.compiled_nlp` instead,
  whose ``nlp_hess_l`` is the block-diagonal exact Hessian (rows in fatrop's order).
- ``compiled=True`` (IPOPT, fatrop): every NLP Function from one generated, compiled and
  cached library (:func:`ocp.compiled_nlp.compiled_nlp_library`), the parameters
  (x̂, references) still inputs, so one library serves every MPC step.
- ``"rti"``: one Gauss–Newton SQP step per call (Diehl's real-time iteration): the
  constraints are linearized at the warm start (the shifted previous plan), the Hessian is
  the Gauss–Newton Σ h J_rᵀ J_r of the least-squares cost, and the QP goes to a CasADi
  ``conic`` solver. The interval variables and states are condensed out (see
  :meth:`OCPSolver._rti`; the collocation states by the half-size Schur complement of
  :class:`ocp.elimination.IntervalElimination`), leaving a dense QP in the N·n_u inputs
  only, handed to the solver through ``Function.buffer``, solved by an
  active-set method (``qpsol`` "daqp" by default, or "qpoases": :data:`RTI_QPSOLS`),
  so input bounds hold to round-off. Other QP solvers are refused with a
  :class:`~pcs_sym.errors.UsageError` (:func:`check_qpsol`): osqp stops at "solved
  inaccurate" on this QP, hpipm needs the OCP structure the dense QP lacks, and qrqp
  reports success at points that break active strain bounds. The
  initial state enters linearly (x_0 = x̂), so the step itself absorbs a new measurement.

Every solve returns an :class:`OCPSolution` with the solver's status string and a
``success`` flag; a failed solve is never passed off as a plan.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from pcs_sym.errors import UsageError

from .compiled import OCP_FLAGS, BufferedCall, compiled_functions
from .compiled_nlp import compiled_nlp_library
from .elimination import IntervalElimination
from .expansion import expansion_function
from .transcription import Transcription

__all__ = [
    "SOLVERS",
    "RTI_QPSOLS",
    "OCPSolution",
    "OCPSolver",
    "check_qpsol",
    "solve_ocp",
    "available_solvers",
]

SOLVERS = ("ipopt", "fatrop", "rti")


def available_solvers() -> tuple[str, ...]:
    """The solvers of :data:`SOLVERS` this CasADi build provides."""
    out = []
    for s in SOLVERS:
        if s == "rti" or ca.has_nlpsol(s):
            out.append(s)
    return tuple(out)


@dataclass
class OCPSolution:
    """The result of one solve.

    Attributes
    ----------
    status : str
        The solver's own status ("Solve_Succeeded", "Maximum_Iterations_Exceeded", "1", …),
        or "infeasible" when a failed NLP solve's phase-1 problem certifies that no point
        satisfies the constraints (:meth:`OCPSolver.phase1`).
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


_IPOPT_QUIET = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}


class OCPSolver:
    """A reusable solver of one :class:`Transcription` (built once, called per MPC step).

    Parameters
    ----------
    transcription : Transcription
    solver : str
        One of :data:`SOLVERS`.
    qpsol : str, optional
        QP solver of "rti" (default "daqp", on the condensed QP): one of :data:`RTI_QPSOLS`,
        others raise :class:`~pcs_sym.errors.UsageError`.
    max_iter : int
        Iteration limit of the NLP solvers.
    tol : float
        Convergence tolerance of the NLP solvers.
    warm_start : bool
        Pass the previous multipliers to IPOPT (``warm_start_init_point``).
    options : dict, optional
        Extra options for ``nlpsol`` / ``conic``.
    check_feasibility : bool
        When IPOPT or fatrop fails, solve the phase-1 problem (:meth:`phase1`); if even
        the smallest constraint violation exceeds ``feasibility_tol``, the status is
        "infeasible" (the solver's own status is kept in ``extras["solver_status"]``).
    feasibility_tol : float
        Σ |g| above which the phase-1 minimum certifies infeasibility.
    compiled : bool
        "ipopt" and "fatrop": the NLP's Functions (objective, constraints, their
        derivatives and the exact block-diagonal Hessian of the Lagrangian) from one
        compiled library of the cache (:func:`ocp.compiled_nlp.compiled_nlp_library`),
        parameters (x̂, references) left as inputs so one library serves every step;
        fatrop then gets the block-diagonal Hessian too, instead of CasADi's generic AD.
        The phase-1 problem (:meth:`phase1`) stays in the VM.
        "rti": evaluate the stage linearization (collocation residuals, their Jacobians,
        the Gauss–Newton cost blocks, over the horizon) and the expansion of the step
        with its diagnostics (:func:`ocp.expansion.expansion_function`) as generated C
        (:func:`ocp.compiled.compiled_functions`, one cached library) instead of in
        CasADi's VM and NumPy. The condensing stays in NumPy: as generated C (CasADi MX
        over the dense blocks) it took longer than NumPy's BLAS on the default task.
        ``compile_facts`` says where and whether the library was built.
    compile_flags : tuple of str, optional
        Compiler flags of the compiled library (default :data:`ocp.compiled.OCP_FLAGS`).

    Examples
    --------
    >>> import pcs_sym, ocp
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"},
    ...     environment={"gravity": [0, 0, 0]},
    ...     actuators=[{"kind": "cable", "offset": [0, -0.05, 0], "until": 0.8}])
    >>> model = pcs_sym.build_model(cfg)
    >>> problem = ocp.declare_ocp(model, horizon=5, u_max=50.0, Q_q=1.0, R=1e-4)
    >>> tr = ocp.transcribe(problem, "collocation")
    >>> sol = ocp.OCPSolver(tr, "ipopt").solve(model.zeros().repeat(2), problem.reference())
    >>> sol.success, sol.status
    (True, 'Solve_Succeeded')
    """

    def __init__(
        self,
        transcription: Transcription,
        solver: str = "ipopt",
        *,
        qpsol: str | None = None,
        max_iter: int = 100,
        tol: float = 1e-8,
        warm_start: bool = False,
        options: dict[str, Any] | None = None,
        check_feasibility: bool = True,
        feasibility_tol: float = 1e-6,
        compiled: bool = False,
        compile_flags: tuple[str, ...] | None = None,
    ) -> None:
        if solver not in SOLVERS:
            raise UsageError(f"solver: expected one of {', '.join(SOLVERS)}, got {solver!r}")
        if solver != "rti" and not ca.has_nlpsol(solver):
            raise UsageError(f"solver: {solver!r} is not available in this CasADi build")
        self.tr = transcription
        self.name = solver
        if qpsol is None:  # dense active set for the small condensed QP
            qpsol = "daqp"
        self.qpsol = check_qpsol(qpsol) if solver == "rti" else qpsol
        self.warm_start = warm_start
        self.check_feasibility = bool(check_feasibility) and solver != "rti"
        self.feasibility_tol = float(feasibility_tol)
        self._phase1: Any = None
        tr = transcription
        opts = dict(options or {})
        #: Build facts of the compiled library (``compiled=True``), else None.
        self.compile_facts: dict[str, Any] | None = None
        self.compiled = bool(compiled)
        flags = OCP_FLAGS if compile_flags is None else tuple(compile_flags)
        start = time.perf_counter()
        if solver == "ipopt":
            o = {
                **_IPOPT_QUIET,
                **tr.functions("exact", triangular=True),
                "ipopt.max_iter": int(max_iter),
                "ipopt.tol": tol,
                "ipopt.acceptable_tol": max(tol, 1e-6),
                "ipopt.acceptable_iter": 5,
                # Bounds are tensions: the final point is put back inside them exactly.
                "ipopt.honor_original_bounds": "yes",
                "error_on_fail": False,
            }
            if warm_start:
                o.update(
                    {
                        "ipopt.warm_start_init_point": "yes",
                        "ipopt.warm_start_bound_push": 1e-8,
                        "ipopt.warm_start_mult_bound_push": 1e-8,
                        "ipopt.mu_init": 1e-4,
                    }
                )
            o.update(opts)
            if compiled:  # the NLP's Functions from one cached library (ocp.compiled_nlp)
                library, self.compile_facts = compiled_nlp_library(tr, flags=flags)
                del o["jac_g"], o["hess_lag"]  # the library's nlp_jac_g and nlp_hess_l
                self._nlp = ca.nlpsol("ocp_ipopt", "ipopt", str(library), o)
            else:
                self._nlp = ca.nlpsol("ocp_ipopt", "ipopt", tr.nlp, o)
        elif solver == "fatrop":
            self._perm = tr.stagewise_order()
            nlp = dict(tr.nlp)
            nlp["g"] = tr.nlp["g"][self._perm.tolist()]
            nu_k = tr.nz - tr.problem.nx
            n_term = tr.problem.n if tr.problem.terminal_constraint else 0
            o = {
                "structure_detection": "manual",
                "expand": True,  # SX for the AD of its Hessian: ≈ 1 s instead of ≈ 19 s
                "N": tr.N,
                "nx": [tr.problem.nx] * (tr.N + 1),
                "nu": [nu_k] * tr.N + [0],
                "ng": [tr.problem.nx + tr.n_res] + [tr.n_res] * (tr.N - 1) + [n_term],
                "print_time": False,
                "fatrop.print_level": 0,
                "fatrop.max_iter": int(max_iter),
                "fatrop.tol": tol,
                "error_on_fail": False,
            }
            o.update(opts)
            if compiled:  # the library's block-diagonal Hessian, not CasADi's generic AD
                library, self.compile_facts = compiled_nlp_library(
                    tr, self._perm, "fatrop", flags=flags
                )
                del o["expand"]
                self._nlp = ca.nlpsol("ocp_fatrop", "fatrop", str(library), o)
            else:
                self._nlp = ca.nlpsol("ocp_fatrop", "fatrop", nlp, o)
        else:
            self._lin = tr.function("stage_linearization").map(tr.N)
            self._diag = tr.function("diagnostics")
            self._eliminate = IntervalElimination(tr)
            self._lin_call: BufferedCall | None = None
            self._expand_call: BufferedCall | None = None
            if compiled:  # generated C (ocp.compiled, cached): linearization, expansion
                fs = [self._lin, expansion_function(tr)]
                (lin, expand), self.compile_facts = compiled_functions(fs, flags)
                self._lin_call, self._expand_call = BufferedCall(lin), BufferedCall(expand)
            pr = tr.problem
            self._v_lo = np.tile(pr.u_min / pr.u_scale, tr.N)  # bounds of the scaled inputs
            self._v_hi = np.tile(pr.u_max / pr.u_scale, tr.N)
            self._q_bounded = np.nonzero(np.isfinite(pr.q_min) | np.isfinite(pr.q_max))[0]
            # Rows per interval: the node and the collocation points but the last (= the node).
            points = 1 + max(0, tr.ns // pr.nx - 1) if pr.nx else 1
            n_con = tr.N * points * len(self._q_bounded) + (pr.n if pr.terminal_constraint else 0)
            n_v = tr.N * pr.nu
            qo = _qp_options(qpsol)
            qo.update(opts)
            # qpOASES prints its copyright notice to the C stdout when it is built, whatever
            # printLevel says: build it with fd 1 silenced, so stdout carries only what
            # pcs-sym prints (e.g. one JSON line).
            quiet = _c_stdout_silenced() if qpsol == "qpoases" else contextlib.nullcontext()
            with quiet:
                self._qp = ca.conic(
                    "rti_qp",
                    qpsol,
                    {"h": ca.Sparsity.dense(n_v, n_v), "a": ca.Sparsity.dense(n_con, n_v)},
                    qo,
                )
                self._qp_call = BufferedCall(self._qp)  # allocates the solver's memory
            names = self._qp.name_in()
            # x0, lam_x0, lam_a0, q, p of conic: zeros (an active-set solver starts cold).
            self._qp_rest = [
                np.zeros(self._qp.nnz_in(i)) for i in range(names.index("x0"), len(names))
            ]
        self.build_time_s = time.perf_counter() - start

    def solve(
        self,
        x0: Any,
        refs: Any,
        guess: Any = None,
        lam_g: Any = None,
        lam_w: Any = None,
        u_first: Any = None,
    ) -> OCPSolution:
        """Solve from state ``x0`` with references ``refs`` (see :meth:`Transcription.parameters`).

        Parameters
        ----------
        x0 : array_like
            Measured state (2n,).
        refs : array_like
            (n_ref,) or (N+1, n_ref) references.
        guess : array_like, optional
            Primal warm start w (default: :meth:`Transcription.initial_guess` at x0).
        lam_g, lam_w : array_like, optional
            Multiplier warm starts.
        u_first : array_like, optional
            Fix the first interval's input to this (physical) value, e.g. an input already
            sent to the plant (computation delay); it must lie within the input bounds.

        Returns
        -------
        OCPSolution
        """
        tr = self.tr
        p = tr.parameters(x0, refs)
        if guess is None:
            guess = tr.initial_guess(x0)
        guess = np.asarray(guess, dtype=float).ravel()
        pr = tr.problem
        v_first = None
        if u_first is not None:
            v_first = np.clip(np.asarray(u_first, dtype=float), pr.u_min, pr.u_max) / pr.u_scale
        if self.name == "rti":
            return self._rti(p, guess, v_first)
        lbw, ubw = tr.lbw, tr.ubw
        if v_first is not None:
            lbw, ubw = lbw.copy(), ubw.copy()
            lbw[pr.nx : pr.nx + pr.nu] = ubw[pr.nx : pr.nx + pr.nu] = v_first
            guess = guess.copy()
            guess[pr.nx : pr.nx + pr.nu] = v_first
        perm = getattr(self, "_perm", None)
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
            return self._failed(guess, p, f"error: {_last_line(exc, 'solver error')}", elapsed)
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
            if min_violation > self.feasibility_tol:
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
                **_IPOPT_QUIET,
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

    def _failed(self, guess: np.ndarray, p: np.ndarray, status: str, elapsed: float):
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

    def _rti(self, p: np.ndarray, guess: np.ndarray, v_first: Any = None) -> OCPSolution:
        """One Gauss-Newton SQP step from ``guess``, condensed onto the inputs.

        Per interval the linearized constraints c + C_x δx + C_v δv + C_s δs = 0 are solved
        for the interval's own variables, δs = −C_s⁻¹ (c + C_x δx + C_v δv), which leaves
        δx_{k+1} = A_k δx_k + B_k δv_k + a_k; the states are then eliminated
        (δx = F + G δV) and the dense QP in δV = (δv_0, …, δv_{N−1}) goes to ``qpsol``.
        The strain bounds are imposed where the NLP imposes them: at the nodes x_1 … x_N
        and at every collocation point (through δs; the last Radau point of an interval is
        its end, the next node), so the QP's fixed point is the NLP's KKT point also when
        strain bounds are active.
        """
        tr, pr = self.tr, self.tr.problem
        N, n, nx, nu, nz, ns = tr.N, pr.n, pr.nx, pr.nu, tr.nz, tr.ns
        clock = time.perf_counter
        start = clock()
        Z = guess[: N * nz].reshape(N, nz)
        x_next = np.vstack([Z[1:, :nx], guess[N * nz :][None, :]])
        refs = p[nx:].reshape(N + 1, pr.n_ref)
        if self._lin_call is not None:  # generated C, straight into NumPy buffers
            c, xend, Jc, Jx, Hs, gs = self._lin_call(Z, refs[:N])
            t_jac = t_np = clock()
        else:
            lin = self._lin(Z.T, refs[:N].T)
            t_jac = clock()
            c, xend, Jc, Jx, Hs, gs = (np.asarray(v) for v in lin)
            t_np = clock()
        m = nx + nu
        # Per interval (all N at once): the constraint and end-state Jacobians by columns
        # (x_k, v_k, s_k), then δs = −(S_c + S_x δx + S_v δv) and the reduced dynamics.
        Xb = Jx.reshape(nx, N, nz).transpose(1, 0, 2)
        x_gap = xend.T - x_next
        if ns:
            sol = self._eliminate(c, Jc)  # [S_c, S_x, S_v] = C_s⁻¹ [c, C_x, C_v]
            t_elim = clock()
            S_c, S_x, S_v = sol[:, :, 0], sol[:, :, 1 : 1 + nx], sol[:, :, 1 + nx :]
            Es = Xb[:, :, nx + nu :]
            A = Xb[:, :, :nx] - Es @ S_x
            Bm = Xb[:, :, nx : nx + nu] - Es @ S_v
            a = x_gap - (Es @ S_c[:, :, None])[:, :, 0]
        else:
            sol = np.zeros((N, 0, 1 + nx + nu))
            t_elim = clock()
            S_c, S_x, S_v = np.zeros((N, 0)), np.zeros((N, 0, nx)), np.zeros((N, 0, nu))
            A, Bm, a = Xb[:, :, :nx].copy(), Xb[:, :, nx : nx + nu].copy(), x_gap
        # Gauss-Newton blocks of the stage costs (transcription._gauss_newton).
        H = Hs.reshape(m, N, m).transpose(1, 0, 2)
        g = gs.T
        Hxx, Hxv, Hvv = H[:, :nx, :nx], H[:, :nx, nx:], H[:, nx:, nx:]
        gx, gv = g[:, :nx], g[:, nx:]
        # Condense: δx_k = F_k + G_k δV.
        n_v = N * nu
        F = np.empty((N + 1, nx))
        G = np.zeros((N + 1, nx, n_v))
        F[0] = p[:nx] - Z[0, :nx]
        for k in range(N):
            F[k + 1] = A[k] @ F[k] + a[k]
            G[k + 1][:, : k * nu] = A[k] @ G[k][:, : k * nu]
            G[k + 1][:, k * nu : (k + 1) * nu] = Bm[k]
        x_ref = np.concatenate([refs[N, :n], np.zeros(n)])
        P = pr.P
        gN = P @ (guess[N * nz :] - x_ref)
        Hc = G[N].T @ P @ G[N]
        gc = G[N].T @ (P @ F[N] + gN)
        Gk, Fk = G[:N], F[:N, :, None]
        GkT = Gk.transpose(0, 2, 1)
        Hc += ((GkT @ Hxx) @ Gk).sum(axis=0)
        cross = (GkT @ Hxv).transpose(1, 0, 2).reshape(n_v, n_v)  # block column k: G_kᵀ Hxv_k
        Hc += cross + cross.T
        for k in range(N):
            Hc[k * nu : (k + 1) * nu, k * nu : (k + 1) * nu] += Hvv[k]
        gc += (GkT @ ((Hxx @ Fk)[:, :, 0] + gx)[:, :, None]).sum(axis=0)[:, 0]
        gc += ((Hxv.transpose(0, 2, 1) @ Fk)[:, :, 0] + gv).ravel()
        Hc = 0.5 * (Hc + Hc.T)
        # A tiny Levenberg-Marquardt shift keeps the QP strictly convex when some input
        # direction has no cost (e.g. R = 0 and no terminal weight on the last interval).
        diag = Hc.reshape(-1)[:: n_v + 1]  # a view of the diagonal
        diag += 1e-10 * (1.0 + float(np.max(np.abs(diag))))
        v_bar = Z[:, nx : nx + nu].ravel()
        lbv = self._v_lo - v_bar
        ubv = self._v_hi - v_bar
        if v_first is not None:  # the first input is fixed (already sent)
            lbv[:nu] = ubv[:nu] = v_first - v_bar[:nu]
        rows, lba, uba = [], [], []
        qb = self._q_bounded
        if len(qb):
            lo, hi = pr.q_min[qb], pr.q_max[qb]
            # The last Radau point (τ = 1) of the last element is the end of the interval,
            # which the linearized gap makes the node x_{k+1} itself: bounding both would
            # repeat a row (a degenerate QP on which the active set cycles).
            pts = max(0, ns // nx - 1) if nx else 0
            s_rows = np.concatenate([j * nx + qb for j in range(pts)]) if pts else qb[:0]
            s_lo, s_hi = np.tile(lo, pts), np.tile(hi, pts)
            for k in range(N):
                if pts:
                    # q at the collocation points: s̄ + δs, δs = −(S_c + S_x δx_k + S_v δv_k).
                    Sx, Sv = S_x[k][s_rows], S_v[k][s_rows]
                    row = -Sx @ G[k]
                    row[:, k * nu : (k + 1) * nu] -= Sv
                    const = Z[k, nx + nu :][s_rows] - S_c[k][s_rows] - Sx @ F[k]
                    rows.append(row)
                    lba.append(s_lo - const)
                    uba.append(s_hi - const)
                q_bar = x_next[k, :n]  # node k + 1
                rows.append(G[k + 1][qb])
                lba.append(lo - q_bar[qb] - F[k + 1][qb])
                uba.append(hi - q_bar[qb] - F[k + 1][qb])
        if pr.terminal_constraint:
            rhs = refs[N, :n] - guess[N * nz : N * nz + n] - F[N][:n]
            rows.append(G[N][:n])
            lba.append(rhs)
            uba.append(rhs)
        A_con = np.vstack(rows) if rows else np.zeros((0, n_v))
        lba_v = np.concatenate(lba) if lba else np.zeros(0)
        uba_v = np.concatenate(uba) if uba else np.zeros(0)
        t_cond = clock()
        try:
            # Through Function.buffer: no conversion of the dense QP data to CasADi matrices
            # (A column-major: its transpose in C order). x0 and the multipliers are zero.
            x_qp = self._qp_call(Hc, gc, A_con.T, lba_v, uba_v, lbv, ubv, *self._qp_rest)[0]
            stats = self._qp_call.stats()
            status = str(stats.get("return_status", "unknown"))
            ok = bool(stats.get("success", False))
        except RuntimeError as exc:
            return self._failed(
                guess, p, f"QP error: {_last_line(exc, 'QP error')}", clock() - start
            )
        t_qp = clock()
        dV = x_qp[:, 0].copy()
        ok = ok and bool(np.all(np.isfinite(dV)))
        # A QP "success" whose point breaks its own constraints is not a step (qrqp
        # returns such points on active strain bounds).
        scale = 1.0 + float(np.max(np.abs(np.concatenate([lba_v, uba_v])), initial=0.0))
        excess = float(np.max(np.maximum(lba_v - A_con @ dV, A_con @ dV - uba_v), initial=0.0))
        if ok and excess > 1e-9 * scale:
            ok, status = False, f"QP point violates its constraints by {excess:.2g}"
        if self._expand_call is not None:
            # Expansion and the diagnostics (f, g at the new point) in one compiled call.
            w_plus, f_w, g_w = self._expand_call(guess, p, sol, A, Bm, a, dV)
            w = w_plus[:, 0].copy()  # the call's buffers are reused by the next step
            dw = w - guess
            end = clock()
        else:
            # Expand: states, then the interval variables.
            dw = np.empty_like(guess)
            dx = F[0].copy()
            for k in range(N):
                dv = dV[k * nu : (k + 1) * nu]
                base = k * nz
                dw[base : base + nx] = dx
                dw[base + nx : base + nx + nu] = dv
                if ns:
                    dw[base + nx + nu : base + nz] = -(S_c[k] + S_x[k] @ dx + S_v[k] @ dv)
                dx = A[k] @ dx + Bm[k] @ dv + a[k]
            dw[N * nz :] = dx
            w = guess + dw
            end = clock()  # the diagnostics below are not part of the step
            f_w, g_w = self._diag(w, p)
        X, U = tr.unpack(w)
        cost, violation = float(np.asarray(f_w).ravel()[0]), tr.nlp_violation(w, p, g_w)
        return OCPSolution(
            status=status,
            success=ok,
            w=w,
            lam_g=np.zeros(tr.n_g),
            lam_w=np.zeros(tr.n_w),
            X=X,
            U=U,
            cost=cost,
            nlp_violation=violation,
            iterations=1,
            solve_time_s=end - start,
            solver="rti",
            extras={
                "qpsol": self.qpsol,
                "step_norm": float(np.max(np.abs(dw), initial=0.0)),
                "jacobians_s": t_jac - start,
                "to_numpy_s": t_np - t_jac,
                "elimination_s": t_elim - t_np,
                "condensing_s": t_cond - t_elim,
                "qp_s": t_qp - t_cond,
                "expansion_s": end - t_qp,
                "qp_bound_excess": float(np.max(np.maximum(lbv - dV, dV - ubv), initial=0.0)),
                "qp_constraint_excess": excess,
            },
        )


@contextlib.contextmanager
def _c_stdout_silenced() -> Iterator[None]:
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


def _last_line(exc: BaseException, default: str) -> str:
    """The last line of an exception's message (CasADi's errors end with the cause)."""
    text = str(exc).strip()
    return text.splitlines()[-1] if text else default


#: QP solvers of the real-time iteration that solve its dense condensed QP (tested).
RTI_QPSOLS = ("daqp", "qpoases")

#: Why the others are refused.
_REFUSED_QPSOLS = {
    "osqp": "osqp stops at 'solved inaccurate' on the condensed QP (its Hessian spans many "
    "orders of magnitude), so every step would fall back",
    "qrqp": "qrqp reports success at points that violate active strain bounds (by 4e-5 "
    "on tests/test_ocp.py's bounded arm), so the iteration cycles",
    "hpipm": "hpipm needs the OCP structure (N, nx, nu per stage), which the condensed dense "
    "QP does not have (CasADi's dense hpipm interface segfaults on it)",
}


def check_qpsol(qpsol: str) -> str:
    """``qpsol`` if the real-time iteration supports it, else a one-line :class:`UsageError`."""
    if qpsol in RTI_QPSOLS:
        if not ca.has_conic(qpsol):
            raise UsageError(f"qpsol: {qpsol!r} is not available in this CasADi build")
        return qpsol
    why = _REFUSED_QPSOLS.get(qpsol, "not tested on the condensed QP")
    raise UsageError(f"qpsol: expected one of {', '.join(RTI_QPSOLS)}, got {qpsol!r} ({why})")


def _qp_options(qpsol: str) -> dict[str, Any]:
    """Quiet defaults per QP solver."""
    if qpsol == "daqp":
        # Bounds to 1e-10 of the scaled input (2e-8 N at T_max = 200 N), not daqp's 1e-6
        # (1.3e-4 N on the default task); at 1e-11 daqp declares feasible QPs with
        # equality rows (terminal constraint) infeasible.
        return {"daqp": {"primal_tol": 1e-10}, "error_on_fail": False}
    if qpsol == "qpoases":
        return {"printLevel": "none", "error_on_fail": False}
    return {"error_on_fail": False}


def solve_ocp(
    transcription: Transcription,
    x0: Any,
    refs: Any,
    solver: str = "ipopt",
    guess: Any = None,
    **options: Any,
) -> OCPSolution:
    """Build a solver for ``transcription`` and solve once (see :class:`OCPSolver`).

    Parameters
    ----------
    transcription : Transcription
    x0 : array_like
        Initial state (2n,).
    refs : array_like
        References (n_ref,) or (N+1, n_ref).
    solver : str
        One of :data:`SOLVERS`.
    guess : array_like, optional
        Primal initial guess.
    **options
        Passed to :class:`OCPSolver`.

    Returns
    -------
    OCPSolution
    """
    return OCPSolver(transcription, solver, **options).solve(x0, refs, guess)
