"""The compiled-library cache: one key recipe, lock, ``meta.json``, check and loader.

Every compiled library (the model's, :mod:`pcs_sym.codegen`; a closed loop's,
:mod:`pcs_sym.integrators`; a section kernel's, :mod:`pcs_sym.kernel_library`; an OCP's,
:mod:`ocp.compiled`) is an :class:`Entry` under :func:`cache_root`::

    <key[:24]>/           kind "model"    (pcs_dynamics.so)
    loops/<key[:24]>/     kind "loop"     (pcs_loop.so)
    kernels/<key[:24]>/   kind "kernel"   (libpcsk_<key[:24]>.so)
    ocp/<key[:24]>/       kind "ocp"      (ocp_<key[:12]>.so)

An entry holds its library, its C source, ``.lock`` (the builder holds it, others wait) and
``meta.json``, written last, so an entry without it is unfinished. The key
(:func:`entry_key`) digests the kind, the cache format, CasADi's version, the machine, what
the library is made of and its flags, and for ``-march=native`` / ``-mcpu=native`` the host
CPU with its instruction-set flags (:func:`host`). An entry is used only when its
``meta.json`` names its kind and key and the library's size and SHA-256 are those recorded at
build time (:meth:`Entry.check`); otherwise it is rebuilt with one line on stderr
(:func:`announce`).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import platform
import shutil
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca

from .atomic import file_lock, write_json
from .errors import CodegenError

__all__ = [
    "FORMAT",
    "KINDS",
    "Entry",
    "announce",
    "cache_root",
    "clear",
    "entries",
    "entry_key",
    "file_sha256",
    "host",
    "library_name",
    "load_external",
]

#: Bump when the entry layout or ``meta.json`` changes (every key changes with it).
FORMAT = 2
#: Kind → sub-folder of the cache root ("" for the model libraries at the top level).
KINDS = {"loop": "loops", "ocp": "ocp", "model": "", "kernel": "kernels"}


def cache_root() -> Path:
    """``$PCS_SYM_CACHE`` or ``~/.cache/pcs-sym/codegen`` (``$XDG_CACHE_HOME`` honoured)."""
    env = os.environ.get("PCS_SYM_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pcs-sym" / "codegen"


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes (read in 1 MiB chunks)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _cpuinfo() -> list[str]:
    try:
        return Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return []


def host() -> str:
    """The host's machine, CPU model and instruction-set flags (Linux ``/proc/cpuinfo``;
    elsewhere :func:`platform.processor`): what ``-march=native`` code depends on."""
    keep = sorted(
        {ln for ln in _cpuinfo() if ln.startswith(("model name", "flags", "Features", "CPU part"))}
    )
    return "\n".join([platform.machine(), *(keep or [platform.processor()])])


def host_name() -> str:
    """Machine and CPU model, one line (recorded in ``meta.json``)."""
    for line in _cpuinfo():
        if line.startswith("model name"):
            return f"{platform.machine()} {line.split(':', 1)[1].strip()}"
    return f"{platform.machine()} {platform.processor()}".strip()


def native(flags: Sequence[str]) -> bool:
    """Whether ``flags`` make machine-specific code (``-march=native``, ``-mcpu=native``)."""
    return any(f.startswith(("-march=native", "-mcpu=native")) for f in flags)


def entry_key(kind: str, payload: Any, flags: Sequence[str]) -> str:
    """SHA-256 of an entry's kind, :data:`FORMAT`, CasADi's version, the machine, ``payload``
    (what the library is made of, JSON) and ``flags``; with native flags, :func:`host` too."""
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    text = json.dumps(
        {
            "kind": kind,
            "format": FORMAT,
            "casadi": str(getattr(ca, "__version__", "")),
            "machine": platform.machine(),
            "host": host() if native(flags) else "",
            "flags": list(flags),
            "payload": payload,
        },
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()


def announce(entry: Entry, reason: str) -> None:
    """The one line on stderr saying an unsound entry is rebuilt, and why."""
    print(f"pcs-sym: cache: {reason}; rebuilding {entry.directory}", file=sys.stderr)


def load_external(symbol: str, library: Path) -> ca.Function:
    """``casadi.external(symbol, library)``; a library that does not load is a CodegenError."""
    try:
        return ca.external(symbol, str(library))
    except RuntimeError as exc:
        raise CodegenError(f"load {library}: {str(exc).strip().splitlines()[-1]}") from None


def library_name(kind: str, key: str) -> str:
    """The file name of an entry's library."""
    return {
        "model": "pcs_dynamics.so",
        "loop": "pcs_loop.so",
        "kernel": f"libpcsk_{key[:24]}.so",
        "ocp": f"ocp_{key[:12]}.so",
    }[kind]


@dataclass(frozen=True)
class Entry:
    """One cache entry: its kind, key, folder and library file name."""

    kind: str
    key: str
    directory: Path
    library_name: str

    @classmethod
    def at(cls, kind: str, key: str, cache: Path | str | None = None) -> Entry:
        """The entry of ``key`` under the cache root ``cache`` (default :func:`cache_root`)."""
        root = Path(cache) if cache is not None else cache_root()
        return cls(kind, key, root / KINDS[kind] / key[:24], library_name(kind, key))

    @property
    def library(self) -> Path:
        return self.directory / self.library_name

    @property
    def meta_path(self) -> Path:
        return self.directory / "meta.json"

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the entry's lock (its folder is created): one builder per entry."""
        stack = contextlib.ExitStack()
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            stack.enter_context(file_lock(self.directory / ".lock"))
        except OSError as exc:
            raise CodegenError(
                f"cache: cannot create or lock {self.directory} ({exc.strerror})"
            ) from None
        with stack:
            yield

    def check(self) -> tuple[dict[str, Any] | None, str | None]:
        """(meta, None) for a sound entry, else (None, why it is not; None if absent).

        Sound: ``meta.json`` parses, names this kind and key, and the library's size and
        SHA-256 are those recorded at build time (a truncated library would crash the
        process on loading, with a bus error and no message; a changed one would compute
        something else).
        """
        library = self.library
        if not self.meta_path.exists():
            return None, (f"meta.json missing beside {library.name}" if library.exists() else None)
        try:
            meta = json.loads(self.meta_path.read_text())
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            return None, f"meta.json unreadable ({type(exc).__name__})"
        needed = ("kind", "key", "library_bytes", "library_sha256")
        if not isinstance(meta, dict) or any(k not in meta for k in needed):
            return None, "meta.json incomplete (no kind, key or library digest)"
        if meta["kind"] != self.kind or meta["key"] != self.key:
            return None, "meta.json describes another build"
        try:
            size = library.stat().st_size
            if size != meta["library_bytes"]:
                return None, (
                    f"cached library {library.name} has {size} bytes, "
                    f"{meta['library_bytes']} recorded at build time"
                )
            if file_sha256(library) != meta["library_sha256"]:
                return None, f"cached library {library.name}: SHA-256 differs from the build's"
        except OSError:
            return None, f"cached library {library.name} missing"
        return meta, None

    def invalidate(self) -> None:
        """Remove ``meta.json`` (the entry is unfinished until :meth:`record`)."""
        self.meta_path.unlink(missing_ok=True)

    def record(self, **facts: Any) -> dict[str, Any]:
        """Write ``meta.json`` (last: it validates the entry) with the library's digest."""
        meta = {
            "format": FORMAT,
            "kind": self.kind,
            "key": self.key,
            "library": self.library_name,
            "library_bytes": self.library.stat().st_size,
            "library_sha256": file_sha256(self.library),
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "host": host_name(),
            "casadi": str(getattr(ca, "__version__", "")),
            **facts,
        }
        write_json(self.meta_path, meta, indent=1)
        return meta


# ---------------------------------------------------------------- pcs-sym cache info|clear


def _folders(root: Path) -> Iterator[tuple[str, Path]]:
    """(kind, folder) of every entry under ``root`` (hidden names are builds in progress)."""
    reserved = {sub for sub in KINDS.values() if sub}
    for kind, sub in KINDS.items():
        base = root / sub
        if not base.is_dir():
            continue
        for folder in sorted(base.iterdir()):
            if folder.is_dir() and not folder.name.startswith(".") and folder.name not in reserved:
                yield kind, folder


def _entry_of(kind: str, folder: Path) -> tuple[Entry, dict[str, Any]]:
    try:
        meta = json.loads((folder / "meta.json").read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        meta = {}
    meta = meta if isinstance(meta, dict) else {}
    key, name = meta.get("key"), meta.get("library")
    key = key if isinstance(key, str) else folder.name
    name = name if isinstance(name, str) else library_name(kind, key)
    return Entry(kind, key, folder, name), meta


def _size(folder: Path) -> int:
    total = 0
    for path in folder.rglob("*"):
        with contextlib.suppress(OSError):
            if path.is_file():
                total += path.stat().st_size
    return total


def entries(cache: Path | str | None = None) -> list[dict[str, Any]]:
    """Every entry under the cache root: ``kind``, ``key``, ``directory``, ``size`` (bytes),
    ``created``, ``sound`` and ``check`` ("passed" or why not). A loop's check includes its
    kernels (it is linked against them)."""
    root = Path(cache) if cache is not None else cache_root()
    kernels: dict[str, str | None] = {}
    rows = []
    for kind, folder in _folders(root):
        entry, meta = _entry_of(kind, folder)
        _, why = entry.check()
        if why is None and not entry.library.exists():
            why = "unfinished (no library)"
        elif why is None and folder.name != entry.key[:24]:
            why = "folder does not match the key in meta.json"
        if why is None and kind == "loop":
            for k in meta.get("kernels") or []:
                if k not in kernels:
                    dep = Entry.at("kernel", k, root)
                    kernels[k] = dep.check()[1] if dep.library.exists() else "missing"
                if kernels[k] is not None:
                    why = f"kernel {k[:24]}: {kernels[k]}"
                    break
        rows.append(
            {
                "kind": kind,
                "key": entry.key,
                "directory": str(folder),
                "size": _size(folder),
                "created": meta.get("created"),
                "sound": why is None,
                "check": "passed" if why is None else why,
            }
        )
    return rows


def clear(cache: Path | str | None = None) -> dict[str, Any]:
    """Remove every entry: under its lock, ``meta.json`` first (so no half-removed entry
    looks sound), then the folder renamed out of the way and deleted. Returns ``removed``
    (entries) and ``freed_bytes``."""
    root = Path(cache) if cache is not None else cache_root()
    removed, freed = 0, 0
    trash = root / f".trash-{os.getpid()}"
    for kind, folder in list(_folders(root)):  # loops before the kernels they link
        entry, _ = _entry_of(kind, folder)
        size = _size(folder)
        with entry.lock():
            try:
                entry.invalidate()
                trash.mkdir(exist_ok=True)
                os.replace(folder, trash / f"{kind}-{folder.name}")
            except OSError as exc:
                raise CodegenError(f"cache: cannot remove {folder} ({exc.strerror})") from None
        removed, freed = removed + 1, freed + size
    if trash.exists():
        shutil.rmtree(trash, ignore_errors=True)
    return {"cache": str(root), "removed": removed, "freed_bytes": freed}
