"""Compiled closed loops and integrators: fixed-step RK4 / 3/8-rule in C, CVODES in C.

The closed loop ẋ = f(t, x), x = (q, q̇, z), plant ``fd`` with the controller's law
inlined (:func:`pcs_sym.simulate.closed_loop`), is generated as C with its Jacobian and
compiled once per loop (content-addressed entries of :mod:`pcs_sym.cache` under
``$PCS_SYM_CACHE/loops``: the key digests the compiler flags and what the C is generated
from — each Function's serialization (:func:`_serialized`), for ``cl_f`` / ``jac_cl_f``
``cl_f``'s and the package's sources (``jac_cl_f`` is then built only to compile it), or,
for a Function that cannot be serialized or calls compiled kernels, the generated C file
itself — so a cached entry is found without generating any C; built under the entry's
lock, loaded only if the library's digest matches the one recorded at build time, else
rebuilt with one line on stderr and the reason in the run's ``extras["rebuilt"]``):

- ``cl_f(t, x) → xdot``: the flat SX closed loop (plant and law in one C function) up to
  :data:`FLAT_MAX_SECTIONS` sections, above it MX calling the library's kernels;
- ``jac_cl_f(t, x, out_xdot) → (∂f/∂t, ∂f/∂x)``: CasADi's Jacobian convention, composed
  from the model's ``jac_fd`` (``∂fd/∂(q, q̇) = −M⁻¹ ∂τ/∂(q, q̇)``, ``∂fd/∂u = M⁻¹B``, by
  the dual passes of :mod:`pcs_sym.algorithms.dual`) and the law's Jacobian by the chain
  rule ``∂q̈/∂x = ∂fd/∂x + ∂fd/∂u ∂u/∂x``, the law's G(q) and F(q) differentiated by the
  same passes (:class:`~pcs_sym.algorithms.derivatives.TangentPlant`) — never the flat
  symbolic Jacobian of the loop; a law that calls other model Functions (``Y_r``, ``D``,
  ``M``) inlines their flat SX and its Jacobian, reported by :func:`law_fallback` (the
  run's ``loop_fallback``);
- ``rk_<scheme>_<S>(y0, h) → Y``: ``K`` output samples of ``S`` explicit Runge–Kutta steps
  each (``fold`` inside ``mapaccum``), so a whole horizon is ⌈samples / K⌉ C calls;
- ``dopri5_100(y, p) → (Y, D)``: 100 step attempts of Dormand–Prince 5(4) with error
  control (:mod:`pcs_sym.embedded_rk`), in a library of its own (:func:`compile_embedded`);
- ``gauss<s>(y0, h) → Y``: ``K`` steps of any sizes (one library serves every step) of
  the s-stage Gauss–Legendre collocation method (order 2s, symplectic, A-stable: Hairer,
  Lubich, Wanner, *Geometric Numerical Integration*, VI.4) in the canonical coordinates
  w = (q, p = M(q) q̇, z), where it is symplectic; the canonical right-hand side comes
  from the Lagrangian property Ṁ = C + Cᵀ (:func:`canonical_rhs`), the stage equations
  are solved by simplified Newton iterations inside the C function, with the iteration
  matrix from the compiled loop's Jacobian (:func:`canonical_jacobian`).

Fixed steps are refused above the stability limit estimated from the linearization
A = ∂f/∂x at x0: for each eigenvalue λ the step h must keep hλ inside the method's region
|R(z)| ≤ 1, R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 (every 4-stage fourth-order method has
this R, so RK4 and the 3/8 rule share the limit: 2.785/|λ| on the negative real axis,
2√2/|λ| on the imaginary one). Gauss–Legendre is A-stable (|R(z)| ≤ 1 on the whole left
half plane, = 1 on the imaginary axis): no step is refused.

:func:`choose_method` classifies the same spectrum: when the fastest mode is damped
(damping ratio ζ = −Re λ / |λ| above :data:`STIFF_DAMPING`) and fast against the horizon
(|λ|max T above :data:`STIFF_PRODUCT`), an explicit method would be held at the stability
limit for the whole run while an implicit one steps over the decayed mode (CVODES BDF);
otherwise CVODES Adams. ``method="auto"`` goes further (:func:`choose_auto`): it estimates
the wall time of each candidate, build included, by :mod:`pcs_sym.method_cost`.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from .algorithms.linkage import generation
from .cache import Entry, announce, cache_root, entry_key, load_external
from .control.loop import loop_symbols
from .errors import CodegenError, UsageError
from .kernel_library import KernelLibrary
from .sundials import DIVERGENCE, run_casadi

__all__ = [
    "RK_METHODS",
    "GAUSS_METHODS",
    "CVODES_METHODS",
    "IDAS_METHODS",
    "EMBEDDED_METHODS",
    "COMPILED_METHODS",
    "STIFF_DAMPING",
    "STIFF_PRODUCT",
    "CompiledLoop",
    "compile_loop",
    "compile_rk",
    "compile_gauss",
    "compile_embedded",
    "compile_rosenbrock",
    "embedded_cached",
    "run_embedded",
    "gauss_tableau",
    "canonical_rhs",
    "canonical_jacobian",
    "linearization_eigenvalues",
    "jacobian_vm",
    "choose_auto",
    "loop_cached",
    "stability_limit",
    "choose_method",
    "run_rk",
    "rk_step",
    "run_gauss",
    "run_cvodes",
    "run_idas",
    "compile_dae",
    "check_step_budget",
    "step_cost",
    "MAX_FIXED_STEPS",
    "contact_stiffness_bound",
    "contact_aware_jacobian",
]

#: Butcher tableaux (a, b, c) of the fixed-step explicit methods.
RK_METHODS: dict[str, tuple[list[list[float]], list[float], list[float]]] = {
    "rk4": (
        [[], [0.5], [0.0, 0.5], [0.0, 0.0, 1.0]],
        [1 / 6, 1 / 3, 1 / 3, 1 / 6],
        [0.0, 0.5, 0.5, 1.0],
    ),
    # Kutta's 3/8 rule: the same stability polynomial (hence limit) as RK4, smaller error
    # constants, no two stages at the same time. On linear(ized) dynamics every 4-stage
    # fourth-order method has the same step map, so on the benchmark rod's near-linear
    # vibrations the two agree (tip errors equal to 3 digits): a cross-check of the
    # fixed-step path that differs only in the nonlinear (Coriolis, large-rotation) terms
    "rk38": (
        [[], [1 / 3], [-1 / 3, 1.0], [1.0, -1.0, 1.0]],
        [1 / 8, 3 / 8, 3 / 8, 1 / 8],
        [0.0, 1 / 3, 2 / 3, 1.0],
    ),
}
#: CVODES with the compiled RHS: "adams" (functional iteration), "bdf" (Newton, compiled J).
CVODES_METHODS = ("adams", "bdf")
#: IDAS on the implicit form M q̈ + bias − B u = 0 with the compiled residual and Jacobian.
IDAS_METHODS = ("idas-dae",)
#: Gauss–Legendre collocation in canonical coordinates (q, p = M(q) q̇, z): name → stages s
#: (order 2s, symplectic, A-stable).
GAUSS_METHODS = {"gauss": 2}
#: Embedded explicit pairs with error control, the step loop in C (:mod:`pcs_sym.embedded_rk`).
#: "ros4": Shampine's Rosenbrock 4(3), linearly implicit with the exact compiled Jacobian,
#: A-stable (:mod:`pcs_sym.rosenbrock`): its steps are bounded by accuracy, not stability.
EMBEDDED_METHODS = ("dopri5", "ros4")
COMPILED_METHODS = (
    *RK_METHODS,
    *GAUSS_METHODS,
    *CVODES_METHODS,
    *IDAS_METHODS,
    *EMBEDDED_METHODS,
    "auto",
)
#: ``auto`` treats the fastest mode as stiff above this damping ratio …
STIFF_DAMPING = 0.1
#: … and when it is this fast against the horizon (|λ|max T).
STIFF_PRODUCT = 100.0
#: Simplified Newton on the Gauss stage equations: the residual ‖r(K)‖∞ / (1 + ‖K‖∞)
#: accepted …
NEWTON_TOL = 1e-8
#: … after this many iterations per step (fixed: the generated step has no data-dependent
#: loop). On the undamped test section at h = 50 ms (0.59 × RK4's limit) the residual was
#: 3e-10 after 8 iterations and 2e-15 after 12 (each iteration contracts the error ≈ 15×).
NEWTON_ITER = 12
#: Output samples per generated RK call.
CHUNK = 100
#: The step budget of the fixed-step methods: a run of more steps (T / dt) is refused with
#: the count and an estimated time unless ``max_steps=None`` (``--force``); memory stays
#: bounded either way (only output samples are stored, step sizes are made per chunk).
MAX_FIXED_STEPS = 10**7
#: At most this many steps unrolled (``fold``) in one column of a generated RK call.
MAX_STEPS_PER_COLUMN = 1000
#: Wall time of one SX instruction of the compiled right-hand side, for the budget's time
#: estimate: 0.53–0.61 ns measured with rk4 at 10⁻⁵ and 10⁻⁶ s (2·10⁶ steps of a 2-section
#: planar rod on a floor, 8950 instructions per cl_f call, 2 shared loaded cores), 0.24 ns for
#: 10⁶ steps of 10⁻⁹ s on a quieter machine; the estimate takes the loaded figure.
SECONDS_PER_INSTRUCTION = 6e-10
#: Fraction of the stability limit used when no dt is given.
SAFETY = 0.9
#: How ``jac_fd`` inside ``jac_cl_f`` is computed (:class:`pcs_sym.codegen.BuildOptions`).
JACOBIAN = "sweep"
#: Up to this many sections ``cl_f`` is one flat SX expression (the fastest calls); above,
#: it calls the library's kernels (the flat fd and its C file grow as N²: about 0.55 M
#: instructions at N = 16, the bench's scaling case).
FLAT_MAX_SECTIONS = 4
#: Compiler flags of ``cl_f`` + ``jac_cl_f``: -O1, as the library (gcc -O2 is superlinear
#: on the kernels' 65k-instruction Jacobian; :class:`pcs_sym.codegen.BuildOptions`) …
FLAGS = ["-O1", "-fPIC", "-shared"]
#: … and of the fixed-step horizon functions (one small hot loop): machine-specific code,
#: so the host's CPU and its instruction-set flags are part of the cache key.
RK_FLAGS = ["-O3", "-march=native", "-fPIC", "-shared"]


# ---------------------------------------------------------------- the compiled loop


@dataclass
class CompiledLoop:
    """The loaded externals of one closed loop (``f``, ``jac``, ``rk``) and build facts."""

    nx: int
    f: ca.Function
    jac: ca.Function
    directory: Path
    cached: bool
    compile_time_s: float
    build_time_s: float
    facts: dict[str, Any] = field(default_factory=dict)

    def jacobian(self, t: float, x: np.ndarray) -> np.ndarray:
        """∂f/∂x at (t, x) (compiled)."""
        return np.asarray(self.jac(t, x, self.f(t, x))[1])


def _loop_sx(loop: Any) -> tuple[ca.Function, ca.Function, ca.Function]:
    """(f(t, x) flat SX, u(t, x) SX, z_dot(t, x) SX) of a closed loop's plant and law."""
    model = loop.model
    t, q, dq, z, x, u, z_dot = loop_symbols(model, loop.controller)
    xdot = ca.vertcat(dq, model.fd(q, dq, u), z_dot)
    opts = {"cse": True}
    f = ca.Function("cl_f", [t, x], [xdot], ["t", "x"], ["xdot"], opts)
    uf = ca.Function("cl_u", [t, x], [u], ["t", "x"], ["u"], opts)
    zf = ca.Function("cl_z", [t, x], [ca.densify(z_dot)], ["t", "x"], ["z_dot"], opts)
    return f, uf, zf


def _law_z(loop: Any) -> ca.Function:
    """ż(t, x) of the law's internal states, SX (small: e.g. q̃ for a PID integral)."""
    t, _, _, _, x, _, z_dot = loop_symbols(loop.model, loop.controller)
    return ca.Function("cl_z", [t, x], [ca.densify(z_dot)], ["t", "x"], ["z_dot"], {"cse": True})


def _library(
    loop: Any, jacobian: str = JACOBIAN, names: tuple[str, ...] | None = None
) -> dict[str, ca.Function]:
    """The model's library Functions (:func:`pcs_sym.codegen.library_functions`: fd, M, C,
    id, ``jac_fd``, …; only ``names`` if given), built once per loop, Jacobian method and
    names (:func:`_pass_memo`)."""
    memo = _pass_memo(loop)
    key = ("library", jacobian, names)
    if key not in memo:
        from .codegen import BuildOptions, library_functions

        options = BuildOptions(jacobian=jacobian, functions=names)
        memo[key] = library_functions(loop.model, options)
    return memo[key]


#: What the closed loop's ``cl_f`` and ``jac_cl_f`` call, and the canonical form's ẇ.
LOOP_FUNCTIONS = ("fd", "jac_fd")
CANONICAL_FUNCTIONS = ("M", "C", "id")


def _law_u(loop: Any, t: Any, x: Any) -> Any:
    """u(t, x) of the law as MX, G(q) and F(q) by kernel calls
    (:class:`~pcs_sym.algorithms.derivatives.TangentPlant`)."""
    from .algorithms.derivatives import TangentPlant

    model, controller = loop.model, loop.controller
    n = model.n
    if controller is None:
        return ca.MX(model.n_u, 1)
    memo = _pass_memo(loop)
    if "plant" not in memo:
        memo["plant"] = TangentPlant(model)
    return controller.expressions(memo["plant"], t, x[:n], x[n : 2 * n], x[2 * n :])[0]


#: The calls a law may make in a compiled loop and keep the cheap Jacobians: F(q) and G(q)
#: of :class:`~pcs_sym.algorithms.derivatives.TangentPlant` (the kernels' dual passes).
CHEAP_LAW_CALLS = ("F_t", "G_t")


def law_fallback(loop: Any) -> str | None:
    """Why the compiled loop's law falls back to flat SX, or None.

    The law is evaluated on :class:`~pcs_sym.algorithms.derivatives.TangentPlant`; any
    model Function it calls besides :data:`CHEAP_LAW_CALLS` (e.g. ``Y_r`` of the adaptive
    law, ``D`` of drag compensation) is the model's flat SX Function, inlined in
    ``jac_cl_f`` (and in ``cl_f`` above :data:`FLAT_MAX_SECTIONS` sections) with CasADi's
    symbolic Jacobian. The reason names them with their SX instruction counts (the run's
    ``loop_fallback``; docs/cli.md).
    """
    memo = _memo(loop)
    if "fallback" not in memo:
        t, x = ca.MX.sym("t"), ca.MX.sym("x", loop.nx)
        probe = ca.Function("law_u", [t, x], [_law_u(loop, t, x)])
        called: dict[str, int] = {}
        for k in range(probe.n_instructions()):
            node = probe.instruction_MX(k)
            if node.is_call():
                fn = node.which_function()
                if fn.name() not in CHEAP_LAW_CALLS:
                    called[fn.name()] = fn.n_instructions()
        memo["fallback"] = (
            None
            if not called
            else "the law calls "
            + ", ".join(f"{k} ({v} SX instructions)" for k, v in sorted(called.items()))
            + f" besides {' and '.join(c[0] for c in CHEAP_LAW_CALLS)}: their flat SX and "
            "its symbolic Jacobian are inlined in the compiled loop"
        )
    return memo["fallback"]


def _loop_kernels(loop: Any, zf: ca.Function) -> ca.Function:
    """``cl_f`` as MX calling the library's kernel ``fd`` (sections > FLAT_MAX_SECTIONS)."""
    model = loop.model
    n = model.n
    fd = _library(loop, names=LOOP_FUNCTIONS)["fd"]
    t, x = ca.MX.sym("t"), ca.MX.sym("x", loop.nx)
    xdot = ca.vertcat(x[n : 2 * n], fd(x[:n], x[n : 2 * n], _law_u(loop, t, x)), zf(t, x))
    return ca.Function("cl_f", [t, x], [xdot], ["t", "x"], ["xdot"])


def _loop_jacobian(loop: Any, zf: ca.Function, jacobian: str) -> ca.Function:
    """``jac_cl_f`` composed from ``jac_fd`` and the law's Jacobian (chain rule).

    The law is evaluated on :class:`~pcs_sym.algorithms.derivatives.TangentPlant` with MX
    symbols, so ∂u/∂x of F(q) and G(q) comes from the kernels' Jacobians (small code), not
    from the flat SX Jacobian of G; ``jacobian`` is the library's method for ``jac_fd``.
    """
    model = loop.model
    n, n_z, n_u = model.n, loop.n_z, model.n_u
    nx = 2 * n + n_z
    jac_fd = _library(loop, jacobian, LOOP_FUNCTIONS)["jac_fd"]
    t, x, out = ca.MX.sym("t"), ca.MX.sym("x", nx), ca.MX.sym("out_xdot", nx)
    u = _law_u(loop, t, x)
    Jq, Jdq, Ju = jac_fd(x[:n], x[n : 2 * n], u, out[n : 2 * n])
    ts, xs = ca.SX.sym("t"), ca.SX.sym("x", nx)
    z_s = zf(ts, xs)
    z_jac = ca.Function("cl_z_jac", [ts, xs], [ca.jacobian(z_s, ts), ca.jacobian(z_s, xs)])
    Zt, Zx = z_jac(t, x)
    top = ca.horzcat(ca.MX(n, n), ca.MX.eye(n), ca.MX(n, n_z))
    mid = ca.horzcat(Jq, Jdq, ca.MX(n, n_z))
    J_t: Any = ca.MX(n, 1)
    if n_u:
        mid = mid + ca.mtimes(Ju, ca.jacobian(u, x))
        J_t = ca.mtimes(Ju, ca.jacobian(u, t))
    J_x = ca.vertcat(top, mid, Zx) if n_z else ca.vertcat(top, mid)
    J_t = ca.vertcat(ca.MX(n, 1), J_t, Zt)
    return ca.Function(
        "jac_cl_f",
        [t, x, out],
        [ca.densify(J_t), ca.densify(J_x)],
        ["t", "x", "out_xdot"],
        ["jac_xdot_t", "jac_xdot_x"],
    )


def rk_step(f: Any, t: Any, x: Any, h: Any, scheme: str) -> Any:
    """x(t + h) by one explicit step of ``scheme`` (:data:`RK_METHODS`) of ẋ = f(t, x)."""
    a, b, c = RK_METHODS[scheme]
    k: list[Any] = []
    for i in range(len(b)):
        xi = x
        for j, aij in enumerate(a[i]):
            if aij != 0.0:
                xi = xi + h * aij * k[j]
        k.append(f(t + c[i] * h, xi))
    return x + h * sum(bi * ki for bi, ki in zip(b, k, strict=True))


def _rk_function(f: ca.Function, scheme: str, S: int, nx: int) -> ca.Function:
    """``rk_<scheme>_<S>(y0, h) → Y``: CHUNK samples of S steps, y = (t, x)."""
    y, h = ca.MX.sym("y", nx + 1), ca.MX.sym("h")
    t, x = y[0], y[1:]
    x_next = rk_step(f, t, x, h, scheme)
    step = ca.Function("rk_step", [y, h], [ca.vertcat(t + h, x_next)])
    sample = step.fold(S)
    ys, hs = ca.MX.sym("y", nx + 1), ca.MX.sym("h")
    one = ca.Function("rk_sample", [ys, hs], [sample(ys, ca.repmat(hs, 1, S))])
    chunk = one.mapaccum(CHUNK)
    y0, H = ca.MX.sym("y0", nx + 1), ca.MX.sym("h", 1, CHUNK)
    return ca.Function(f"rk_{scheme}_{S}", [y0, H], [chunk(y0, H)], ["y0", "h"], ["Y"])


def gauss_tableau(s: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, b, c) of the s-stage Gauss–Legendre method (order 2s; Hairer–Wanner II, IV.5).

    c are the roots of the shifted Legendre polynomial P_s(2τ − 1), b the Gauss weights,
    A_ij = ∫₀^{c_i} ℓ_j(τ) dτ with ℓ_j the Lagrange polynomials on c (collocation).
    """
    if not (isinstance(s, int) and s >= 1):
        raise UsageError(f"stages: expected a positive integer, got {s!r}")
    x, w = np.polynomial.legendre.leggauss(s)
    c, b = 0.5 * (x + 1.0), 0.5 * w
    A = np.empty((s, s))
    for j in range(s):
        others = np.delete(c, j)
        P = np.polynomial.Polynomial
        ell = (P.fromroots(others) if len(others) else P([1.0])) / np.prod(c[j] - others)
        L = ell.integ()
        A[:, j] = L(c) - L(0.0)
    return A, b, c


def canonical_rhs(loop: Any) -> ca.Function:
    """``cl_canon(t, w) → w_dot``: the closed loop in canonical coordinates w = (q, p, z).

    q̇ = M(q)⁻¹ p (numeric LDLᵀ in the generated code) and, from p = M q̇, M q̈ = B u −
    id(q, q̇, 0) and the Lagrangian property Ṁ = C + Cᵀ (C the skew form C̄, docs/math.md),

        ṗ = M q̈ + Ṁ q̇ = B u − id(q, q̇, 0) + (C + Cᵀ) q̇,

    i.e. B u + Cᵀ q̇ − N 𝒢 − K q − (V + D) q̇ + F with every generalized force of ``id``.
    M, C and id are the model's library functions (MX calling per-section SX kernels,
    :func:`pcs_sym.codegen.library_functions`); the law u(t, x), ż(t, x) is SX. On a
    closed chain ṗ = M q̈ + (C + Cᵀ) q̇ with q̈ the library's Baumgarte fd, which carries
    the constraint force −M⁻¹Aᵀλ (docs/constraints.md).
    """
    memo, key = _pass_memo(loop), "canon"
    if key in memo:
        return memo[key]
    model = loop.model
    n, n_z = model.n, loop.n_z
    closed = bool(model.n_lambda)
    lib = _library(loop, names=CANONICAL_FUNCTIONS + (("fd",) if closed else ()))
    t, q, dq, z, x, u, z_dot = loop_symbols(model, loop.controller)
    Bu = ca.mtimes(model.B(q), u) if model.n_u else ca.SX.zeros(n)
    u = ca.densify(u) if model.n_u else ca.SX(0, 1)
    law = ca.Function("cl_canon_law", [t, x], [Bu, u, ca.densify(z_dot)], {"cse": True})
    tm, w = ca.MX.sym("t"), ca.MX.sym("w", 2 * n + n_z)
    qm, pm, zm = w[:n], w[n : 2 * n], w[2 * n :]
    M = lib["M"](qm)
    v = ca.solve(M, pm, "ldl")
    Bu_m, u_m, zd = law(tm, ca.vertcat(qm, v, zm))
    C = lib["C"](qm, v)
    if closed:  # ṗ = M q̈ + Ṁ q̇ with q̈ the Baumgarte fd (its KKT rows: −Aᵀλ in ṗ)
        p_dot = ca.mtimes(M, lib["fd"](qm, v, u_m)) + ca.mtimes(C + C.T, v)
    else:
        p_dot = Bu_m - lib["id"](qm, v, ca.MX.zeros(n)) + ca.mtimes(C + C.T, v)
    g = ca.Function("cl_canon", [tm, w], [ca.vertcat(v, p_dot, zd)], ["t", "w"], ["w_dot"])
    memo[key] = g
    return g


def canonical_jacobian(loop: Any) -> ca.Function:
    """``cl_canon_jac(t, w) → J̃``: the Newton matrix's approximation of ∂ẇ/∂w.

    By the chain rule through x = (q, q̇, z): ∂q̇/∂q|_p = −M⁻¹ P(q̇), ∂q̇/∂p = M⁻¹ with
    P(c) = ∂(M(q) c)/∂q, and, from ṗ = M q̈ + Ṁ q̇ (Ṁ = C + Cᵀ),

        ∂ṗ/∂q ≈ P(q̈) + M ∂q̈/∂q,   ∂ṗ/∂q̇ = M ∂q̈/∂q̇ + Ṁ + P(q̇),   ∂ṗ/∂z = M ∂q̈/∂z,

    dropping only ∂(Ṁ q̇)/∂q (second derivatives of M, quadratic in q̇). ∂(q̈, ż)/∂x is
    ``jac_cl_f`` (composed from ``jac_fd`` and the law's Jacobian, as for ``bdf``), P by
    central differences of the library's M. Used only as the iteration matrix of the
    simplified Newton method: the converged stages do not depend on it.
    """
    memo, key = _pass_memo(loop), "canon_jac"
    if key in memo:
        return memo[key]
    model = loop.model
    n, n_z = model.n, loop.n_z
    nx = 2 * n + n_z
    jac_x = _loop_jacobian(loop, _law_z(loop), JACOBIAN)
    g = canonical_rhs(loop)
    lib = _library(loop, names=CANONICAL_FUNCTIONS)
    t, w = ca.MX.sym("t"), ca.MX.sym("w", nx)
    q, p, z = w[:n], w[n : 2 * n], w[2 * n :]
    M = lib["M"](q)
    # P(c) by central differences of M (2n calls of its kernels; AD of them would be ~10 MB
    # of C on the paper's arm): [M(q + ε e_k) − M(q − ε e_k)] c / 2ε, error O(ε²) + round-off
    eps = 1e-6
    E = eps * ca.MX.eye(n)
    M_map = lib["M"].map(n)
    dM = (M_map(ca.repmat(q, 1, n) + E) - M_map(ca.repmat(q, 1, n) - E)) / (2 * eps)

    def P_fn(q_: Any, c_: Any) -> Any:  # column k: ∂M/∂q_k c
        return ca.mtimes(dM, ca.kron(ca.MX.eye(n), c_))

    M_inv = ca.solve(M, ca.MX.eye(n), "ldl")
    v = ca.mtimes(M_inv, p)
    x = ca.vertcat(q, v, z)
    C = lib["C"](q, v)
    w_dot = g(t, w)
    a = ca.mtimes(M_inv, w_dot[n : 2 * n] - ca.mtimes(C + C.T, v))  # q̈ without the flat fd
    J = jac_x(t, x, ca.vertcat(v, a, w_dot[2 * n :]))[1]  # ∂ẋ/∂x
    a_x, z_x = J[n : 2 * n, :], J[2 * n :, :]
    P_v = P_fn(q, v)
    dp_dx = ca.mtimes(M, a_x) + ca.horzcat(P_fn(q, a), C + C.T + P_v, ca.MX(n, n_z))
    dw_dx = ca.vertcat(ca.horzcat(ca.MX(n, n), ca.MX.eye(n), ca.MX(n, n_z)), dp_dx, z_x)
    dx_dw = ca.vertcat(
        ca.horzcat(ca.MX.eye(n), ca.MX(n, n), ca.MX(n, n_z)),
        ca.horzcat(-ca.mtimes(M_inv, P_v), M_inv, ca.MX(n, n_z)),
        ca.horzcat(ca.MX(n_z, 2 * n), ca.MX.eye(n_z)),
    )
    out = ca.Function("cl_canon_jac", [t, w], [ca.mtimes(dw_dx, dx_dw)])
    memo[key] = out
    return out


def _gauss_function(g: ca.Function, jac: ca.Function, s: int, nx: int) -> ca.Function:
    """``gauss<s>(y0, h) → Y``: CHUNK Gauss steps of sizes h (1 × CHUNK), y = (t, w, r).

    Each step solves the collocation equations K_i = g(t + c_i h, w + h Σ_j a_ij K_j) for
    the stage slopes K by :data:`NEWTON_ITER` simplified Newton iterations from
    K_i = g(t, w), with the iteration matrix I − h A ⊗ J̃ (J̃ = ``jac`` at the step's start,
    inverted once per step); r carries the largest relative residual ‖r(K)‖∞ / (1 + ‖K‖∞)
    met so far, so a step whose iteration did not converge is seen by the caller.
    """
    A, b, c = gauss_tableau(s)
    K, w, th = ca.MX.sym("K", nx * s), ca.MX.sym("w", nx), ca.MX.sym("th", 2)
    t, h = th[0], th[1]
    Ks = [K[i * nx : (i + 1) * nx] for i in range(s)]
    res = []
    for i in range(s):
        w_i = w + h * sum(float(A[i, j]) * Ks[j] for j in range(s))
        res.append(Ks[i] - g(t + float(c[i]) * h, w_i))
    r = ca.Function("gauss_res", [K, w, th], [ca.vertcat(*res)])
    N_inv = ca.MX.sym("N_inv", nx * s, nx * s)
    it = ca.Function("gauss_iteration", [K, w, th, N_inv], [K - ca.mtimes(N_inv, r(K, w, th))])
    y, hs = ca.MX.sym("y", nx + 2), ca.MX.sym("h")
    t0, w0, r0 = y[0], y[1 : nx + 1], y[nx + 1]
    th0 = ca.vertcat(t0, hs)
    N = ca.MX.eye(nx * s) - hs * ca.kron(ca.DM(A), jac(t0, w0))
    Ni = ca.solve(N, ca.MX.eye(nx * s), "qr")
    Kf = ca.repmat(g(t0, w0), s, 1)
    for _ in range(NEWTON_ITER):
        Kf = it(Kf, w0, th0, Ni)
    w1 = w0 + hs * sum(float(b[i]) * Kf[i * nx : (i + 1) * nx] for i in range(s))
    rel = ca.norm_inf(r(Kf, w0, th0)) / (1 + ca.norm_inf(Kf))
    step = ca.Function("gauss_step", [y, hs], [ca.vertcat(t0 + hs, w1, ca.fmax(r0, rel))])
    chunk = step.mapaccum(CHUNK)
    y0, H = ca.MX.sym("y0", nx + 2), ca.MX.sym("h", 1, CHUNK)
    return ca.Function(f"gauss{s}", [y0, H], [chunk(y0, H)], ["y0", "h"], ["Y"])


def _memo(loop: Any) -> dict[Any, Any]:
    memo = getattr(loop, "_compiled_memo", None)
    if memo is None:
        memo = {}
        with contextlib.suppress(AttributeError):
            object.__setattr__(loop, "_compiled_memo", memo)
    return memo


def _pass_memo(loop: Any) -> dict[Any, Any]:
    """The loop's memo, or, while kernels are being linked, the memo of that build only:
    its graphs call the build's compiled kernels (or stand-ins), the others inline them
    (:func:`~pcs_sym.algorithms.linkage.generation`)."""
    g = generation()
    return _memo(loop) if g == 0 else _memo(loop).setdefault(("linking", g), {})


def _symbolic(loop: Any) -> tuple[ca.Function, ca.Function, ca.Function]:
    memo = _memo(loop)
    if "sx" not in memo:
        memo["sx"] = _loop_sx(loop)
    return memo["sx"]


def _cache_root(cache: Path | str | None) -> Path:
    return Path(cache) if cache is not None else cache_root()


def _rebuilt(loop: Any) -> str | None:
    """Why the entries this run's compiles met were rebuilt (taken from the loop), or None."""
    reasons = _memo(loop).pop("rebuilt", [])
    return "; ".join(reasons) if reasons else None


def _linked(
    loop: Any, cache: Path | str | None, make: Callable[[], dict[str, ca.Function]]
) -> tuple[dict[str, ca.Function], KernelLibrary | None]:
    """``make()``, over compiled kernels (:mod:`pcs_sym.kernel_library`, some maybe still
    compiling: :func:`_compiled` waits for them) above :data:`FLAT_MAX_SECTIONS` sections;
    with the library to link against (or None)."""
    # a closed chain's jac_fd is CasADi's AD through the KKT solve, which externals without
    # derivatives (the linked kernels) do not allow: one library, kernels inlined
    if loop.model.model.sections <= FLAT_MAX_SECTIONS or loop.model.n_lambda:
        return make(), None
    kernels = KernelLibrary(_cache_root(cache) / "kernels")
    try:
        return kernels.build(make), kernels
    except BaseException:
        kernels.close()
        raise
    finally:  # graphs memoized for that build only (they call its stand-ins)
        memo = _memo(loop)
        for key in [k for k in memo if isinstance(k, tuple) and k[0] == "linking"]:
            del memo[key]


@dataclass(frozen=True)
class Deferred:
    """Functions to compile known by a key before they are built: ``names`` (the externals
    to load), ``payload`` (what the C is generated from, JSON: the entry's key) and
    ``make()`` (the Functions, called only when the entry is built)."""

    names: tuple[str, ...]
    payload: Any
    make: Callable[[], dict[str, ca.Function]]


@functools.cache
def _generator() -> str:
    """SHA-256 of :func:`pcs_sym.codegen.generate`'s source (its CodeGenerator options)."""
    import inspect

    from .codegen import generate

    return hashlib.sha256(inspect.getsource(generate).encode()).hexdigest()


@functools.cache
def _sources() -> str:
    """The digest of the package's sources (:func:`pcs_sym.codegen._source_digest`), once
    per process."""
    from .codegen import _source_digest

    return _source_digest()


def _serialized(functions: dict[str, ca.Function]) -> dict[str, Any] | None:
    """The key payload of ``functions`` from their serializations (the generated C is a
    function of them, of CasADi's version and of the generator: the C need not be
    generated to find the entry), or None if one cannot be serialized."""
    try:
        digests = {
            k: hashlib.sha256(f.serialize().encode()).hexdigest() for k, f in functions.items()
        }
    except RuntimeError:
        return None
    return {"serialized": digests, "generator": _generator()}


def _compiled(
    functions: dict[str, ca.Function] | Deferred,
    cache: Path | str | None,
    flags: list[str] | None = None,
    kernels: KernelLibrary | None = None,
    rebuilt: list[str] | None = None,
) -> tuple[dict[str, ca.Function], Path, bool, float]:
    """Externals of ``functions`` from the content-addressed cache (compiled if absent),
    linked against ``kernels`` (the compiled kernels their calls were resolved to): the
    skeleton is compiled while the kernels still compiling finish, then linked. Why an
    unsound entry (the skeleton's, a kernel's) was rebuilt is appended to ``rebuilt``."""
    try:
        return _compile_skeleton(
            functions, cache, FLAGS if flags is None else flags, kernels, rebuilt
        )
    finally:
        if kernels is not None:
            kernels.close()


def _compile_skeleton(
    functions: dict[str, ca.Function] | Deferred,
    cache: Path | str | None,
    flags: list[str],
    kernels: KernelLibrary | None,
    rebuilt: list[str] | None,
) -> tuple[dict[str, ca.Function], Path, bool, float]:
    from .codegen import compile_library, generate

    root = _cache_root(cache) / "loops"
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CodegenError(f"cache: cannot create {root} ({exc.strerror})") from None
    name = "pcs_loop"
    reasons: list[str] = []
    if isinstance(functions, Deferred):
        names, payload, make = functions.names, functions.payload, functions.make
    else:
        built = functions
        names, make = tuple(built), lambda: built
        payload = None if kernels is not None else _serialized(built)
    with tempfile.TemporaryDirectory(prefix=".loop-", dir=root) as tmp:
        source = None
        if payload is None:  # keyed by the generated C (it calls kernels, or no serialization)
            source = generate(make(), Path(tmp), name)
            payload = hashlib.sha256(source.read_bytes()).hexdigest()
        entry = Entry.at("loop", entry_key("loop", payload, flags), cache)
        library = entry.library
        with entry.lock():
            meta, why = entry.check()
            cached, seconds = meta is not None, 0.0
            if meta is None:
                if why is not None:
                    announce(entry, why)
                    reasons.append(why)
                entry.invalidate()
                if source is None:
                    source = generate(make(), Path(tmp), name)
                for suffix in (".c", ".h"):
                    os.replace(Path(tmp) / f"{name}{suffix}", entry.directory / f"{name}{suffix}")
                if kernels is None:
                    seconds = compile_library(entry.directory / f"{name}.c", library, flags)
                else:  # compiled while the kernels finish, linked once they are there
                    start = time.perf_counter()
                    obj = Path(tmp) / f"{name}.o"
                    compile_library(entry.directory / f"{name}.c", obj, _object_flags(flags))
                    kernels.wait()
                    link = kernels.link_args(entry.directory)
                    compile_library(obj, library, ["-shared"], link=link)
                    seconds = time.perf_counter() - start
                entry.record(
                    functions=list(names),
                    flags=flags,
                    kernels=sorted(kernels.used) if kernels is not None else [],
                    compile_time_s=seconds,
                )
    if kernels is not None:
        kernels.wait()  # a cached skeleton: its kernels (if any was rebuilt) must be there
        reasons += [f"kernel {k[:24]}: {why}" for k, why in kernels.rebuilt.items()]
    if rebuilt is not None:
        rebuilt.extend(reasons)
    ext = {k: load_external(k, library.resolve()) for k in names}
    return ext, entry.directory, cached, seconds


def _object_flags(flags: list[str]) -> list[str]:
    """``flags`` of a shared library as those of its object file."""
    return [*(f for f in flags if f != "-shared"), "-c"]


def compile_loop(loop: Any, *, cache: Path | str | None = None) -> CompiledLoop:
    """Generate, compile (or load from the cache) ``cl_f`` and ``jac_cl_f`` of a closed loop.

    Parameters
    ----------
    loop : pcs_sym.simulate.ClosedLoop
        Its model and controller (the law must build from SX symbols).
    cache : path, optional
        Cache root (default :func:`pcs_sym.cache.cache_root`); entries in ``loops/``.

    Returns
    -------
    CompiledLoop
    """
    memo = _memo(loop)
    if ("base", str(cache)) in memo:
        return memo[("base", str(cache))]
    start = time.perf_counter()
    # a closed chain's jac_fd is CasADi's AD through the KKT solve, which the linked kernels
    # (externals without derivatives) do not allow: its cl_f is flat at every size
    flat = loop.model.model.sections <= FLAT_MAX_SECTIONS or bool(loop.model.n_lambda)
    functions: dict[str, ca.Function] | Deferred
    if flat:
        f, _, zf = _symbolic(loop)
        functions, kernels = _deferred_loop(loop, f, zf), None
    else:
        zf = _law_z(loop)
        functions, kernels = _linked(
            loop,
            cache,
            lambda: {
                "cl_f": _loop_kernels(loop, zf),
                "jac_cl_f": _loop_jacobian(loop, zf, JACOBIAN),
            },
        )
        f = functions["cl_f"]
    ext, directory, cached, seconds = _compiled(
        functions, cache, kernels=kernels, rebuilt=memo.setdefault("rebuilt", [])
    )
    out = CompiledLoop(
        nx=loop.nx,
        f=ext["cl_f"],
        jac=ext["jac_cl_f"],
        directory=directory,
        cached=cached,
        compile_time_s=seconds,
        build_time_s=time.perf_counter() - start - seconds,
        facts={
            "instructions_f": f.n_instructions(),
            "structure": "flat" if flat else "kernels",
            **(kernels.facts() if kernels is not None else {}),
        },
    )
    memo[("base", str(cache))] = out
    _remember(loop, cache, directory)
    return out


def _deferred_loop(loop: Any, f: ca.Function, zf: ca.Function) -> Deferred:
    """The flat ``cl_f`` and ``jac_cl_f`` keyed before ``jac_cl_f`` is built: by ``cl_f``'s
    serialization (the plant and the law, every number) and the digest of the package's
    sources (the code that composes ``jac_cl_f`` from them, :data:`JACOBIAN`)."""

    def make() -> dict[str, ca.Function]:
        return {"cl_f": f, "jac_cl_f": _loop_jacobian(loop, zf, JACOBIAN)}

    payload: Any = None
    with contextlib.suppress(RuntimeError):
        payload = {
            "cl_f": hashlib.sha256(f.serialize().encode()).hexdigest(),
            "jac_cl_f": JACOBIAN,
            "source": _sources(),
            "generator": _generator(),
        }
    if payload is None:
        built = make()
        return Deferred(tuple(built), _serialized(built), lambda: built)
    return Deferred(("cl_f", "jac_cl_f"), payload, make)


def _index_path(loop: Any, cache: Path | str | None, suffix: str = "") -> Path | None:
    """Where the cache index names the compiled-loop entry of ``loop`` (keyed by the digest
    of its serialized symbolic ``f``, the flags, CasADi's version and the package's sources,
    as the entry's key: known without generating any C), or None when ``f`` cannot be
    serialized (memoized on the loop)."""
    memo = _memo(loop)
    if "index_key" not in memo:
        try:
            text = "\n".join(
                [
                    loop.f.serialize(),
                    " ".join(FLAGS),
                    str(getattr(ca, "__version__", "")),
                    _sources(),
                ]
            )
            memo["index_key"] = hashlib.sha256(text.encode()).hexdigest()
        except RuntimeError:
            memo["index_key"] = None
    key = memo["index_key"]
    if key is None:
        return None
    return _cache_root(cache) / "loops" / ".index" / f"{key[:32]}{suffix}.json"


def _remember(loop: Any, cache: Path | str | None, directory: Path, suffix: str = "") -> None:
    """Record in the index that ``loop``'s compiled entry (``suffix``: of which function,
    "" the loop's) is ``directory`` (best effort)."""
    path = _index_path(loop, cache, suffix)
    if path is None:
        return
    from .atomic import write_json

    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        write_json(path, {"directory": directory.name})


def loop_cached(loop: Any, *, cache: Path | str | None = None) -> bool:
    """Whether :func:`compile_loop` would load ``loop`` without compiling: already loaded in
    this process, or the index names an entry with its ``meta.json`` (the full check of
    :meth:`pcs_sym.cache.Entry.check` still runs when it is loaded)."""
    memo = _memo(loop)
    if ("base", str(cache)) in memo:
        return True
    return _indexed(loop, cache, "")


def _indexed(loop: Any, cache: Path | str | None, suffix: str) -> bool:
    """Whether the index names an entry of ``loop`` (``suffix``: which function) with its
    ``meta.json`` (memoized once found: within this process the entry stays)."""
    memo = _memo(loop)
    if ("indexed", suffix, str(cache)) in memo:
        return True
    path = _index_path(loop, cache, suffix)
    if path is None or not path.exists():
        return False
    try:
        import json

        name = json.loads(path.read_text())["directory"]
    except (OSError, ValueError, KeyError, TypeError):
        return False
    found = (_cache_root(cache) / "loops" / str(name) / "meta.json").exists()
    if found:  # within this process the entry stays (a removed one is rebuilt when loaded)
        memo[("indexed", suffix, str(cache))] = True
    return found


def compile_rk(
    loop: Any, scheme: str, S: int, *, cache: Path | str | None = None
) -> tuple[ca.Function, bool, float]:
    """(``rk_<scheme>_<S>`` external, cached, compile seconds) of a closed loop."""
    memo = _memo(loop)
    key = ("rk", scheme, S, str(cache))
    if key not in memo:
        f = _symbolic(loop)[0]
        name = f"rk_{scheme}_{S}"
        functions = {name: _rk_function(f, scheme, S, loop.nx)}
        ext, _, cached, seconds = _compiled(
            functions, cache, RK_FLAGS, rebuilt=memo.setdefault("rebuilt", [])
        )
        memo[key] = (ext[name], cached, seconds)
    return memo[key]


def compile_embedded(
    loop: Any, *, cache: Path | str | None = None
) -> tuple[ca.Function, ca.Function, bool, float]:
    """(``dopri5_<ATTEMPTS>`` external, ``cl_f`` (the loop's ẋ, from the same library),
    cached, compile seconds) of a closed loop (:mod:`pcs_sym.embedded_rk`; flat SX ``cl_f``
    inlined, compiled with :data:`RK_FLAGS`; every tolerance and horizon)."""
    from .embedded_rk import ATTEMPTS, chunk_function

    memo = _memo(loop)
    key = ("dopri5", str(cache))
    if key not in memo:
        f = _symbolic(loop)[0]
        name = f"dopri5_{ATTEMPTS}"
        functions = {name: chunk_function(f, loop.nx), "cl_f": f}
        ext, directory, cached, seconds = _compiled(
            functions, cache, RK_FLAGS, rebuilt=memo.setdefault("rebuilt", [])
        )
        memo[key] = (ext[name], ext["cl_f"], cached, seconds)
        _remember(loop, cache, directory, ".dopri5")
    return memo[key]


def embedded_cached(loop: Any, *, cache: Path | str | None = None, method: str = "dopri5") -> bool:
    """Whether :func:`compile_embedded` (``method`` "dopri5") or :func:`compile_rosenbrock`
    ("ros4") would load without compiling (as :func:`loop_cached`)."""
    return (method, str(cache)) in _memo(loop) or _indexed(loop, cache, f".{method}")


#: Compiler flags of ``ros4``'s library: -O2, its flat SX Jacobian being large (68,624
#: instructions on the 4-section planar bench rod, 23 s of gcc -O2 alone on a loaded core).
ROS_FLAGS = ["-O2", "-march=native", "-fPIC", "-shared"]


def compile_rosenbrock(
    loop: Any, *, cache: Path | str | None = None
) -> tuple[ca.Function, ca.Function, bool, float]:
    """(``ros4_<ATTEMPTS>`` external, ``cl_f``, cached, compile seconds) of a closed loop
    (:mod:`pcs_sym.rosenbrock`: the flat SX ``cl_f`` and its flat SX Jacobian inlined, one
    library for every tolerance and horizon)."""
    from .rosenbrock import ATTEMPTS, chunk_function, jacobian_function

    memo = _memo(loop)
    key = ("ros4", str(cache))
    if key not in memo:
        f = _symbolic(loop)[0]
        name = f"ros4_{ATTEMPTS}"
        jac = jacobian_function(f, loop.nx)
        functions = {name: chunk_function(f, jac, loop.nx, loop.model.n), "cl_f": f}
        functions["ros4_jac"] = jac  # also auto's spectrum (choose_auto): flat, compiled
        ext, directory, cached, seconds = _compiled(
            functions, cache, ROS_FLAGS, rebuilt=memo.setdefault("rebuilt", [])
        )
        memo[key] = (ext[name], ext["cl_f"], cached, seconds)
        memo[("ros4_jac", str(cache))] = ext["ros4_jac"]
        _remember(loop, cache, directory, ".ros4")
    return memo[key]


def compile_gauss(
    loop: Any, s: int, *, cache: Path | str | None = None
) -> tuple[ca.Function, bool, float]:
    """(``gauss<s>`` external, cached, compile seconds) of a closed loop (any step size)."""
    memo = _memo(loop)
    key = ("gauss", s, str(cache))
    if key not in memo:
        name = f"gauss{s}"
        functions, kernels = _linked(
            loop,
            cache,
            lambda: {
                name: _gauss_function(canonical_rhs(loop), canonical_jacobian(loop), s, loop.nx)
            },
        )
        ext, _, cached, seconds = _compiled(
            functions, cache, kernels=kernels, rebuilt=memo.setdefault("rebuilt", [])
        )
        memo[key] = (ext[name], cached, seconds)
    return memo[key]


# ---------------------------------------------------------------- spectrum


@functools.lru_cache(maxsize=4096)
def _rk4_radius(theta: float) -> float:
    """Distance from 0 to the boundary of RK4's stability region along angle θ (memoized:
    ``auto``'s decision is part of a run's wall time)."""

    def R(rho: Any) -> Any:
        z = rho * np.exp(1j * theta)
        return np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)

    grid = np.linspace(1e-3, 4.0, 4000)
    vals = R(grid)
    out = np.nonzero(vals > 1 + 1e-12)[0]
    if not len(out):
        return float(grid[-1])
    lo, hi = (grid[out[0] - 1] if out[0] else 0.0), grid[out[0]]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if R(mid) <= 1 + 1e-12 else (lo, mid)
    return float(lo)


def stability_limit(eigenvalues: np.ndarray) -> dict[str, Any]:
    """The largest RK4 step keeping every hλ in |R(hλ)| ≤ 1 (the 3/8 rule has the same R).

    Eigenvalues in the right half plane (modes the linearized plant itself amplifies) are
    taken on the imaginary axis: no step size damps them. Returns the limit (s, ``inf``
    without nonzero eigenvalues), the eigenvalue that sets it and |λ|max.
    """
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    lam = lam[np.abs(lam) > 1e-12]
    if not len(lam):
        return {"dt_limit_s": float("inf"), "abs_lambda_max": 0.0, "lambda_limiting": None}
    # the boundary's radius over θ ∈ [π/2, π] lies between 2.61 and 2.97 (< 2 × its least):
    # an eigenvalue below half of |λ|max cannot set the limit
    lam = lam[np.abs(lam) >= 0.5 * np.max(np.abs(lam))]
    theta = np.clip(np.abs(np.angle(lam)), np.pi / 2, np.pi)
    radii = {}
    h = np.empty(len(lam))
    for i, th in enumerate(theta):
        key = round(float(th), 9)
        if key not in radii:
            radii[key] = _rk4_radius(key)
        h[i] = radii[key] / abs(lam[i])
    i = int(np.argmin(h))
    return {
        "dt_limit_s": float(h[i]),
        "abs_lambda_max": float(np.max(np.abs(lam))),
        "lambda_limiting": [float(lam[i].real), float(lam[i].imag)],
    }


def choose_method(eigenvalues: np.ndarray, T: float) -> tuple[str, str]:
    """("adams" or "bdf", why) from the spectrum of the linearization (see module doc)."""
    from .method_cost import spectrum_facts

    spectrum = spectrum_facts(eigenvalues, T)
    mag, zeta = spectrum["rho"], spectrum["zeta"]
    if mag == 0:
        return "adams", "the linearization has no nonzero eigenvalue: non-stiff, CVODES Adams"
    facts = f"|λ|max = {mag:.4g} rad/s, its damping ratio ζ = {zeta:.3g}, |λ|max·T = {mag * T:.3g}"
    if zeta > STIFF_DAMPING and mag * T > STIFF_PRODUCT:
        return "bdf", (
            f"{facts}: a damped fast mode (ζ > {STIFF_DAMPING:g}, |λ|·T > {STIFF_PRODUCT:g}) "
            "is stiff; implicit CVODES BDF with the compiled Jacobian"
        )
    return "adams", (
        f"{facts}: no damped fast mode (ζ ≤ {STIFF_DAMPING:g} or |λ|·T ≤ {STIFF_PRODUCT:g}); "
        "explicit CVODES Adams (functional iteration, compiled RHS)"
    )


# ---------------------------------------------------------------- runs


def _fixed_steps(t_grid: np.ndarray, target: float) -> tuple[int, float, np.ndarray, int]:
    """(S steps per sample, h, the step size of each sample interval, samples).

    S = ⌈dt_out / target⌉, h = dt_out / S; a shorter last interval (T not a multiple of
    dt_out) gets its own step, last / S.
    """
    dt_out = float(t_grid[1] - t_grid[0]) if len(t_grid) > 1 else float(t_grid[-1])
    S = max(1, int(np.ceil(dt_out / target - 1e-9)))
    h = dt_out / S
    n_samples = len(t_grid) - 1
    per_sample = np.full(n_samples, h)
    last = t_grid[-1] - t_grid[-2] if n_samples else 0.0
    if n_samples and abs(last - dt_out) > 1e-12:
        per_sample[n_samples - 1] = last / S
    return S, h, per_sample, n_samples


class _ColumnSteps:
    """The step size of every C-call column, made a chunk at a time (memory independent of
    the step count): column i lies in sample interval i // stride; past the last sample the
    width is 0 (the state stays where it is), padding to whole chunks of CHUNK."""

    def __init__(self, per_sample: np.ndarray, stride: int) -> None:
        self.per_sample, self.stride = per_sample, int(stride)
        columns = len(per_sample) * self.stride
        self.length = int(np.ceil(columns / CHUNK)) * CHUNK

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, window: slice) -> np.ndarray:
        i = np.arange(*window.indices(self.length))
        k = i // self.stride
        inside = k < len(self.per_sample)
        return np.where(inside, self.per_sample[np.minimum(k, len(self.per_sample) - 1)], 0.0)


def step_cost(method: str, instructions: int) -> float:
    """Estimated seconds per step of ``method`` on a right-hand side of ``instructions``
    (4 evaluations per RK step, 1 + s (NEWTON_ITER + 1) per Gauss step)."""
    calls = len(RK_METHODS[method][1]) if method in RK_METHODS else 1
    if method in GAUSS_METHODS:
        calls = 1 + GAUSS_METHODS[method] * (NEWTON_ITER + 1)
    return calls * instructions * SECONDS_PER_INSTRUCTION


def check_step_budget(
    T: float, h: float, method: str, max_steps: float | None, cost: float | None = None
) -> int:
    """The number of fixed steps T / h, or :class:`UsageError` above ``max_steps``.

    ``cost`` (s per step, :func:`step_cost`) turns the count into an estimated wall time.
    ``None`` lifts the budget: memory stays bounded either way (outputs are sampled).
    """
    steps = int(np.ceil(T / h - 1e-9))
    if max_steps is not None and steps > max_steps:
        eta = f" (estimated {steps * cost:.3g} s)" if cost else ""
        raise UsageError(
            f"--dt: {method} over {T:g} s at a step of {h:.3g} s is {steps:.3g} steps{eta}, "
            f"above the budget of {max_steps:.0e} fixed steps; use a larger --dt, an adaptive "
            "method (bdf, BDF), or pass --force to run it anyway"
        )
    return steps


def _drive(
    fn: ca.Function,
    y: np.ndarray,
    H: Any,
    t_grid: np.ndarray,
    nw: int,
    check: Any = None,
    stride: int = 1,
    bar: Any = None,
) -> tuple[np.ndarray, np.ndarray, bool, str]:
    """The states of the horizon, CHUNK columns per call of ``fn`` (y = (t, w, …)).

    Column j of the calls is the state after step j + 1 of ``H``; every ``stride``-th is an
    output sample (t_grid[k] after k · stride steps). Stops at the first column that is
    non-finite, beyond DIVERGENCE, or that ``check(Yc)`` flags; the last state reached
    (finite) is then kept with its time even between samples. Returns (t, W, success,
    message). ``bar`` (a tqdm bar in simulated seconds) follows the chunks.
    """
    n_cols = (len(t_grid) - 1) * stride
    t_out, X = [float(t_grid[0])], [y[1 : nw + 1].copy()]
    for c in range(0, len(H), CHUNK):
        Y = np.asarray(fn(y, H[c : c + CHUNK].reshape(1, -1)))
        m = max(0, min(CHUNK, n_cols - c))
        Xc = Y[1 : nw + 1, :m].T
        bad = ~np.all(np.isfinite(Xc), axis=1) | (np.max(np.abs(Xc), axis=1) > DIVERGENCE)
        why = np.where(bad, f"state diverged (|x| > {DIVERGENCE:g})", "")
        if check is not None:
            flag, reason = check(Y[:, :m])
            why = np.where(~bad & flag, reason, why)
            bad = bad | flag
        stop = int(np.argmax(bad)) if np.any(bad) else m
        for j in range(stop):
            if (c + j + 1) % stride == 0:
                t_out.append(float(t_grid[(c + j + 1) // stride]))
                X.append(Xc[j])
        if stop < m:
            k = stop
            last = k if np.all(np.isfinite(Xc[k])) else k - 1
            if last >= 0 and (c + last + 1) % stride != 0:
                t_out.append(float(Y[0, last]))
                X.append(Xc[last])
            t_k = float(Y[0, k]) if np.isfinite(Y[0, k]) else float(t_grid[-1])
            return np.asarray(t_out), np.asarray(X), False, f"{why[k]} by t = {t_k:.6g} s"
        y = Y[:, m - 1] if m else y
        if bar is not None and m:
            bar.update(float(Y[0, m - 1]) - bar.n)
    return np.asarray(t_out), np.asarray(X), True, "reached the final time"


def run_rk(
    loop: Any,
    t_grid: np.ndarray,
    x0: np.ndarray,
    scheme: str,
    dt: float | None,
    max_steps: float | None = MAX_FIXED_STEPS,
    bar: Any = None,
) -> tuple[np.ndarray, np.ndarray, int, int, bool, str, dict[str, Any]]:
    """Fixed-step ``scheme`` over the uniform grid, whole chunks per C call.

    Returns (t, X, rhs evaluations, steps, success, message, extras). A ``dt`` above the
    stability limit of the linearization at x0 (with obstacles: also with every contact
    point pressed in, :func:`contact_aware_jacobian`) raises :class:`UsageError` with the
    estimate, and so do more than ``max_steps`` steps (:func:`check_step_budget`).
    """
    t_build = time.perf_counter()
    base = compile_loop(loop)
    A0 = base.jacobian(0.0, x0)
    est = stability_limit(np.linalg.eigvals(A0))
    contact = ""
    if loop.model.has_state_force:  # the smaller of the limits without and with contact
        pressed = stability_limit(np.linalg.eigvals(contact_aware_jacobian(loop, A0, x0)))
        est["dt_limit_contact_s"] = pressed["dt_limit_s"]
        if pressed["dt_limit_s"] < est["dt_limit_s"]:
            est, contact = (
                {**pressed, "dt_limit_contact_s": pressed["dt_limit_s"]},
                (" with every contact point pressed in"),
            )
    limit = est["dt_limit_s"]
    if dt is not None:
        _check_dt(dt)
        if dt > limit:
            raise UsageError(
                f"dt: {dt:g} s is above {scheme}'s stability limit {limit:.4g} s estimated from "
                f"the linearization at x0{contact} (|λ|max = {est['abs_lambda_max']:.4g} "
                f"rad/s); use dt ≤ {limit:.4g} or an implicit method (gauss, bdf)"
            )
    S, h, per_sample, _ = _fixed_steps(t_grid, dt if dt is not None else SAFETY * limit)
    cost = step_cost(scheme, loop.model.fd.n_instructions())
    check_step_budget(float(t_grid[-1] - t_grid[0]), h, scheme, max_steps, cost)
    # at most MAX_STEPS_PER_COLUMN steps inside one column of the C call: a finer step makes
    # more columns per output sample (stride), never a longer unrolled fold
    stride = int(np.ceil(S / MAX_STEPS_PER_COLUMN))
    S_column = int(np.ceil(S / stride))
    per_sample *= S / (S_column * stride)
    h *= S / (S_column * stride)
    S = S_column * stride
    rk, cached, seconds = compile_rk(loop, scheme, S_column)
    build_s = time.perf_counter() - t_build
    columns = _ColumnSteps(per_sample, stride)
    y0 = np.concatenate([[0.0], x0])
    t_out, X_arr, ok, msg = _drive(rk, y0, columns, t_grid, loop.nx, stride=stride, bar=bar)
    steps = (len(X_arr) - 1) * S
    extras = {
        "dt": h,
        "steps_per_sample": S,
        "stability": est,
        "compile_time_s": seconds,
        "build_s": build_s,
        "cached": cached,
        "rebuilt": _rebuilt(loop),
        "loop_fallback": law_fallback(loop),
    }
    return t_out, X_arr, 4 * steps, steps, ok, msg, extras


def _check_dt(dt: float) -> None:
    if not (np.isfinite(dt) and dt > 0):
        raise UsageError(f"dt: expected a positive step (s), got {dt}")


def run_gauss(
    loop: Any,
    t_grid: np.ndarray,
    x0: np.ndarray,
    dt: float | None,
    stages: int = 2,
    max_steps: float | None = MAX_FIXED_STEPS,
    bar: Any = None,
) -> tuple[np.ndarray, np.ndarray, int, int, bool, str, dict[str, Any]]:
    """Gauss–Legendre collocation (s stages, order 2s) in w = (q, p = M q̇, z), in C.

    Symplectic for the conservative rod (no damping, no control) and A-stable: no step is
    refused. The default step is RK4's (min(0.9 × its stability limit at x0, dt_out)), so the
    two are compared at the same h; any ``dt`` may be given. A step whose Newton iteration
    leaves a relative residual above :data:`NEWTON_TOL` ends the run (success False).
    Returns (t, X, rhs evaluations (1 + s (NEWTON_ITER + 1) per step), steps, success,
    message, extras).
    """
    t_build = time.perf_counter()
    n = loop.model.n
    extras: dict[str, Any] = {"stages": stages, "order": 2 * stages}
    if dt is not None:
        _check_dt(dt)
        target = dt
    else:
        # the spectrum from the composed Jacobian, evaluated once (no compile needed)
        jac = _loop_jacobian(loop, _law_z(loop), JACOBIAN)
        J0 = np.asarray(jac(0.0, x0, np.zeros(loop.nx))[1])
        est = stability_limit(np.linalg.eigvals(J0))
        extras["rk4_dt_limit_s"] = est["dt_limit_s"]
        target = SAFETY * est["dt_limit_s"]
    S, h, _, n_samples = _fixed_steps(t_grid, target)
    cost = step_cost("gauss", loop.model.fd.n_instructions())
    check_step_budget(float(t_grid[-1] - t_grid[0]), h, "gauss", max_steps, cost)
    # one step per column (the library does not depend on S): S equal steps per sample
    H = _ColumnSteps(np.diff(t_grid) / S, S)
    fn, cached, seconds = compile_gauss(loop, stages)
    M0 = np.asarray(loop.model.M(x0[:n]))
    w0 = np.concatenate([x0[:n], M0 @ x0[n : 2 * n], x0[2 * n :]])
    build_s = time.perf_counter() - t_build
    worst = [0.0]

    def check(Yc: np.ndarray) -> tuple[np.ndarray, str]:
        r = Yc[-1]
        if len(r):
            worst[0] = max(worst[0], float(np.nanmax(r)))
        return ~(r <= NEWTON_TOL), f"Newton did not converge (residual > {NEWTON_TOL:g})"

    y0 = np.concatenate([[0.0], w0, [0.0]])
    t_out, W_arr, ok, msg = _drive(fn, y0, H, t_grid, loop.nx, check, stride=S, bar=bar)
    X_arr = W_arr.copy()
    if len(W_arr):
        M_all = np.asarray(loop.model.M.map(len(W_arr))(W_arr[:, :n].T))
        M_all = M_all.reshape(n, len(W_arr), n).transpose(1, 0, 2)
        X_arr[:, n : 2 * n] = np.linalg.solve(M_all, W_arr[:, n : 2 * n, None])[..., 0]
    steps = int(round(float(t_out[-1] - t_grid[0]) / h)) if len(t_out) else 0
    extras.update(
        dt=h,
        steps_per_sample=S,
        newton_residual=worst[0],
        compile_time_s=seconds,
        build_s=build_s,
        cached=cached,
        rebuilt=_rebuilt(loop),
        loop_fallback=law_fallback(loop),
    )
    n_rhs = (1 + stages * (NEWTON_ITER + 1)) * steps
    return t_out, X_arr, n_rhs, steps, ok, msg, extras


def run_embedded(
    loop: Any,
    t_grid: np.ndarray,
    x0: np.ndarray,
    rtol: float,
    atol: float,
    method: str = "dopri5",
) -> tuple[np.ndarray, np.ndarray, int, int, bool, str, dict[str, Any]]:
    """Dormand–Prince 5(4) (``method`` "dopri5", :mod:`pcs_sym.embedded_rk`) or Shampine's
    Rosenbrock 4(3) ("ros4", :mod:`pcs_sym.rosenbrock`) with error control over the grid:
    :data:`~pcs_sym.embedded_rk.ATTEMPTS` step attempts per C call, samples from the pair's
    continuous output; at most ``MAX_ADAPTIVE_STEPS`` attempts (as CVODES's steps)."""
    from .embedded_rk import DOPRI5, integrate
    from .rosenbrock import ROS4
    from .sundials import MAX_ADAPTIVE_STEPS

    if method not in EMBEDDED_METHODS:
        raise UsageError(f"method: expected one of {', '.join(EMBEDDED_METHODS)}, got {method!r}")
    t_build = time.perf_counter()
    build = compile_rosenbrock if method == "ros4" else compile_embedded
    fn, f, cached, seconds = build(loop)
    extras: dict[str, Any] = {
        "compile_time_s": seconds,
        "build_s": time.perf_counter() - t_build,
        "cached": cached,
        "rebuilt": _rebuilt(loop),
        "loop_fallback": law_fallback(loop),
    }
    t_out, X, n_rhs, n_steps, ok, msg, facts = integrate(
        fn,
        f,
        t_grid,
        np.asarray(x0, dtype=float),
        rtol,
        atol,
        divergence=DIVERGENCE,
        max_attempts=MAX_ADAPTIVE_STEPS,
        pair=ROS4 if method == "ros4" else DOPRI5,
    )
    extras.update(facts)
    return t_out, X, n_rhs, n_steps, ok, msg, extras


def run_cvodes(
    loop: Any, t_grid: np.ndarray, x0: np.ndarray, method: str, rtol: float, atol: float
) -> tuple[np.ndarray, np.ndarray, int, int, bool, str, dict[str, Any]]:
    """CVODES over the grid with the compiled RHS (and, for BDF, the compiled Jacobian)."""
    t_build = time.perf_counter()
    cl = compile_loop(loop)
    t, x = ca.MX.sym("t"), ca.MX.sym("x", loop.nx)
    ode = ca.if_else(ca.mmax(ca.fabs(x)) > DIVERGENCE, ca.MX.zeros(loop.nx), cl.f(t, x))
    opts: dict[str, Any] = {"abstol": atol, "reltol": rtol, "max_num_steps": 1000000}
    if method == "adams":
        opts.update(linear_multistep_method="adams", nonlinear_solver_iteration="functional")
    integ = ca.integrator("sim", "cvodes", {"t": t, "x": x, "ode": ode}, 0.0, t_grid[1:], opts)
    extras = {
        "compile_time_s": cl.compile_time_s,
        "build_s": time.perf_counter() - t_build,
        "cached": cl.cached,
        "rebuilt": _rebuilt(loop),
        "loop_fallback": law_fallback(loop),
    }
    try:
        res = integ(x0=x0)
    except RuntimeError:
        # located as in pcs_sym.simulate: one output interval at a time (CVODES BDF on the
        # same compiled RHS), so the samples up to the failure and the last state are kept
        shim = _Shim(cl.f, cl, loop.nx)
        t_out, X, n_rhs, n_steps, _, msg = run_casadi(shim, t_grid, x0, "cvodes", rtol, atol)
        return t_out, X, n_rhs, n_steps, False, f"{method}: {msg}", extras
    X = np.hstack([x0.reshape(-1, 1), np.asarray(res["xf"])]).T
    stats = integ.stats()
    n_rhs, n_steps = int(stats.get("nfevals", 0)), int(stats.get("nsteps", 0))
    bad = ~np.all(np.isfinite(X), axis=1) | (np.max(np.abs(X), axis=1) > DIVERGENCE)
    if np.any(bad):
        k = int(np.argmax(bad))
        msg = f"state diverged (|x| > {DIVERGENCE:g}) by t = {t_grid[k]:.6g} s"
        return t_grid[: k + 1], X[: k + 1], n_rhs, n_steps, False, msg, extras
    if not bool(stats.get("success", True)):
        return t_grid, X, n_rhs, n_steps, False, f"cvodes ({method}) failed", extras
    return t_grid, X, n_rhs, n_steps, True, "reached the final time", extras


# ---------------------------------------------------------------- IDAS on the implicit form


def _dae_functions(loop: Any) -> dict[str, ca.Function]:
    """``dae_f(t, x, a) → r`` and its Jacobian ``jac_dae_f`` (CasADi's naming) for IDAS.

    The semi-explicit DAE of the closed loop in its implicit form, x = (q, q̇, z), the
    algebraic variable a = q̈:

        q̇' = a,   z' = ż(t, x),   0 = id(q, q̇, a) − B(q) u(t, x),

    r = (q̇, a, ż, id − B u). ``id`` and ``jac_id`` (∂τ/∂q, ∂τ/∂q̇ and ∂τ/∂q̈ = M, one
    forward sweep through the section kernels) are the model's library functions
    (:func:`pcs_sym.codegen.library_functions`, jacobian "sweep"); the law's B(q) u(t, x)
    is differentiated through :class:`~pcs_sym.algorithms.derivatives.TangentPlant` (as for
    ``jac_cl_f``), ż(t, x) symbolically, joined by the chain rule.

    On a closed chain a = (q̈, λ) (the kept rows) and the Baumgarte KKT rows join the
    residual (index 1: ∂/∂a is [[M, Aᵀ], [A, 0]], regular; docs/constraints.md):

        0 = id(q, q̇, q̈) − B u + Aᵀ λ,   0 = A q̈ − γ,   γ = −Ȧ q̇ − 2α Φ̇ − β² Φ,

    the rows and their derivatives by CasADi's AD of the model's SX constraint terms.
    """
    model = loop.model
    n, n_z = model.n, loop.n_z
    m = len(model.constraint_terms.keep) if model.n_lambda else 0
    nx = 2 * n + n_z
    lib = _library(loop, "sweep", ("id", "jac_id"))
    t, x, alg = ca.MX.sym("t"), ca.MX.sym("x", nx), ca.MX.sym("a", n + m)
    a, lam = alg[:n], alg[n:]
    out = ca.MX.sym("out_r", nx + n + m)
    q, dq = x[:n], x[n : 2 * n]
    Bu_m = ca.mtimes(model.B(q), _law_u(loop, t, x)) if model.n_u else ca.MX(n, 1)
    Bu_t, Bu_x = ca.jacobian(Bu_m, t), ca.jacobian(Bu_m, x)
    ts, xs = ca.SX.sym("t"), ca.SX.sym("x", nx)
    z_s = _law_z(loop)(ts, xs)
    z_law = ca.Function("dae_z", [ts, xs], [z_s, ca.jacobian(z_s, ts), ca.jacobian(z_s, xs)])
    zd, Z_t, Z_x = z_law(t, x)
    tau_q, tau_dq, M = lib["jac_id"](q, dq, a, out[nx : nx + n])
    tau_x = ca.horzcat(tau_q, tau_dq, ca.MX(n, n_z))
    tau = lib["id"](q, dq, a) - Bu_m
    rows_x, rows_a, rows = ca.MX(m, nx), ca.MX(m, n + m), ca.MX(m, 1)
    if m:
        kkt = _kkt_rows(model)(q, dq, a, lam)
        tau = tau + kkt[0]
        rows = kkt[1]
        tau_x = tau_x + ca.horzcat(kkt[2], ca.MX(n, n + n_z))
        rows_x = ca.horzcat(kkt[3], kkt[4], ca.MX(m, n_z))
        rows_a = ca.horzcat(kkt[5], ca.MX(m, m))
    r = ca.vertcat(dq, a, zd, tau, rows)
    f = ca.Function("dae_f", [t, x, alg], [r], ["t", "x", "a"], ["r"])
    J_x = ca.vertcat(
        ca.horzcat(ca.MX(n, n), ca.MX.eye(n), ca.MX(n, n_z)),
        ca.MX(n, nx),
        Z_x,
        tau_x - Bu_x,
        rows_x,
    )
    A_T = rows_a[:, :n].T
    J_a = ca.vertcat(
        ca.MX(n, n + m),
        ca.horzcat(ca.MX.eye(n), ca.MX(n, m)),
        ca.MX(n_z, n + m),
        ca.horzcat(M, A_T),
        rows_a,
    )
    J_t = ca.vertcat(ca.MX(2 * n, 1), Z_t, -Bu_t, ca.MX(m, 1))
    jac = ca.Function(
        "jac_dae_f",
        [t, x, alg, out],
        [ca.densify(J_t), ca.densify(J_x), ca.densify(J_a)],
        ["t", "x", "a", "out_r"],
        ["jac_r_t", "jac_r_x", "jac_r_a"],
    )
    return {"dae_f": f, "jac_dae_f": jac}


def _kkt_rows(model: Any) -> ca.Function:
    """(Aᵀλ, A q̈ − γ, ∂(Aᵀλ)/∂q, ∂(A q̈ − γ)/∂q, ∂(A q̈ − γ)/∂q̇, A) of a closed chain's kept
    rows at (q, q̇, q̈, λ): SX of the model's constraint terms (small, kinematic)."""
    terms = model.constraint_terms
    q, dq = model.q, model.dq
    ddq, lam = ca.SX.sym("ddq", model.n), ca.SX.sym("lam", len(terms.keep))
    force = ca.mtimes(terms.A.T, lam)
    rows = ca.mtimes(terms.A, ddq) - terms.gamma()
    outs = [force, rows, ca.jacobian(force, q), ca.jacobian(rows, q), ca.jacobian(rows, dq)]
    return ca.Function("kkt_rows", [q, dq, ddq, lam], [*outs, terms.A], {"cse": True})


def compile_dae(loop: Any, *, cache: Path | str | None = None) -> tuple[ca.Function, bool, float]:
    """(``dae_f`` external with its compiled Jacobian, cached, compile seconds)."""
    memo = _memo(loop)
    key = ("dae", str(cache))
    if key not in memo:
        functions, kernels = _linked(loop, cache, lambda: _dae_functions(loop))
        ext, _, cached, seconds = _compiled(
            functions, cache, kernels=kernels, rebuilt=memo.setdefault("rebuilt", [])
        )
        memo[key] = (ext["dae_f"], cached, seconds)
    return memo[key]


def run_idas(
    loop: Any, t_grid: np.ndarray, x0: np.ndarray, rtol: float, atol: float
) -> tuple[np.ndarray, np.ndarray, int, int, bool, str, dict[str, Any]]:
    """IDAS over the grid on the compiled residual and Jacobian (:func:`_dae_functions`).

    The algebraic variable starts consistent, a0 = fd(q0, q̇0, u(0, x0)) (on a closed chain
    with the KKT solve's λ of the kept rows appended), and IDAS's own
    ``calc_ic`` refines it. After a failure the run is repeated one output interval at a
    time, so the samples up to the failure are returned.
    """
    t_build = time.perf_counter()
    n, nx = loop.model.n, loop.nx
    f, cached, seconds = compile_dae(loop)
    a0 = np.asarray(loop.f(0.0, x0)).ravel()[n : 2 * n]
    if loop.model.n_lambda:  # λ of the KKT solve at x0 (consistent)
        from .constrained_dae import consistent_multipliers

        u0 = np.asarray(loop.u(0.0, x0)).ravel()
        a0 = np.concatenate([a0, consistent_multipliers(loop.model, x0[:n], x0[n : 2 * n], u0)])
    extras = {
        "compile_time_s": seconds,
        "build_s": time.perf_counter() - t_build,
        "cached": cached,
        "rebuilt": _rebuilt(loop),
        "loop_fallback": law_fallback(loop),
    }
    # the error test on (q, q̇, z) only, as for the ODE methods (a = q̈ is index 1)
    opts: dict[str, Any] = {
        "abstol": atol,
        "reltol": rtol,
        "max_num_steps": 1000000,
        "suppress_algebraic": True,
    }

    def dae(s: Any, scale: Any, t0: Any) -> dict[str, Any]:
        x, a = ca.MX.sym("x", nx), ca.MX.sym("a", len(a0))
        r = f(t0 + scale * s, x, a)
        frozen = ca.mmax(ca.fabs(x)) > DIVERGENCE  # beyond it: ẋ = 0, a = 0
        ode = ca.if_else(frozen, ca.MX.zeros(nx), scale * r[:nx])
        alg = ca.if_else(frozen, a, r[nx:])
        return {"x": x, "z": a, "ode": ode, "alg": alg}

    t = ca.MX.sym("t")
    integ = ca.integrator("sim", "idas", {"t": t, **dae(t, 1.0, 0.0)}, 0.0, t_grid[1:], opts)
    try:
        res = integ(x0=x0, z0=a0)
        X = np.hstack([x0.reshape(-1, 1), np.asarray(res["xf"])]).T
        stats = integ.stats()
        n_rhs, n_steps = int(stats.get("nfevals", 0)), int(stats.get("nsteps", 0))
        ok = bool(stats.get("success", True))
        msg = "reached the final time" if ok else "idas failed"
    except RuntimeError as exc:
        text = str(exc).strip()
        first = f"idas failed: {text.splitlines()[-1] if text else 'integrator error'}"
        # one output interval at a time (s ∈ [0, 1] ↦ t0 + h s, p = (t0, h))
        s, p = ca.MX.sym("s"), ca.MX.sym("p", 2)
        step = ca.integrator(
            "sim_step", "idas", {"t": s, "p": p, **dae(s, p[1], p[0])}, 0.0, [1.0], opts
        )
        Xs, a_k, n_rhs, n_steps = [x0.copy()], a0, 0, 0
        for k in range(len(t_grid) - 1):
            try:
                out = step(x0=Xs[-1], z0=a_k, p=[t_grid[k], t_grid[k + 1] - t_grid[k]])
            except RuntimeError:
                break
            st = step.stats()
            n_rhs, n_steps = n_rhs + int(st.get("nfevals", 0)), n_steps + int(st.get("nsteps", 0))
            Xs.append(np.asarray(out["xf"]).ravel())
            a_k = np.asarray(out["zf"]).ravel()
            if not np.all(np.isfinite(Xs[-1])) or np.max(np.abs(Xs[-1])) > DIVERGENCE:
                break
        X, ok, msg = np.asarray(Xs), False, f"{first} (last state reached at t = "
        msg += f"{t_grid[len(X) - 1]:.6g} s)"
    bad = ~np.all(np.isfinite(X), axis=1) | (np.max(np.abs(X), axis=1) > DIVERGENCE)
    if np.any(bad):
        k = int(np.argmax(bad))
        keep = k + 1 if np.all(np.isfinite(X[k])) else k
        msg = f"state diverged (|x| > {DIVERGENCE:g}) by t = {t_grid[k]:.6g} s"
        return t_grid[:keep], X[:keep], n_rhs, n_steps, False, msg, extras
    return t_grid[: len(X)], X, n_rhs, n_steps, ok, msg, extras


@dataclass
class _Shim:
    """The part of a ClosedLoop that :func:`pcs_sym.sundials.run_casadi` reads."""

    f: ca.Function
    compiled: Any
    nx: int


def linearization_eigenvalues(loop: Any, x0: np.ndarray) -> np.ndarray:
    """Eigenvalues of ∂f/∂x at (0, x0), from the compiled Jacobian."""
    return np.linalg.eigvals(compile_loop(loop).jacobian(0.0, x0))


def jacobian_vm(loop: Any, x0: np.ndarray) -> np.ndarray:
    """∂f/∂x at (0, x0) by central differences of the loop's ``f`` in CasADi's
    VM: 2 nx evaluations in one mapped call, relative steps 1e-6, nothing compiled (truncation
    error O(h²), round-off about 1e-10 of ‖f‖ per entry: ample for a cost estimate)."""
    nx = loop.nx
    x0 = np.asarray(x0, dtype=float).ravel()
    h = 1e-6 * np.maximum(1.0, np.abs(x0))
    X = np.hstack([x0[:, None] + np.diag(h), x0[:, None] - np.diag(h)])
    memo = _memo(loop)
    if "f_map" not in memo:
        memo["f_map"] = loop.f.map(2 * nx)
    F = np.asarray(memo["f_map"](np.zeros((1, 2 * nx)), X))
    return (F[:, :nx] - F[:, nx:]) / (2 * h)


def choose_auto(loop: Any, x0: np.ndarray, T: float, rtol: float) -> tuple[Any, str, list[Any]]:
    """``auto``'s choice for ``loop`` from x0 (:func:`pcs_sym.method_cost.choose_by_cost`):
    the VM spectrum (:func:`jacobian_vm`, with obstacles also with every contact point pressed
    in for RK4's limit), the horizon, ``rtol``, and whether the compiled loop is cached
    (:func:`loop_cached`; a loop already loaded in this process gives its compiled Jacobian
    instead of the VM's differences, ros4's flat library first) or dopri5's library
    (:func:`embedded_cached`). Returns
    (the chosen
    :class:`~pcs_sym.method_cost.MethodCost`, the reason, every estimate)."""
    from .method_cost import choose_by_cost, modal_amplitudes

    model = loop.model
    memo = _memo(loop)
    loaded = memo.get(("base", "None"))  # compiled and loaded in this process
    ros4 = memo.get(("ros4", "None"))
    if ros4 is not None:  # ros4's flat library: its cl_f and Jacobian (the fastest calls)
        from .buffered_call import BufferedCall

        if "ros4_calls" not in memo:
            memo["ros4_calls"] = (BufferedCall(ros4[1]), BufferedCall(memo[("ros4_jac", "None")]))
        f_call, jac_call = memo["ros4_calls"]
        t0, x = np.zeros(1), np.asarray(x0, dtype=float)
        xdot0 = f_call(t0, x)[0].ravel().copy()
        A = jac_call(t0, x)[1].copy()
    else:
        A = loaded.jacobian(0.0, x0) if loaded is not None else jacobian_vm(loop, x0)
        xdot0 = np.asarray((loaded.f if loaded is not None else loop.f)(0.0, x0)).ravel()
    lam = np.linalg.eigvals(A)
    limit = stability_limit(lam)["dt_limit_s"]
    if model.has_state_force:  # RK4's limit also with every contact point pressed in
        pressed = np.linalg.eigvals(contact_aware_jacobian(loop, A, x0))
        limit = min(limit, stability_limit(pressed)["dt_limit_s"])
    from .sundials import MAX_ADAPTIVE_STEPS

    return choose_by_cost(
        lam,
        T,
        rtol,
        int(model.fd.n_instructions()),
        loop_cached=loop_cached(loop),
        rk_limit_s=limit,
        max_fixed_steps=MAX_FIXED_STEPS,
        embedded_cached=embedded_cached(loop),
        max_adaptive_steps=MAX_ADAPTIVE_STEPS,
        rosenbrock_cached=embedded_cached(loop, method="ros4"),
        modal=modal_amplitudes(A, x0, xdot0, model.n),
    )


def contact_stiffness_bound(model: Any, q: np.ndarray) -> np.ndarray | None:
    """K̄_c = Σ_k (Σ_o k_o,k) w_k J_kᵀ J_k at q (n × n), None without obstacles or limits;
    the rigid bodies' contact points add Σ_j (Σ_o k_o,j) J_jᵀ J_j.

    J_k = ∂p_k/∂q at the contact points X_k: the stiffness the penalty contacts of docs/math.md
    eq. (23) add when every contact point is pressed into every obstacle (the penalty's
    slope is at most k_o,k w_k at point k, and n nᵀ ≤ I), an upper bound of ∂Q_c/∂q without
    the damping term; plus each joint limit's k on its coordinate (its penalty's slope).
    """
    mdl = model.model
    limits = np.zeros((model.n, model.n))
    for jt in mdl.joints:
        if jt.limit is not None:
            i = mdl.basis.slices[jt.section].start
            limits[i, i] = jt.limit.stiffness
    if not mdl.obstacles:
        return limits if model.has_limits else None
    from .algorithms.kinematics import rod_poses

    qs = ca.SX.sym("q", model.n)
    poses = rod_poses(mdl, qs, mdl.contact_where)
    # each point's penalty slope: Σ_o k_o,k (N/m², per unit length) times its contact length w_k
    slope = np.asarray(mdl.contact_stiffness, dtype=float).sum(axis=0) * np.asarray(mdl.contact_w)
    Kc = sum(
        float(k) * ca.mtimes(J.T, J)  # base frame: JᵀJ as in the world
        for k, J in zip(slope, [ca.jacobian(g[0:3, 3], qs) for g in poses], strict=True)
    )
    # the rigid bodies' contact points (k in N/m already), at their centres or corners
    from .frames import frame_pose_world

    for j, (body, point, _) in enumerate(mdl.contact_body_points):
        g = frame_pose_world(mdl, qs, body)
        J = ca.jacobian(g[0:3, 3] + ca.mtimes(g[0:3, 0:3], ca.DM(point)), qs)
        Kc = Kc + float(np.asarray(mdl.contact_body_stiffness)[:, j].sum()) * ca.mtimes(J.T, J)
    return np.asarray(ca.Function("contact_JtJ", [qs], [Kc])(q)) + limits


def contact_aware_jacobian(loop: Any, A: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """∂f/∂x with −M⁻¹ K̄_c added to ∂q̈/∂q (:func:`contact_stiffness_bound`): the spectrum a
    fixed step must resolve once the rod touches an obstacle (the compiled Jacobian has no
    contact terms, and at x0 the rod may touch nothing)."""
    n = loop.model.n
    Kc = contact_stiffness_bound(loop.model, x0[:n])
    if Kc is None:
        return A
    A = np.array(A, dtype=float)
    A[n : 2 * n, :n] -= np.linalg.solve(np.asarray(loop.model.M(x0[:n])), Kc)
    return A
