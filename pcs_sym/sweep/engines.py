"""Execution engines: serial (the reference), a plain process pool, and Dask.

Each engine runs ``fn(payload)`` for every payload and yields ``(position, result)``
as jobs finish, in completion order; an exception raised *by the engine* (a worker
that died, a broken pool) is yielded in place of the result, so the caller records
that job as failed and goes on. The job function itself never raises
(:func:`pcs_sym.sweep.tasks.run_job`).

- :class:`SerialEngine`: a loop in this process (``--workers 0``): the reference
  and the debugging engine (breakpoints and tracebacks work).
- :class:`DaskEngine`: ``dask.distributed``; a ``LocalCluster`` of ``workers``
  single-threaded processes, or the scheduler at ``address`` (a real cluster).
- :class:`ProcessPoolEngine`: ``concurrent.futures.ProcessPoolExecutor``, the
  baseline against which the benchmark measures Dask's per-job overhead; its workers
  exit when the parent dies (:func:`die_with_parent`).
"""

from __future__ import annotations

import logging
import os
import sys
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from typing import Any

__all__ = [
    "Engine",
    "SerialEngine",
    "ProcessPoolEngine",
    "DaskEngine",
    "make_engine",
    "die_with_parent",
]

Job = Callable[[Any], Any]


class Engine:
    """Base class: a context manager with :meth:`run`."""

    name = "engine"
    workers = 1

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        """Release workers (idempotent)."""

    def run(self, fn: Job, payloads: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        raise NotImplementedError


class SerialEngine(Engine):
    """Every job in this process, one after the other, in order."""

    name = "serial"

    def run(self, fn: Job, payloads: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        for i, payload in enumerate(payloads):
            yield i, fn(payload)


class ProcessPoolEngine(Engine):
    """``concurrent.futures.ProcessPoolExecutor`` with ``workers`` spawned processes."""

    name = "processes"

    def __init__(self, workers: int) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.workers = workers
        self._pool: Any = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=die_with_parent,
            initargs=(os.getpid(),),
        )

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def run(self, fn: Job, payloads: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        from concurrent.futures import as_completed

        futures = {self._pool.submit(fn, p): i for i, p in enumerate(payloads)}
        try:
            for fut in as_completed(futures):
                try:
                    yield futures[fut], fut.result()
                except Exception as exc:  # a worker died (BrokenProcessPool): record, go on
                    yield futures[fut], exc
        finally:
            for fut in futures:
                fut.cancel()


def die_with_parent(parent: int, poll_s: float = 1.0) -> None:
    """In a worker process: exit when the process ``parent`` is gone.

    A pool's workers otherwise outlive a parent that was killed (``kill -9``, an OOM
    kill) and go on computing jobs nobody collects. On Linux the kernel sends SIGKILL
    at the parent's death (``prctl(PR_SET_PDEATHSIG)``); elsewhere, and as a fallback, a
    daemon thread checks every ``poll_s`` seconds that the parent is still ours.
    """
    import threading

    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):  # no prctl: the thread below still watches
            pass
    if os.getppid() != parent:  # died before the signal was armed
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        os._exit(1)

    threading.Thread(target=watch, name="pcs-sym-parent-watch", daemon=True).start()


class DaskEngine(Engine):
    """``dask.distributed``: a ``LocalCluster`` (``workers`` processes) or ``address``.

    The dashboard link (when the scheduler serves one; it needs ``bokeh``) is
    printed on stderr. A worker that dies is replaced and its running job retried by
    the scheduler; a job whose workers keep dying comes back as ``KilledWorker``.
    """

    name = "dask"

    def __init__(
        self,
        workers: int | None = None,
        address: str | None = None,
        *,
        announce: Callable[[str], None] | None = None,
    ) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:  # pragma: no cover - dask is a dependency
            from ..errors import UsageError

            raise UsageError(
                "--workers/--scheduler: dask.distributed is not installed "
                "(pip install 'dask[distributed]'), or use --workers 0"
            ) from None
        say = announce or (lambda text: sys.stderr.write(text + "\n"))
        self._cluster: Any = None
        if address is None:
            n = workers or os.cpu_count() or 1
            self._cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                # shutdown heartbeat races are noise; a job's errors are in its row
                silence_logs=logging.CRITICAL,
            )
            self._client: Any = Client(self._cluster)
        else:
            try:
                self._client = Client(address, timeout="10s")
            except (OSError, TimeoutError) as exc:
                from ..errors import UsageError

                raise UsageError(f"--scheduler: cannot connect to {address}: {exc}") from None
        info = self._client.scheduler_info()
        self.workers = len(info.get("workers", {})) or (workers or 1)
        where = "LocalCluster" if address is None else address
        say(f"pcs-sym: dask: {where}, {self.workers} workers")
        if "dashboard" in info.get("services", {}):
            say(f"pcs-sym: dask dashboard: {self._client.dashboard_link}")
        else:
            say("pcs-sym: dask dashboard: not served (install bokeh for it)")

    @property
    def client(self) -> Any:
        return self._client

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def run(self, fn: Job, payloads: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        from distributed import as_completed

        tag = uuid.uuid4().hex[:8]
        keys = [
            f"pcs-sym-job-{p.get('id', i) if isinstance(p, dict) else i}-{tag}"
            for i, p in enumerate(payloads)
        ]
        # one message for all jobs; results gathered as they complete, in batches
        submitted = self._client.map(fn, list(payloads), key=keys, pure=False)
        futures = {f.key: i for i, f in enumerate(submitted)}
        try:
            for batch in as_completed(submitted).batches():
                ok = [f for f in batch if f.status == "finished"]
                try:
                    values = self._client.gather(ok) if ok else []
                except Exception:  # one result lost on the way: fetch them one by one
                    values = [_result_or_error(f) for f in ok]
                for fut, value in zip(ok, values, strict=True):
                    yield futures[fut.key], value
                for fut in batch:
                    if fut.status != "finished":  # the engine's error: KilledWorker, lost comm
                        yield futures[fut.key], fut.exception()
                    fut.release()
        finally:
            pending = [f for f in submitted if not f.done()]
            if pending and self._client is not None:
                self._client.cancel(pending)


def _result_or_error(fut: Any) -> Any:
    try:
        return fut.result()
    except Exception as exc:
        return exc


def make_engine(
    workers: int | None = None,
    scheduler: str | None = None,
    engine: str | None = None,
    announce: Callable[[str], None] | None = None,
) -> Engine:
    """``workers = 0`` → serial; ``scheduler`` → that Dask cluster; else a LocalCluster.

    ``engine = "processes"`` picks the plain process pool (``workers`` processes).
    """
    from ..errors import UsageError

    if workers is not None and workers < 0:
        raise UsageError(f"--workers: expected a non-negative integer, got {workers}")
    if scheduler is not None and workers is not None:
        raise UsageError("--workers and --scheduler: give one (the cluster has its workers)")
    if engine not in (None, "dask", "processes", "serial"):
        raise UsageError(f"--engine: expected dask, processes or serial, got {engine!r}")
    if engine == "serial" or (workers == 0 and scheduler is None):
        return SerialEngine()
    if engine == "processes":
        if scheduler is not None:
            raise UsageError("--engine processes runs on this machine; drop --scheduler")
        return ProcessPoolEngine(workers or os.cpu_count() or 1)
    return DaskEngine(workers=workers, address=scheduler, announce=announce)
