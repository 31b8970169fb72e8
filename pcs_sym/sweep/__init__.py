"""Parameter sweeps and datasets: many statics, modes, simulations or checks, resumably.

``sweep(spec, out, workers=N | scheduler=ADDRESS)`` expands a TOML spec
(:mod:`~pcs_sym.sweep.spec`) into jobs (:mod:`~pcs_sym.sweep.jobs`: grid, list,
Sobol/uniform samples), runs them on an engine (:mod:`~pcs_sym.sweep.engines`:
serial, a process pool, a Dask ``LocalCluster`` or any Dask scheduler), and writes
one row per job and one table (:mod:`~pcs_sym.sweep.table`: Parquet or CSV).

The package itself is callable, so ``pcs_sym.sweep(spec, out, ...)`` is
:func:`~pcs_sym.sweep.run.sweep` while ``import pcs_sym.sweep as sw`` still gives the
package:

>>> import pcs_sym, pcs_sym.sweep as sw
>>> callable(pcs_sym.sweep) and sw.sweep is sw.run.sweep
True
"""

import sys
import types
from typing import Any

from .engines import DaskEngine, Engine, ProcessPoolEngine, SerialEngine, make_engine
from .jobs import Job, expand
from .run import SweepResult, job_payload, sweep
from .spec import TASK_OPTIONS, TASKS, SweepSpec, load_spec, parse_path, spec_from_dict
from .table import find_table, read_metadata, read_table, write_table
from .tasks import flatten, run_job

__all__ = [
    "TASKS",
    "TASK_OPTIONS",
    "DaskEngine",
    "Engine",
    "Job",
    "ProcessPoolEngine",
    "SerialEngine",
    "SweepResult",
    "SweepSpec",
    "expand",
    "find_table",
    "flatten",
    "job_payload",
    "load_spec",
    "make_engine",
    "parse_path",
    "read_metadata",
    "read_table",
    "run_job",
    "spec_from_dict",
    "sweep",
    "write_table",
]


class _CallableModule(types.ModuleType):
    """This package, callable as :func:`sweep` (``pcs_sym.sweep(spec, out)``)."""

    def __call__(self, *args: Any, **kwargs: Any) -> SweepResult:
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
