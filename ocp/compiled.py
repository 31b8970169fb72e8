"""The real-time iteration's generated C, cached like the dynamics.

:func:`compiled_functions` turns ``casadi.Function`` s (here the stage linearization of
the RTI mapped over the horizon: collocation residuals, their Jacobians and the
Gauss–Newton cost blocks; and the step's expansion with its diagnostics,
:func:`ocp.expansion.expansion_function`) into loaded externals of one library: written
as C by :func:`pcs_sym.codegen.generate`, compiled by
:func:`pcs_sym.codegen.compile_library` with :data:`OCP_FLAGS` into
``$PCS_SYM_CACHE/ocp/<key>/`` (the key: SHA-256 of the serialized Functions, the flags,
the CasADi version and, for -march=native, the host CPU), reused on the next call with
the same Functions. :class:`BufferedCall` evaluates a Function (compiled, or any other,
e.g. the QP solver) through ``Function.buffer`` into preallocated NumPy arrays, so a step
makes no conversion of CasADi matrices. :func:`compiled_library` is the cache itself
(also used by :mod:`ocp.compiled_nlp` for the NLP solvers' libraries): every entry's
library is checked against the SHA-256 recorded when it was built before it is used.
"""

from __future__ import annotations

import hashlib
import json
import platform
import shutil
import time
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from pcs_sym.atomic import file_lock, write_json
from pcs_sym.cache_entry import file_sha256
from pcs_sym.codegen import BuildOptions, cache_root, compile_library, generate
from pcs_sym.errors import CodegenError

__all__ = [
    "compiled_function",
    "compiled_functions",
    "compiled_library",
    "library_key",
    "file_sha256",
    "compiler_available",
    "BufferedCall",
    "OCP_FLAGS",
    "host_cpu",
    "flags_for",
]

#: Flags of the OCP libraries. On the default MPC's linearization (median of 300 calls,
#: measured once on the 2-core Xeon of the issue-13 session): -O1 1.19 ms, -O1 -march=native
#: 0.55 ms, -O2 -march=native 0.38 ms (compiled in ≈ 46 s), -O3 -march=native 0.32 ms
#: (≈ 97 s). The vector instructions of the host do most of it; -O2 keeps the build short.
#: A library built with -march=native runs on its host's CPU only: the cache key
#: includes the host's CPU description (:func:`host_cpu`).
OCP_FLAGS = ("-O2", "-march=native", "-fPIC", "-shared")


#: Above this size (bytes) a generated C file is compiled at -O1: gcc's -O2 on the
#: 29 MB file of a multiple-shooting linearization (RK4 of the symbolic forward dynamics)
#: took more than 10 GB of memory and 8 minutes before it was stopped; the default MPC's
#: library (linearization and expansion) is 4.2 MB.
O2_MAX_SOURCE_BYTES = 8_000_000


def flags_for(source: Path, flags: tuple[str, ...]) -> tuple[str, ...]:
    """``flags``, with -O2/-O3 lowered to -O1 for a source above :data:`O2_MAX_SOURCE_BYTES`
    (a function of the source, so the cache key of the requested flags stays valid)."""
    if Path(source).stat().st_size <= O2_MAX_SOURCE_BYTES:
        return tuple(flags)
    return tuple("-O1" if f in ("-O2", "-O3") else f for f in flags)


def host_cpu() -> str:
    """The host CPU's model and instruction-set flags (Linux ``/proc/cpuinfo``), else
    :func:`platform.processor` and :func:`platform.machine`."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        lines = []
    keep = [ln for ln in lines if ln.startswith(("model name", "flags", "Features", "CPU part"))]
    if keep:
        return "\n".join(sorted(set(keep)))
    return f"{platform.processor()} {platform.machine()}"


def compiler_available(compiler: str | None = None) -> bool:
    """Whether the C compiler of :class:`pcs_sym.codegen.BuildOptions` is on PATH."""
    return shutil.which(compiler or BuildOptions().compiler) is not None


def compiled_function(
    f: ca.Function, flags: tuple[str, ...] = OCP_FLAGS, cache: Path | str | None = None
) -> tuple[ca.Function, dict[str, Any]]:
    """``f`` as a compiled external (built once per distinct ``f`` and flags, then cached).

    Parameters
    ----------
    f : casadi.Function
        Generated as it is (a ``map`` of an SX Function: one loop over the SX body in
        the C code; expanding it would unroll the loop N times).
    flags : tuple of str
        Compiler flags.
    cache : path, optional
        Cache root (default :func:`pcs_sym.codegen.cache_root`).

    Returns
    -------
    (casadi.Function, dict)
        The external, and ``{"key", "directory", "cached", "generate_s", "compile_s"}``.

    Raises
    ------
    CodegenError
        No compiler, or it failed.
    """
    (ext,), facts = compiled_functions([f], flags, cache)
    return ext, facts


def compiled_functions(
    fs: list[ca.Function], flags: tuple[str, ...] = OCP_FLAGS, cache: Path | str | None = None
) -> tuple[list[ca.Function], dict[str, Any]]:
    """The Functions ``fs`` as externals of one compiled library (cached like
    :func:`compiled_function`; the key covers every Function, in order).

    Returns
    -------
    (list of casadi.Function, dict)
        The externals in the order of ``fs``, and the build facts
        (:func:`compiled_library`).
    """
    library, facts = compiled_library(fs, flags, cache)
    try:
        exts = [ca.external(f.name(), str(library)) for f in fs]
    except RuntimeError as exc:
        raise CodegenError(f"loading {library} failed: {exc}") from None
    return exts, facts


def library_key(fs: list[ca.Function], flags: tuple[str, ...]) -> str:
    """SHA-256 of the serialized Functions (what the generated C is made of), the flags,
    the CasADi version and, for -march/-mcpu=native, the host CPU (:func:`host_cpu`)."""
    texts = [f.serialize() for f in fs]
    host = host_cpu() if any(f.startswith(("-march=native", "-mcpu=native")) for f in flags) else ""
    return hashlib.sha256(
        json.dumps([texts, list(flags), str(getattr(ca, "__version__", "")), host]).encode()
    ).hexdigest()


def _entry_problem(directory: Path, library: Path, key: str) -> str | None:
    """Why the cache entry ``directory`` cannot be used (None: sound, or absent).

    Sound: ``meta.json`` parses, names this key, and the library's size and SHA-256 are
    those recorded when it was built (a truncated or overwritten library would crash
    the process on loading, or compute something else).
    """
    meta_path = directory / "meta.json"
    if not meta_path.exists():
        return f"meta.json missing beside {library.name}" if library.exists() else None
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        return f"meta.json unreadable ({type(exc).__name__})"
    if not isinstance(meta, dict) or meta.get("key") != key:
        return "meta.json describes another build"
    if not library.exists():
        return f"cached library {library.name} missing"
    if "library_sha256" not in meta or "library_bytes" not in meta:
        return "meta.json records no library digest"
    if library.stat().st_size != meta["library_bytes"]:
        return f"cached library {library.name}: size differs from the build's"
    if file_sha256(library) != meta["library_sha256"]:
        return f"cached library {library.name}: SHA-256 differs from the build's"
    return None


def compiled_library(
    fs: list[ca.Function], flags: tuple[str, ...] = OCP_FLAGS, cache: Path | str | None = None
) -> tuple[Path, dict[str, Any]]:
    """The shared library holding ``fs`` (each under its own name), built once and cached.

    The entry is ``<cache>/ocp/<key[:24]>/`` (key: :func:`library_key`), built under
    :func:`pcs_sym.atomic.file_lock` (one builder per key, the others wait and reuse it),
    compiled to a temporary name and renamed (:func:`pcs_sym.codegen.compile_library`);
    ``meta.json``, written last, records the library's size and SHA-256, checked before
    every use: a corrupted or foreign library is rebuilt, never loaded.

    Returns
    -------
    (pathlib.Path, dict)
        The library, and ``{"key", "directory", "library", "cached", "rebuilt"}`` plus, when
        built, ``"generate_s"``, ``"compile_s"``, ``"flags"``, ``"source_bytes"``.

    Raises
    ------
    CodegenError
        No compiler, or it failed.
    """
    names = [f.name() for f in fs]
    if len(set(names)) != len(names):
        raise ValueError(f"fs: Function names must be distinct, got {names}")
    key = library_key(fs, flags)
    root = Path(cache) if cache is not None else cache_root()
    directory = root / "ocp" / key[:24]
    name = "ocp_" + key[:12]
    library = directory / f"{name}.so"
    facts: dict[str, Any] = {
        "key": key,
        "directory": str(directory),
        "library": str(library),
        "cached": True,
        "rebuilt": None,
    }
    with file_lock(root / "ocp" / f"{key[:24]}.lock"):
        problem = _entry_problem(directory, library, key)
        if problem is not None or not library.exists():
            facts["cached"], facts["rebuilt"] = False, problem
            (directory / "meta.json").unlink(missing_ok=True)  # invalid until rebuilt
            start = time.perf_counter()
            source = generate({f.name(): f for f in fs}, directory, name)
            facts["generate_s"] = time.perf_counter() - start
            used = flags_for(source, flags)
            facts["flags"] = list(used)
            facts["source_bytes"] = source.stat().st_size
            facts["compile_s"] = compile_library(source, library, list(used))
            meta = {
                "functions": names,
                **facts,
                "library_bytes": library.stat().st_size,
                "library_sha256": file_sha256(library),
            }
            write_json(directory / "meta.json", meta, indent=2)  # last: it validates the entry
    return library, facts


class BufferedCall:
    """Evaluate a Function through ``Function.buffer`` into preallocated dense arrays.

    ``call(*args)`` takes C-contiguous float arrays whose flat order is the input's
    column-major order and returns the outputs as arrays of the output's shape (views of
    buffers reused by the next call).
    """

    def __init__(self, f: ca.Function) -> None:
        self.f = f
        self._buf, self._eval = f.buffer()
        self._out = []
        for i in range(f.n_out()):
            r, c = f.size_out(i)
            flat = np.zeros(r * c)
            self._buf.set_res(i, memoryview(flat))  # type: ignore[call-arg, arg-type]
            self._out.append((flat, r, c))
        self._args: list[np.ndarray] = []

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        self._args = [np.ascontiguousarray(a, dtype=float).ravel() for a in args]
        for i, a in enumerate(self._args):
            self._buf.set_arg(i, memoryview(a))  # type: ignore[call-arg, arg-type]
        self._eval()
        return [flat.reshape((r, c), order="F") for flat, r, c in self._out]

    def stats(self) -> dict[str, Any]:
        """The Function's statistics of the last call (e.g. a QP solver's status)."""
        return dict(self._buf.stats())  # type: ignore[attr-defined]
