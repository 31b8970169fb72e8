"""Expansion of a sweep spec into jobs: grid x list x random (Sobol or uniform) samples.

Each job is the varied values (key path -> value) plus the task; its id is a hash of
the task, the task options, the base config and those values, so a rerun of the same
spec finds the same ids in ``--out`` (and a changed spec never reuses a stale result).

>>> from pcs_sym.sweep.spec import spec_from_dict
>>> spec = spec_from_dict({"task": "statics",
...     "grid": {"rod.youngs_modulus": [1e5, 2e5]}, "list": {"rod.radius": [0.05, 0.1, 0.12]}})
>>> [tuple(j.values.values()) for j in expand(spec)][:3]
[(100000.0, 0.05), (100000.0, 0.1), (100000.0, 0.12)]
>>> len(expand(spec))
6
"""

from __future__ import annotations

import hashlib
import itertools
import json
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from .spec import SweepSpec

__all__ = ["Job", "expand", "random_samples"]


@dataclass(frozen=True)
class Job:
    """One job: its position in the sweep, its id, and the varied values it sets."""

    index: int
    id: str
    values: dict[str, Any]


def random_samples(spec: SweepSpec) -> np.ndarray:
    """``spec.random_n`` points in the box of ``spec.random`` (rows), seeded.

    Sobol points are scrambled (``scipy.stats.qmc.Sobol``); a count that is not a
    power of two loses Sobol's balance properties, which scipy warns about; here the
    warning is silenced and the first ``n`` points are used.
    """
    from scipy.stats import qmc

    low = np.array([lo for lo, _ in spec.random.values()])
    high = np.array([hi for _, hi in spec.random.values()])
    d, n = len(low), spec.random_n
    if spec.random_method == "sobol":
        sampler = qmc.Sobol(d, scramble=True, seed=spec.random_seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            unit = sampler.random(n)
    else:
        unit = np.random.default_rng(spec.random_seed).random((n, d))
    return low + unit * (high - low)


def _job_id(spec: SweepSpec, values: dict[str, Any]) -> str:
    key = {
        "task": spec.task,
        "options": spec.task_options,
        "base": spec.base_data,
        "values": values,
    }
    text = json.dumps(key, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def expand(spec: SweepSpec) -> list[Job]:
    """Every job of ``spec``: the product of the grid, the zipped lists and the samples.

    A spec that varies nothing is one job (the base config).
    """
    blocks: list[list[dict[str, Any]]] = []
    if spec.grid:
        keys = list(spec.grid)
        blocks.append(
            [
                dict(zip(keys, combo, strict=True))
                for combo in itertools.product(*spec.grid.values())
            ]
        )
    if spec.lists:
        keys = list(spec.lists)
        blocks.append(
            [dict(zip(keys, row, strict=True)) for row in zip(*spec.lists.values(), strict=True)]
        )
    if spec.random:
        keys = list(spec.random)
        blocks.append(
            [{k: float(v) for k, v in zip(keys, row, strict=True)} for row in random_samples(spec)]
        )
    jobs = []
    for i, parts in enumerate(itertools.product(*blocks)):
        values: dict[str, Any] = {}
        for part in parts:
            values.update(part)
        jobs.append(Job(index=i, id=_job_id(spec, values), values=values))
    return jobs
