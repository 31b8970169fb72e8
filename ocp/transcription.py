"""Transcription of an :class:`~ocp.problem.OCP` into a structured NLP.

Two methods, one layout. The NLP variables are, stage by stage,

    w = (z_0, z_1, …, z_{N−1}, x_N),   z_k = (x_k, v_k, s_k),   u_k = u_scale ⊙ v_k,

with s_k the interval's extra variables, and the constraints are

    g = (x_0 − x̂;  c_0, x_1 − F(z_0);  c_1, x_2 − F(z_1);  …;  [q_N − q_ref,N]),

so every interval's residuals c_k depend on z_k only, and the gap x_{k+1} − F(z_k) closes it.

- ``"multiple_shooting"``: s_k is empty, c_k is empty and F is M steps of the classical
  RK4 rule on ẋ = (q̇, fd(q, q̇, u)) with zero-order-hold input. M is chosen so that
  |h λ_max| / M ≤ 2.5 for the spectral radius λ_max of the linearization at the
  reference, inside RK4's stability region (the arm's viscous stretch and shear modes
  reach |λ| ≈ 1e3 s⁻¹).
- ``"collocation"``: s_k are the states at the d Radau IIA points τ_j of the interval
  (A- and L-stable, order 2d − 1), c_k the collocation equations in inverse-dynamics
  form, for j = 1…d,

      Σ_r C_rj q_r − h q̇_j = 0,    id(q_j, q̇_j, a_j) − B(q_j) u_k = 0,   a_j = Σ_r C_rj q̇_r / h,

  (``id`` = M a + C q̇ + D q̇ + K q + V q̇ − F − G: no mass-matrix solve, cheap
  derivatives), and F(z_k) = Σ_r D_r x_r the end of the interpolating polynomial.
  ``elements`` > 1 splits the interval into that many collocation elements (one input):
  with h |λ_max| ≫ 1 a single element resolves the fast modes' response to an input step
  only roughly (≈ 2 % in the optimal cost on the test arm); several elements converge.

The objective is Σ_k h ℓ(x_k, u_k; r_k) + V_f(x_N; r_N) for both (rectangle rule at the
nodes), so the two transcriptions discretize the same continuous problem.

Derivatives are assembled from per-interval SX Functions, each built once: the
Jacobian of g is a staircase of interval Jacobians, the Hessian of the Lagrangian is
block diagonal over (z_0, …, z_{N−1}, x_N) — exact, or the Gauss–Newton approximation
Σ h J_rᵀ J_r of the least-squares cost for real-time iterations.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from pcs_sym.errors import ShapeError, UsageError

from .problem import OCP

__all__ = [
    "TRANSCRIPTION_METHODS",
    "METHODS",
    "Transcription",
    "transcribe",
    "radau_coefficients",
    "rk4_steps_for",
]

TRANSCRIPTION_METHODS = ("collocation", "multiple_shooting")
METHODS = TRANSCRIPTION_METHODS
"""Deprecated name of :data:`TRANSCRIPTION_METHODS` (the simulator's are
:data:`pcs_sym.simulate.METHODS`)."""


def radau_coefficients(degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Radau IIA collocation: points τ (with τ_0 = 0), derivative matrix C, end weights D.

    C[r, j] = ℓ_r'(τ_j) for the Lagrange basis ℓ_r on (τ_0, …, τ_d); D[r] = ℓ_r(1).

    Parameters
    ----------
    degree : int
        Number of collocation points d ≥ 1.

    Returns
    -------
    tau, C, D : ndarray
        Shapes (d+1,), (d+1, d+1), (d+1,).
    """
    tau = np.concatenate([[0.0], ca.collocation_points(int(degree), "radau")])
    d = len(tau) - 1
    C = np.zeros((d + 1, d + 1))
    D = np.zeros(d + 1)
    for r in range(d + 1):
        basis = np.poly1d([1.0])
        for s in range(d + 1):
            if s != r:
                basis *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
        D[r] = basis(1.0)
        deriv = np.polyder(basis)
        C[r] = deriv(tau)
    return tau, C, D


def _combine(weights: Any, xs: list[Any]) -> Any:
    """The collocation combination Σ_r w_r x_r (the points' states weighted by C or D)."""
    out = weights[0] * xs[0]
    for w, x in zip(weights[1:], xs[1:], strict=True):
        out = out + w * x
    return out


def rk4_steps_for(problem: OCP, q: Any = None, u: Any = None, margin: float = 2.5) -> int:
    """RK4 substeps per interval so that h |λ_max| / M ≤ ``margin`` at the linearization (q, u).

    Parameters
    ----------
    problem : OCP
    q, u : array_like, optional
        Linearization point (default: the straight rod, zero input).
    margin : float
        |h λ| per substep; RK4 is stable on the real axis up to 2.785.

    Returns
    -------
    int
    """
    from pcs_sym.modal import linearize

    model = problem.model
    q = np.zeros(model.n) if q is None else np.asarray(q, dtype=float)
    u = np.zeros(model.n_u) if u is None else np.asarray(u, dtype=float)
    A, _ = linearize(model, q, u)
    rho = float(np.max(np.abs(np.linalg.eigvals(A))))
    return max(1, int(np.ceil(problem.sample_time * rho / margin)))


@dataclass
class Transcription:
    """A transcribed OCP: the NLP, its bounds and layout, and its derivative Functions.

    Build it with :func:`transcribe`. ``nlp`` is the CasADi NLP dict
    (x = w, p = (x̂, r_0, …, r_N), f, g); ``functions(hessian)`` gives the
    ``jac_g`` and ``hess_lag`` Functions nlpsol accepts.
    """

    problem: OCP
    method: str
    degree: int
    elements: int
    rk4_steps: int
    nz: int
    ns: int
    n_res: int
    nlp: dict[str, Any] = field(repr=False)
    lbw: np.ndarray = field(repr=False)
    ubw: np.ndarray = field(repr=False)
    lbg: np.ndarray = field(repr=False)
    ubg: np.ndarray = field(repr=False)
    stage: ca.Function = field(repr=False)
    stage_cost: ca.Function = field(repr=False)
    _fn: dict[str, ca.Function] = field(default_factory=dict, repr=False)

    @property
    def N(self) -> int:
        return self.problem.horizon

    @property
    def n_w(self) -> int:
        return self.N * self.nz + self.problem.nx

    @property
    def n_g(self) -> int:
        return len(self.lbg)

    # ------------------------------------------------------------ layout

    def parameters(self, x0: Any, refs: Any) -> np.ndarray:
        """The parameter vector p = (x̂, r_0, …, r_N).

        Parameters
        ----------
        x0 : array_like
            Measured state (2n,).
        refs : array_like
            One reference (n_ref,) for all stages, or one per stage (N+1, n_ref).
        """
        pr = self.problem
        x0 = np.asarray(x0, dtype=float).reshape(pr.nx)
        refs = np.asarray(refs, dtype=float)
        if refs.ndim == 1:
            refs = np.tile(refs, (self.N + 1, 1))
        if refs.shape != (self.N + 1, pr.n_ref):
            raise ShapeError(
                f"refs: expected shape ({pr.n_ref},) or ({self.N + 1}, {pr.n_ref}), "
                f"got {refs.shape}"
            )
        return np.concatenate([x0, refs.ravel()])

    def unpack(self, w: Any) -> tuple[np.ndarray, np.ndarray]:
        """States X (N+1, 2n) at the nodes and physical inputs U (N, n_u) of a solution w."""
        pr = self.problem
        w = np.asarray(w, dtype=float).ravel()
        Z = w[: self.N * self.nz].reshape(self.N, self.nz)
        X = np.vstack([Z[:, : pr.nx], w[self.N * self.nz :][None, :]])
        U = Z[:, pr.nx : pr.nx + pr.nu] * pr.u_scale
        return X, U

    def initial_guess(self, x0: Any, u: Any = None) -> np.ndarray:
        """w with every state (nodes and collocation points) at x0 and every input at u."""
        pr = self.problem
        x0 = np.asarray(x0, dtype=float).reshape(pr.nx)
        u = np.zeros(pr.nu) if u is None else np.asarray(u, dtype=float).reshape(pr.nu)
        v = np.clip(u, pr.u_min, pr.u_max) / pr.u_scale
        z = np.concatenate([x0, v, np.tile(x0, self.ns // pr.nx if pr.nx else 0)])
        return np.concatenate([np.tile(z, self.N), x0])

    def shift(self, w: Any) -> np.ndarray:
        """The plan shifted by one interval (the warm start of the next MPC step).

        Stage k takes stage k+1's values; the last interval keeps its input and starts
        (all its states) at the old final state x_N.
        """
        pr = self.problem
        w = np.asarray(w, dtype=float).ravel()
        Z = w[: self.N * self.nz].reshape(self.N, self.nz)
        xN = w[self.N * self.nz :]
        last = np.concatenate(
            [xN, Z[-1, pr.nx : pr.nx + pr.nu], np.tile(xN, self.ns // pr.nx if pr.nx else 0)]
        )
        Z_new = np.vstack([Z[1:], last[None, :]])
        return np.concatenate([Z_new.ravel(), xN])

    def shift_duals(self, lam_g: Any) -> np.ndarray:
        """Constraint multipliers shifted like :meth:`shift` (last interval repeated)."""
        lam = np.asarray(lam_g, dtype=float).ravel().copy()
        nx, blk = self.problem.nx, self.n_res + self.problem.nx
        body = lam[nx : nx + self.N * blk].reshape(self.N, blk)
        body = np.vstack([body[1:], body[-1:]])
        lam[nx : nx + self.N * blk] = body.ravel()
        return lam

    def stagewise_order(self) -> np.ndarray:
        """A permutation of g into (gap_0, x_0 − x̂, c_0, gap_1, c_1, …, [terminal]).

        The order fatrop's (and hpipm's) OCP structure expects: each stage's dynamics
        first, then its path constraints.
        """
        nx, N, nr = self.problem.nx, self.N, self.n_res
        rows: list[int] = []
        for k in range(N):
            base = nx + k * (nr + nx)
            rows += list(range(base + nr, base + nr + nx))
            if k == 0:
                rows += list(range(nx))
            rows += list(range(base, base + nr))
        rows += list(range(nx + N * (nr + nx), self.n_g))
        return np.asarray(rows, dtype=int)

    def nlp_violation(self, w: Any, p: Any, g: Any = None) -> float:
        """Largest violation of g = 0 and of the variable bounds at w (same units as g).

        ``g``: the constraint values g(w, p) when already evaluated (e.g. by the compiled
        "diagnostics" Function), else evaluated here.
        """
        w = np.asarray(w, dtype=float).ravel()
        if g is None:
            g = self.function("g")(w, p)
        g = np.asarray(g, dtype=float).ravel()
        vg = np.max(np.maximum(self.lbg - g, g - self.ubg), initial=0.0)
        vw = np.max(np.maximum(self.lbw - w, w - self.ubw), initial=0.0)
        return float(max(vg, vw, 0.0))

    # ------------------------------------------------------------ derivatives

    def function(self, name: str) -> ca.Function:
        """NLP Functions of (w, p): "f", "g", "diagnostics" → (f, g), "jac_g" → (g, J),
        "hess_exact", "hess_gn" → H (full symmetric; inputs w, p, lam_f, lam_g),
        "stage_jac", "stage_hess", "stage_gn", "stage_linearization"."""
        if name not in self._fn:
            self._fn.update(_build_functions(self, name))
        return self._fn[name]

    def functions(self, hessian: str = "exact", triangular: bool = False) -> dict[str, Any]:
        """``jac_g`` and ``hess_lag`` options for ``casadi.nlpsol``.

        Parameters
        ----------
        hessian : str
            "exact" (block-diagonal exact Hessian of the Lagrangian) or "gauss-newton".
        triangular : bool
            Return the upper triangle (IPOPT's convention).
        """
        H = self.function("hess_exact" if hessian == "exact" else "hess_gn")
        if triangular:
            w, p = ca.MX.sym("w", self.n_w), ca.MX.sym("p", self.nlp["p"].numel())
            lf, lg = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.n_g)
            H = ca.Function(
                "nlp_hess_l",
                [w, p, lf, lg],
                [ca.triu(H(w, p, lf, lg))],
                ["x", "p", "lam_f", "lam_g"],
                ["triu_hess_gamma_x_x"],
            )
        return {"jac_g": self.function("jac_g"), "hess_lag": H}


def point_dynamics(model: Any) -> Any:
    """The residual of the dynamics at a collocation point, (q, q̇, a, u) ↦ r.

    Without ``[[constraints]]``: id(q, q̇, a) − B(q) u (N, N·m; no mass-matrix solve). On a
    closed chain: a − fd(q, q̇, u), fd the model's Baumgarte-stabilized constrained q̈ (the
    KKT solve that ``simulate`` integrates, the multipliers eliminated), so the prediction
    holds Φ̈ + 2α Φ̇ + β² Φ = 0 as the plant does.
    """
    if model.n_lambda:
        return lambda q, dq, a, u: a - model.fd(q, dq, u)
    return lambda q, dq, a, u: model.id(q, dq, a) - ca.mtimes(model.B(q), u)


def collocation_residuals(
    problem: OCP, degree: int, elements: int, z: Any, dynamics: Any = None
) -> tuple[Any, Any]:
    """The interval's collocation residuals c(z) and end state F(z) (module docstring).

    ``dynamics(q_j, q̇_j, a_j, u)`` is the residual of the dynamics at a point (default
    id(q_j, q̇_j, a_j) − B(q_j) u with the model's SX Functions); ``z`` is SX or MX. The
    rows come per element and point: n kinematic rows, then n dynamic rows.
    """
    n, nx, nu = problem.n, problem.nx, problem.nu
    if dynamics is None:
        dynamics = point_dynamics(problem.model)
    h = problem.sample_time / elements
    _, C, D = radau_coefficients(degree)
    u = ca.DM(problem.u_scale) * z[nx : nx + nu]
    x_start = z[:nx]
    res = []
    for e in range(elements):
        off = nx + nu + e * degree * nx
        xs = [x_start] + [z[off + j * nx : off + (j + 1) * nx] for j in range(degree)]
        for j in range(1, degree + 1):
            xp = _combine(C[:, j], xs)
            q_j, dq_j = xs[j][:n], xs[j][n:]
            res.append(xp[:n] - h * dq_j)
            res.append(dynamics(q_j, dq_j, xp[n:] / h, u))
        x_start = _combine(D, xs)
    return ca.vertcat(*res), x_start


def _stage_collocation(
    problem: OCP, degree: int, elements: int = 1
) -> tuple[ca.Function, int, int]:
    nx, nu = problem.nx, problem.nu
    ns = nx * degree * elements
    z = ca.SX.sym("z", nx + nu + ns)
    ref = ca.SX.sym("ref", problem.n_ref)
    c, x_end = collocation_residuals(problem, degree, elements, z)
    stage = ca.Function("stage_con", [z, ref], [c, x_end], ["z", "ref"], ["c", "xend"])
    return stage, ns, int(c.numel())


def _stage_shooting(problem: OCP, steps: int) -> tuple[ca.Function, int, int]:
    model = problem.model
    n, nx, nu, h = problem.n, problem.nx, problem.nu, problem.sample_time
    z = ca.SX.sym("z", nx + nu)
    ref = ca.SX.sym("ref", problem.n_ref)
    xk, v = z[:nx], z[nx:]
    u = ca.DM(problem.u_scale) * v

    def f(x: Any) -> Any:
        return ca.vertcat(x[n:], model.fd(x[:n], x[n:], u))

    dt = h / steps
    x = xk
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    stage = ca.Function("stage_con", [z, ref], [ca.SX(0, 1), x], ["z", "ref"], ["c", "xend"])
    return stage, 0, 0


def _fd_and_jacobian(model: Any) -> tuple[Any, Any]:
    """fd(q, q̇, u) and jac_fd(q, q̇, u, q̈) → (∂fd/∂q, ∂fd/∂q̇, ∂fd/∂u): the kernel-structured
    library Functions (:func:`pcs_sym.codegen.library_functions`, with the obstacles' and
    joint limits' force), or on a closed chain the model's SX ``fd`` (the Baumgarte KKT solve)
    and its SX Jacobians."""
    if not model.n_lambda:
        from pcs_sym.codegen import BuildOptions, library_functions

        lib = library_functions(model, BuildOptions(functions=("fd", "jac_fd")))
        return lib["fd"], lib["jac_fd"]
    q, dq, u, a = model.q, model.dq, model.u, model.ddq
    ddq = model.fd(q, dq, u)
    jac = [ca.jacobian(ddq, v) for v in (q, dq, u)]
    names = (["q", "dq", "u", "ddq"], ["J_q", "J_dq", "J_u"])
    return model.fd, ca.Function("jac_fd", [q, dq, u, a], jac, *names)


def _shooting_sensitivities(problem: OCP, steps: int) -> ca.Function:
    """z ↦ (F(z), ∂F/∂z) of the multiple-shooting interval: M RK4 steps with their
    sensitivities.

    One step maps (x, S) with S = ∂x/∂z, z = (x_k, v_k), by the RK4 rule applied to the
    variational equation: k_i = f(x_i), K_i = A(x_i) S_i + [0, B_v(x_i)] with
    x_i = x + c_i h k_{i−1}, S_i = S + c_i h K_{i−1}, A = ∂f/∂x = [[0, I], [∂fd/∂q, ∂fd/∂q̇]]
    and B_v = [0; ∂fd/∂u diag(u_scale)], then x⁺ = x + h/6 (k_1 + 2k_2 + 2k_3 + k_4) and
    S⁺ likewise — exactly the derivative of the RK4 step, since RK4 is linear in its
    stages. fd and ∂fd/∂(q, q̇, u) are the model's kernel-structured Functions of
    :func:`pcs_sym.codegen.library_functions` (the Jacobian by one forward sweep), called,
    not inlined, and the M steps are a ``mapaccum``: the generated C holds one step,
    not M unrolled ones. On the 2-section test arm (18 steps, sample time 0.05 s): 0.69 MB
    of C, the same F and ∂F/∂z to 2e-15 relative; the SX Jacobian of the unrolled RK4 had
    11.6 M instructions (63 s to build) and its C file was at 336 MB when stopped.
    """
    model = problem.model
    fd, jac_fd = _fd_and_jacobian(model)
    n, nx, nu = problem.n, problem.nx, problem.nu
    nz = nx + nu
    X, S, V = ca.MX.sym("x", nx), ca.MX.sym("S", nx, nz), ca.MX.sym("v", nu)
    u = ca.DM(problem.u_scale) * V
    B_scale = ca.DM(np.diag(problem.u_scale)) if nu else ca.DM(0, 0)

    def rhs(x: Any, Sx: Any) -> tuple[Any, Any]:
        q, dq = x[:n], x[n:]
        a = fd(q, dq, u)
        J_q, J_dq, J_u = jac_fd(q, dq, u, a)
        dS = ca.mtimes(ca.horzcat(J_q, J_dq), Sx)
        if nu:
            dS = dS + ca.horzcat(ca.MX(n, nx), ca.mtimes(J_u, B_scale))
        return ca.vertcat(dq, a), ca.vertcat(Sx[n:, :], dS)

    h = problem.sample_time / steps
    k1, d1 = rhs(X, S)
    k2, d2 = rhs(X + 0.5 * h * k1, S + 0.5 * h * d1)
    k3, d3 = rhs(X + 0.5 * h * k2, S + 0.5 * h * d2)
    k4, d4 = rhs(X + h * k3, S + h * d3)
    x_next = X + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    S_next = S + h / 6.0 * (d1 + 2 * d2 + 2 * d3 + d4)
    step = ca.Function(
        "rk4_sensitivity_step",
        [ca.vertcat(X, ca.vec(S)), V],
        [ca.vertcat(x_next, ca.vec(S_next))],
        ["xs", "v"],
        ["xs_next"],
    )
    steps_f = step.mapaccum("rk4_sensitivity_steps", int(steps))
    z = ca.MX.sym("z", nz)
    S0 = ca.horzcat(ca.MX.eye(nx), ca.MX(nx, nu))
    end = steps_f(ca.vertcat(z[:nx], ca.vec(S0)), ca.repmat(z[nx:], 1, int(steps)))[:, -1]
    return ca.Function(
        "shooting_sensitivities",
        [z],
        [end[:nx], ca.reshape(end[nx:], nx, nz)],
        ["z"],
        ["xend", "Jx"],
    )


def _stage_cost(problem: OCP, nz: int) -> ca.Function:
    """h ℓ(x_k, u_k; r_k) = ½ h ‖r‖² as a function of the stage vector z_k."""
    nx, nu = problem.nx, problem.nu
    z, ref = ca.SX.sym("z", nz), ca.SX.sym("ref", problem.n_ref)
    u = ca.DM(problem.u_scale) * z[nx : nx + nu]
    r = problem.residual_function(z[:nx], u, ref)
    cost = 0.5 * problem.sample_time * ca.dot(r, r)
    return ca.Function("stage_cost", [z, ref], [cost, r], ["z", "ref"], ["cost", "r"])


def objective_constraints(
    problem: OCP, stage: ca.Function, stage_cost: ca.Function, w: Any, p: Any
) -> tuple[Any, Any]:
    """The NLP's f(w, p) and g(w, p) (module docstring) from the interval Functions."""
    pr = problem
    n, nx, N = pr.n, pr.nx, pr.horizon
    nz = stage.size1_in(0)
    x0 = p[:nx]
    refs = ca.reshape(p[nx:], pr.n_ref, N + 1)
    Z = ca.reshape(w[: N * nz], nz, N)
    X_next = ca.horzcat(Z[:nx, 1:], w[N * nz :]) if N > 1 else w[N * nz :]
    c, xend = stage.map(N)(Z, refs[:, :N])
    cost, _ = stage_cost.map(N)(Z, refs[:, :N])
    xN = w[N * nz :]
    f = ca.sum2(cost) + pr.terminal_function(xN, refs[:, N])
    blocks = ca.vertcat(c, X_next - xend) if stage.numel_out(0) else X_next - xend
    g_parts = [Z[:nx, 0] - x0, ca.vec(blocks)]
    if pr.terminal_constraint:
        g_parts.append(xN[:n] - refs[:n, N])
    return f, ca.vertcat(*g_parts)


def transcribe(
    problem: OCP,
    method: str = "collocation",
    *,
    degree: int = 2,
    elements: int = 1,
    rk4_steps: int | None = None,
) -> Transcription:
    """Transcribe ``problem`` into a structured NLP (see the module docstring).

    Parameters
    ----------
    problem : OCP
    method : str
        "collocation" (Radau IIA, implicit, for the stiff arm) or "multiple_shooting"
        (RK4 with ``rk4_steps`` substeps per interval).
    degree : int
        Collocation points per element (collocation).
    elements : int
        Collocation elements per interval (collocation), each with its own points; the
        input is constant over the interval.
    rk4_steps : int, optional
        RK4 substeps per interval (default: :func:`rk4_steps_for` at the straight rod).

    Returns
    -------
    Transcription

    Examples
    --------
    >>> import pcs_sym, ocp
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"},
    ...     actuators=[{"kind": "cable", "offset": [0, 0.05, 0], "until": 0.8}])
    >>> problem = ocp.declare_ocp(pcs_sym.build_model(cfg), horizon=4, u_max=100.0, Q_q=1.0)
    >>> tr = ocp.transcribe(problem, "collocation", degree=2)
    >>> tr.n_w, tr.n_g
    (82, 78)
    """
    if method not in TRANSCRIPTION_METHODS:
        raise UsageError(
            f"method: expected one of {', '.join(TRANSCRIPTION_METHODS)}, got {method!r}"
        )
    pr = problem
    n, nx, nu, N = pr.n, pr.nx, pr.nu, pr.horizon
    if method == "collocation":
        if not (isinstance(degree, (int, np.integer)) and 1 <= degree <= 9):
            raise UsageError(f"degree: expected an integer in 1…9, got {degree!r}")
        if not (isinstance(elements, (int, np.integer)) and elements >= 1):
            raise UsageError(f"elements: expected a positive integer, got {elements!r}")
        steps = 0
        stage, ns, n_res = _stage_collocation(pr, int(degree), int(elements))
    else:
        steps = rk4_steps_for(pr) if rk4_steps is None else int(rk4_steps)
        if steps < 1:
            raise UsageError(f"rk4_steps: expected a positive integer, got {rk4_steps!r}")
        stage, ns, n_res = _stage_shooting(pr, steps)
    nz = nx + nu + ns
    stage_cost = _stage_cost(pr, nz)

    w = ca.MX.sym("w", N * nz + nx)
    p = ca.MX.sym("p", nx + (N + 1) * pr.n_ref)
    f, g = objective_constraints(pr, stage, stage_cost, w, p)

    inf = np.inf
    x_lo = np.concatenate([pr.q_min, np.full(n, -inf)])
    x_hi = np.concatenate([pr.q_max, np.full(n, inf)])
    v_lo, v_hi = pr.u_min / pr.u_scale, pr.u_max / pr.u_scale
    reps = ns // nx if nx else 0
    z_lo = np.concatenate([x_lo, v_lo, np.tile(x_lo, reps)])
    z_hi = np.concatenate([x_hi, v_hi, np.tile(x_hi, reps)])
    lbw = np.concatenate([np.tile(z_lo, N), x_lo])
    ubw = np.concatenate([np.tile(z_hi, N), x_hi])
    # x_0 is fixed by its constraint: no bounds on it, so a measured state outside the
    # strain bounds does not make the problem infeasible by itself.
    lbw[:nx], ubw[:nx] = -inf, inf
    n_g = int(g.numel())
    return Transcription(
        problem=pr,
        method=method,
        degree=int(degree) if method == "collocation" else 0,
        elements=int(elements) if method == "collocation" else 0,
        rk4_steps=steps,
        nz=nz,
        ns=ns,
        n_res=n_res,
        nlp={"x": w, "p": p, "f": f, "g": g},
        lbw=lbw,
        ubw=ubw,
        lbg=np.zeros(n_g),
        ubg=np.zeros(n_g),
        stage=stage,
        stage_cost=stage_cost,
    )


def _collocation_hessian(tr: Transcription, z: Any, ref: Any, cost: Any) -> ca.Function:
    """∇²_zz of the interval's Lagrangian σ ℓ − λ_xᵀ F + λ_cᵀ c, one kernel per point.

    F and the kinematic rows of c are linear in z, so only the cost and the dynamic rows
    μ_jᵀ (id(y_j) − B(q_j) u) contribute, with y_j = (q_j, q̇_j, a_j) = T_j z linear:
    H = σ ∇²ℓ + Σ_j L_jᵀ P(L_j z, μ_j) L_j, L_j = [T_j; E_v] the constant map to (y_j, v)
    and P the Hessian of μᵀ (id(y) − B(q) diag(u_scale) v) in (y, v): one SX kernel,
    called (mapped) at the d·elements points instead of the Hessian of d inlined copies
    of id in all of z.
    """
    pr = tr.problem
    n, nx, nu, nz = pr.n, pr.nx, pr.nu, tr.nz
    _, C, D = radau_coefficients(tr.degree)
    d, h = tr.degree, pr.sample_time / tr.elements
    # The points' (q_j, q̇_j, a_j) as linear functions of z, as in _stage_collocation.
    ys, mu_rows = [], []
    x_start = z[:nx]
    for e in range(tr.elements):
        off = nx + nu + e * d * nx
        xs = [x_start] + [z[off + j * nx : off + (j + 1) * nx] for j in range(d)]
        for j in range(1, d + 1):
            xp = _combine(C[:, j], xs)
            ys.append(ca.vertcat(xs[j][:n], xs[j][n:], xp[n:] / h, z[nx : nx + nu]))
            base = 2 * n * (e * d + j - 1)
            mu_rows.append(np.arange(base + n, base + 2 * n))
        x_start = _combine(D, xs)
    L = [ca.DM(ca.evalf(ca.substitute(ca.jacobian(y, z), z, ca.DM.zeros(nz)))) for y in ys]
    y, v, mu = ca.SX.sym("y", 3 * n), ca.SX.sym("v", nu), ca.SX.sym("mu", n)
    q = y[:n]
    u = ca.DM(pr.u_scale) * v
    res = point_dynamics(pr.model)(q, y[n : 2 * n], y[2 * n :], u)
    yv = ca.vertcat(y, v)
    P = ca.Function("point_hess", [yv, mu], [ca.hessian(ca.dot(mu, res), yv)[0]])
    sig_sx = ca.SX.sym("sigma")
    H_cost = ca.Function("cost_hess", [z, ref, sig_sx], [ca.hessian(sig_sx * cost, z)[0]])
    zm, refm = ca.MX.sym("z", nz), ca.MX.sym("ref", pr.n_ref)
    sig, lc, lx = ca.MX.sym("sigma"), ca.MX.sym("lam_c", tr.n_res), ca.MX.sym("lam_x", nx)
    points = len(L)
    Ps = P.map(points)(
        ca.horzcat(*[ca.mtimes(Lj, zm) for Lj in L]),
        ca.horzcat(*[lc[rows.tolist()] for rows in mu_rows]),
    )
    m = 3 * n + nu
    H = H_cost(zm, refm, sig)
    for j, Lj in enumerate(L):
        H = H + ca.mtimes(ca.mtimes(Lj.T, Ps[:, j * m : (j + 1) * m]), Lj)
    return ca.Function(
        "stage_hess",
        [zm, refm, sig, lc, lx],
        [H],
        ["z", "ref", "sigma", "lam_c", "lam_x"],
        ["H"],
    )


def _gauss_newton(problem: OCP, r: Any, z: Any) -> tuple[Any, Any]:
    """Gauss–Newton Hessian h J_rᵀ J_r and gradient h J_rᵀ r of the stage cost ½ h ‖r(z)‖².

    The one definition used by the NLP's "hess_gn" and by the real-time iteration.
    """
    Jr = ca.jacobian(r, z)
    h = problem.sample_time
    return h * ca.mtimes(Jr.T, Jr), h * ca.mtimes(Jr.T, r)


def _build_functions(tr: Transcription, name: str) -> dict[str, ca.Function]:
    """The derivative Functions of a transcription, assembled from per-interval blocks."""
    pr, stage = tr.problem, tr.stage
    n, nx, N, nz, n_res = pr.n, pr.nx, tr.N, tr.nz, tr.n_res
    w, p = tr.nlp["x"], tr.nlp["p"]
    out: dict[str, ca.Function] = {}
    if name == "f":
        return {"f": ca.Function("f", [w, p], [tr.nlp["f"]], ["w", "p"], ["f"])}
    if name == "g":
        return {"g": ca.Function("g", [w, p], [tr.nlp["g"]], ["w", "p"], ["g"])}
    if name == "diagnostics":  # the objective and the constraints in one call
        return {name: ca.Function(name, [w, p], [tr.nlp["f"], tr.nlp["g"]], ["w", "p"], ["f", "g"])}
    z, ref = ca.SX.sym("z", nz), ca.SX.sym("ref", pr.n_ref)
    c, xend = stage(z, ref)
    cost, r = tr.stage_cost(z, ref)
    refs = ca.reshape(p[nx:], pr.n_ref, N + 1)
    Z = ca.reshape(w[: N * nz], nz, N)

    if name == "stage_linearization" and tr.method == "multiple_shooting":
        # F and ∂F/∂z by the RK4 sensitivity recursion (:func:`_shooting_sensitivities`),
        # not the SX Jacobian of the unrolled RK4 (11.6 M instructions on the test arm).
        H_gn, g_gn = _gauss_newton(pr, r, z)
        m = pr.nx + pr.nu
        gn = ca.Function("stage_gn_blocks", [z, ref], [H_gn[:m, :m], g_gn[:m]])
        zm, refm = ca.MX.sym("z", nz), ca.MX.sym("ref", pr.n_ref)
        xe, Jx = _shooting_sensitivities(pr, tr.rk4_steps)(zm)
        Hm, gm = gn(zm, refm)
        outs = [ca.MX(0, 1), xe, ca.MX(0, nz), Jx, Hm, gm]
        return {
            name: ca.Function(
                name,
                [zm, refm],
                [ca.densify(v) for v in outs],
                ["z", "ref"],
                ["c", "xend", "Jc", "Jx", "H", "g"],
            )
        }
    if name == "stage_linearization":
        # For the real-time iteration: constraint values and Jacobians, and the
        # Gauss-Newton Hessian and gradient of the cost on (x_k, v_k), per interval.
        H_gn, g_gn = _gauss_newton(pr, r, z)
        m = pr.nx + pr.nu
        return {
            name: ca.Function(
                name,
                [z, ref],
                [
                    ca.densify(v)
                    for v in (
                        c,
                        xend,
                        ca.jacobian(c, z),
                        ca.jacobian(xend, z),
                        H_gn[:m, :m],
                        g_gn[:m],
                    )
                ],
                ["z", "ref"],
                ["c", "xend", "Jc", "Jx", "H", "g"],
            )
        }
    if name in ("jac_g", "stage_jac"):
        J_stage = ca.Function(
            "stage_jac", [z, ref], [ca.jacobian(ca.vertcat(c, -xend), z)], ["z", "ref"], ["J"]
        )
        Js = J_stage.map(N)(Z, refs[:, :N])
        rows = nx + N * (n_res + nx) + (n if pr.terminal_constraint else 0)
        cols = tr.n_w
        # Staircase: row block k = [0 … J_k | (0; I) at x_{k+1} … 0].
        eye_block = ca.vertcat(ca.MX(n_res, nx), ca.MX.eye(nx)) if n_res else ca.MX.eye(nx)
        parts = [ca.horzcat(ca.MX.eye(nx), ca.MX(nx, cols - nx))]
        for k in range(N):
            Jk = Js[:, k * nz : (k + 1) * nz]
            left = k * nz
            right = cols - left - nz - nx
            blk = ca.horzcat(Jk, eye_block)
            if left:
                blk = ca.horzcat(ca.MX(n_res + nx, left), blk)
            if right:
                blk = ca.horzcat(blk, ca.MX(n_res + nx, right))
            parts.append(blk)
        if pr.terminal_constraint:
            parts.append(ca.horzcat(ca.MX(n, cols - nx), ca.MX.eye(nx)[:n, :]))
        Jg = ca.vertcat(*parts)
        assert Jg.shape == (rows, cols)
        out["stage_jac"] = J_stage
        out["jac_g"] = ca.Function(
            "nlp_jac_g", [w, p], [tr.nlp["g"], Jg], ["x", "p"], ["g", "jac_g_x"]
        )
        return out

    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", tr.n_g)
    if name in ("hess_exact", "stage_hess"):
        if tr.method == "collocation":
            H_stage = _collocation_hessian(tr, z, ref, cost)
        else:
            sig, lc, lx = ca.SX.sym("sigma"), ca.SX.sym("lam_c", n_res), ca.SX.sym("lam_x", nx)
            lag = sig * cost - ca.dot(lx, xend) + (ca.dot(lc, c) if n_res else 0)
            H_stage = ca.Function(
                "stage_hess",
                [z, ref, sig, lc, lx],
                [ca.hessian(lag, z)[0]],
                ["z", "ref", "sigma", "lam_c", "lam_x"],
                ["H"],
            )
        lam_blocks = ca.reshape(lam_g[nx : nx + N * (n_res + nx)], n_res + nx, N)
        Hs = H_stage.map(N)(
            Z, refs[:, :N], ca.repmat(lam_f, 1, N), lam_blocks[:n_res, :], lam_blocks[n_res:, :]
        )
        H_term = lam_f * ca.DM(pr.P)
        H = ca.diagcat(*[Hs[:, k * nz : (k + 1) * nz] for k in range(N)], H_term)
        out["stage_hess"] = H_stage
        out["hess_exact"] = ca.Function(
            "nlp_hess_l",
            [w, p, lam_f, lam_g],
            [H],
            ["x", "p", "lam_f", "lam_g"],
            ["hess_gamma_x_x"],
        )
        return out

    if name in ("hess_gn", "stage_gn"):
        G_stage = ca.Function(
            "stage_gn", [z, ref], [_gauss_newton(pr, r, z)[0]], ["z", "ref"], ["H"]
        )
        Gs = G_stage.map(N)(Z, refs[:, :N])
        H = lam_f * ca.diagcat(*[Gs[:, k * nz : (k + 1) * nz] for k in range(N)], ca.DM(pr.P))
        out["stage_gn"] = G_stage
        out["hess_gn"] = ca.Function(
            "nlp_hess_gn",
            [w, p, lam_f, lam_g],
            [H],
            ["x", "p", "lam_f", "lam_g"],
            ["hess_gamma_x_x"],
        )
        return out
    raise KeyError(f"no transcription function {name!r}")
