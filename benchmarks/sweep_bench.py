"""Sweep throughput benchmark (not a test): serial vs Dask workers vs a plain process pool.

For two tasks on the 2-section planar arm (the paper's material, 10 N tip load, gravity):

- ``statics``: one equilibrium per job (E varied, so every job builds its own model);
- ``simulate``: 1 s of the PD + gravity-compensation loop per job (BDF, kp varied);

it runs the same jobs through ``pcs_sym.sweep`` on the serial engine, a Dask
``LocalCluster`` with 1 and with 2 worker processes, and a ``ProcessPoolExecutor``
with 2 processes, and reports jobs per second and the ratio to serial. Start-up (the
engine, then one warm-up job per worker) is excluded and reported apart. Then it
measures the per-job overhead of the engines themselves: ``--trivial`` jobs that do
nothing (``abs``) on one worker, Dask against the process pool, as a ratio.

    python benchmarks/sweep_bench.py [--jobs 6] [--trivial 200] [--json out.json]

Prints a markdown table and, with ``--json``, writes every number. The machine is
shared: the load average is printed with the table; read ratios to about ±30 %.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any

from pcs_sym.bench.tables import sweep_table
from pcs_sym.sweep import DaskEngine, ProcessPoolEngine, SerialEngine, sweep
from pcs_sym.sweep.table import versions

ROD = {"sections": 2, "strain_modes": "planar"}


def _spec(task: str, jobs: int) -> dict[str, Any]:
    if task == "statics":
        values = [1e5 * (1 + 0.25 * i) for i in range(jobs)]
        return {"task": "statics", "config": {"rod": ROD}, "list": {"rod.youngs_modulus": values}}
    values = [3.0 + 0.25 * i for i in range(jobs)]
    return {
        "task": "simulate",
        "config": {"rod": ROD},
        "task_options": {"controller": "pd-gravity", "time": 1.0},
        "list": {"task_options.kp": values},
    }


def _engines() -> list[tuple[str, Any]]:
    return [
        ("serial", lambda: SerialEngine()),
        ("dask --workers 1", lambda: DaskEngine(workers=1, announce=lambda s: None)),
        ("dask --workers 2", lambda: DaskEngine(workers=2, announce=lambda s: None)),
        ("process pool 2", lambda: ProcessPoolEngine(2)),
    ]


def throughput(task: str, jobs: int) -> list[dict[str, Any]]:
    """Jobs per second of ``task`` on every engine (start-up timed apart)."""
    out = []
    for name, make in _engines():
        start = time.perf_counter()
        engine = make()
        with engine, tempfile.TemporaryDirectory() as folder:
            # warm-up: one job per worker (processes up, pcs_sym imported, a first model built)
            warm = _spec(task, engine.workers)
            warm["list"] = {k: [1.01 * v for v in vs] for k, vs in warm["list"].items()}
            sweep(warm, Path(folder) / "warm", engine=engine, table_format="csv")
            startup = time.perf_counter() - start
            res = sweep(_spec(task, jobs), Path(folder) / "out", engine=engine, table_format="csv")
        assert res.done == jobs, (name, res.as_dict())
        wall = res.wall_time_s
        out.append(
            {
                "task": task,
                "engine": name,
                "jobs": jobs,
                "seconds": wall,
                "jobs_per_s": jobs / wall,
                "startup_s": startup,
            }
        )
    serial = out[0]["jobs_per_s"]
    for row in out:
        row["ratio_to_serial"] = row["jobs_per_s"] / serial
    return out


def overhead(n: int) -> dict[str, Any]:
    """Per-job seconds of a job that does nothing, one worker: Dask vs the process pool."""
    result: dict[str, Any] = {"trivial_jobs": n}
    for name, make in (
        ("dask", lambda: DaskEngine(workers=1, announce=lambda s: None)),
        ("process_pool", lambda: ProcessPoolEngine(1)),
    ):
        with make() as engine:
            list(engine.run(abs, list(range(4))))  # warm: the worker is up and has imported
            start = time.perf_counter()
            got = dict(engine.run(abs, list(range(n))))
            per_job = (time.perf_counter() - start) / n
        assert sorted(got) == list(range(n))
        result[f"{name}_per_job_ms"] = 1e3 * per_job
    result["dask_over_pool"] = result["dask_per_job_ms"] / result["process_pool_per_job_ms"]
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=6, help="jobs per task and engine")
    parser.add_argument("--trivial", type=int, default=200, help="no-op jobs for the overhead")
    parser.add_argument("--json", metavar="FILE", help="write every number here")
    args = parser.parse_args()
    load = os.getloadavg()
    rows = throughput("statics", args.jobs) + throughput("simulate", args.jobs)
    over = overhead(args.trivial)
    result = {
        "command": f"python benchmarks/sweep_bench.py --jobs {args.jobs} --trivial {args.trivial}",
        "load_average": load[0],
        "cores": os.cpu_count(),
        "throughput": rows,
        "overhead": over,
        "versions": versions(),
    }
    print(sweep_table(result))
    if args.json:
        from pcs_sym.atomic import write_json

        write_json(args.json, result)


if __name__ == "__main__":
    main()
