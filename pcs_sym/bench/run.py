"""The whole benchmark run: the case groups in order, ``bench.json`` and ``bench.md``."""

from __future__ import annotations

import os
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import write_json, write_text
from ..config import RobotConfig
from ..errors import SolverError
from .common import failed, first_line, machine_info
from .mpc_step import mpc_cases
from .peers.dcm import dcm_cases
from .peers.mujoco_cable import mujoco_cases
from .peers.pyelastica import pyelastica_cases
from .realtime import realtime_cases
from .report import markdown_report
from .scaling import scaling_cases
from .settings import CASE_GROUPS, BenchSettings
from .simulate_cases import rollouts_cases, simulate_cases

__all__ = ["run_benchmarks", "jsonable"]


def run_benchmarks(
    settings: BenchSettings | None = None,
    *,
    base: RobotConfig | None = None,
    out: str | Path | None = "bench_out",
    progress: bool = False,
    command: str = "",
) -> dict[str, Any]:
    """Run the benchmark cases; return ``{"cases": [...], "machine": ..., ...}``.

    Parameters
    ----------
    settings : BenchSettings, optional
        Sizes (default :meth:`BenchSettings.full`); ``settings.cases`` picks the groups.
    base : RobotConfig, optional
        The arm of cases 1–2 (default: the paper's).
    out : str or Path, optional
        Folder for ``bench.json``, ``bench.md`` and ``scaling.png`` (None: write nothing);
        every file is written under a temporary name and renamed into place.
    progress : bool
        One line per step on stderr.
    command : str
        The command line, recorded in the result.

    Returns
    -------
    dict
        ``cases`` (each with a stable ``id``, name, seconds, ratio, baseline),
        ``machine``, ``settings``, ``command``, ``total_s``. A missing optional peer
        (PyElastica, MuJoCo, the paper's DCM code, a C compiler) is a case with
        ``"skipped": "skipped: …"``.

    Raises
    ------
    SolverError
        A case of pcs-sym's own, or the comparison with a peer, failed: the run stops
        after that case group, ``bench.json``/``bench.md`` are written with what was
        measured, and ``exc.state`` is the result so far (``cases`` ending with the
        failed case, whose ``error`` says what failed). The CLI exits with status 1.

    Examples
    --------
    >>> import pcs_sym
    >>> from pcs_sym.bench import BenchSettings, run_benchmarks
    >>> arm = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"})
    >>> s = BenchSettings(horizon=0.01, methods=("BDF",), cases=("realtime",))
    >>> [c["name"] for c in run_benchmarks(s, base=arm, out=None)["cases"]][0]
    'realtime BDF'
    """
    settings = settings or BenchSettings.full()
    unknown = set(settings.cases) - set(CASE_GROUPS)
    if unknown:
        raise ValueError(f"cases: expected some of {', '.join(CASE_GROUPS)}, got {sorted(unknown)}")
    out_dir = Path(out) if out is not None else None
    machine = machine_info()
    start = time.perf_counter()
    groups = {
        "realtime": lambda: realtime_cases(settings, base, progress),
        "scaling": lambda: scaling_cases(settings, base, out_dir, progress),
        "pyelastica": lambda: pyelastica_cases(settings, progress),
        "mujoco": lambda: mujoco_cases(settings, progress),
        "dcm": lambda: dcm_cases(settings, progress),
        "mpc": lambda: mpc_cases(settings, progress, arms=("planar",)),
        "mpc24": lambda: mpc_cases(settings, progress, arms=("arm24",)),
        "simulate": lambda: simulate_cases(settings, progress),
        "rollouts": lambda: rollouts_cases(settings, progress),
    }
    cases: list[dict[str, Any]] = []
    for group in CASE_GROUPS:
        if group not in settings.cases:
            continue
        try:
            cases += groups[group]()
        except Exception as exc:  # pcs-sym's own code raised: an error case, then stop
            cases.append(
                failed(group, "", f"{group} failed: {first_line(exc)}", case_id=f"{group}/failed")
            )
        if any("error" in c for c in cases):
            break
    errors = [c for c in cases if "error" in c]
    machine["load_average_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    result = {
        "cases": cases,
        "machine": machine,
        "settings": _settings_dict(settings),
        "command": command,
        "total_s": time.perf_counter() - start,
    }
    if errors:
        result["error"] = f"{errors[0]['name']}: {errors[0]['error']}"
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        write_json(out_dir / "bench.json", jsonable(result), indent=2)
        source = str(out_dir / "bench.json")  # bench.md is what the report prints from it
        write_text(out_dir / "bench.md", markdown_report(result, source=source))
    if errors:
        raise SolverError(f"bench: {result['error']}", state=jsonable(result))
    return result


def _settings_dict(settings: BenchSettings) -> dict[str, Any]:
    return asdict(settings)


def jsonable(obj: Any) -> Any:
    """``obj`` with NumPy scalars and arrays as Python numbers and lists, inf/NaN as None."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
