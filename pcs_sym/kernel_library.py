"""Section kernels compiled once, linked by every library that calls them.

A generated skeleton (the closed loop's ``cl_f`` and ``jac_cl_f``, MX over the section
kernels) used to carry the kernels' code: on the 16-section arm about 100k of its 120k lines
of C, and most of gcc's time, although the kernels do not depend on N nor on the model beyond
its strain basis, quadrature and rest strain. Here each kernel is a cache entry of its own,

    <cache>/kernels/<key>/libpcsk_<key>.so,   key = SHA-256 of the serialized Function,
                                              the compiler flags and CasADi's version,

exporting the symbol ``pcsk_<key>``. While a skeleton is built inside :meth:`KernelLibrary.build`
the passes call the kernels' compiled libraries (:mod:`pcs_sym.algorithms.linkage`); CasADi
generates an ``extern`` declaration for such a call, and the skeleton is linked against the
kernels' libraries with a run path relative to its own folder (the cache can move as a whole).
A kernel that is missing is generated when the build meets it and compiled in the background
(one gcc per core) while the build goes on; the skeleton is then built again over them.

The kernels are compiled at -O1 (:data:`KERNEL_FLAGS`), like the model's library: at -O0
gcc takes about half the time but the loop's calls are 2–3× slower
(``python benchmarks/kernels_bench.py`` measures both against the kernels inlined at -O1).
Their compilation is paid once per rod (strain basis, quadrature, rest strain), not per loop.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca

from .algorithms.linkage import resolving
from .atomic import file_lock, write_json
from .cache_entry import file_sha256, sound_entry
from .errors import CodegenError

__all__ = ["KERNEL_FLAGS", "KernelLibrary"]

#: Flags of the kernels' libraries (``-Wl,-soname`` is added per kernel).
KERNEL_FLAGS = ["-O1", "-fPIC", "-shared"]


@dataclass(frozen=True)
class KernelEntry:
    """One kernel's cache entry: folder, library and exported symbol."""

    key: str
    directory: Path

    @property
    def symbol(self) -> str:
        return f"pcsk_{self.key[:20]}"

    @property
    def library(self) -> Path:
        return self.directory / f"lib{self.symbol}.so"


class KernelLibrary:
    """The compiled kernels under ``root`` (usually ``<cache>/kernels``).

    Parameters
    ----------
    root : path
    flags : list of str, optional
        Compiler flags of the kernels (default :data:`KERNEL_FLAGS`).
    workers : int, optional
        Compilers run at once (default: the number of cores).
    """

    def __init__(
        self, root: Path | str, flags: list[str] | None = None, workers: int | None = None
    ) -> None:
        self.root = Path(root)
        self.flags = list(KERNEL_FLAGS if flags is None else flags)
        self.workers = max(1, workers or os.cpu_count() or 1)
        #: entries the last build linked, by key
        self.used: dict[str, KernelEntry] = {}
        #: kernels compiled by this object: key → compile seconds
        self.compiled: dict[str, float] = {}
        self.compile_wall_s = 0.0
        self._missing: dict[str, ca.Function] = {}
        self._jobs: dict[str, Future[None]] = {}
        self._pool: ThreadPoolExecutor | None = None
        self._tmp = self.root
        self._started = 0.0
        self._keys: dict[int, tuple[ca.Function, str]] = {}
        self._externals: dict[str, ca.Function] = {}

    # ------------------------------------------------------------------ keys, entries

    def key(self, f: ca.Function) -> str:
        """Content key of a kernel (serialized Function, flags, CasADi version)."""
        known = self._keys.get(id(f))
        if known is not None and known[0] is f:
            return known[1]
        h = hashlib.sha256(f.serialize().encode())
        h.update(" ".join(self.flags).encode() + str(getattr(ca, "__version__", "")).encode())
        key = h.hexdigest()
        self._keys[id(f)] = (f, key)
        return key

    def entry(self, key: str) -> KernelEntry:
        return KernelEntry(key, self.root / key[:24])

    def is_sound(self, key: str) -> bool:
        """The entry exists, is complete, and its library matches its recorded digest."""
        e = self.entry(key)
        return sound_entry(e.directory, e.library, key) is not None

    # ------------------------------------------------------------------ resolving

    def resolve(self, f: ca.Function) -> ca.Function:
        """The kernel's compiled library as an external; while it is missing, ``f`` itself
        (and, inside :meth:`build`, its compilation is started at once)."""
        key = self.key(f)
        ext = self._externals.get(key)
        if ext is None:
            e = self.entry(key)
            if not self.is_sound(key):
                self._missing[key] = f
                if self._pool is not None and key not in self._jobs:
                    self._jobs[key] = self._submit(e, f)
                return f
            try:
                ext = ca.external(e.symbol, str(e.library))
            except RuntimeError as exc:
                raise CodegenError(f"load {e.library}: {str(exc).strip()}") from None
            self._externals[key] = ext
        self.used[key] = self.entry(key)
        return ext

    def build(self, make: Callable[[], dict[str, ca.Function]]) -> dict[str, ca.Function]:
        """``make()`` with every kernel call resolved to a compiled kernel.

        A first pass meets the missing kernels; each is generated when met and compiled in
        the background (one compiler per worker) while the pass goes on; then ``make()``
        runs again over the compiled kernels. ``make`` must build afresh (no graphs
        memoized outside the current :func:`~pcs_sym.algorithms.linkage.generation`).
        """
        self.root.mkdir(parents=True, exist_ok=True)
        self.used, self._missing, self._jobs = {}, {}, {}
        with (
            tempfile.TemporaryDirectory(prefix=".kernels-", dir=self.root) as tmp,
            ThreadPoolExecutor(max_workers=self.workers) as pool,
        ):
            self._pool, self._tmp = pool, Path(tmp)
            try:
                with resolving(self.resolve):
                    functions = make()
                if self._jobs:
                    for job in self._jobs.values():
                        job.result()
                    self.compile_wall_s += time.perf_counter() - self._started
            finally:
                self._pool = None
        if self._missing:
            self.used, self._missing, self._jobs = {}, {}, {}
            with resolving(self.resolve):
                functions = make()
            if self._missing:
                raise CodegenError("kernel library: kernels still missing after compiling them")
        return functions

    # ------------------------------------------------------------------ compiling

    def _submit(self, e: KernelEntry, f: ca.Function) -> Future[None]:
        """Generate the kernel's C here (CasADi in this thread), compile it in the pool."""
        from .codegen import _renamed, generate

        if not self._jobs:
            self._started = time.perf_counter()
        source = generate({e.symbol: _renamed(f, e.symbol)}, self._tmp / e.key[:24], e.symbol)
        assert self._pool is not None
        return self._pool.submit(self._compile, e, source, f.n_instructions())

    def _compile(self, e: KernelEntry, source: Path, instructions: int) -> None:
        """Compile one kernel into its entry under the entry's lock (no CasADi calls here)."""
        from .codegen import compile_library

        e.directory.mkdir(parents=True, exist_ok=True)
        with file_lock(e.directory / ".lock"):
            if self.is_sound(e.key):  # built meanwhile by another process
                return
            os.replace(source, e.directory / source.name)
            flags = [*self.flags, f"-Wl,-soname,{e.library.name}"]
            seconds = compile_library(e.directory / source.name, e.library, flags)
            meta: dict[str, Any] = {
                "key": e.key,
                "symbol": e.symbol,
                "flags": flags,
                "instructions": instructions,
                "compile_time_s": seconds,
                "library_bytes": e.library.stat().st_size,
                "library_sha256": file_sha256(e.library),
            }
            write_json(e.directory / "meta.json", meta, indent=1)  # last: validates it
            self.compiled[e.key] = seconds

    def link_args(self, directory: Path) -> list[str]:
        """Linker inputs of a skeleton in ``directory``: the used kernels' libraries and a
        run path to them relative to ``directory`` (``$ORIGIN/…``)."""
        entries = sorted(self.used.values(), key=lambda e: e.key)
        if not entries:
            return []
        here = Path(directory).resolve()
        rpath = ":".join("$ORIGIN/" + os.path.relpath(e.directory.resolve(), here) for e in entries)
        return [*(str(e.library) for e in entries), f"-Wl,-rpath,{rpath}"]

    def facts(self) -> dict[str, Any]:
        """What the last build linked and what this object compiled."""
        return {
            "kernels": len(self.used),
            "kernels_compiled": len(self.compiled),
            "kernels_compile_s": sum(self.compiled.values()),
            "kernels_compile_wall_s": self.compile_wall_s,
        }
