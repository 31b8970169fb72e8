"""Shared pieces of the benchmark cases: the case records, timers, the power-law fit, the machine.

A case is a dict with a stable ``id`` (``group/what``, e.g. ``peer/mujoco-statics``; the
key to read a case by), ``name``, ``seconds``, ``ratio = seconds / baseline_seconds`` and
``baseline``; a missing optional peer gives ``"skipped": "skipped: …"`` (:func:`skipped`),
a failure of pcs-sym's own case or of the comparison code gives ``"error": "…"``
(:func:`failed`), which makes :func:`pcs_sym.bench.run_benchmarks` stop and raise.
"""

from __future__ import annotations

import contextlib
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

__all__ = [
    "case",
    "skipped",
    "failed",
    "say",
    "best_of",
    "first_line",
    "time_per_call",
    "time_evaluation",
    "cache_env",
    "fit_exponent",
    "machine_info",
    "machine_busy_s",
    "others_cores",
    "worker_times",
]


def case(
    name: str,
    seconds: float | None,
    baseline: str,
    baseline_seconds: float | None,
    *,
    case_id: str,
    **details: Any,
) -> dict[str, Any]:
    """A measured case: ``ratio = seconds / baseline_seconds`` (None if either is missing).

    ``case_id`` is the case's stable ``id`` in ``bench.json``.
    """
    ok = seconds is not None and baseline_seconds is not None and baseline_seconds > 0
    ratio = float(seconds) / float(baseline_seconds) if ok else None  # type: ignore[arg-type]
    return {
        "id": case_id,
        "name": name,
        "seconds": seconds,
        "ratio": ratio,
        "baseline": baseline,
        "baseline_seconds": baseline_seconds,
        **details,
    }


def skipped(name: str, baseline: str, reason: str, *, case_id: str) -> dict[str, Any]:
    """A case not run because an optional peer is missing (the only reason to skip)."""
    message = reason if reason.startswith("skipped: ") else f"skipped: {reason}"
    return {**_unmeasured(name, baseline, case_id), "skipped": message}


def _unmeasured(name: str, baseline: str, case_id: str) -> dict[str, Any]:
    """The keys of a case with no time (skipped or failed)."""
    return {
        "id": case_id,
        "name": name,
        "seconds": None,
        "ratio": None,
        "baseline": baseline,
        "baseline_seconds": None,
    }


def failed(
    name: str, baseline: str, message: str, *, case_id: str, **details: Any
) -> dict[str, Any]:
    """A case that ran and failed (pcs-sym's own run or the comparison code): an error.

    Examples
    --------
    >>> c = failed("realtime BDF", "simulated time (1 s)", "failed", case_id="realtime/x")
    >>> c["id"], c["error"]
    ('realtime/x', 'failed')
    """
    return {**_unmeasured(name, baseline, case_id), "error": message, **details}


def machine_busy_s() -> float | None:
    """CPU seconds all processes of the machine have used since boot (``/proc/stat``: every
    state but idle and iowait), or None where it is not readable."""
    try:
        with open("/proc/stat") as fh:
            ticks = [int(x) for x in fh.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    return (sum(ticks) - ticks[3] - ticks[4]) / os.sysconf("SC_CLK_TCK")


def others_cores(f: Callable[[], Any]) -> tuple[Any, float | None]:
    """(``f()``, the mean number of cores the machine's other processes used meanwhile:
    the machine's CPU seconds minus this process's, over the wall time; None without
    ``/proc/stat``)."""
    busy, own, start = machine_busy_s(), time.process_time(), time.perf_counter()
    out = f()
    wall, own = time.perf_counter() - start, time.process_time() - own
    after = machine_busy_s()
    if busy is None or after is None or wall <= 0:
        return out, None
    return out, max(after - busy - own, 0.0) / wall


def _schedstat() -> dict[str, tuple[int, int]]:
    """Thread id → (ns on a CPU, ns runnable but waiting for one) of this process's threads
    (Linux ``/proc/self/task/*/schedstat``; empty elsewhere)."""
    out = {}
    with contextlib.suppress(OSError):
        for task in os.listdir("/proc/self/task"):
            with contextlib.suppress(OSError, ValueError, IndexError):
                with open(f"/proc/self/task/{task}/schedstat") as fh:
                    run, wait = fh.read().split()[:2]
                out[task] = (int(run), int(wait))
    return out


def worker_times(f: Callable[[], Any], period_s: float = 1e-3) -> tuple[Any, list[list[float]]]:
    """(``f()``, [CPU seconds, seconds waiting for a CPU] of each thread that ``f`` started),
    sampled every ``period_s`` while ``f`` runs (CasADi releases the GIL in its calls): what
    each worker of a threaded ``map`` computed, and how long other processes kept it off a
    core. The last ``period_s`` of a thread may be missed; empty without ``/proc``."""
    import threading

    before = set(_schedstat())
    seen: dict[str, tuple[int, int]] = {}
    done = threading.Event()

    def sample() -> None:
        while not done.is_set():
            for tid, times in _schedstat().items():
                if tid not in before:
                    seen[tid] = times
            done.wait(period_s)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    try:
        out = f()
    finally:
        done.set()
        sampler.join()
    seen.pop(str(sampler.native_id), None)
    return out, [[run * 1e-9, wait * 1e-9] for run, wait in seen.values()]


def best_of(run: Callable[[], float], repeats: int, first: float) -> float:
    """The smallest of ``first`` and ``repeats − 1`` more wall times of ``run``."""
    return min([first, *(run() for _ in range(max(0, repeats - 1)))])


def say(progress: bool, message: str) -> None:
    """One progress line on stderr (when ``progress``)."""
    if progress:
        print(f"[bench] {message}", file=sys.stderr, flush=True)


def time_per_call(f: Callable[[], Any], calls: int = 100, rounds: int = 5) -> float:
    """Median over ``rounds`` of the mean wall time of ``calls`` calls of ``f`` (s).

    Parameters
    ----------
    f : callable
        Called with no arguments (after one warm-up call).
    calls, rounds : int
        Calls per round and rounds; the median of rounds damps a busy neighbour.

    Returns
    -------
    float
        Seconds per call.

    Examples
    --------
    >>> time_per_call(lambda: sum(range(10)), calls=10, rounds=3) > 0
    True
    """
    f()
    per_round = []
    n = max(1, calls // rounds)
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(n):
            f()
        per_round.append((time.perf_counter() - start) / n)
    return float(np.median(per_round))


@contextlib.contextmanager
def cache_env(root: str) -> Iterator[None]:
    """``$PCS_SYM_CACHE`` set to ``root`` inside the block (a cold cache for a case)."""
    old = os.environ.get("PCS_SYM_CACHE")
    os.environ["PCS_SYM_CACHE"] = root
    try:
        yield
    finally:
        if old is None:
            del os.environ["PCS_SYM_CACHE"]
        else:
            os.environ["PCS_SYM_CACHE"] = old


def time_evaluation(
    f: ca.Function, args: Sequence[Any], calls: int = 100, rounds: int = 5
) -> float:
    """Median seconds per evaluation of a ``casadi.Function`` through ``Function.buffer``.

    The buffer call skips the conversion of Python arguments (tens of µs per call), so
    this times the evaluation itself: CasADi's virtual machine for an SX/MX Function, the
    C code for a compiled one.

    Parameters
    ----------
    f : casadi.Function
    args : sequence of array_like
        One numeric value per input.
    calls, rounds : int
        The median is over ``rounds`` batches of ``calls // rounds`` evaluations.

    Returns
    -------
    float
        Seconds per evaluation.
    """
    from ..codegen import buffered_time_per_call

    return buffered_time_per_call(f, list(args), calls=max(1, calls // rounds), repeats=rounds)


def fit_exponent(sizes: Sequence[float], seconds: Sequence[float | None]) -> float | None:
    """Exponent p of the least-squares fit t = c N^p in log-log coordinates.

    Parameters
    ----------
    sizes, seconds : sequence of float
        N and the measured times; non-positive or missing times are dropped.

    Returns
    -------
    float or None
        p, or None with fewer than two usable points.

    Examples
    --------
    >>> round(fit_exponent([1, 2, 4, 8], [1.0, 4.0, 16.0, 64.0]), 6)
    2.0
    """
    pts = [
        (float(n), float(t))
        for n, t in zip(sizes, seconds, strict=True)
        if t is not None and np.isfinite(t) and t > 0
    ]
    if len({n for n, _ in pts}) < 2:
        return None
    x = np.log([n for n, _ in pts])
    y = np.log([t for _, t in pts])
    return float(np.polyfit(x, y, 1)[0])


def _git_commit() -> str | None:
    """The commit of the pcs-sym checkout this module runs from, if it is one, with "+dirty"
    when tracked files differ from it."""
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        proc = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
        if proc.returncode != 0 or not proc.stdout.strip():
            return None
        dirty = subprocess.run(  # uncommitted changes to tracked files: "+dirty"
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
        return proc.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    return None


def machine_info() -> dict[str, Any]:
    """CPU, cores, load, OS and library versions of this run, and the date."""
    cpu = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    import casadi
    import scipy

    info: dict[str, Any] = {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "os": platform.platform(),
        "python": platform.python_version(),
        "casadi": getattr(casadi, "__version__", None),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE"),
        "commit": _git_commit(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }
    return info


def first_line(exc: BaseException) -> str:
    """``TypeName: first line of the message`` of an exception."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")
