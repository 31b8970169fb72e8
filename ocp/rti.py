"""The real-time iteration: one Gauss–Newton SQP step per call (Diehl's RTI).

The constraints are linearized at the warm start (the shifted previous plan), the Hessian
is the Gauss–Newton Σ h J_rᵀ J_r of the least-squares cost, and the QP goes to a CasADi
``conic`` solver. A step is four stages, each a method of :class:`RTIBackend`:

1. :meth:`~RTIBackend.linearize`: the stage linearization over the horizon (collocation
   residuals, their Jacobians, the Gauss–Newton cost blocks), in CasADi's VM or as
   generated C (``compiled=True``, :func:`ocp.compiled.compiled_functions`);
2. :meth:`~RTIBackend.condense`: the interval variables eliminated
   (:class:`ocp.elimination.IntervalElimination`, the half-size Schur complement of the
   collocation states), then the states (δx = F + G δV), leaving a dense QP in the N·n_u
   scaled inputs with the strain bounds at the nodes and collocation points;
3. :meth:`~RTIBackend.solve_qp`: the dense QP through ``Function.buffer`` to an active-set
   solver (``qpsol`` "daqp" by default, or "qpoases": :data:`RTI_QPSOLS`), so input
   bounds hold to round-off; other QP solvers are refused (:func:`check_qpsol`);
4. :meth:`~RTIBackend.expand`: δV back to the full NLP step, and the diagnostics (cost,
   NLP violation) at the new point, outside the timed step.

The initial state enters linearly (x_0 = x̂), so the step itself absorbs a new measurement.
"""

from __future__ import annotations

import contextlib
import sys
import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from pcs_sym.errors import UsageError

from .backend import Backend, OCPSolution, c_stdout_silenced, last_line
from .compiled import AUTO_MAX_SOURCE_BYTES, BufferedCall, SourceTooLarge, compiled_functions
from .elimination import IntervalElimination
from .expansion import expansion_function
from .kernel_stage import kernel_stage

__all__ = ["KERNEL_STAGE_ABOVE", "RTI_QPSOLS", "RTIBackend", "check_qpsol"]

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


#: Above this many instructions of the flat SX linearization of one interval the
#: compiled RTI uses the kernel stage (:func:`ocp.kernel_stage.kernel_stage`). The planar
#: arm's (147 k, degree 2) compiles to 4.1 MB of C whose linearization took 0.79 ms a step
#: against 1.73 ms for the kernel stage's 1.1 MB; the 24-strain arm's (1.6 M) is 43 MB of C
#: that gcc did not compile in 30 minutes (development runs of 2026-12-22, 2 shared cores).
KERNEL_STAGE_ABOVE = 400_000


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


@dataclass
class Linearization:
    """The stage linearization at the guess (arrays as :meth:`RTIBackend.linearize` lays them)."""

    Z: np.ndarray  # (N, nz) interval variables of the guess
    x_next: np.ndarray  # (N, nx) node k + 1 of the guess
    refs: np.ndarray  # (N + 1, n_ref)
    c: np.ndarray
    xend: np.ndarray
    Jc: np.ndarray
    Jx: np.ndarray
    Hs: np.ndarray
    gs: np.ndarray


@dataclass
class CondensedQP:
    """The dense QP in δV, and what :meth:`RTIBackend.expand` needs to undo the condensing."""

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray  # constraint rows
    lba: np.ndarray
    uba: np.ndarray
    lbv: np.ndarray
    ubv: np.ndarray
    sol: np.ndarray  # [S_c, S_x, S_v] per interval
    S_c: np.ndarray
    S_x: np.ndarray
    S_v: np.ndarray
    A_dyn: np.ndarray  # reduced dynamics δx_{k+1} = A δx_k + B δv_k + a
    B_dyn: np.ndarray
    a_dyn: np.ndarray
    F0: np.ndarray
    t_elim: float


def _end_selection(tr: Any) -> np.ndarray | None:
    """Rows r of s with F(z) = s[r] (∂F/∂z a constant row selection, to the round-off of
    the Radau end weights: the last point is the end of the interval), else None."""
    pr = tr.problem
    if not tr.ns:
        return None
    z, ref = ca.SX.sym("z", tr.nz), ca.SX.sym("ref", pr.n_ref)
    _, xend = tr.stage(z, ref)
    J = ca.jacobian(xend, z)
    if ca.depends_on(J, ca.vertcat(z, ref)):
        return None
    D = np.asarray(ca.evalf(ca.densify(J)))
    m = pr.nx + pr.nu
    rows = np.argmax(D[:, m:], axis=1)
    E = np.zeros_like(D[:, m:])
    E[np.arange(len(rows)), rows] = 1.0
    if np.any(D[:, :m]) or np.max(np.abs(D[:, m:] - E)) > 1e-14:
        return None
    return rows


class RTIBackend(Backend):
    """One Gauss–Newton step per call, condensed onto the inputs (module docstring)."""

    name = "rti"
    uses_qp = True
    compile_by_default = True  # a small library: the linearization and the expansion

    def build(self) -> None:
        tr, opts = self.tr, self.opts
        self.qpsol = qpsol = check_qpsol(opts.qpsol)
        self._lin = tr.function("stage_linearization").map(tr.N)
        self._diag = tr.function("diagnostics")
        self._eliminate = IntervalElimination(tr)
        self._lin_call: BufferedCall | None = None
        self._expand_call: BufferedCall | None = None
        if opts.compiled:  # generated C (ocp.compiled, cached): linearization, expansion
            try:
                self._lin_call, self._expand_call = self.compiled_library()
            except SourceTooLarge as exc:
                if not opts.compile_fallback:
                    raise
                self.compile_facts = {"skipped": str(exc)}
                print(f"pcs-sym: {exc}: the RTI runs in CasADi's VM", file=sys.stderr)
        if self._lin_call is None:  # the VM's linearization: no DM → NumPy conversion
            self._lin_call = BufferedCall(self._lin)
        pr = tr.problem
        self._v_lo = np.tile(pr.u_min / pr.u_scale, tr.N)  # bounds of the scaled inputs
        self._v_hi = np.tile(pr.u_max / pr.u_scale, tr.N)
        self._q_bounded = np.nonzero(np.isfinite(pr.q_min) | np.isfinite(pr.q_max))[0]
        self._end_rows = _end_selection(tr)
        # Rows per interval: the node and the collocation points but the last (= the node).
        points = 1 + max(0, tr.ns // pr.nx - 1) if pr.nx else 1
        n_con = tr.N * points * len(self._q_bounded) + (pr.n if pr.terminal_constraint else 0)
        n_v = tr.N * pr.nu
        qo = _qp_options(qpsol)
        qo.update(opts.options)
        # qpOASES prints its copyright notice to the C stdout when it is built, whatever
        # printLevel says: build it with fd 1 silenced, so stdout carries only what
        # pcs-sym prints (e.g. one JSON line).
        quiet = c_stdout_silenced() if qpsol == "qpoases" else contextlib.nullcontext()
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
        self._qp_rest = [np.zeros(self._qp.nnz_in(i)) for i in range(names.index("x0"), len(names))]

    def compiled_library(self) -> tuple[BufferedCall, BufferedCall]:
        """The linearization and the expansion (with diagnostics) as one compiled library.

        For collocation with a flat SX linearization above :data:`KERNEL_STAGE_ABOVE`
        instructions both are the MX skeletons over the section kernels
        (:func:`ocp.kernel_stage.kernel_stage`: each kernel once in the C, whatever n);
        on a closed chain always the SX stage (the kernels' id has no constraint forces).
        """
        tr = self.tr
        lin, diagnostics = self._lin, None
        kernels = tr.method == "collocation" and not tr.problem.model.n_lambda
        if kernels and self._flat_size() > KERNEL_STAGE_ABOVE:
            ks = kernel_stage(tr)
            lin, diagnostics = ks["stage_linearization"].map(tr.N), ks["diagnostics"]
        fs = [lin, expansion_function(tr, diagnostics)]
        limit = AUTO_MAX_SOURCE_BYTES if self.opts.compile_fallback else None
        (lin, expand), self.compile_facts = compiled_functions(
            fs, self.opts.compile_flags, max_source_bytes=limit
        )
        return BufferedCall(lin), BufferedCall(expand)

    def _flat_size(self) -> int:
        """Instructions of one interval's flat SX linearization."""
        return int(self.tr.function("stage_linearization").n_instructions())

    def linearize(self, p: np.ndarray, guess: np.ndarray) -> tuple[Linearization, float]:
        """The stage linearization at ``guess``; also the time when the Jacobians were done."""
        tr, pr = self.tr, self.tr.problem
        N, nx, nz = tr.N, pr.nx, tr.nz
        Z = guess[: N * nz].reshape(N, nz)
        x_next = np.vstack([Z[1:, :nx], guess[N * nz :][None, :]])
        refs = p[nx:].reshape(N + 1, pr.n_ref)
        # Generated C or the VM, straight into NumPy buffers (reused by the next call).
        assert self._lin_call is not None
        c, xend, Jc, Jx, Hs, gs = self._lin_call(Z, refs[:N])
        t_jac = time.perf_counter()
        return Linearization(Z, x_next, refs, c, xend, Jc, Jx, Hs, gs), t_jac

    def condense(
        self, L: Linearization, p: np.ndarray, guess: np.ndarray, v_first: Any
    ) -> tuple[CondensedQP, np.ndarray, np.ndarray]:
        """Eliminate the interval variables, then the states: the dense QP in δV.

        Per interval the linearized constraints c + C_x δx + C_v δv + C_s δs = 0 are solved
        for the interval's own variables, δs = −C_s⁻¹ (c + C_x δx + C_v δv), which leaves
        δx_{k+1} = A_k δx_k + B_k δv_k + a_k; the states are then eliminated
        (δx = F + G δV; tests/test_rti_condensing.py checks the QP's H and g against a
        dense elimination of the NLP's dynamics rows). The strain bounds are
        imposed where the NLP imposes them: at the nodes x_1 … x_N and at every collocation
        point (through δs; the last Radau point of an interval is its end, the next node),
        so the QP's fixed point is the NLP's KKT point also when strain bounds are active.
        Returns the QP and F, G.
        """
        tr, pr = self.tr, self.tr.problem
        N, n, nx, nu, nz, ns = tr.N, pr.n, pr.nx, pr.nu, tr.nz, tr.ns
        Z, x_next, refs = L.Z, L.x_next, L.refs
        m = nx + nu
        # Per interval (all N at once): the constraint and end-state Jacobians by columns
        # (x_k, v_k, s_k), then δs = −(S_c + S_x δx + S_v δv) and the reduced dynamics.
        Xb = L.Jx.reshape(nx, N, nz).transpose(1, 0, 2)
        x_gap = L.xend.T - x_next
        if ns:
            sol = self._eliminate(L.c, L.Jc)  # [S_c, S_x, S_v] = C_s⁻¹ [c, C_x, C_v]
            t_elim = time.perf_counter()
            S_c, S_x, S_v = sol[:, :, 0], sol[:, :, 1 : 1 + nx], sol[:, :, 1 + nx :]
            # [a, A, B] = [x_gap, X_x, X_v] − E_s [S_c, S_x, S_v]; E_s a row selection
            # (Radau: the end is the last point) is a gather, X_x = X_v = 0 then.
            sel = self._end_rows
            EsS = sol[:, sel, :] if sel is not None else Xb[:, :, m:] @ sol
            A = Xb[:, :, :nx] - EsS[:, :, 1 : 1 + nx]
            Bm = Xb[:, :, nx:m] - EsS[:, :, 1 + nx :]
            a = x_gap - EsS[:, :, 0]
        else:
            sol = np.zeros((N, 0, 1 + nx + nu))
            t_elim = time.perf_counter()
            S_c, S_x, S_v = np.zeros((N, 0)), np.zeros((N, 0, nx)), np.zeros((N, 0, nu))
            A, Bm, a = Xb[:, :, :nx].copy(), Xb[:, :, nx : nx + nu].copy(), x_gap
        # Condense: δx_k = F_k + G_k δV, as one array [F_k, G_k] per node (one product a
        # step): δx_0 = x̂ − x̄_0, δx_{k+1} = A_k δx_k + B_k δv_k + a_k.
        n_v = N * nu
        M = np.zeros((N + 1, nx, 1 + n_v))
        M[0, :, 0] = p[:nx] - Z[0, :nx]
        for k in range(N):
            cols = 1 + k * nu
            M[k + 1, :, :cols] = A[k] @ M[k, :, :cols]
            M[k + 1, :, 0] += a[k]
            M[k + 1, :, cols : cols + nu] = Bm[k]
        F, G = M[:, :, 0], M[:, :, 1:]
        # Gauss-Newton blocks of the stage costs (transcription._gauss_newton).
        H = L.Hs.reshape(m, N, m).transpose(1, 0, 2)
        g = L.gs.T
        Hxx, Hxv, Hvv = H[:, :nx, :nx], H[:, :nx, nx:], H[:, nx:, nx:]
        gx, gv = g[:, :nx], g[:, nx:]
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
        qp = CondensedQP(
            H=Hc,
            g=gc,
            A=np.vstack(rows) if rows else np.zeros((0, n_v)),
            lba=np.concatenate(lba) if lba else np.zeros(0),
            uba=np.concatenate(uba) if uba else np.zeros(0),
            lbv=lbv,
            ubv=ubv,
            sol=sol,
            S_c=S_c,
            S_x=S_x,
            S_v=S_v,
            A_dyn=A,
            B_dyn=Bm,
            a_dyn=a,
            F0=F[0],
            t_elim=t_elim,
        )
        return qp, F, G

    def solve_qp(self, qp: CondensedQP) -> tuple[np.ndarray, bool, str, float]:
        """δV of the dense QP, success, status, and the excess of its constraint rows.

        Raises RuntimeError when the QP solver does.
        """
        # Through Function.buffer: no conversion of the dense QP data to CasADi matrices
        # (A column-major: its transpose in C order). x0 and the multipliers are zero.
        x_qp = self._qp_call(qp.H, qp.g, qp.A.T, qp.lba, qp.uba, qp.lbv, qp.ubv, *self._qp_rest)[0]
        stats = self._qp_call.stats()
        status = str(stats.get("return_status", "unknown"))
        ok = bool(stats.get("success", False))
        dV = x_qp[:, 0].copy()
        ok = ok and bool(np.all(np.isfinite(dV)))
        # A QP "success" whose point breaks its own constraints is not a step (qrqp
        # returns such points on active strain bounds).
        scale = 1.0 + float(np.max(np.abs(np.concatenate([qp.lba, qp.uba])), initial=0.0))
        Ad = qp.A @ dV
        excess = float(np.max(np.maximum(qp.lba - Ad, Ad - qp.uba), initial=0.0))
        if ok and excess > 1e-9 * scale:
            ok, status = False, f"QP point violates its constraints by {excess:.2g}"
        return dV, ok, status, excess

    def expand(
        self, qp: CondensedQP, p: np.ndarray, guess: np.ndarray, dV: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, float, Any, Any]:
        """The full step's new point w, the step dw, the time the step ended, and f, g at w."""
        tr, pr = self.tr, self.tr.problem
        N, nx, nu, nz, ns = tr.N, pr.nx, pr.nu, tr.nz, tr.ns
        if self._expand_call is not None:
            # Expansion and the diagnostics (f, g at the new point) in one compiled call.
            w_plus, f_w, g_w = self._expand_call(guess, p, qp.sol, qp.A_dyn, qp.B_dyn, qp.a_dyn, dV)
            w = w_plus[:, 0].copy()  # the call's buffers are reused by the next step
            return w, w - guess, time.perf_counter(), f_w, g_w
        # Expand: states, then the interval variables.
        A, Bm, a = qp.A_dyn, qp.B_dyn, qp.a_dyn
        dw = np.empty_like(guess)
        dx = qp.F0.copy()
        for k in range(N):
            dv = dV[k * nu : (k + 1) * nu]
            base = k * nz
            dw[base : base + nx] = dx
            dw[base + nx : base + nx + nu] = dv
            if ns:
                dw[base + nx + nu : base + nz] = -(qp.S_c[k] + qp.S_x[k] @ dx + qp.S_v[k] @ dv)
            dx = A[k] @ dx + Bm[k] @ dv + a[k]
        dw[N * nz :] = dx
        w = guess + dw
        end = time.perf_counter()  # the diagnostics below are not part of the step
        f_w, g_w = self._diag(w, p)
        return w, dw, end, f_w, g_w

    def solve(
        self, p: np.ndarray, guess: np.ndarray, lam_g: Any, lam_w: Any, v_first: Any
    ) -> OCPSolution:
        """One Gauss-Newton SQP step from ``guess``: linearize, condense, QP, expand."""
        tr = self.tr
        clock = time.perf_counter
        start = clock()
        L, t_jac = self.linearize(p, guess)
        t_np = t_jac  # no conversion: the outputs are NumPy buffers
        qp, _, _ = self.condense(L, p, guess, v_first)
        t_cond = clock()
        try:
            dV, ok, status, excess = self.solve_qp(qp)
        except RuntimeError as exc:
            return self.failed(guess, f"QP error: {last_line(exc, 'QP error')}", clock() - start)
        t_qp = clock()
        w, dw, end, f_w, g_w = self.expand(qp, p, guess, dV)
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
            solver=self.name,
            extras={
                "qpsol": self.qpsol,
                "step_norm": float(np.max(np.abs(dw), initial=0.0)),
                "jacobians_s": t_jac - start,
                "to_numpy_s": t_np - t_jac,
                "elimination_s": qp.t_elim - t_np,
                "condensing_s": t_cond - qp.t_elim,
                "qp_s": t_qp - t_cond,
                "expansion_s": end - t_qp,
                "qp_bound_excess": float(np.max(np.maximum(qp.lbv - dV, dV - qp.ubv), initial=0.0)),
                "qp_constraint_excess": excess,
            },
        )
