"""Code-generated C dynamics: generate → compile → load → verify (CasADi CodeGenerator + gcc).

:func:`compile_model` writes one C file (with a header) holding the model's

    M(q), C(q, dq) (skew form C̄), N(q), G(q), F(q), fd(q, dq, u), id(q, dq, ddq),
    jac_fd(q, dq, u, out_ddq) → (∂fd/∂q, ∂fd/∂q̇, ∂fd/∂u), jac_id(q, dq, ddq, out_tau) →
    (∂τ/∂q, ∂τ/∂q̇, M) (when ``jac_fd`` is by the sweep), tip_pose(q), K(), V(),
    fd_map / fd_map_serial (fd over a batch of states, threaded / serial),
    and, with ``regressor=True``, Y(q, dq, ddq); on a closed chain (``[[constraints]]``)
    fd is the Baumgarte-stabilized q̈ (:func:`pcs_sym.constraint_terms.schur_acceleration`
    on the model's constraint rows), jac_fd its AD Jacobian, and
    constraint_state(q, dq) → (Φ, Φ̇, A) is in the library too,

compiles it with gcc into a cache directory keyed by the configuration hash
(:func:`pcs_sym.config_hash`), the pcs-sym version, a digest of every ``.py`` file of the
package and the build options, loads every function with ``casadi.external`` and can
compare each one with the symbolic function it came from (:func:`verify`). A second call
with the same key loads the cached library without compiling.

The cache is safe to share: each entry is built under a file lock (a second process
waits, then loads), every file is written under a temporary name and renamed into place,
and a cached library is loaded only if its size and SHA-256 digest match those recorded
in ``meta.json`` at build time; a damaged library or an unreadable ``meta.json`` is
rebuilt, with one line on stderr and the reason in :attr:`CompiledModel.rebuilt`.

Structure, not the compiler, makes the code fast (:mod:`pcs_sym.algorithms`): every
function is an MX skeleton that calls per-section SX kernels, so the C file holds each
kernel once whatever the number of sections, the mass matrix is factorized numerically
inside the generated code (CasADi's ``ldl`` linear solver), and the Jacobian of fd uses
the inverse-dynamics identity

    ∂fd/∂(q, q̇) = −M⁻¹ ∂τ/∂(q, q̇) |_{q̈ = fd},   ∂fd/∂u = M⁻¹ B,   τ = id(q, q̇, q̈) − B u,

with ∂τ/∂x from one forward sweep of all 2n directions through the section kernels'
Jacobians (:mod:`pcs_sym.algorithms.derivatives`) and one LDLᵀ of M. The
``jac_fd`` name and signature follow CasADi's convention, so the loaded ``fd`` has exact
derivatives (closed-loop Jacobians, implicit integrators, MPC).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from . import algorithms
from .algorithms import coriolis, crba, derivatives, loads, regressor, rnea, sweeps  # noqa: F401
from .atomic import atomic_path
from .cache import Entry, announce, cache_root, entry_key, load_external
from .config import config_hash
from .errors import CodegenError
from .functions import PCSModel
from .state_force import state_force_function, state_force_jacobian

__all__ = [
    "CODEGEN_FORMAT",
    "CodegenError",
    "BuildOptions",
    "CompiledModel",
    "library_functions",
    "generate",
    "compile_library",
    "compile_model",
    "compile_functions",
    "verify",
    "buffered_time_per_call",
    "time_per_call",
    "benchmark",
    "batch_throughput",
    "cache_root",
    "cache_key",
    "instruction_counts",
]

#: Bump when the generated function set or its layout changes (invalidates caches).
CODEGEN_FORMAT = 1
#: Base name of the generated files (``pcs_dynamics.c``, ``.h``, ``.so``).
LIBRARY_NAME = "pcs_dynamics"
#: The package whose every ``.py`` file is digested into the cache key.
PACKAGE_DIR = Path(__file__).resolve().parent

#: The library's Functions (``Y`` too with ``BuildOptions(regressor=True)``; ``jac_id`` only
#: with the sweep Jacobian).
LIBRARY_FUNCTIONS = (
    *("M", "C", "N", "G", "F", "fd", "id", "jac_fd", "jac_id", "tip_pose", "K", "V"),
    *("fd_map", "fd_map_serial"),
)


@dataclass(frozen=True)
class BuildOptions:
    """How the library is built; every field is part of the cache key.

    ``opt`` is the optimization flag (``-O1`` by default: gcc -O2 is superlinear on the
    65k-instruction straight-line Jacobian of the section kernel, 78 s against 10 s for fd
    and ``jac_fd`` of the default arm, for calls up to 2× faster;
    ``benchmarks/results/archive/codegen_options-2026-12-16.md``); ``native`` adds
    ``-O3 -march=native`` (machine-specific code, fused multiply-adds); ``regressor``
    includes Y (by the recursion, :func:`pcs_sym.algorithms.regressor.regressor`);
    ``structure`` is
    ``"kernels"`` (MX skeleton calling per-section SX kernels) or ``"flat"`` (the model's
    own flat SX Functions for M, C, N, G, F, fd, id); ``granularity`` (``"hybrid"``,
    ``"point"``, ``"section"``, :class:`pcs_sym.algorithms.sweeps.Sweep`) trades code size
    for speed; ``batch`` and ``threads`` size
    ``fd_map``; ``functions`` restricts the library to a subset of the names (dependencies
    such as ``fd`` for ``fd_map`` are generated anyway); ``jacobian`` is how ``jac_fd`` is
    computed: ``"sweep"`` (the default; one forward pass of all 2n directions through the
    section kernels' Jacobians, :mod:`pcs_sym.algorithms.dual`; about 10× fd, with ``jac_id``
    in the library too), ``"adjoint"`` (n reverse sweeps through point kernels; about 70×
    fd, a smaller C file) or ``"auto"`` (the sweep).
    """

    opt: str = "-O1"
    native: bool = False
    regressor: bool = False
    structure: str = "kernels"
    granularity: str = "hybrid"
    batch: int = 256
    threads: int = 2
    compiler: str = "gcc"
    functions: tuple[str, ...] | None = None
    jacobian: str = "sweep"

    def flags(self) -> list[str]:
        """Compiler flags (optimization first)."""
        opt = ["-O3", "-march=native"] if self.native else [self.opt]
        return [*opt, "-fPIC", "-shared", "-pthread"]

    def as_dict(self) -> dict[str, Any]:
        return {
            "opt": self.opt,
            "native": self.native,
            "regressor": self.regressor,
            "structure": self.structure,
            "granularity": self.granularity,
            "batch": self.batch,
            "threads": self.threads,
            "compiler": self.compiler,
            "functions": None if self.functions is None else list(self.functions),
            "jacobian": self.jacobian,
        }


# ---------------------------------------------------------------- the functions


def library_functions(
    model: PCSModel, options: BuildOptions | None = None
) -> dict[str, ca.Function]:
    """The Functions that go into the C file, by name (see the module docstring).

    The same algorithms (:mod:`pcs_sym.algorithms`) as the model's SX Functions, called
    with MX arguments, so that the per-section kernels stay calls.

    Parameters
    ----------
    model : PCSModel
    options : BuildOptions, optional

    Returns
    -------
    dict
        name → ``casadi.Function`` (MX skeletons calling SX kernels, or flat SX).

    Examples
    --------
    >>> import pcs_sym
    >>> from pcs_sym.codegen import library_functions
    >>> model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))
    >>> sorted(library_functions(model))[:4]
    ['C', 'F', 'G', 'K']
    """
    options = options or BuildOptions()
    if options.structure not in ("kernels", "flat"):
        raise CodegenError(f"structure: expected 'kernels' or 'flat', got {options.structure!r}")
    available = {*LIBRARY_FUNCTIONS, *(["Y"] if options.regressor else [])}
    if model.n_lambda:  # a closed chain: Φ, Φ̇ and A of its rows too
        available.add("constraint_state")
    if options.jacobian == "adjoint":
        available.discard("jac_id")
    unknown = sorted(set(options.functions or ()) - available)
    if unknown:
        raise CodegenError(f"functions: unknown {unknown}; expected some of {sorted(available)}")
    mdl, gran = model.model, options.granularity
    n, n_u = model.n, model.n_u
    q, dq, u, ddq = (ca.MX.sym(s, k) for s, k in (("q", n), ("dq", n), ("u", n_u), ("ddq", n)))
    K, V = ca.DM(model.K_matrix), ca.DM(model.V_matrix)
    out: dict[str, ca.Function] = {}
    maps = {"fd_map", "fd_map_serial"}
    wanted = None if options.functions is None else set(options.functions)
    if wanted is not None and wanted & maps:
        wanted.add("fd")
    if options.jacobian not in ("auto", "sweep", "adjoint"):
        raise CodegenError(
            f"jacobian: expected 'auto', 'sweep' or 'adjoint', got {options.jacobian!r}"
        )
    method = "sweep" if options.jacobian == "auto" else options.jacobian

    def want(name: str) -> bool:
        return wanted is None or name in wanted

    M_fd: Any = None
    forces: Any = None
    state_force = state_force_function(model)
    if want("fd") or (want("jac_fd") and (method == "adjoint" or model.n_lambda)):
        B = model.B(q)
        M_fd, rnea_fd = algorithms.rnea.forward_dynamics_terms(mdl, q, dq, granularity=gran)
        forces = (ca.mtimes(B, u) if n_u else ca.MX(n, 1)) - rnea_fd - ca.mtimes(K, q)
        forces = forces - ca.mtimes(V, dq)
        if state_force is not None:  # obstacles, joint limits: Q_s(q, q̇) on the right
            forces = forces + state_force(q, dq)
        # numeric LDLᵀ of M inside the generated code
        acc = mdl.rayleigh_damped(ca.solve(M_fd, forces, "ldl"), dq)  # Rayleigh α M q̇
        if model.n_lambda:  # the Baumgarte-stabilized q̈ of the model's own constraint rows
            acc = _constrained_fd(model, q, dq, M_fd, acc)

    def add(name: str, ins: list[Any], in_names: list[str], outs: list[Any], out_names: list[str]):
        out[name] = ca.Function(name, ins, outs, in_names, out_names)

    if options.structure == "kernels":
        if want("M"):
            M = algorithms.crba.mass_matrix(mdl, q, granularity=gran)[0]
            add("M", [q], ["q"], [M], ["M"])
        if want("C"):
            C = algorithms.coriolis.coriolis_matrix(mdl, q, dq, granularity=gran)
            add("C", [q, dq], ["q", "dq"], [C], ["C"])
        if want("N"):
            N = algorithms.crba.gravity_matrix(mdl, q, granularity=gran)
            add("N", [q], ["q"], [N], ["N"])
        if want("G"):
            add("G", [q], ["q"], [algorithms.rnea.gravity_force(mdl, q, granularity=gran)], ["G"])
        if want("F"):
            F = algorithms.loads.load_force(mdl, q, granularity=gran)[0]
            add("F", [q], ["q"], [F], ["F"])
        if want("fd"):
            add("fd", [q, dq, u], ["q", "dq", "u"], [acc], ["ddq"])
        if want("id"):
            tau = algorithms.rnea.rnea(mdl, q, dq, mdl.rayleigh_shift(ddq, dq), granularity=gran)
            tau = tau["tau"] + ca.mtimes(K, q) + ca.mtimes(V, dq)
            if state_force is not None:
                tau = tau - state_force(q, dq)
            add("id", [q, dq, ddq], ["q", "dq", "ddq"], [tau], ["tau"])
    else:
        for name in ("M", "C", "N", "G", "F", "fd", "id"):
            if not want(name):
                continue
            f = model.function(name)
            sx_in = f.sx_in()
            out[name] = ca.Function(
                name, sx_in, f.call(sx_in), f.name_in(), f.name_out(), {"cse": True}
            )

    # Jacobian of fd (CasADi's naming: jac_fd(q, dq, u, out_ddq) → jac_ddq_q, …)
    if want("jac_fd") and model.n_lambda:  # the KKT solve's: CasADi's AD of the MX graph
        jac_outs = [ca.jacobian(acc, v) for v in (q, dq, u)]
        out_ddq = ca.MX.sym("out_ddq", n)
        add("jac_fd", [q, dq, u, out_ddq], ["q", "dq", "u", "out_ddq"], jac_outs, JAC_FD_OUT)
    elif want("jac_fd"):
        out["jac_fd"] = _jac_fd(model, q, dq, u, method, gran, M_fd, forces)
    if model.n_lambda and want("constraint_state"):  # kinematic and small: the model's SX
        cs = model.constraint_state
        out["constraint_state"] = ca.Function(
            "constraint_state", cs.sx_in(), cs.call(cs.sx_in()), cs.name_in(), cs.name_out()
        )
    if method == "sweep" and want("jac_id"):
        # ∂id/∂(q, q̇, q̈) by the same sweep (the same kernels in the C file): a loaded ``id``
        # has exact derivatives too
        _, tau_q, tau_dq = algorithms.derivatives.residual_jacobian(model, gran)(
            q, dq, mdl.rayleigh_shift(ddq, dq), ca.MX(n_u, 1)
        )
        M_id = algorithms.crba.mass_matrix(mdl, q, granularity=gran)[0]
        tau_dq = mdl.rayleigh_shift(tau_dq, M_id)  # ∂(α M q̇)/∂q̇; ∂/∂q is in tau_q
        Q_jac = state_force_jacobian(model)
        if Q_jac is not None:  # id − Q_s: less ∂Q_s/∂(q, q̇)
            Q_q, Q_dq = Q_jac(q, dq)
            tau_q, tau_dq = tau_q - Q_q, tau_dq - Q_dq
        out_tau = ca.MX.sym("out_tau", n)
        add(
            "jac_id",
            [q, dq, ddq, out_tau],
            ["q", "dq", "ddq", "out_tau"],
            [tau_q, tau_dq, M_id],
            ["jac_tau_q", "jac_tau_dq", "jac_tau_ddq"],
        )
    if want("tip_pose"):
        tip = model.tip_pose
        out["tip_pose"] = ca.Function(
            "tip_pose", tip.sx_in(), tip.call(tip.sx_in()), ["q"], ["g_WT"]
        )
    out["K"] = ca.Function("K", [], [K], [], ["K"])
    out["V"] = ca.Function("V", [], [V], [], ["V"])
    if want("fd_map"):
        fd_map = out["fd"].map(options.batch, "thread", options.threads)
        out["fd_map"] = _renamed(fd_map, "fd_map")
    if want("fd_map_serial"):
        out["fd_map_serial"] = _renamed(out["fd"].map(options.batch, "serial"), "fd_map_serial")
    if options.regressor and want("Y"):
        Y = algorithms.regressor.regressor(mdl, q, dq, ddq, granularity=gran)
        add("Y", [q, dq, ddq], ["q", "dq", "ddq"], [Y], ["Y"])
    if options.functions is not None:
        out = {k: v for k, v in out.items() if k in options.functions}
    return out


#: ``jac_fd``'s outputs (CasADi's naming for the Jacobian of ``fd``'s ``ddq``).
JAC_FD_OUT = ["jac_ddq_q", "jac_ddq_dq", "jac_ddq_u"]


def _constrained_fd(model: PCSModel, q: Any, dq: Any, M: Any, ddq_free: Any) -> Any:
    """q̈ = q̈_free − M⁻¹Aᵀλ of a closed chain (:func:`pcs_sym.constraint_terms.
    schur_acceleration`) with M from the kernels and A, γ = −Ȧ q̇ − 2α Φ̇ − β² Φ from the
    model's own constraint rows (one SX function of (q, q̇) in the C file)."""
    from .constraint_terms import schur_acceleration

    terms = model.constraint_terms
    rows = ca.Function(
        "constraint_rows", [model.q, model.dq], [terms.A, terms.gamma()], ["q", "dq"], ["A", "g"]
    )
    A, gamma = rows(q, dq)
    Minv_AT = ca.solve(M, A.T, "ldl")
    return schur_acceleration(A, gamma, ddq_free, Minv_AT, lambda S, b: ca.solve(S, b, "ldl"))[0]


def _jac_fd(
    model: PCSModel,
    q: Any,
    dq: Any,
    u: Any,
    method: str,
    gran: str,
    M: Any,
    forces: Any,
) -> ca.Function:
    """``jac_fd(q, dq, u, out_ddq) → (∂fd/∂q, ∂fd/∂q̇, ∂fd/∂u)`` by ``method``."""
    if method == "sweep":
        # one forward sweep through the section kernels' Jacobians (algorithms.derivatives)
        jac = algorithms.derivatives.fd_jacobian_terms(model, q, dq, u, granularity=gran)
        jac_outs = [jac["jac_ddq_q"], jac["jac_ddq_dq"], jac["jac_ddq_u"]]
    else:
        jac_outs = _adjoint_jacobian(model, q, dq, u, M, forces)
    out_ddq = ca.MX.sym("out_ddq", model.n)
    return ca.Function(
        "jac_fd",
        [q, dq, u, out_ddq],
        jac_outs,
        ["q", "dq", "u", "out_ddq"],
        JAC_FD_OUT,
    )


def _adjoint_jacobian(
    model: PCSModel,
    q: Any,
    dq: Any,
    u: Any,
    M: Any,
    forces: Any,
) -> list[Any]:
    """(∂fd/∂q, ∂fd/∂q̇, ∂fd/∂u): the n rows of −M⁻¹ ∂τ/∂x by one reverse sweep each.

    The reverse sweeps go through point kernels (small code); M⁻¹ (the adjoint seeds of
    the rows) and M⁻¹ B come from one LDLᵀ factorization.
    """
    mdl, n, n_u = model.model, model.n, model.n_u
    K, V = ca.DM(model.K_matrix), ca.DM(model.V_matrix)
    B = model.B(q)
    sol = ca.solve(M, ca.horzcat(forces, ca.DM.eye(n), B), "ldl")
    acc_j, M_inv, M_inv_B = sol[:, 0], sol[:, 1 : n + 1], sol[:, n + 1 :]
    qs, dqs, accs, us = (ca.MX.sym(s, k) for s, k in (("q", n), ("dq", n), ("a", n), ("u", n_u)))
    residual = algorithms.rnea.rnea(mdl, qs, dqs, accs)["tau"]
    residual = residual + ca.mtimes(K, qs) + ca.mtimes(V, dqs)
    if n_u:
        residual = residual - ca.mtimes(model.B(qs), us)
    state_force = state_force_function(model)
    if state_force is not None:  # ``forces`` carries +Q_s: the residual −Q_s
        residual = residual - state_force(qs, dqs)
    r_fn = ca.Function(
        "pcs_residual", [qs, dqs, accs, us], [residual], ["q", "dq", "a", "u"], ["r"]
    )
    rows = r_fn.reverse(1).map(n, "serial")
    adj = rows(q, dq, acc_j, u, r_fn(q, dq, acc_j, u), M_inv)
    # Rayleigh: fd − α q̇ (forces and the residual are without α M q̇)
    return [-adj[0].T, mdl.rayleigh_damped(-adj[1].T, ca.MX.eye(n)), M_inv_B]


def _renamed(f: ca.Function, name: str) -> ca.Function:
    """``f`` under another name (an MX wrapper that calls it)."""
    args = f.mx_in()
    return ca.Function(name, args, f.call(args), f.name_in(), f.name_out())


# ---------------------------------------------------------------- generate, compile


def generate(functions: dict[str, ca.Function], directory: Path, name: str = LIBRARY_NAME) -> Path:
    """Write ``name.c`` and ``name.h`` holding ``functions`` into ``directory``.

    Parameters
    ----------
    functions : dict
        name → ``casadi.Function`` (each keeps its own name in the C file).
    directory : pathlib.Path
    name : str
        Base name of the files.

    Returns
    -------
    pathlib.Path
        The C file.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    cg = ca.CodeGenerator(f"{name}.c", {"with_header": True})
    for f in functions.values():
        cg.add(f)
    # generated beside the target, then renamed into place: never a half-written file (the
    # folder's name must not contain "<name>.c": CasADi takes that for the old signature)
    with tempfile.TemporaryDirectory(prefix=".generate-", dir=directory) as tmp:
        try:
            cg.generate(tmp + os.sep)
        except RuntimeError as exc:
            raise CodegenError(f"code generation failed: {_first_line(str(exc))}") from None
        for ext in (".h", ".c"):
            os.chmod(Path(tmp) / f"{name}{ext}", 0o644)
            os.replace(Path(tmp) / f"{name}{ext}", directory / f"{name}{ext}")
    return directory / f"{name}.c"


def _first_line(text: str) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    for ln in lines:
        if "error" in ln.lower():
            return ln
    return lines[-1] if lines else "unknown error"


def compile_library(
    source: Path,
    library: Path,
    flags: list[str],
    compiler: str = "gcc",
    timeout: float = 1800,
    link: list[str] | None = None,
) -> float:
    """Compile ``source`` into the shared library ``library`` (with ``-c`` in ``flags``: an
    object file; a ``.o`` source with ``-shared``: link it); returns the seconds it took.

    Parameters
    ----------
    source, library : pathlib.Path
    flags : list of str
        Compiler flags, e.g. :meth:`BuildOptions.flags`.
    compiler : str
        Looked up on PATH.
    timeout : float
        Seconds before giving up.
    link : list of str, optional
        Linker inputs after the source (libraries it calls, run paths:
        :meth:`pcs_sym.kernel_library.KernelLibrary.link_args`).

    Returns
    -------
    float

    Raises
    ------
    CodegenError
        The compiler is missing, or it failed (the first error line is the message).
    """
    cc = shutil.which(compiler)
    if cc is None:
        raise CodegenError(f"compiler: {compiler!r} not found on PATH (install gcc or set CC)")
    # compiled to a temporary name and renamed: a process that has the old library loaded
    # keeps its (unchanged) file, and no reader ever sees half a library
    with atomic_path(library) as tmp:
        libm = [] if "-c" in flags else ["-lm"]  # "-c": an object file, nothing is linked
        cmd = [cc, *flags, str(source), *(link or []), "-o", str(tmp), *libm]
        start = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            raise CodegenError(f"compile: {compiler} took longer than {timeout:g} s") from None
        seconds = time.perf_counter() - start
        if proc.returncode != 0:
            raise CodegenError(f"compile: {compiler} failed: {_first_line(proc.stderr)}")
    os.chmod(library, 0o755)
    return seconds


def _source_digest(package: Path | None = None) -> str:
    """SHA-256 over every ``.py`` file of the package (relative path and bytes, sorted).

    The generated code depends on most modules (config, kinematics, the recursion, the
    regressor, …); digesting all of them, rather than a hand-kept list, means a formula
    change anywhere never loads a stale library (at the price of a rebuild after edits
    that could not have changed it).
    """
    root = Path(package) if package is not None else PACKAGE_DIR
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


def _version() -> str:
    from . import __version__

    return __version__


def cache_key(model: PCSModel, options: BuildOptions) -> str:
    """The model entry's key (:func:`pcs_sym.cache.entry_key`): config hash, pcs-sym version,
    package digest, :data:`CODEGEN_FORMAT` and the build options."""
    payload = {
        "config": config_hash(model.config),
        "pcs_sym": _version(),
        "format": CODEGEN_FORMAT,
        "source": _source_digest(),
        "options": options.as_dict(),
    }
    return entry_key("model", payload, options.flags())


# ---------------------------------------------------------------- the compiled model


@dataclass
class CompiledModel:
    """A compiled library of one model: loaded externals, paths and build facts.

    The externals are attributes (``cm.fd``, ``cm.M``, …) and ``functions[name]``;
    ``symbolic[name]`` is the Function each was generated from (built on first use when
    the library came from the cache).
    """

    model: PCSModel
    options: BuildOptions
    key: str
    directory: Path
    library: Path
    source: Path
    header: Path
    functions: dict[str, ca.Function]
    cached: bool
    compile_time_s: float
    generate_time_s: float
    meta: dict[str, Any] = field(default_factory=dict)
    #: Why a cached entry was rebuilt (damaged library, unreadable meta.json), else None.
    rebuilt: str | None = None
    _symbolic: dict[str, ca.Function] | None = field(default=None, repr=False)

    def __getattr__(self, name: str) -> Any:
        functions = self.__dict__.get("functions", {})
        if name in functions:
            return functions[name]
        raise AttributeError(name)

    @cached_property
    def symbolic(self) -> dict[str, ca.Function]:
        if self._symbolic is None:
            self._symbolic = library_functions(self.model, self.options)
        return self._symbolic

    def with_compiled(self) -> Any:
        """A view of the model whose M, C, N, G, F, fd, id are the compiled externals."""
        return _CompiledView(self.model, self.functions)


class _CompiledView:
    def __init__(self, model: PCSModel, functions: dict[str, ca.Function]) -> None:
        self._model, self._compiled = model, functions

    def __getattr__(self, name: str) -> Any:
        if name in ("M", "C", "N", "G", "F", "fd", "id") and name in self._compiled:
            return self._compiled[name]
        return getattr(self._model, name)


def _load(library: Path, names: list[str]) -> dict[str, ca.Function]:
    return {name: load_external(name, library.resolve()) for name in names}


def compile_model(
    model: PCSModel,
    options: BuildOptions | None = None,
    *,
    cache: Path | str | None = None,
    force: bool = False,
) -> CompiledModel:
    """Generate, compile (or reuse from the cache) and load the C library of ``model``.

    Parameters
    ----------
    model : PCSModel
    options : BuildOptions, optional
        Optimization level, regressor, structure, batch size (default: ``-O1``, kernels).
    cache : path, optional
        Cache root (default :func:`cache_root`); the library lives in ``cache/<key>/``.
    force : bool
        Rebuild even when the cache holds the library.

    Returns
    -------
    CompiledModel

    Examples
    --------
    >>> import numpy as np, pcs_sym
    >>> from pcs_sym.codegen import compile_model
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"})
    >>> cm = compile_model(pcs_sym.build_model(cfg))  # doctest: +SKIP
    >>> bool(np.allclose(cm.fd(np.zeros(3), np.zeros(3), np.zeros(3)),
    ...                  cm.model.fd(np.zeros(3), np.zeros(3), np.zeros(3))))  # doctest: +SKIP
    True
    """
    options = options or BuildOptions()
    key = cache_key(model, options)
    entry = Entry.at("model", key, cache)
    with entry.lock():  # one build per entry: a second process waits here, then loads it
        rebuilt = None
        if not force:
            meta, rebuilt = entry.check()
            if meta is not None:
                return CompiledModel(
                    model=model,
                    options=options,
                    key=key,
                    directory=entry.directory,
                    library=entry.library,
                    source=entry.directory / f"{LIBRARY_NAME}.c",
                    header=entry.directory / f"{LIBRARY_NAME}.h",
                    functions=_load(entry.library, meta["functions"]),
                    cached=True,
                    compile_time_s=0.0,
                    generate_time_s=0.0,
                    meta=meta,
                )
            if rebuilt is not None:
                announce(entry, rebuilt)
        return _build(model, options, entry, rebuilt)


def _build(
    model: PCSModel, options: BuildOptions, entry: Entry, rebuilt: str | None
) -> CompiledModel:
    """Generate, compile and record one cache entry (the caller holds its lock)."""
    entry.invalidate()
    start = time.perf_counter()
    functions = library_functions(model, options)
    source = generate(functions, entry.directory)
    generate_time = time.perf_counter() - start
    seconds = compile_library(source, entry.library, options.flags(), options.compiler)
    meta = entry.record(
        config_hash=config_hash(model.config),
        pcs_sym=_version(),
        options=options.as_dict(),
        flags=options.flags(),
        functions=list(functions),
        compile_time_s=seconds,
        generate_time_s=generate_time,
        source_bytes=source.stat().st_size,
    )
    return CompiledModel(
        model=model,
        options=options,
        key=entry.key,
        directory=entry.directory,
        library=entry.library,
        source=source,
        header=entry.directory / f"{LIBRARY_NAME}.h",
        functions=_load(entry.library, list(functions)),
        cached=False,
        compile_time_s=seconds,
        generate_time_s=generate_time,
        meta=meta,
        rebuilt=rebuilt,
        _symbolic=functions,
    )


def compile_functions(
    functions: dict[str, ca.Function],
    directory: Path | str,
    flags: list[str] | None = None,
    name: str = LIBRARY_NAME,
) -> tuple[dict[str, ca.Function], float]:
    """Generate and compile arbitrary Functions (no cache): (externals, compile seconds)."""
    directory = Path(directory)
    source = generate(functions, directory, name)
    library = directory / f"{name}.so"
    seconds = compile_library(source, library, flags or BuildOptions().flags())
    loaded = {k: ca.external(k, str(library)) for k in functions}
    return loaded, seconds


# ---------------------------------------------------------------- verify, benchmark


def _random_inputs(f: ca.Function, rng: np.random.Generator, scale: float) -> list[np.ndarray]:
    args = []
    for i in range(f.n_in()):
        shape = f.size_in(i)
        name = f.name_in(i)
        amp = scale if name in ("q",) else 1.0
        args.append(amp * rng.normal(size=shape))
    return args


def verify(
    cm: CompiledModel, *, samples: int = 3, seed: int = 0, scale: float = 0.3
) -> dict[str, Any]:
    """Compare every compiled function with the symbolic ones on seeded random inputs.

    Two references per function, on the same inputs (q ~ ``scale`` · 𝒩(0, 1), the rest
    𝒩(0, 1)):

    - ``generated``: the CasADi Function the C code was generated from, evaluated by
      CasADi's virtual machine — what generation and compilation changed;
    - ``model``: the model's own SX Function (M, C, N, G, F, fd, id, tip_pose, K, V, Y),
      the flat expression built from the same kernels — a cross-check of the MX skeleton
      (fd differs by the conditioning of M times rounding, ~1e-14 relative).

    Errors are max |compiled − reference| and that over max |reference|.

    Returns
    -------
    dict
        ``functions`` (name → errors against both references), ``max_abs_error`` and
        ``max_rel_error`` (against ``generated``), ``model_max_abs_error`` and
        ``model_max_rel_error``.
    """
    rng = np.random.default_rng(seed)
    model = cm.model
    report: dict[str, dict[str, float]] = {}
    for name, ext in cm.functions.items():
        refs = {"generated": cm.symbolic[name]}
        if name in model.function_names or name == "constraint_state":
            refs["model"] = getattr(model, name)
        errs = {k: [0.0, 0.0] for k in refs}
        for _ in range(samples if ext.n_in() else 1):
            args = [ca.DM(a) for a in _random_inputs(ext, rng, scale)]
            got = [np.asarray(x, dtype=float) for x in ext.call(args)]
            for label, ref in refs.items():
                for x, y_dm in zip(got, ref.call(args), strict=True):
                    y = np.asarray(y_dm, dtype=float)
                    if x.size:
                        errs[label][0] = max(errs[label][0], float(np.max(np.abs(x - y))))
                        errs[label][1] = max(errs[label][1], float(np.max(np.abs(y))))
        entry: dict[str, float] = {}
        for label, (abs_err, ref_max) in errs.items():
            prefix = "" if label == "generated" else "model_"
            entry[f"{prefix}max_abs_error"] = abs_err
            entry[f"{prefix}max_rel_error"] = abs_err / ref_max if ref_max > 0 else abs_err
        report[name] = entry
    model_entries = [r for r in report.values() if "model_max_abs_error" in r]
    return {
        "functions": report,
        "max_abs_error": max(r["max_abs_error"] for r in report.values()),
        "max_rel_error": max(r["max_rel_error"] for r in report.values()),
        "model_max_abs_error": max(r["model_max_abs_error"] for r in model_entries),
        "model_max_rel_error": max(r["model_max_rel_error"] for r in model_entries),
    }


def buffered_time_per_call(
    f: ca.Function, args: list[Any], calls: int = 1000, repeats: int = 5, clock: Any = None
) -> float:
    """Median seconds per call of ``f`` through ``Function.buffer`` (≈ 0.4 µs overhead).

    Parameters
    ----------
    f : casadi.Function
    args : list of array_like
        One numeric value per input.
    calls, repeats : int
        The median is over ``repeats`` batches of ``calls`` calls each (per-call average
        inside a batch), after one warm-up call.
    clock : callable, optional
        Seconds now (default ``time.perf_counter``, wall time; ``time.thread_time``: the
        calling thread's CPU time, which time taken by other processes does not enter).

    Returns
    -------
    float
    """
    buf, trigger = f.buffer()
    ins = [np.ascontiguousarray(np.asarray(a, dtype=float).reshape(-1, order="F")) for a in args]
    outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
    # the typemap takes (buffer) for the stubs' (buffer, size)
    for i, a in enumerate(ins):
        buf.set_arg(i, memoryview(a))  # type: ignore[call-arg, arg-type]
    for i, o in enumerate(outs):
        buf.set_res(i, memoryview(o))  # type: ignore[call-arg, arg-type]
    trigger()
    now = clock or time.perf_counter
    batches = []
    for _ in range(repeats):
        start = now()
        for _ in range(calls):
            trigger()
        batches.append((now() - start) / calls)
    return float(np.median(batches))


time_per_call = buffered_time_per_call
"""Deprecated name of :func:`buffered_time_per_call`; the benchmarks' timer of a callable
is :func:`pcs_sym.bench.common.time_per_call`."""


def _python_call(f: ca.Function, args: list[Any], calls: int) -> float:
    samples = []
    for _ in range(calls):
        start = time.perf_counter()
        f(*args)
        samples.append(time.perf_counter() - start)
    return float(np.median(samples))


def benchmark(
    cm: CompiledModel,
    names: tuple[str, ...] = ("fd", "M", "C", "id", "G", "jac_fd"),
    *,
    budget_s: float = 0.5,
    seed: int = 0,
) -> dict[str, Any]:
    """Per-call µs of each compiled function and of the model's SX Function, same inputs.

    ``compiled`` / ``casadi_python``: median over batches of calls through
    ``Function.buffer`` (no Python argument conversion); ``python_call``: median of plain
    ``f(*args)`` calls with NumPy arguments (what a Python loop pays). The reference of
    ``jac_fd`` is its generating MX Function (the model has no SX Jacobian of fd).
    Each measurement runs for about ``budget_s`` seconds.
    """
    rng = np.random.default_rng(seed)
    out: dict[str, Any] = {}
    for name in names:
        if name not in cm.functions:
            continue
        ext = cm.functions[name]
        ref = cm.model.function(name) if name in cm.model.function_names else cm.symbolic[name]
        args = _random_inputs(ext, rng, 0.3)
        per: dict[str, Any] = {}
        for label, f in (("compiled", ext), ("casadi_python", ref)):
            probe = buffered_time_per_call(f, args, calls=3, repeats=1)
            calls = int(np.clip(budget_s / 5 / max(probe, 1e-7), 5, 20000))
            per[label] = 1e6 * buffered_time_per_call(f, args, calls=calls, repeats=5)
        per["speedup"] = per["casadi_python"] / per["compiled"]
        per["python_call"] = {
            "compiled": 1e6 * _python_call(ext, args, 200),
            "casadi_python": 1e6 * _python_call(ref, args, 50),
        }
        out[name] = per
    return out


def batch_throughput(cm: CompiledModel, *, seed: int = 0, repeats: int = 5) -> dict[str, Any]:
    """Throughput of ``fd_map`` (threads) and ``fd_map_serial`` over one batch of states.

    Returns evaluations per second in total and per thread, for the serial map and the
    threaded one (``options.threads`` threads), and the single-call time for reference.
    """
    rng = np.random.default_rng(seed)
    n, n_u, batch = cm.model.n, cm.model.n_u, cm.options.batch
    args = [0.3 * rng.normal(size=(n, batch)), rng.normal(size=(n, batch))]
    args.append(rng.normal(size=(n_u, batch)))
    result: dict[str, Any] = {"batch": batch, "threads": cm.options.threads}
    for label, name, threads in (
        ("serial", "fd_map_serial", 1),
        ("threaded", "fd_map", cm.options.threads),
    ):
        seconds = buffered_time_per_call(cm.functions[name], args, calls=20, repeats=repeats)
        rate = batch / seconds
        result[label] = {
            "threads": threads,
            "us_per_evaluation": 1e6 / rate,
            "evaluations_per_s": rate,
            "evaluations_per_s_per_thread": rate / threads,
        }
    result["speedup"] = (
        result["threaded"]["evaluations_per_s"] / result["serial"]["evaluations_per_s"]
    )
    return result


# ---------------------------------------------------------------- CLI


def instruction_counts(model: PCSModel, functions: dict[str, ca.Function]) -> dict[str, Any]:
    """SX instructions of the model's flat Functions and of the kernels the C file holds.

    ``<name>.sx``: the model's flat SX Function (fd, M, C, id, G, N, Y); ``kernels``: the
    SX kernels of the C file (section kernels of the forward-dynamics path and the point
    kernels of the Coriolis matrix and of the Jacobian's reverse sweeps). The direct
    assembly these replaced is the test oracle (tests/oracles/direct.py).
    """
    k = algorithms.sweeps.Sweep(model.model, granularity="hybrid").kernels
    sx = [k.dynamics, k.rnea, k.mass, k.gravity, k.pre("full"), k.kin("full")]
    sx += [k.point_coriolis, k.pre("rates"), k.kin("rates"), k.point_rnea, k.coriolis_end]
    counts: dict[str, Any] = {
        name: {"sx": int(model.function(name).n_instructions())}
        for name in ("fd", "M", "C", "id", "G", "N", "Y")
    }
    counts["kernels"] = {f.name(): int(f.n_instructions()) for f in sx}
    return counts
