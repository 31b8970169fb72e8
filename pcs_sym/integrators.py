"""Compiled closed loops and integrators: fixed-step RK4 / 3/8-rule in C, CVODES in C.

The closed loop ẋ = f(t, x), x = (q, q̇, z), plant ``fd`` with the controller's law
inlined (:func:`pcs_sym.simulate.closed_loop`), is generated as C with its Jacobian and
compiled once per loop (content-addressed cache under ``$PCS_SYM_CACHE/loops``: the key is
the SHA-256 of the generated C file and the compiler flags, built under the cache's file
lock, loaded only if the library's digest matches the one recorded at build time):

- ``cl_f(t, x) → xdot``: the flat SX closed loop (plant and law in one C function) up to
  :data:`FLAT_MAX_SECTIONS` sections, above it MX calling the library's kernels;
- ``jac_cl_f(t, x, out_xdot) → (∂f/∂t, ∂f/∂x)``: CasADi's Jacobian convention, composed
  from the model's ``jac_fd`` (``∂fd/∂(q, q̇) = −M⁻¹ ∂τ/∂(q, q̇)``, ``∂fd/∂u = M⁻¹B``, by
  the dual passes of :mod:`pcs_sym.algorithms.dual`) and the law's Jacobian by the chain
  rule ``∂q̈/∂x = ∂fd/∂x + ∂fd/∂u ∂u/∂x``, the law's G(q) and F(q) differentiated by the
  same passes (:class:`~pcs_sym.algorithms.derivatives.TangentPlant`) — never the flat
  symbolic Jacobian of the loop;
- ``rk_<scheme>_<S>(y0, h) → Y``: ``K`` output samples of ``S`` explicit Runge–Kutta steps
  each (``fold`` inside ``mapaccum``), so a whole horizon is ⌈samples / K⌉ C calls.

Fixed steps are refused above the stability limit estimated from the linearization
A = ∂f/∂x at x0: for each eigenvalue λ the step h must keep hλ inside the method's region
|R(z)| ≤ 1, R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 (every 4-stage fourth-order method has
this R, so RK4 and the 3/8 rule share the limit: 2.785/|λ| on the negative real axis,
2√2/|λ| on the imaginary one).

``method="auto"`` chooses from the same spectrum: when the fastest mode is damped
(damping ratio ζ = −Re λ / |λ| above :data:`STIFF_DAMPING`) and fast against the horizon
(|λ|max T above :data:`STIFF_PRODUCT`), an explicit method would be held at the stability
limit for the whole run while an implicit one steps over the decayed mode: CVODES BDF with
Newton iteration and the compiled Jacobian. Otherwise (undamped or lightly damped rods:
eigenvalues near the imaginary axis) CVODES Adams with functional iteration, which needs
no Jacobian at all.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from .atomic import file_lock, write_json
from .control.loop import loop_symbols
from .errors import CodegenError, UsageError
from .sundials import DIVERGENCE, run_casadi

__all__ = [
    "RK_METHODS",
    "CVODES_METHODS",
    "COMPILED_METHODS",
    "STIFF_DAMPING",
    "STIFF_PRODUCT",
    "CompiledLoop",
    "compile_loop",
    "compile_rk",
    "linearization_eigenvalues",
    "stability_limit",
    "choose_method",
    "run_rk",
    "run_cvodes",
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
COMPILED_METHODS = (*RK_METHODS, *CVODES_METHODS, "auto")
#: ``auto`` treats the fastest mode as stiff above this damping ratio …
STIFF_DAMPING = 0.1
#: … and when it is this fast against the horizon (|λ|max T).
STIFF_PRODUCT = 100.0
#: Output samples per generated RK call.
CHUNK = 100
#: Fraction of the stability limit used when no dt is given.
SAFETY = 0.9
#: How ``jac_fd`` inside ``jac_cl_f`` is computed (:class:`pcs_sym.codegen.BuildOptions`).
JACOBIAN = "sweep"
#: Up to this many sections ``cl_f`` is one flat SX expression (the fastest calls); above,
#: it calls the library's kernels (the flat fd and its C file grow as N²: 0.56 M
#: instructions at N = 16).
FLAT_MAX_SECTIONS = 4
#: Compiler flags of ``cl_f`` + ``jac_cl_f``: -O1, as the library (gcc -O2 is superlinear
#: on the kernels' 65k-instruction Jacobian; :class:`pcs_sym.codegen.BuildOptions`) …
FLAGS = ["-O1", "-fPIC", "-shared"]
#: … and of the fixed-step horizon functions (one small hot loop): machine-specific code,
#: so the host's CPU model is part of the cache key.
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


def _law_u(loop: Any, t: Any, x: Any) -> Any:
    """u(t, x) of the law as MX, G(q) and F(q) by kernel calls
    (:class:`~pcs_sym.algorithms.derivatives.TangentPlant`)."""
    from .algorithms.derivatives import TangentPlant

    model, controller = loop.model, loop.controller
    n = model.n
    if controller is None:
        return ca.MX(model.n_u, 1)
    return controller.expressions(TangentPlant(model), t, x[:n], x[n : 2 * n], x[2 * n :])[0]


def _loop_kernels(loop: Any, zf: ca.Function) -> ca.Function:
    """``cl_f`` as MX calling the library's kernel ``fd`` (sections > FLAT_MAX_SECTIONS)."""
    from .codegen import BuildOptions, library_functions

    model = loop.model
    n = model.n
    fd = library_functions(model, BuildOptions(functions=("fd",)))["fd"]
    t, x = ca.MX.sym("t"), ca.MX.sym("x", loop.nx)
    xdot = ca.vertcat(x[n : 2 * n], fd(x[:n], x[n : 2 * n], _law_u(loop, t, x)), zf(t, x))
    return ca.Function("cl_f", [t, x], [xdot], ["t", "x"], ["xdot"])


def _loop_jacobian(loop: Any, zf: ca.Function, jacobian: str) -> ca.Function:
    """``jac_cl_f`` composed from ``jac_fd`` and the law's Jacobian (chain rule).

    The law is evaluated on :class:`~pcs_sym.algorithms.derivatives.TangentPlant` with MX
    symbols, so ∂u/∂x of F(q) and G(q) comes from the kernels' Jacobians (small code), not
    from the flat SX Jacobian of G; ``jacobian`` is the library's method for ``jac_fd``.
    """
    from .codegen import BuildOptions, library_functions

    model = loop.model
    n, n_z, n_u = model.n, loop.n_z, model.n_u
    nx = 2 * n + n_z
    opts = BuildOptions(functions=("jac_fd",), jacobian=jacobian)
    jac_fd = library_functions(model, opts)["jac_fd"]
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


def _rk_function(f: ca.Function, scheme: str, S: int, nx: int) -> ca.Function:
    """``rk_<scheme>_<S>(y0, h) → Y``: CHUNK samples of S steps, y = (t, x)."""
    a, b, c = RK_METHODS[scheme]
    y, h = ca.MX.sym("y", nx + 1), ca.MX.sym("h")
    t, x = y[0], y[1:]
    k: list[Any] = []
    for i in range(len(b)):
        xi = x
        for j, aij in enumerate(a[i]):
            if aij != 0.0:
                xi = xi + h * aij * k[j]
        k.append(f(t + c[i] * h, xi))
    x_next = x + h * sum(bi * ki for bi, ki in zip(b, k, strict=True))
    step = ca.Function("rk_step", [y, h], [ca.vertcat(t + h, x_next)])
    sample = step.fold(S)
    ys, hs = ca.MX.sym("y", nx + 1), ca.MX.sym("h")
    one = ca.Function("rk_sample", [ys, hs], [sample(ys, ca.repmat(hs, 1, S))])
    chunk = one.mapaccum(CHUNK)
    y0, H = ca.MX.sym("y0", nx + 1), ca.MX.sym("h", 1, CHUNK)
    return ca.Function(f"rk_{scheme}_{S}", [y0, H], [chunk(y0, H)], ["y0", "h"], ["Y"])


def _memo(loop: Any) -> dict[Any, Any]:
    memo = getattr(loop, "_compiled_memo", None)
    if memo is None:
        memo = {}
        with contextlib.suppress(AttributeError):
            object.__setattr__(loop, "_compiled_memo", memo)
    return memo


def _symbolic(loop: Any) -> tuple[ca.Function, ca.Function, ca.Function]:
    memo = _memo(loop)
    if "sx" not in memo:
        memo["sx"] = _loop_sx(loop)
    return memo["sx"]


def _compiled(
    functions: dict[str, ca.Function], cache: Path | str | None, flags: list[str] | None = None
) -> tuple[dict[str, ca.Function], Path, bool, float]:
    """Externals of ``functions`` from the content-addressed cache (compiled if absent)."""
    from .codegen import cache_root, compile_library, generate

    flags = FLAGS if flags is None else flags
    root = (Path(cache) if cache is not None else cache_root()) / "loops"
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CodegenError(f"cache: cannot create {root} ({exc.strerror})") from None
    name = "pcs_loop"
    with tempfile.TemporaryDirectory(prefix=".loop-", dir=root) as tmp:
        source = generate(functions, Path(tmp), name)
        h = hashlib.sha256(source.read_bytes())
        h.update(" ".join(flags).encode() + str(getattr(ca, "__version__", "")).encode())
        h.update(_host().encode())
        key = h.hexdigest()
        directory = root / key[:24]
        directory.mkdir(parents=True, exist_ok=True)
        library = directory / f"{name}.so"
        with file_lock(directory / ".lock"):
            meta = _sound_entry(directory, library, key)
            cached, seconds = meta is not None, 0.0
            if meta is None:
                for suffix in (".c", ".h"):
                    os.replace(Path(tmp) / f"{name}{suffix}", directory / f"{name}{suffix}")
                seconds = compile_library(directory / f"{name}.c", library, flags)
                meta = {
                    "key": key,
                    "functions": list(functions),
                    "flags": flags,
                    "compile_time_s": seconds,
                    "library_bytes": library.stat().st_size,
                    "library_sha256": _sha256(library),
                }
                write_json(directory / "meta.json", meta, indent=1)  # last: validates it
    try:
        ext = {k: ca.external(k, str(library.resolve())) for k in functions}
    except RuntimeError as exc:
        raise CodegenError(f"load {library}: {str(exc).strip().splitlines()[-1]}") from None
    return ext, directory, cached, seconds


def compile_loop(loop: Any, *, cache: Path | str | None = None) -> CompiledLoop:
    """Generate, compile (or load from the cache) ``cl_f`` and ``jac_cl_f`` of a closed loop.

    Parameters
    ----------
    loop : pcs_sym.simulate.ClosedLoop
        Its model and controller (the law must build from SX symbols).
    cache : path, optional
        Cache root (default :func:`pcs_sym.codegen.cache_root`); entries in ``loops/``.

    Returns
    -------
    CompiledLoop
    """
    memo = _memo(loop)
    if ("base", str(cache)) in memo:
        return memo[("base", str(cache))]
    start = time.perf_counter()
    flat = loop.model.model.sections <= FLAT_MAX_SECTIONS
    f, _, zf = _symbolic(loop) if flat else (None, None, _law_z(loop))
    if f is None:
        f = _loop_kernels(loop, zf)
    functions = {"cl_f": f, "jac_cl_f": _loop_jacobian(loop, zf, JACOBIAN)}
    ext, directory, cached, seconds = _compiled(functions, cache)
    out = CompiledLoop(
        nx=loop.nx,
        f=ext["cl_f"],
        jac=ext["jac_cl_f"],
        directory=directory,
        cached=cached,
        compile_time_s=seconds,
        build_time_s=time.perf_counter() - start - seconds,
        facts={"instructions_f": f.n_instructions(), "structure": "flat" if flat else "kernels"},
    )
    memo[("base", str(cache))] = out
    return out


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
        ext, _, cached, seconds = _compiled(functions, cache, RK_FLAGS)
        memo[key] = (ext[name], cached, seconds)
    return memo[key]


def _host() -> str:
    """Machine and CPU model (``-march=native`` code runs only where it was built)."""
    import platform

    cpu = ""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    return f"{platform.machine()} {cpu or platform.processor()}"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _sound_entry(directory: Path, library: Path, key: str) -> dict[str, Any] | None:
    """meta.json of a complete entry whose library matches its recorded digest, else None."""
    import json

    try:
        meta = json.loads((directory / "meta.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(meta, dict) or meta.get("key") != key or not library.exists():
        return None
    if library.stat().st_size != meta.get("library_bytes") or _sha256(library) != meta.get(
        "library_sha256"
    ):
        return None
    return meta


# ---------------------------------------------------------------- spectrum


def _rk4_radius(theta: float) -> float:
    """Distance from 0 to the boundary of RK4's stability region along angle θ."""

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
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    if not len(lam) or np.max(np.abs(lam)) == 0:
        return "adams", "the linearization has no nonzero eigenvalue: non-stiff, CVODES Adams"
    i = int(np.argmax(np.abs(lam)))
    mag = float(abs(lam[i]))
    zeta = float(-lam[i].real / mag)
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


def run_rk(
    loop: Any, t_grid: np.ndarray, x0: np.ndarray, scheme: str, dt: float | None
) -> tuple[np.ndarray, np.ndarray, int, int, bool, str, dict[str, Any]]:
    """Fixed-step ``scheme`` over the uniform grid, whole chunks per C call.

    Returns (t, X, rhs evaluations, steps, success, message, extras). A ``dt`` above the
    stability limit of the linearization at x0 raises :class:`UsageError` with the estimate.
    """
    t_build = time.perf_counter()
    base = compile_loop(loop)
    lam = np.linalg.eigvals(base.jacobian(0.0, x0))
    est = stability_limit(lam)
    limit = est["dt_limit_s"]
    if dt is not None:
        if not (np.isfinite(dt) and dt > 0):
            raise UsageError(f"dt: expected a positive step (s), got {dt}")
        if dt > limit:
            raise UsageError(
                f"dt: {dt:g} s is above {scheme}'s stability limit {limit:.4g} s estimated from "
                f"the linearization at x0 (|λ|max = {est['abs_lambda_max']:.4g} rad/s); "
                f"use dt ≤ {limit:.4g} or an implicit method (bdf)"
            )
    dt_out = float(t_grid[1] - t_grid[0]) if len(t_grid) > 1 else float(t_grid[-1])
    target = dt if dt is not None else SAFETY * limit
    S = max(1, int(np.ceil(dt_out / target - 1e-9)))
    h = dt_out / S
    rk, cached, seconds = compile_rk(loop, scheme, S)
    build_s = time.perf_counter() - t_build
    n_samples = len(t_grid) - 1
    H = np.full(int(np.ceil(n_samples / CHUNK)) * CHUNK, h)
    H[n_samples:] = 0.0  # padded samples: zero steps leave the state where it is
    last = t_grid[-1] - t_grid[-2] if n_samples else 0.0
    if n_samples and abs(last - dt_out) > 1e-12:  # a shorter last interval (T not a multiple)
        H[n_samples - 1] = last / S
    y = np.concatenate([[0.0], x0])
    X = [x0.copy()]
    ok, msg = True, "reached the final time"
    for c in range(0, len(H), CHUNK):
        Y = np.asarray(rk(y, H[c : c + CHUNK].reshape(1, -1)))
        Xc = Y[1:, : max(0, min(CHUNK, n_samples - c))].T
        bad = ~np.all(np.isfinite(Xc), axis=1) | (np.max(np.abs(Xc), axis=1) > DIVERGENCE)
        if np.any(bad):
            k = int(np.argmax(bad))
            X.extend(Xc[: k + 1] if np.all(np.isfinite(Xc[k])) else Xc[:k])
            ok, msg = (
                False,
                f"state diverged (|x| > {DIVERGENCE:g}) by t = {t_grid[c + k + 1]:.6g} s",
            )
            break
        X.extend(Xc)
        y = Y[:, -1]
    X_arr = np.asarray(X)
    steps = (len(X_arr) - 1) * S
    extras = {
        "dt": h,
        "steps_per_sample": S,
        "stability": est,
        "compile_time_s": seconds,
        "build_s": build_s,
        "cached": cached,
    }
    return t_grid[: len(X_arr)], X_arr, 4 * steps, steps, ok, msg, extras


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


@dataclass
class _Shim:
    """The part of a ClosedLoop that :func:`pcs_sym.sundials.run_casadi` reads."""

    f: ca.Function
    compiled: Any
    nx: int


def linearization_eigenvalues(loop: Any, x0: np.ndarray) -> np.ndarray:
    """Eigenvalues of ∂f/∂x at (0, x0), from the compiled Jacobian."""
    return np.linalg.eigvals(compile_loop(loop).jacobian(0.0, x0))
