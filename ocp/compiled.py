"""The real-time iteration's generated C, cached like the dynamics.

:func:`compiled_functions` turns ``casadi.Function`` s (here the stage linearization of
the RTI mapped over the horizon: collocation residuals, their Jacobians and the
Gauss–Newton cost blocks; and the step's expansion with its diagnostics,
:func:`ocp.expansion.expansion_function`) into loaded externals of one library: written
as C by :func:`pcs_sym.codegen.generate`, compiled by
:func:`pcs_sym.codegen.compile_library` with :data:`OCP_FLAGS` into
``$PCS_SYM_CACHE/ocp/<key>/`` (the key, :func:`pcs_sym.cache.entry_key`: SHA-256 of the
serialized Functions, the flags, the CasADi version and, for -march=native, the host CPU
with its instruction-set flags), reused on the next call with
the same Functions. :class:`~pcs_sym.buffered_call.BufferedCall` (re-exported here)
evaluates a Function (compiled, or any other, e.g. the QP solver) through
``Function.buffer`` into preallocated NumPy arrays, so a step makes no conversion of CasADi
matrices. :func:`compiled_library` is the cache itself
(also used by :mod:`ocp.compiled_nlp` for the NLP solvers' libraries), an entry of
:mod:`pcs_sym.cache`: its library is checked against the SHA-256 recorded when it was built
before it is used, and rebuilt with one line on stderr when it does not match.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path
from typing import Any

import casadi as ca

from pcs_sym.buffered_call import BufferedCall
from pcs_sym.cache import Entry, announce, entry_key, load_external
from pcs_sym.codegen import BuildOptions, compile_library, generate
from pcs_sym.errors import CodegenError, UsageError

__all__ = [
    "compiled_function",
    "compiled_functions",
    "compiled_library",
    "library_key",
    "compiler_available",
    "BufferedCall",
    "OCP_FLAGS",
    "flags_for",
    "SourceTooLarge",
    "AUTO_MAX_SOURCE_BYTES",
]

#: Flags of the OCP libraries. On the default MPC's linearization (median of 300 calls,
#: measured once on the 2-core Xeon of the issue-13 session): -O1 1.19 ms, -O1 -march=native
#: 0.55 ms, -O2 -march=native 0.38 ms (compiled in ≈ 46 s), -O3 -march=native 0.32 ms
#: (≈ 97 s). The vector instructions of the host do most of it; -O2 keeps the build short.
#: A library built with -march=native runs on its host's CPU only: the cache key
#: includes the host's CPU and its instruction-set flags (:func:`pcs_sym.cache.host`).
OCP_FLAGS = ("-O2", "-march=native", "-fPIC", "-shared")


#: Above this size (bytes) a generated C file is compiled at -O1: gcc's -O2 on the
#: 29 MB file of a multiple-shooting linearization (RK4 of the symbolic forward dynamics)
#: took more than 10 GB of memory and 8 minutes before it was stopped; the default MPC's
#: library (linearization and expansion) is 4.2 MB.
O2_MAX_SOURCE_BYTES = 8_000_000


class SourceTooLarge(CodegenError):
    """The generated C is above the size compiled by default (:data:`AUTO_MAX_SOURCE_BYTES`)."""


#: Above this size (bytes) a generated C file is not compiled when compiling was the default
#: rather than asked for (``compiled="auto"``): the 24-strain arm's flat SX RTI linearization
#: is 43 MB of C, which gcc -O1 did not compile within 30 minutes on 2 shared cores (the RTI
#: now builds it over the section kernels, :data:`ocp.rti.KERNEL_STAGE_ABOVE`: 3.1 MB); the
#: planar arm's is 4.2 MB (about a minute).
AUTO_MAX_SOURCE_BYTES = 16_000_000


def flags_for(source: Path, flags: tuple[str, ...]) -> tuple[str, ...]:
    """``flags``, with -O2/-O3 lowered to -O1 for a source above :data:`O2_MAX_SOURCE_BYTES`
    (a function of the source, so the cache key of the requested flags stays valid)."""
    if Path(source).stat().st_size <= O2_MAX_SOURCE_BYTES:
        return tuple(flags)
    return tuple("-O1" if f in ("-O2", "-O3") else f for f in flags)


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
        Cache root (default :func:`pcs_sym.cache.cache_root`).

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
    fs: list[ca.Function],
    flags: tuple[str, ...] = OCP_FLAGS,
    cache: Path | str | None = None,
    max_source_bytes: int | None = None,
) -> tuple[list[ca.Function], dict[str, Any]]:
    """The Functions ``fs`` as externals of one compiled library (cached like
    :func:`compiled_function`; the key covers every Function, in order).

    Returns
    -------
    (list of casadi.Function, dict)
        The externals in the order of ``fs``, and the build facts
        (:func:`compiled_library`).
    """
    library, facts = compiled_library(fs, flags, cache, max_source_bytes)
    return [load_external(f.name(), library) for f in fs], facts


def library_key(fs: list[ca.Function], flags: tuple[str, ...]) -> str:
    """The OCP entry's key (:func:`pcs_sym.cache.entry_key`) of the serialized Functions
    (what the generated C is made of) and the flags."""
    return entry_key("ocp", [f.serialize() for f in fs], flags)


def compiled_library(
    fs: list[ca.Function],
    flags: tuple[str, ...] = OCP_FLAGS,
    cache: Path | str | None = None,
    max_source_bytes: int | None = None,
) -> tuple[Path, dict[str, Any]]:
    """The shared library holding ``fs`` (each under its own name), built once and cached.

    The entry is ``<cache>/ocp/<key[:24]>/`` (key: :func:`library_key`), built under its
    lock (one builder per key, the others wait and reuse it), compiled to a temporary name
    and renamed (:func:`pcs_sym.codegen.compile_library`); ``meta.json``, written last,
    records the library's size and SHA-256, checked before every use: a corrupted or
    foreign library is rebuilt (one line on stderr), never loaded.

    Returns
    -------
    (pathlib.Path, dict)
        The library, and ``{"key", "directory", "library", "cached", "rebuilt"}`` (rebuilt:
        why a cached entry was not used, or None) plus, when built, ``"generate_s"``,
        ``"compile_s"``, ``"flags"``, ``"source_bytes"``.

    Raises
    ------
    CodegenError
        No compiler, or it failed.
    SourceTooLarge
        The generated C is above ``max_source_bytes`` (not compiled; the entry is left
        empty).
    """
    names = [f.name() for f in fs]
    if len(set(names)) != len(names):
        raise UsageError(f"fs: Function names must be distinct, got {names}")
    key = library_key(fs, flags)
    entry = Entry.at("ocp", key, cache)
    name = entry.library.stem
    facts: dict[str, Any] = {
        "key": key,
        "directory": str(entry.directory),
        "library": str(entry.library),
        "cached": True,
        "rebuilt": None,
    }
    with entry.lock():
        meta, problem = entry.check()
        if meta is None:
            if problem is not None:
                announce(entry, problem)
            facts["cached"], facts["rebuilt"] = False, problem
            entry.invalidate()
            start = time.perf_counter()
            source = generate({f.name(): f for f in fs}, entry.directory, name)
            facts["generate_s"] = time.perf_counter() - start
            size = source.stat().st_size
            if max_source_bytes is not None and size > max_source_bytes:
                entry.invalidate()
                raise SourceTooLarge(
                    f"the generated C is {size / 1e6:.3g} MB, above the "
                    f"{max_source_bytes / 1e6:.3g} MB that is compiled by default"
                )
            used = flags_for(source, flags)
            facts["flags"] = list(used)
            facts["source_bytes"] = source.stat().st_size
            facts["compile_s"] = compile_library(source, entry.library, list(used))
            entry.record(functions=names, **{k: v for k, v in facts.items() if k != "key"})
    return entry.library, facts
