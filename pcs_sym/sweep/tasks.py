"""The tasks a sweep job runs, and the job function the engines call.

:func:`run_job` is what every engine (serial, process pool, Dask) executes: it builds
the job's config with the normal loader (so a bad value is that job's
:class:`~pcs_sym.errors.ConfigError`), builds the model, runs the task, and returns
the row (the task's JSON outputs flattened to scalars, status, error, wall time) and
the arrays for the job's ``.npz``. It never raises: any exception is the job's error.

Models are kept per worker process, keyed by :func:`~pcs_sym.config.config_hash`, so
jobs that share a config (different task options, a rerun of a failed job) build it
once; ``compiled = true`` loads the compiled dynamics from the codegen cache (keyed by
the same hash, shared through ``PCS_SYM_CACHE``). Jobs that differ in a numeric
parameter build their own symbolic model: the model bakes Θ into its expressions
(``theta_nominal``), so one symbolic model with Θ as an input is not available yet.
"""

from __future__ import annotations

import json
import time
import traceback
from collections import OrderedDict
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

__all__ = ["run_job", "flatten", "check_task_options", "TASK_FUNCTIONS"]

_MODELS: OrderedDict[str, Any] = OrderedDict()
_MODEL_CACHE_SIZE = 8
Outputs = tuple[dict[str, Any], dict[str, np.ndarray], str | None]


def _model(cfg: Any) -> Any:
    from ..config import config_hash
    from ..functions import build_model

    key = config_hash(cfg)
    if key in _MODELS:
        _MODELS.move_to_end(key)
        return _MODELS[key]
    model = build_model(cfg)
    _MODELS[key] = model
    while len(_MODELS) > _MODEL_CACHE_SIZE:
        _MODELS.popitem(last=False)
    return model


def _statics(model: Any, opts: Mapping[str, Any]) -> Outputs:
    from ..statics import solve_statics

    st = solve_statics(model, tip_force=opts["tip_force"], frame=opts["frame"])
    out = {
        "tip_position": st.tip_position,
        "residual": st.residual,
        "converged": st.converged,
        "load_steps": st.load_steps,
        "message": st.message,
    }
    arrays = {"q": st.q, "tip_rotation": st.tip_rotation, "strains": model.strains(st.q)}
    return out, arrays, None if st.converged else f"not converged: {st.message}"


def _modes(model: Any, opts: Mapping[str, Any]) -> Outputs:
    from ..modal import natural_modes

    md = natural_modes(model, count=opts["count"])
    out = {"frequencies_hz": md.frequencies_hz, "stable": md.stable}
    arrays = {"frequencies_hz": md.frequencies_hz, "shapes": md.shapes, "q": md.q}
    return out, arrays, None


def _controller(model: Any, opts: Mapping[str, Any]) -> Any:
    """The feedback law of ``pcs-sym simulate --controller NAME`` with the given gains
    (:mod:`pcs_sym.control.registry`; ``setpoint = None``: the default)."""
    from ..control.registry import make_controller, options_from

    return make_controller(opts["controller"], model, options_from(dict(opts)))


def _simulate(model: Any, opts: Mapping[str, Any]) -> Outputs:
    from ..paper import steady_state_error
    from ..simulate import simulate

    ctrl = _controller(model, opts)
    traj = simulate(
        model,
        float(opts["time"]),
        controller=ctrl,
        method=opts["method"],
        dt_out=float(opts["dt_out"]),
        compiled=bool(opts["compiled"]),
    )
    out = traj.summary()
    out.pop("q_final")
    out["simulation_wall_time_s"] = out.pop("wall_time_s")
    if ctrl is not None and traj.success and hasattr(ctrl, "reference"):
        out["steady_state_error"] = steady_state_error(traj, ctrl.reference, rate=False)
    arrays = {
        "t": traj.t,
        "q": traj.q,
        "dq": traj.dq,
        "z": traj.z,
        "u": traj.u,
        "tip_position": traj.tip_position,
    }
    return out, arrays, None if traj.success else f"simulation failed: {traj.message}"


def _reach(model: Any, opts: Mapping[str, Any]) -> Outputs:
    """Inverse statics (``pcs-sym reach``): ``target`` [x, y, z] is required; ``body``,
    ``at`` and ``point`` name the point (:mod:`pcs_sym.body_point`)."""
    from ..inverse_statics import inverse_statics

    rotation = None if opts["rotation"] is None else np.reshape(opts["rotation"], (3, 3))
    res = inverse_statics(
        model, opts["target"], rotation, at=opts["at"], body=opts["body"], point=opts["point"]
    )
    out = {
        "reachable": res.reachable,
        "tip_error": res.tip_error,
        "tip_position": res.tip_position,
        "u": res.u,
        "residual": res.residual,
        "active_bounds": len(res.active_bounds),
        "effort": res.effort,
    }
    return out, {"q": res.q, "u": res.u}, None


def _branches(model: Any, opts: Mapping[str, Any]) -> Outputs:
    """Equilibrium branches (``pcs-sym branches``): ``param``, ``start``, ``stop`` required."""
    from ..branches import continuation
    from ..errors import UsageError

    for key in ("param", "start", "stop"):
        if opts[key] is None:
            raise UsageError(f"task_options.{key}: the branches task needs {key}")
    res = continuation(
        model,
        opts["param"],
        opts["start"],
        opts["stop"],
        switch=int(opts["switch"]),
        max_points=int(opts["max_points"]),
    )

    def first(kind: str) -> float:
        found = [sp.parameter for sp in res.special_points if sp.kind == kind]
        return found[0] if found else float("nan")

    out = {
        "points": len(res.points),
        "special_points": len(res.special_points),
        "first_branch_point": first("branch_point"),
        "first_fold": first("fold"),
        "success": res.success,
    }
    arrays = {
        "parameter": np.array([p.parameter for p in res.points]),
        "tip_position": np.array([p.tip_position for p in res.points]),
        "stable": np.array([p.stable for p in res.points]),
        "branch": np.array([p.branch for p in res.points]),
        "special_parameter": np.array([sp.parameter for sp in res.special_points]),
        "special_kind": np.array([sp.kind for sp in res.special_points], dtype=str),
    }
    ended = "; ".join(b["message"] for b in res.branches if not b["completed"])
    return out, arrays, None if res.success else f"continuation stopped early: {ended}"


def _check(model: Any, opts: Mapping[str, Any]) -> Outputs:
    from ..properties import DEFAULT_STRAIN_RANGE, check_properties

    R = DEFAULT_STRAIN_RANGE if opts["strain_range"] is None else float(opts["strain_range"])
    report = check_properties(
        model, samples=int(opts["samples"]), seed=int(opts["seed"]), strain_range=R
    )
    out = report.as_dict()
    for constant in ("tolerances", "claims", "required_forms", "n", "samples", "seed"):
        out.pop(constant, None)
    out["check_wall_time_s"] = out.pop("wall_time_s", None)
    return out, {}, None


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)


def _numbers(value: Any, count: int) -> bool:
    flat = np.ravel(np.asarray(value, dtype=object)) if isinstance(value, list) else None
    return flat is not None and flat.size == count and all(_is_number(v) for v in flat)


def check_task_options(task: str, opts: Mapping[str, Any]) -> None:
    """A job's task options, checked without a model (one-line UsageError naming the option).

    :func:`~pcs_sym.sweep.run.sweep` calls it on every job before any runs, so a spec whose
    jobs would all fail on their options (a ``reach`` without a target) is bad input.
    """
    from ..control import READINGS
    from ..control.registry import controller_names
    from ..errors import UsageError

    def bad(key: str, expected: str) -> UsageError:
        return UsageError(f"task_options.{key}: expected {expected}, got {opts[key]!r}")

    if task == "reach":
        if opts["target"] is None:
            raise UsageError("task_options.target: the reach task needs a target [x, y, z] (m)")
        if not _numbers(opts["target"], 3):
            raise bad("target", "[x, y, z], three finite numbers (m)")
        if opts["rotation"] is not None and not _numbers(opts["rotation"], 9):
            raise bad("rotation", "a 3x3 rotation matrix (nine finite numbers)")
        if opts["at"] is not None and not (_is_number(opts["at"]) and opts["at"] > 0):
            raise bad("at", "a positive arc length (m)")
        if opts["body"] is not None and not (isinstance(opts["body"], str) and opts["body"]):
            raise bad("body", 'a body name ("rod", a rod body or a rigid body)')
        if opts["point"] is not None and not _numbers(opts["point"], 3):
            raise bad("point", "[x, y, z] in the body's frame, three finite numbers (m)")
    elif task == "simulate":
        if opts["controller"] not in controller_names():
            raise bad("controller", f"one of {', '.join(controller_names())}")
        if opts["reading"] not in READINGS:
            raise bad("reading", f"one of {', '.join(READINGS)}")
        for key in ("time", "dt_out"):
            if not (_is_number(opts[key]) and opts[key] > 0):
                raise bad(key, "a positive duration (s)")
        for key in ("kp", "kd", "ki"):
            if not _is_number(opts[key]):
                raise bad(key, "a finite number")
        if opts["setpoint"] is not None and not _is_number(opts["setpoint"]):
            raise bad("setpoint", "a finite number")
    elif task == "statics":
        if opts["tip_force"] is not None and not _numbers(opts["tip_force"], 3):
            raise bad("tip_force", "[fx, fy, fz], three finite numbers (N)")
    elif task == "modes":
        count = opts["count"]
        if count is not None and not (isinstance(count, int) and count >= 1):
            raise bad("count", "a positive integer")
    elif task == "check":
        for key, low in (("samples", 1), ("seed", 0)):
            value = opts[key]
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
                raise bad(key, "a positive integer" if low else "a non-negative integer")
        R = opts["strain_range"]
        if R is not None and not (_is_number(R) and R > 0):
            raise bad("strain_range", "a positive number")


TASK_FUNCTIONS: dict[str, Callable[[Any, Mapping[str, Any]], Outputs]] = {
    "statics": _statics,
    "modes": _modes,
    "simulate": _simulate,
    "check": _check,
    "reach": _reach,
    "branches": _branches,
}


def _scalar(value: Any) -> Any:
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        x = float(value)
        return x if np.isfinite(x) else None
    return value


def _numeric(value: Any) -> bool:
    if isinstance(value, (list, tuple)):
        return all(_numeric(v) for v in value)
    return isinstance(value, (int, float, bool, np.number, np.bool_))


def flatten(obj: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested JSON outputs as one level of scalars.

    >>> flatten({"tip_position": [0.1, 0.2], "skew": {"C_bar": 1e-16}, "failures": ["a"]})
    {'tip_position[0]': 0.1, 'tip_position[1]': 0.2, 'skew.C_bar': 1e-16, 'failures': '["a"]'}
    """
    out: dict[str, Any] = {}
    for key, value in obj.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if isinstance(value, Mapping):
            out.update(flatten(value, name))
        elif isinstance(value, (list, tuple)) and _numeric(value):
            for i, item in enumerate(value):
                if isinstance(item, (list, tuple)):
                    out.update(flatten({f"{name}[{i}]": item}))
                else:
                    out[f"{name}[{i}]"] = _scalar(item)
        elif isinstance(value, (list, tuple)):
            out[name] = json.dumps(value, default=str)
        else:
            out[name] = _scalar(value)
    return out


def run_job(payload: Mapping[str, Any]) -> dict[str, Any]:
    """Run one job; never raises.

    Parameters
    ----------
    payload : dict
        ``id``, ``index``, ``values`` (key path -> value), ``task``, ``options`` and
        ``config`` (the job's raw TOML data).

    Returns
    -------
    dict
        ``row`` (job, index, the varied values, status ``done``/``failed``, error,
        error_type, wall_time_s, the flattened outputs) and ``arrays`` (name -> array).
    """
    from ..config import config_from_dict

    start = time.perf_counter()
    row: dict[str, Any] = {"job": payload["id"], "index": payload["index"]}
    row.update(payload["values"])
    arrays: dict[str, np.ndarray] = {}
    try:
        check_task_options(payload["task"], payload["options"])
        cfg = config_from_dict(payload["config"])
        model = _model(cfg)
        outputs, arrays, failure = TASK_FUNCTIONS[payload["task"]](model, payload["options"])
        status, error, error_type = (
            ("failed", failure, "SolverError") if failure else ("done", None, None)
        )
    except Exception as exc:  # a job that raises is recorded with its error
        outputs, status = {}, "failed"
        error = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        error_type = type(exc).__name__
        if not isinstance(exc, ValueError):  # not bad input: keep where it came from
            row["traceback"] = traceback.format_exc(limit=-3)
    row.update(status=status, error=error, error_type=error_type)
    row["wall_time_s"] = time.perf_counter() - start
    for key, value in flatten(outputs).items():
        row[f"out.{key}" if key in row else key] = value
    return {"row": row, "arrays": {k: np.asarray(v) for k, v in arrays.items()}}
