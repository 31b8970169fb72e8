"""`sweep`: expand a spec into jobs, skip the finished ones, run the rest, write the table.

Nothing is lost: each job's row (and ``.npz``) is written atomically as soon as it
finishes; a rerun with the same ``out`` skips every finished job and reruns the
failed ones only with ``retry_failed``; an interruption (Ctrl-C, a killed worker)
loses at most the jobs that were running, and the table is written on the way out.
One sweep at a time works in a folder (a file lock; a second waits, then skips what the
first finished), and a folder holding another spec's jobs is refused, not overwritten.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..atomic import file_lock, write_json
from ..errors import UsageError
from .engines import Engine, make_engine
from .jobs import Job, expand
from .spec import SweepSpec, job_config_data, job_task_options, load_spec, spec_from_dict
from .table import ResultStore, versions, write_table
from .tasks import check_task_options, run_job

#: The lock file in ``--out`` that one sweep at a time holds.
LOCK_NAME = ".lock"

__all__ = ["SweepResult", "sweep", "job_payload", "check_same_sweep", "LOCK_NAME"]


@dataclass
class SweepResult:
    """What a sweep did: counts over the spec's jobs, the table's path, the rows."""

    jobs: int
    done: int
    failed: int
    skipped: int
    ran: int
    table: str
    wall_time_s: float
    engine: str
    workers: int
    rows: list[dict[str, Any]] = field(repr=False, default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """The JSON of ``pcs-sym sweep --json``."""
        return {
            "jobs": self.jobs,
            "done": self.done,
            "failed": self.failed,
            "skipped": self.skipped,
            "ran": self.ran,
            "table": self.table,
            "wall_time_s": self.wall_time_s,
            "engine": self.engine,
            "workers": self.workers,
        }


def _as_spec(spec: SweepSpec | Mapping[str, Any] | str | os.PathLike[str]) -> SweepSpec:
    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, Mapping):
        return spec_from_dict(spec)
    return load_spec(spec)


def job_payload(spec: SweepSpec, job: Job) -> dict[str, Any]:
    """The plain-data payload :func:`~pcs_sym.sweep.tasks.run_job` receives."""
    return {
        "id": job.id,
        "index": job.index,
        "values": dict(job.values),
        "task": spec.task,
        "options": job_task_options(spec, job.values),
        "config": job_config_data(spec, job.values),
    }


def _engine_failure(payload: Mapping[str, Any], exc: BaseException) -> dict[str, Any]:
    row = {"job": payload["id"], "index": payload["index"], **payload["values"]}
    message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    row.update(status="failed", error=f"engine: {message}", error_type=type(exc).__name__)
    row["wall_time_s"] = None
    return {"row": row, "arrays": {}}


def sweep(
    spec: SweepSpec | Mapping[str, Any] | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    engine: str | Engine | None = None,
    retry_failed: bool = False,
    progress: bool = False,
    table_format: str = "auto",
    limit: int | None = None,
    announce: Callable[[str], None] | None = None,
) -> SweepResult:
    """Run every job of a sweep spec, resumably, on a serial loop, processes, or Dask.

    Parameters
    ----------
    spec : SweepSpec, dict or path
        The spec (see :mod:`pcs_sym.sweep.spec`); a dict's ``config`` file is relative
        to the working directory, a file's to the file.
    out : path
        The results folder; a rerun with the same folder skips finished jobs.
    workers : int, optional
        0: serial in this process; N: a Dask ``LocalCluster`` of N processes
        (default: one per core).
    scheduler : str, optional
        A Dask scheduler address (``tcp://host:8786``): run on that cluster.
    engine : str or Engine, optional
        "dask" (default), "processes" (a plain process pool) or "serial", or an
        :class:`~pcs_sym.sweep.engines.Engine` already started (left open).
    retry_failed : bool
        Rerun the jobs recorded as failed in ``out``.
    progress : bool
        A tqdm bar on stderr.
    table_format : str
        "auto" (Parquet if pyarrow is importable, else CSV), "parquet" or "csv".
    limit : int, optional
        Run at most this many of the pending jobs (the rest stay pending).

    Returns
    -------
    SweepResult

    Examples
    --------
    >>> import tempfile, pcs_sym.sweep as sw
    >>> spec = {"task": "statics", "config": {"rod": {"sections": 1, "strain_modes": "planar"}},
    ...         "grid": {"rod.youngs_modulus": [1e5, 2e5]}}
    >>> res = sw.sweep(spec, tempfile.mkdtemp(), workers=0, table_format="csv")
    >>> (res.jobs, res.done, res.failed, res.skipped)
    (2, 2, 0, 0)
    """
    start = time.perf_counter()
    spec = _as_spec(spec)
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"--out: expected a folder, got an existing file {folder}")
    if limit is not None and limit < 0:
        raise UsageError(f"limit: expected a non-negative integer, got {limit}")
    jobs = expand(spec)
    for job in jobs:  # every job's options, before any job runs or any file is written
        check_task_options(spec.task, job_task_options(spec, job.values))
    say = announce or (lambda text: sys.stderr.write(text + "\n"))

    def waiting() -> None:
        say(f"pcs-sym: sweep: another sweep is running in {folder}; waiting for it")

    # one sweep per folder at a time: a second waits, then skips what the first finished
    with file_lock(folder / LOCK_NAME, on_wait=waiting):
        return _run_locked(
            spec, jobs, folder, start, workers, scheduler, engine, retry_failed, progress,
            table_format, limit, announce,
        )  # fmt: skip


def _spec_name(metadata: Mapping[str, Any]) -> str:
    source = metadata.get("spec")
    name = source.get("name") if isinstance(source, Mapping) else None
    return repr(name) if isinstance(name, str) else "(unnamed)"


def check_same_sweep(folder: Path, spec: SweepSpec, jobs: list[Job]) -> None:
    """Refuse ``folder`` if its ``spec.json`` records jobs that ``spec`` does not have.

    Each job's row is kept by its id, but the table and ``spec.json`` are the folder's
    one sweep: a second spec there would replace them and drop the first one's rows
    from the table. The same spec, or one that only adds jobs (a longer grid), resumes.
    """
    try:
        old = json.loads((folder / "spec.json").read_text())
    except FileNotFoundError:
        return
    except (OSError, ValueError):  # unreadable, not JSON: not a record to resume from
        old = None
    recorded = old.get("jobs") if isinstance(old, dict) else None
    if not isinstance(recorded, list):
        raise UsageError(
            f"--out: {folder / 'spec.json'} is not a sweep's record; use another folder"
        )
    ids = {job.id for job in jobs}
    foreign = [j for j in recorded if not (isinstance(j, dict) and j.get("id") in ids)]
    if foreign:
        raise UsageError(
            f"--out: {folder} holds the results of another sweep (spec {_spec_name(old)}, "
            f"{len(recorded)} jobs, {len(foreign)} not in spec {spec.name!r}); "
            "use another folder, or remove it to start over"
        )


def _run_locked(
    spec: SweepSpec,
    jobs: list[Job],
    folder: Path,
    start: float,
    workers: int | None,
    scheduler: str | None,
    engine: str | Engine | None,
    retry_failed: bool,
    progress: bool,
    table_format: str,
    limit: int | None,
    announce: Callable[[str], None] | None,
) -> SweepResult:
    """The body of :func:`sweep`, with the folder's lock held."""
    check_same_sweep(folder, spec, jobs)
    store = ResultStore(folder)
    store.prepare()
    metadata = {
        "spec": spec.source,
        "task": spec.task,
        "varied": list(spec.varied),
        "base_config": spec.base_config().to_dict(),
        "versions": versions(),
        "jobs": [{"index": j.index, "id": j.id, "values": j.values} for j in jobs],
    }
    write_json(folder / "spec.json", metadata)

    finished: dict[str, dict[str, Any]] = {}
    pending: list[Job] = []
    for job in jobs:
        row = store.load(job.id)
        if row is not None and (row.get("status") == "done" or not retry_failed):
            finished[job.id] = row
        else:
            pending.append(job)
    skipped = len(finished)
    if limit is not None:
        pending = pending[:limit]

    own = not isinstance(engine, Engine)
    runner: Engine | None = None
    ran = 0
    try:
        if pending:
            runner = (
                make_engine(workers, scheduler, engine, announce)  # type: ignore[arg-type]
                if own
                else engine  # type: ignore[assignment]
            )
            assert runner is not None
            payloads = [job_payload(spec, j) for j in pending]
            bar = _bar(progress, len(payloads))
            try:
                for i, result in runner.run(run_job, payloads):
                    if isinstance(result, BaseException):
                        result = _engine_failure(payloads[i], result)
                    finished[pending[i].id] = store.save(result)
                    ran += 1
                    if bar is not None:
                        bar.update(1)
                        bar.set_postfix(failed=_count(finished, "failed"), refresh=False)
            finally:
                if bar is not None:
                    bar.close()
    finally:  # the table first (fast, needs no engine), then the engine's shutdown
        rows = [finished[j.id] for j in jobs if j.id in finished]
        table = write_table(folder, rows, spec.varied, metadata, table_format)
        if own and runner is not None:
            runner.close()
    return SweepResult(
        jobs=len(jobs),
        done=_count(finished, "done"),
        failed=_count(finished, "failed"),
        skipped=skipped,
        ran=ran,
        table=str(table),
        wall_time_s=time.perf_counter() - start,
        engine=runner.name if runner is not None else "none",
        workers=runner.workers if runner is not None else 0,
        rows=rows,
    )


def _count(rows: Mapping[str, Mapping[str, Any]], status: str) -> int:
    return sum(1 for r in rows.values() if r.get("status") == status)


def _bar(enabled: bool, total: int) -> Any:
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="job", file=sys.stderr, desc="sweep")
