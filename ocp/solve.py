"""Solvers of a transcribed OCP: IPOPT and fatrop (exact Hessian), and a real-time iteration.

- ``"ipopt"``: interior point, exact block-diagonal Hessian of the Lagrangian.
- ``"fatrop"``: the structure-exploiting interior point method for OCPs (when CasADi
  was built with it), on the same NLP with its constraints reordered stage by stage
  (gap k, then interval k's path constraints), as fatrop's structure requires. Fatrop
  takes no user Hessian, so CasADi builds it by generic AD through the mapped
  intervals: on the default task it converges to IPOPT's optimum but each Hessian costs
  ≈ 0.7 s against 30 ms for the block-diagonal one IPOPT gets. A check, not a fast path.
- ``"rti"``: one Gauss–Newton SQP step per call (Diehl's real-time iteration): the
  constraints are linearized at the warm start (the shifted previous plan), the Hessian is
  the Gauss–Newton Σ h J_rᵀ J_r of the least-squares cost, and the QP goes to a CasADi
  ``conic`` solver. The interval variables and states are condensed out (see
  :meth:`OCPSolver._rti`), leaving a dense QP in the N·n_u inputs only, solved by an
  active-set method (``qpsol`` "qrqp" by default; "daqp", "qpoases", "osqp" also work),
  so input bounds hold to round-off. The initial state enters linearly (x_0 = x̂), so
  the step itself absorbs a new measurement.

Every solve returns an :class:`OCPSolution` with the solver's status string and a
``success`` flag; a failed solve is never passed off as a plan.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from .transcription import Transcription

__all__ = ["SOLVERS", "OCPSolution", "OCPSolver", "solve_ocp", "available_solvers"]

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
        The solver's own status ("Solve_Succeeded", "Infeasible_Problem_Detected",
        "solved", "primal infeasible", …).
    success : bool
        Whether the solver reports success and the result is finite.
    w, lam_g, lam_w : ndarray
        Primal solution and multipliers (NLP layout).
    X, U : ndarray
        Node states (N+1, 2n) and physical inputs (N, n_u).
    cost : float
        Objective at w.
    violation : float
        Largest violation of the constraints and bounds at w (NLP units).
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
    violation: float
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
        QP solver of "rti" (default "qrqp", on the condensed QP).
    max_iter : int
        Iteration limit of the NLP solvers.
    tol : float
        Convergence tolerance of the NLP solvers.
    warm_start : bool
        Pass the previous multipliers to IPOPT (``warm_start_init_point``).
    options : dict, optional
        Extra options for ``nlpsol`` / ``conic``.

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
    ) -> None:
        if solver not in SOLVERS:
            raise ValueError(f"solver: expected one of {', '.join(SOLVERS)}, got {solver!r}")
        if solver != "rti" and not ca.has_nlpsol(solver):
            raise ValueError(f"solver: {solver!r} is not available in this CasADi build")
        self.tr = transcription
        self.name = solver
        if qpsol is None:  # dense active set for the small condensed QP
            qpsol = "qrqp"
        self.qpsol = qpsol
        self.warm_start = warm_start
        tr = transcription
        opts = dict(options or {})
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
            self._nlp = ca.nlpsol("ocp_ipopt", "ipopt", tr.nlp, o)
        elif solver == "fatrop":
            self._perm = tr.stagewise_order()
            nlp = dict(tr.nlp)
            nlp["g"] = tr.nlp["g"][self._perm.tolist()]
            nu_k = tr.nz - tr.problem.nx
            n_term = tr.problem.n if tr.problem.terminal_constraint else 0
            o = {
                "structure_detection": "manual",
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
            self._nlp = ca.nlpsol("ocp_fatrop", "fatrop", nlp, o)
        else:
            self._lin = tr.function("stage_linearization").map(tr.N)
            pr = tr.problem
            self._q_bounded = np.nonzero(np.isfinite(pr.q_min) | np.isfinite(pr.q_max))[0]
            n_con = tr.N * len(self._q_bounded) + (pr.n if pr.terminal_constraint else 0)
            n_v = tr.N * pr.nu
            qo = _qp_options(qpsol)
            qo.update(opts)
            self._qp = ca.conic(
                "rti_qp",
                qpsol,
                {"h": ca.Sparsity.dense(n_v, n_v), "a": ca.Sparsity.dense(n_con, n_v)},
                qo,
            )
        self.build_time_s = time.perf_counter() - start

    def solve(
        self,
        x0: Any,
        refs: Any,
        guess: Any = None,
        lam_g: Any = None,
        lam_w: Any = None,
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

        Returns
        -------
        OCPSolution
        """
        tr = self.tr
        p = tr.parameters(x0, refs)
        if guess is None:
            guess = tr.initial_guess(x0)
        guess = np.asarray(guess, dtype=float).ravel()
        if self.name == "rti":
            return self._rti(p, guess, lam_g, lam_w)
        perm = getattr(self, "_perm", None)
        args: dict[str, Any] = {
            "x0": guess,
            "p": p,
            "lbx": tr.lbw,
            "ubx": tr.ubw,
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
            msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else "solver error"
            return self._failed(guess, p, f"error: {msg}", elapsed)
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
        return OCPSolution(
            status=status,
            success=ok,
            w=w,
            lam_g=lam_out,
            lam_w=np.asarray(res["lam_x"]).ravel(),
            X=X,
            U=U,
            cost=float(res["f"]),
            violation=tr.violation(w, p),
            iterations=int(iters),
            solve_time_s=elapsed,
            solver=self.name,
        )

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
            violation=nan,
            iterations=0,
            solve_time_s=elapsed,
            solver=self.name,
        )

    def _rti(self, p: np.ndarray, guess: np.ndarray, lam_g: Any, lam_w: Any) -> OCPSolution:
        """One Gauss-Newton SQP step from ``guess``, condensed onto the inputs.

        Per interval the linearized constraints c + C_x δx + C_v δv + C_s δs = 0 are solved
        for the interval's own variables, δs = −C_s⁻¹ (c + C_x δx + C_v δv), which leaves
        δx_{k+1} = A_k δx_k + B_k δv_k + a_k; the states are then eliminated
        (δx = F + G δV) and the dense QP in δV = (δv_0, …, δv_{N−1}) goes to ``qpsol``.
        """
        del lam_g, lam_w  # Gauss-Newton needs no multipliers
        tr, pr = self.tr, self.tr.problem
        N, n, nx, nu, nz, ns = tr.N, pr.n, pr.nx, pr.nu, tr.nz, tr.ns
        start = time.perf_counter()
        Z = guess[: N * nz].reshape(N, nz)
        x_next = np.vstack([Z[1:, :nx], guess[N * nz :][None, :]])
        refs = p[nx:].reshape(N + 1, pr.n_ref)
        c, xend, Jc, Jx, r, Jr = (np.asarray(v) for v in self._lin(Z.T, refs[:N].T))
        A = np.empty((N, nx, nx))
        Bm = np.empty((N, nx, nu))
        a = np.empty((N, nx))
        S_c = np.zeros((N, ns))
        S_x = np.zeros((N, ns, nx))
        S_v = np.zeros((N, ns, nu))
        Hxx = np.empty((N, nx, nx))
        Hxv = np.empty((N, nx, nu))
        Hvv = np.empty((N, nu, nu))
        gx = np.empty((N, nx))
        gv = np.empty((N, nu))
        h = pr.sample_time  # stage cost ½ h ‖r‖²: Gauss-Newton Hessian h JᵀJ, gradient h Jᵀr
        for k in range(N):
            cols = slice(k * nz, (k + 1) * nz)
            Ex, Ev, Es = (
                Jx[:, cols][:, :nx],
                Jx[:, cols][:, nx : nx + nu],
                Jx[:, cols][:, nx + nu :],
            )
            A[k], Bm[k] = Ex, Ev
            a[k] = xend[:, k] - x_next[k]
            if ns:
                Ck = Jc[:, cols]
                sol = np.linalg.solve(
                    Ck[:, nx + nu :], np.column_stack([c[:, k], Ck[:, :nx], Ck[:, nx : nx + nu]])
                )
                S_c[k], S_x[k], S_v[k] = sol[:, 0], sol[:, 1 : 1 + nx], sol[:, 1 + nx :]
                A[k] = Ex - Es @ S_x[k]
                Bm[k] = Ev - Es @ S_v[k]
                a[k] = a[k] - Es @ S_c[k]
            Jrx, Jrv = Jr[:, cols][:, :nx], Jr[:, cols][:, nx : nx + nu]
            Hxx[k], Hxv[k], Hvv[k] = h * Jrx.T @ Jrx, h * Jrx.T @ Jrv, h * Jrv.T @ Jrv
            gx[k], gv[k] = h * Jrx.T @ r[:, k], h * Jrv.T @ r[:, k]
        # Condense: δx_k = F_k + G_k δV.
        n_v = N * nu
        F = np.empty((N + 1, nx))
        G = np.zeros((N + 1, nx, n_v))
        F[0] = p[:nx] - Z[0, :nx]
        for k in range(N):
            F[k + 1] = A[k] @ F[k] + a[k]
            G[k + 1] = A[k] @ G[k]
            G[k + 1][:, k * nu : (k + 1) * nu] += Bm[k]
        x_ref = np.concatenate([refs[N, :n], np.zeros(n)])
        P = pr.P
        gN = P @ (guess[N * nz :] - x_ref)
        Hc = G[N].T @ P @ G[N]
        gc = G[N].T @ (P @ F[N] + gN)
        for k in range(N):
            sl = slice(k * nu, (k + 1) * nu)
            GHxv = G[k].T @ Hxv[k]
            Hc += G[k].T @ Hxx[k] @ G[k]
            Hc[:, sl] += GHxv
            Hc[sl, :] += GHxv.T
            Hc[sl, sl] += Hvv[k]
            gc += G[k].T @ (Hxx[k] @ F[k] + gx[k])
            gc[sl] += Hxv[k].T @ F[k] + gv[k]
        Hc = 0.5 * (Hc + Hc.T)
        # A tiny Levenberg-Marquardt shift keeps the QP strictly convex when some input
        # direction has no cost (e.g. R = 0 and no terminal weight on the last interval).
        Hc[np.diag_indices_from(Hc)] += 1e-10 * (1.0 + float(np.max(np.abs(np.diag(Hc)))))
        v_bar = Z[:, nx : nx + nu].ravel()
        lbv = np.tile(pr.u_min / pr.u_scale, N) - v_bar
        ubv = np.tile(pr.u_max / pr.u_scale, N) - v_bar
        rows, lba, uba = [], [], []
        qb = self._q_bounded
        for k in range(1, N + 1):
            if len(qb):
                q_bar = x_next[k - 1, :n]
                rows.append(G[k][qb])
                lba.append(pr.q_min[qb] - q_bar[qb] - F[k][qb])
                uba.append(pr.q_max[qb] - q_bar[qb] - F[k][qb])
        if pr.terminal_constraint:
            rhs = refs[N, :n] - guess[N * nz : N * nz + n] - F[N][:n]
            rows.append(G[N][:n])
            lba.append(rhs)
            uba.append(rhs)
        A_con = np.vstack(rows) if rows else np.zeros((0, n_v))
        prep_s = time.perf_counter() - start
        try:
            qp = self._qp(
                h=Hc,
                g=gc,
                a=A_con,
                lba=np.concatenate(lba) if lba else np.zeros(0),
                uba=np.concatenate(uba) if uba else np.zeros(0),
                lbx=lbv,
                ubx=ubv,
            )
            stats = self._qp.stats()
            status = str(stats.get("return_status", "unknown"))
            ok = bool(stats.get("success", False))
        except RuntimeError as exc:
            elapsed = time.perf_counter() - start
            msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else "QP error"
            return self._failed(guess, p, f"QP error: {msg}", elapsed)
        dV = np.asarray(qp["x"]).ravel()
        ok = ok and bool(np.all(np.isfinite(dV)))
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
        X, U = tr.unpack(w)
        elapsed = time.perf_counter() - start  # diagnostics below are not part of the step
        return OCPSolution(
            status=status,
            success=ok,
            w=w,
            lam_g=np.zeros(tr.n_g),
            lam_w=np.zeros(tr.n_w),
            X=X,
            U=U,
            cost=float(tr.function("f")(w, p)),
            violation=tr.violation(w, p),
            iterations=1,
            solve_time_s=elapsed,
            solver="rti",
            extras={
                "qpsol": self.qpsol,
                "step_norm": float(np.max(np.abs(dw), initial=0.0)),
                "linearization_s": prep_s,
                "qp_s": elapsed - prep_s,
                "qp_bound_excess": float(np.max(np.maximum(lbv - dV, dV - ubv), initial=0.0)),
            },
        )


def _qp_options(qpsol: str) -> dict[str, Any]:
    """Quiet, accurate defaults per QP solver."""
    if qpsol == "osqp":
        return {
            "osqp": {
                "verbose": False,
                "eps_abs": 1e-8,
                "eps_rel": 1e-8,
                "max_iter": 4000,
                "polish": True,
                "polish_refine_iter": 5,
            },
            "error_on_fail": False,
        }
    if qpsol == "qrqp":
        return {
            "print_iter": False,
            "print_header": False,
            "print_info": False,
            "error_on_fail": False,
        }
    if qpsol == "hpipm":
        return {"hpipm": {"iter_max": 100}, "error_on_fail": False}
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
