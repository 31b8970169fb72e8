"""The sweep specification (a TOML file) and TOML key paths into a robot config.

A spec names a base config (a file relative to the spec, an inline ``[config]`` table,
or the paper's arm), one task, the task's options, and the varied keys, each by its
TOML path (``rod.youngs_modulus``, ``loads[0].force[1]``, ``task_options.kp``), as a
``[grid]`` (every combination), a ``[list]`` (equal-length lists, taken row by row) or
``[random]`` samples (Sobol or uniform, seeded) in ``[low, high]``.

Every key path is checked against the base config before any job runs: a path that
the config loader reports as an unknown key, or that does not lead anywhere (an index
past the end of a list), is a one-line :class:`~pcs_sym.errors.UsageError`. A *value*
that the loader rejects (a negative radius) is not a spec error: it is that job's
:class:`~pcs_sym.errors.ConfigError`, recorded in its row.

>>> tokens = parse_path("loads[0].force[1]")
>>> tokens
('loads', 0, 'force', 1)
>>> set_path({}, tokens, 5.0, {"loads": [{"kind": "tip_wrench", "force": [0, 10, 0]}]})
{'loads': [{'kind': 'tip_wrench', 'force': [0, 5.0, 0]}]}
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..config import RobotConfig, config_from_dict, read_toml
from ..control.registry import DEFAULT_CONTROLLER, DEFAULTS
from ..errors import ConfigError, UsageError

__all__ = [
    "TASKS",
    "TASK_OPTIONS",
    "SweepSpec",
    "load_spec",
    "spec_from_dict",
    "parse_path",
    "set_path",
    "job_config_data",
]

#: Tasks a job can run; ``mpc`` is not available yet (see the README).
TASKS: tuple[str, ...] = ("statics", "modes", "simulate", "check", "reach", "branches")

#: Options each task accepts in ``[task_options]`` (and as ``task_options.KEY`` paths).
TASK_OPTIONS: dict[str, dict[str, Any]] = {
    "statics": {"tip_force": None, "frame": "base"},
    "modes": {"count": None},
    "simulate": {
        "controller": DEFAULT_CONTROLLER,
        "time": 1.0,
        "setpoint": None,  # default: the paper's desired shear strain (DEFAULTS.setpoint)
        "kp": DEFAULTS.kp,
        "kd": DEFAULTS.kd,
        "ki": DEFAULTS.ki,
        "reading": DEFAULTS.reading,
        "method": "BDF",
        "dt_out": 1e-2,
        "compiled": False,
    },
    "check": {"samples": 5, "seed": 0, "strain_range": None},
    "reach": {"target": None, "rotation": None, "at": None, "body": None, "point": None},
    "branches": {"param": None, "start": None, "stop": None, "switch": 1, "max_points": 400},
}

_SPEC_KEYS = ("task", "config", "grid", "list", "random", "task_options", "name")
_RANDOM_KEYS = ("n", "seed", "method")
_TASK_PREFIX = "task_options."
_PATH = re.compile(r"[A-Za-z_]\w*(?:\.[A-Za-z_]\w*|\[\d+\])*")
_TOKEN = re.compile(r"([A-Za-z_]\w*)|\[(\d+)\]")


def parse_path(path: str) -> tuple[str | int, ...]:
    """Split a TOML key path such as ``rod.segments[1].radius`` into keys and indices."""
    if not isinstance(path, str) or not path:
        raise UsageError(f"sweep spec: expected a key path such as rod.radius, got {path!r}")
    if _PATH.fullmatch(path) is None:
        raise UsageError(
            f"sweep spec: {path!r}: not a key path (expected e.g. rod.radius or loads[0].force[1])"
        )
    tokens: list[str | int] = [key if key else int(index) for key, index in _TOKEN.findall(path)]
    return tuple(tokens)


def _lookup(data: Any, tokens: tuple[str | int, ...]) -> Any:
    """The value at ``tokens`` in nested dicts/lists, or None if there is none."""
    cur = data
    for tok in tokens:
        if isinstance(tok, str) and isinstance(cur, Mapping) and tok in cur:
            cur = cur[tok]
        elif isinstance(tok, int) and isinstance(cur, list) and tok < len(cur):
            cur = cur[tok]
        else:
            return None
    return cur


def set_path(
    data: dict[str, Any], tokens: tuple[str | int, ...], value: Any, canonical: Mapping[str, Any]
) -> dict[str, Any]:
    """Set ``value`` at ``tokens`` in the raw TOML ``data`` (in place; returned).

    A missing table is created empty (the loader fills in the base's values); a missing
    array (``loads``, ``force``) is copied from ``canonical``, the resolved config's
    ``to_dict()``, so that ``loads[0].force[1]`` changes one number of the base's load.
    """
    path = _show_path(tokens)
    cur: Any = data
    for depth, tok in enumerate(tokens):
        last = depth == len(tokens) - 1
        here = _show_path(tokens[: depth + 1])
        if isinstance(tok, str):
            if not isinstance(cur, dict):
                raise UsageError(f"sweep spec: {path}: {_show_path(tokens[:depth])} is not a table")
            if last:
                cur[tok] = value
                break
            if tok not in cur:
                known = _lookup(canonical, tokens[: depth + 1])
                if isinstance(known, list):
                    cur[tok] = copy.deepcopy(known)
                elif isinstance(tokens[depth + 1], str):
                    cur[tok] = {}
                else:
                    raise UsageError(f"sweep spec: {path}: unknown key path ({here} is not a list)")
            cur = cur[tok]
        else:
            if not isinstance(cur, list):
                raise UsageError(f"sweep spec: {path}: {_show_path(tokens[:depth])} is not a list")
            if tok >= len(cur):
                raise UsageError(
                    f"sweep spec: {path}: index {tok} out of range "
                    f"({_show_path(tokens[:depth])} has {len(cur)} entries)"
                )
            if last:
                cur[tok] = value
                break
            cur = cur[tok]
    return data


def _show_path(tokens: tuple[str | int, ...]) -> str:
    out = ""
    for tok in tokens:
        out += f"[{tok}]" if isinstance(tok, int) else (f".{tok}" if out else tok)
    return out


def _jsonable(value: Any, where: str) -> Any:
    """A TOML value as plain JSON (numbers, strings, bools, lists): job ids hash it."""
    if isinstance(value, bool) or isinstance(value, str) or isinstance(value, int):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise UsageError(f"sweep spec: {where}: expected finite numbers, got {value}")
        return value
    if isinstance(value, list):
        return [_jsonable(v, where) for v in value]
    raise UsageError(f"sweep spec: {where}: expected numbers, strings or lists, got {value!r}")


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep specification.

    Attributes
    ----------
    task : str
        One of :data:`TASKS`.
    base_data : dict
        The base config's raw TOML tables (``{}``: the paper's arm).
    task_options : dict
        The task's options, defaults filled in (:data:`TASK_OPTIONS`).
    grid, lists : dict
        Key path -> list of values (``lists``: all of one length, zipped).
    random : dict
        Key path -> (low, high); ``n``, ``seed``, ``method`` ("sobol" or "uniform").
    source : dict
        The spec as given (stored in the results table's metadata).
    """

    task: str
    base_data: dict[str, Any]
    task_options: dict[str, Any]
    grid: dict[str, list[Any]] = field(default_factory=dict)
    lists: dict[str, list[Any]] = field(default_factory=dict)
    random: dict[str, tuple[float, float]] = field(default_factory=dict)
    random_n: int = 0
    random_seed: int = 0
    random_method: str = "sobol"
    name: str = "sweep"
    source: dict[str, Any] = field(default_factory=dict)

    @property
    def varied(self) -> tuple[str, ...]:
        """Every varied key path, in spec order (grid, list, random)."""
        return (*self.grid, *self.lists, *self.random)

    def base_config(self) -> RobotConfig:
        """The validated base config."""
        return config_from_dict(self.base_data)


def _options(task: str, given: Any) -> dict[str, Any]:
    if not isinstance(given, Mapping):
        raise UsageError(f"sweep spec: task_options: expected a table, got {given!r}")
    allowed = TASK_OPTIONS[task]
    for key in given:
        if key not in allowed:
            raise UsageError(
                f"sweep spec: task_options.{key}: unknown option of task {task!r} "
                f"(expected one of: {', '.join(sorted(allowed))})"
            )
    out = dict(allowed)
    out.update({k: _jsonable(v, f"task_options.{k}") for k, v in given.items()})
    return out


def _value_lists(table: Any, where: str) -> dict[str, list[Any]]:
    if not isinstance(table, Mapping):
        raise UsageError(f"sweep spec: [{where}]: expected a table of key path = [values]")
    out = {}
    for key, values in table.items():
        if not isinstance(values, list) or not values:
            raise UsageError(f"sweep spec: {where}.{key!r}: expected a non-empty list of values")
        out[str(key)] = [_jsonable(v, f"{where}.{key}") for v in values]
    return out


def _random(table: Any) -> tuple[dict[str, tuple[float, float]], int, int, str]:
    if not isinstance(table, Mapping):
        raise UsageError("sweep spec: [random]: expected a table")
    n, seed, method = table.get("n"), table.get("seed", 0), table.get("method", "sobol")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise UsageError(f"sweep spec: random.n: expected a positive integer, got {n!r}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise UsageError(f"sweep spec: random.seed: expected a non-negative integer, got {seed!r}")
    if method not in ("sobol", "uniform"):
        raise UsageError(
            f"sweep spec: random.method: expected 'sobol' or 'uniform', got {method!r}"
        )
    ranges: dict[str, tuple[float, float]] = {}
    for key, bounds in table.items():
        if key in _RANDOM_KEYS:
            continue
        ok = (
            isinstance(bounds, list)
            and len(bounds) == 2
            and all(isinstance(b, (int, float)) and not isinstance(b, bool) for b in bounds)
            and all(math.isfinite(b) for b in bounds)
            and bounds[0] < bounds[1]
        )
        if not ok:
            raise UsageError(f"sweep spec: random.{key!r}: expected [low, high] with low < high")
        ranges[str(key)] = (float(bounds[0]), float(bounds[1]))
    if not ranges:
        raise UsageError("sweep spec: [random]: expected at least one key path = [low, high]")
    return ranges, n, seed, method


def _base_data(config: Any, folder: Path) -> dict[str, Any]:
    if config is None:
        return {}
    if isinstance(config, Mapping):
        return copy.deepcopy(dict(config))
    if not isinstance(config, (str, os.PathLike)):
        raise UsageError(f"sweep spec: config: expected a file name or a table, got {config!r}")
    file = Path(config)
    file = file if file.is_absolute() else folder / file
    data = read_toml(file, "configuration file", ConfigError)
    data.setdefault("name", file.stem)
    return data


def _probe(spec: SweepSpec, path: str, value: Any, canonical: Mapping[str, Any]) -> None:
    """Reject a key path the config loader does not know, with one line, before any job."""
    if path.startswith(_TASK_PREFIX):
        key = path[len(_TASK_PREFIX) :]
        if key not in TASK_OPTIONS[spec.task]:
            raise UsageError(
                f"sweep spec: {path}: unknown option of task {spec.task!r} "
                f"(expected one of: {', '.join(sorted(TASK_OPTIONS[spec.task]))})"
            )
        return
    tokens = parse_path(path)
    data = set_path(copy.deepcopy(spec.base_data), tokens, value, canonical)
    try:
        config_from_dict(data)
    except ConfigError as exc:  # only this key changed from a valid base: a key error is ours
        if "unknown key" in str(exc) or "not used by" in str(exc):
            raise UsageError(f"sweep spec: {path}: unknown key path ({exc})") from None


def spec_from_dict(data: Mapping[str, Any], folder: str | os.PathLike[str] = ".") -> SweepSpec:
    """Validate a spec given as a dict (the parsed TOML); ``config`` is relative to ``folder``.

    Raises
    ------
    UsageError
        One line naming the offending spec key (unknown key path, bad table, bad task).
    ConfigError
        If the base config itself is invalid.
    """
    if not isinstance(data, Mapping):
        raise UsageError("sweep spec: expected a table")
    for key in data:
        if key not in _SPEC_KEYS:
            raise UsageError(
                f"sweep spec: {key}: unknown key (expected one of: {', '.join(_SPEC_KEYS)})"
            )
    task = data.get("task")
    if task not in TASKS:
        extra = " (use 'reach')" if task == "inverse_statics" else ""
        extra = " (mpc: not available in sweeps yet)" if task == "mpc" else extra
        raise UsageError(
            f"sweep spec: task: expected one of {', '.join(TASKS)}, got {task!r}{extra}"
        )
    base_data = _base_data(data.get("config"), Path(folder))
    base = config_from_dict(base_data)
    grid = _value_lists(data.get("grid", {}), "grid")
    lists = _value_lists(data.get("list", {}), "list")
    lengths = {len(v) for v in lists.values()}
    if len(lengths) > 1:
        raise UsageError(f"sweep spec: [list]: expected lists of one length, got {sorted(lengths)}")
    ranges, n, seed, method = _random(data["random"]) if "random" in data else ({}, 0, 0, "sobol")
    seen: set[str] = set()
    for key in (*grid, *lists, *ranges):
        if key in seen:
            raise UsageError(
                f"sweep spec: {key}: varied twice (in more than one of grid/list/random)"
            )
        seen.add(key)
    name = data.get("name", "sweep")
    if not isinstance(name, str) or not name:
        raise UsageError(f"sweep spec: name: expected a non-empty string, got {name!r}")
    spec = SweepSpec(
        task=task,
        base_data=base_data,
        task_options=_options(task, data.get("task_options", {})),
        grid=grid,
        lists=lists,
        random=ranges,
        random_n=n,
        random_seed=seed,
        random_method=method,
        name=name,
        source=json.loads(json.dumps(dict(data), default=str)),
    )
    canonical = base.to_dict()
    for key, values in (*grid.items(), *lists.items()):
        _probe(spec, key, values[0], canonical)
    for key, (low, _high) in ranges.items():
        _probe(spec, key, low, canonical)
    return spec


def load_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and validate a sweep spec file (TOML); see :func:`spec_from_dict`."""
    file = Path(path)
    data = read_toml(file, "sweep spec", UsageError)
    data.setdefault("name", file.stem)
    return spec_from_dict(data, file.parent)


def job_config_data(spec: SweepSpec, values: Mapping[str, Any]) -> dict[str, Any]:
    """The raw TOML data of one job: the base with each varied config key set."""
    canonical = spec.base_config().to_dict()
    data = copy.deepcopy(spec.base_data)
    for key, value in values.items():
        if not key.startswith(_TASK_PREFIX):
            set_path(data, parse_path(key), value, canonical)
    return data


def job_task_options(spec: SweepSpec, values: Mapping[str, Any]) -> dict[str, Any]:
    """The task options of one job: the spec's, with varied ``task_options.*`` keys set."""
    out = dict(spec.task_options)
    for key, value in values.items():
        if key.startswith(_TASK_PREFIX):
            out[key[len(_TASK_PREFIX) :]] = value
    return out
