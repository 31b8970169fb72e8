"""Entries of the compiled-library caches: digests, the host, the soundness check, loading.

An entry is a folder holding a shared library and ``meta.json`` (written last, so an entry
without it is unfinished). It is used only when ``meta.json`` names the expected key and the
library's size and SHA-256 match the ones recorded when it was built.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import platform
from pathlib import Path
from typing import Any

import casadi as ca

from .errors import CodegenError

__all__ = ["file_sha256", "host", "load_external", "sound_entry"]


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes (read in 1 MiB chunks)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def host() -> str:
    """Machine and CPU model (``-march=native`` code runs only where it was built)."""
    cpu = ""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    return f"{platform.machine()} {cpu or platform.processor()}"


def sound_entry(directory: Path, library: Path, key: str) -> dict[str, Any] | None:
    """meta.json of a complete entry whose library matches its recorded digest, else None."""
    try:
        meta = json.loads((directory / "meta.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(meta, dict) or meta.get("key") != key or not library.exists():
        return None
    if library.stat().st_size != meta.get("library_bytes"):
        return None
    return meta if file_sha256(library) == meta.get("library_sha256") else None


def load_external(symbol: str, library: Path) -> ca.Function:
    """``casadi.external(symbol, library)``; a library that does not load is a CodegenError."""
    try:
        return ca.external(symbol, str(library))
    except RuntimeError as exc:
        raise CodegenError(f"load {library}: {str(exc).strip().splitlines()[-1]}") from None
