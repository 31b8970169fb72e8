"""Section kernels compiled once, linked by every library that calls them.

A generated skeleton (the closed loop's ``cl_f`` and ``jac_cl_f``, MX over the section
kernels) used to carry the kernels' code, most of its C and of gcc's time, although the
kernels do not depend on N nor on the model beyond its strain basis, quadrature and rest
strain. Here each kernel is a cache entry of its own,

    <cache>/kernels/<k>/libpcsk_<k>.so,   k = the first 24 hex digits of its key
                                          (:func:`pcs_sym.cache.entry_key` of the serialized
                                          Function and the flags),

exporting the symbol ``pcsk_<k>`` (and naming its library so: the loader matches it by name).
While a skeleton is built inside :meth:`KernelLibrary.build` the passes call the kernels'
compiled libraries (:mod:`pcs_sym.algorithms.linkage`); CasADi generates an ``extern``
declaration for such a call, and the skeleton is linked against the kernels' libraries with a
run path relative to its own folder (the cache can move as a whole).

A kernel that is missing is generated when the build meets it and compiled in the background
(one gcc per core). Meanwhile the build goes on over a stand-in: a small library with the
kernel's inputs, outputs and work sizes (read from the kernel's generated C) whose call is an
error, enough for CasADi to generate the skeleton against it. The skeleton is compiled while the
kernels are, and linked when they are done (:meth:`KernelLibrary.wait`), after their work sizes
have been checked against the stand-ins'.

The kernels are compiled at -O1 (:data:`KERNEL_FLAGS`), like the model's library: with the
kernels at -O0 a cold build took 0.4–0.6 of the time but the loop's calls were 1.1–1.6×
slower (``python benchmarks/kernels_bench.py``, ``benchmarks/results/kernels.md``, against the
kernels inlined at -O1). Their compilation is paid once per rod (strain basis, quadrature,
rest strain), not per loop.
"""

from __future__ import annotations

import os
import re
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import casadi as ca

from .algorithms.linkage import resolving
from .atomic import copy_file, write_text
from .cache import Entry, announce, entry_key, library_name, load_external
from .errors import CodegenError

__all__ = ["KERNEL_FLAGS", "KernelLibrary"]

#: Flags of the kernels' libraries (``-Wl,-soname`` is added per kernel).
KERNEL_FLAGS = ["-O1", "-fPIC", "-shared"]


def symbol(e: Entry) -> str:
    """The symbol a kernel's library exports (``lib<symbol>.so``: the loader matches it)."""
    return e.library_name[3:-3]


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
        self.used: dict[str, Entry] = {}
        #: kernels compiled by this object: key → compile seconds
        self.compiled: dict[str, float] = {}
        #: unsound entries met (damaged library, bad meta.json): key → why, rebuilt
        self.rebuilt: dict[str, str] = {}
        #: seconds spent waiting for them (:meth:`wait`)
        self.wait_s = 0.0
        self._jobs: dict[str, Future[None]] = {}
        self._standins: dict[str, ca.Function] = {}
        self._pool: ThreadPoolExecutor | None = None
        self._tmp_dir: tempfile.TemporaryDirectory[str] | None = None
        self._keys: dict[int, tuple[ca.Function, str]] = {}
        self._externals: dict[str, ca.Function] = {}

    # ------------------------------------------------------------------ keys, entries

    def key(self, f: ca.Function) -> str:
        """Content key of a kernel (serialized Function, flags; :func:`entry_key`)."""
        known = self._keys.get(id(f))
        if known is not None and known[0] is f:
            return known[1]
        key = entry_key("kernel", f.serialize(), self.flags)
        self._keys[id(f)] = (f, key)
        return key

    def entry(self, key: str) -> Entry:
        return Entry("kernel", key, self.root / key[:24], library_name("kernel", key))

    def is_sound(self, key: str) -> bool:
        """The entry exists, is complete, and its library matches its recorded digest."""
        return self.entry(key).check()[0] is not None

    # ------------------------------------------------------------------ resolving

    def resolve(self, f: ca.Function) -> ca.Function:
        """The kernel's compiled library as an external. Inside :meth:`build`, a missing
        kernel is compiled in the background and its stand-in returned; elsewhere ``f``."""
        key = self.key(f)
        ext = self._externals.get(key)
        if ext is None:
            e = self.entry(key)
            if not self.is_sound(key):
                if self._pool is None:
                    return f
                ext = self._standin(e, f)
            else:
                ext = load_external(symbol(e), e.library)
            self._externals[key] = ext
        self.used[key] = self.entry(key)
        return ext

    def build(self, make: Callable[[], dict[str, ca.Function]]) -> dict[str, ca.Function]:
        """``make()`` with every kernel call resolved to a compiled kernel or, while it
        compiles, its stand-in; call :meth:`wait` before linking or loading the result.
        ``make`` must build afresh (no graphs memoized outside the current
        :func:`~pcs_sym.algorithms.linkage.generation`)."""
        self.used = {}
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=self.workers)
        with resolving(self.resolve):
            functions = make()
        # link only what the graphs call (a pass may have met kernels no output needs)
        called = {g.name() for fn in functions.values() for g in fn.find_functions()}
        self.used = {k: e for k, e in self.used.items() if symbol(e) in called}
        return functions

    def wait(self) -> None:
        """Wait for the kernels compiling; check each against its stand-in; clean up."""
        start = time.perf_counter()
        try:
            for key, job in self._jobs.items():
                job.result()
                e, standin = self.entry(key), self._standins[key]
                real = load_external(symbol(e), e.library)
                if _signature(real) != _signature(standin):
                    raise CodegenError(f"kernel library: {e.library} does not match its stand-in")
                self._externals[key] = real
        finally:
            self.close()
            self.wait_s += time.perf_counter() - start

    def close(self) -> None:
        """Stop the pool (after the running compilers) and remove the temporary files."""
        if self._pool is not None:  # on an error: the queued compilers are not started
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._tmp_dir is not None:
            self._tmp_dir.cleanup()
            self._tmp_dir = None
        self._jobs, self._standins = {}, {}

    def __enter__(self) -> KernelLibrary:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ compiling

    def _standin(self, e: Entry, f: ca.Function) -> ca.Function:
        """Generate the kernel's C here (CasADi in this thread), start its compilation in
        the pool, and return its stand-in."""
        from .codegen import _renamed, compile_library, generate

        if self._pool is None:
            raise CodegenError("kernel library: a stand-in outside build()")
        if self._tmp_dir is None:
            try:
                self.root.mkdir(parents=True, exist_ok=True)
                self._tmp_dir = tempfile.TemporaryDirectory(prefix=".kernels-", dir=self.root)
            except OSError as exc:
                raise CodegenError(f"cache: cannot write {self.root} ({exc.strerror})") from None
        folder = Path(self._tmp_dir.name) / e.key[:24]
        name = symbol(e)
        source = generate({name: _renamed(f, name)}, folder, name)
        self._jobs[e.key] = self._pool.submit(self._compile, e, source, f.n_instructions())
        stub = write_text(
            folder / f"{name}_standin.c", _standin_source(name, f, source.read_text())
        )
        compile_library(stub, stub.with_suffix(".so"), ["-O0", "-fPIC", "-shared"])
        self._standins[e.key] = load_external(name, stub.with_suffix(".so"))
        return self._standins[e.key]

    def _compile(self, e: Entry, source: Path, instructions: int) -> None:
        """Compile one kernel into its entry under the entry's lock (no CasADi calls here)."""
        from .codegen import compile_library

        with e.lock():
            meta, why = e.check()
            if meta is not None:  # built meanwhile by another process
                return
            if why is not None:  # damaged (said here, under the lock: never a build under way)
                announce(e, why)
                self.rebuilt[e.key] = why
            flags = [*self.flags, f"-Wl,-soname,{e.library.name}"]
            try:
                e.invalidate()
                target = copy_file(source, e.directory / source.name)
                seconds = compile_library(target, e.library, flags)
                e.record(
                    symbol=symbol(e), flags=flags, instructions=instructions, compile_time_s=seconds
                )
            except OSError as exc:
                raise CodegenError(f"cache: cannot write {e.directory} ({exc.strerror})") from None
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
            "kernels_wait_s": self.wait_s,
        }


def _signature(f: ca.Function) -> tuple[Any, ...]:
    """What a skeleton generated against ``f`` depends on: I/O, names and work sizes."""
    io = [(f.sparsity_in(i).compress(), f.name_in(i)) for i in range(f.n_in())]
    io += [(f.sparsity_out(i).compress(), f.name_out(i)) for i in range(f.n_out())]
    return (tuple(map(str, io)), f.sz_arg(), f.sz_res(), f.sz_iw(), f.sz_w())


_WORK = re.compile(r"\*sz_(arg|res|iw|w) = (\d+);")


def _standin_source(symbol: str, f: ca.Function, generated: str) -> str:
    """C of a library with ``symbol``'s interface (CasADi's external API: inputs, outputs,
    names, sparsity, work sizes as the kernel's generated C reports them) whose call fails."""
    start = generated.find(f"int {symbol}_work(")
    body = generated[start : generated.find("}", start)] if start >= 0 else ""
    sizes = dict(_WORK.findall(body))
    if start < 0 or set(sizes) != {"arg", "res", "iw", "w"}:
        raise CodegenError(f"kernel library: no work sizes in the generated C of {symbol}")

    def table(kind: str, n: int, value: Callable[[int], str], ctype: str) -> str:
        rows = ", ".join(value(i) for i in range(n))
        return f"static {ctype} {kind}[{max(n, 1)}] = {{{rows or 0}}};"

    sp_in = [f.sparsity_in(i).compress() for i in range(f.n_in())]
    sp_out = [f.sparsity_out(i).compress() for i in range(f.n_out())]
    lines = ["#define casadi_int long long int"]
    for kind, pats in (("sin", sp_in), ("sout", sp_out)):
        for i, pat in enumerate(pats):
            lines.append(f"static const casadi_int {kind}{i}[] = {{{', '.join(map(str, pat))}}};")
    lines += [
        table("names_in", f.n_in(), lambda i: f'"{f.name_in(i)}"', "const char*"),
        table("names_out", f.n_out(), lambda i: f'"{f.name_out(i)}"', "const char*"),
        table("sp_in", f.n_in(), lambda i: f"sin{i}", "const casadi_int*"),
        table("sp_out", f.n_out(), lambda i: f"sout{i}", "const casadi_int*"),
        f"int {symbol}(const double** arg, double** res, casadi_int* iw, double* w, int m)"
        " { return 1; }",
        f"int {symbol}_checkout(void) {{ return 0; }}",
        f"void {symbol}_release(int m) {{}}",
        f"void {symbol}_incref(void) {{}}",
        f"void {symbol}_decref(void) {{}}",
        f"casadi_int {symbol}_n_in(void) {{ return {f.n_in()}; }}",
        f"casadi_int {symbol}_n_out(void) {{ return {f.n_out()}; }}",
        f"double {symbol}_default_in(casadi_int i) {{ return 0; }}",
        f"const char* {symbol}_name_in(casadi_int i) "
        f"{{ return i >= 0 && i < {f.n_in()} ? names_in[i] : 0; }}",
        f"const char* {symbol}_name_out(casadi_int i) "
        f"{{ return i >= 0 && i < {f.n_out()} ? names_out[i] : 0; }}",
        f"const casadi_int* {symbol}_sparsity_in(casadi_int i) "
        f"{{ return i >= 0 && i < {f.n_in()} ? sp_in[i] : 0; }}",
        f"const casadi_int* {symbol}_sparsity_out(casadi_int i) "
        f"{{ return i >= 0 && i < {f.n_out()} ? sp_out[i] : 0; }}",
        f"int {symbol}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, "
        "casadi_int* sz_w) {",
        *(f"  if (sz_{k}) *sz_{k} = {sizes[k]};" for k in ("arg", "res", "iw", "w")),
        "  return 0;",
        "}",
    ]
    return "\n".join(lines) + "\n"
