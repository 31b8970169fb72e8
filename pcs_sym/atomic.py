"""Atomic file output: write to a temporary name in the same folder, then rename.

A reader never sees a half-written file and a process that has the old file open
(a loaded shared library, say) keeps its copy: ``os.replace`` swaps the directory
entry, it does not overwrite the bytes in place.

>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> write_text(folder / "a.txt", "hello")
PosixPath('...a.txt')
>>> (folder / "a.txt").read_text()
'hello'
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

__all__ = [
    "atomic_path",
    "write_text",
    "write_bytes",
    "write_json",
    "copy_file",
    "save_figure",
    "save_npz",
    "file_lock",
    "replace_with",
]


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    The temporary name keeps ``path``'s suffix (``suffix`` overrides it), so writers
    that choose a format by extension (matplotlib, NumPy) still do. On an exception
    the temporary file is removed and ``path`` is left as it was.
    """
    target = Path(path)
    ext = target.suffix if suffix is None else suffix
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{target.stem}.", suffix=f".tmp{ext}", dir=target.parent
    )
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def _write(path: str | os.PathLike[str], mode: str, data: Any) -> Path:
    with atomic_path(path) as tmp, open(tmp, mode) as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    return Path(path)


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) atomically; returns the path."""
    return _write(path, "w", text)


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` atomically; returns the path."""
    return _write(path, "wb", data)


def write_json(path: str | os.PathLike[str], obj: Any, indent: int | None = 2) -> Path:
    """Write ``obj`` as JSON atomically; returns the path."""
    return write_text(path, json.dumps(obj, indent=indent) + "\n")


def copy_file(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> Path:
    """Copy ``src`` to ``dst`` through a temporary file and a rename (never in place)."""
    with atomic_path(dst) as tmp:
        shutil.copyfile(src, tmp)
    return Path(dst)


def save_figure(fig: Any, path: str | os.PathLike[str], **kwargs: Any) -> Path:
    """``fig.savefig`` to a temporary name, then rename (format from ``path``'s suffix)."""
    target = Path(path)
    kwargs.setdefault("format", target.suffix.lstrip(".") or None)
    with atomic_path(target) as tmp:
        fig.savefig(tmp, **kwargs)
    return target


def save_npz(path: str | os.PathLike[str], **arrays: Any) -> Path:
    """``numpy.savez_compressed`` atomically (``path`` should end in ``.npz``)."""
    import numpy as np

    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return Path(path)


@contextlib.contextmanager
def file_lock(
    path: str | os.PathLike[str], on_wait: Callable[[], None] | None = None
) -> Iterator[IO[str]]:
    """Hold an exclusive ``fcntl`` lock on ``path`` (created if missing) for the block.

    Used per cache entry, so two processes building the same library do not both
    build: the second waits, then finds the finished entry (and per sweep folder).
    ``on_wait`` is called once, before waiting, when another process holds the lock.
    """
    lock = Path(path)
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "a+") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            if on_wait is not None:
                on_wait()
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield fh
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def replace_with(path: str | os.PathLike[str], writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp)`` on a temporary path beside ``path``, then rename it into place."""
    with atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)
