"""The user's path of ``simulate``: ``simulate/auto-vs-best``, ``simulate/first-result``,
``rollouts/threads``.

- ``simulate/auto-vs-best`` (``ratio``): on each bench rod (:mod:`pcs_sym.bench.rods`: the
  damped 6-DoF rod over 3 s, the undamped PyElastica rod with ``rod_sections`` planar
  sections over ``rod_horizon``), with the compiled loop and dopri5's library cached (built
  first, not timed),
  ``auto``'s wall time (its decision included) over that of the fastest of the adaptive
  candidates ``cvodes`` (VM), ``adams``, ``bdf`` and ``dopri5`` at the same rtol / atol (the bench's
  1e-7 / 1e-9; the fixed-step rk4 has no tolerance and is not in the comparison); each time
  the best of ``repeats`` (short runs repeated until they add up to 0.5 s, at most 15); the
  case's ratio is the worst rod's. In quick mode a candidate
  whose cost-model estimate is above :data:`QUICK_SKIP` times the fastest measured one is
  not run (listed in ``not_run`` with its estimate; the damped rod's Adams, ≈ 18 s).
- ``simulate/first-result`` (``seconds``): the damped 6-DoF rod from its config to the
  result of 3 s simulated with ``simulate``'s default method, in a fresh process on an
  empty cache (a temporary ``$PCS_SYM_CACHE``): model build, closed loop, decision and run
  (the imports, ``import_s``, not counted). Baseline: the simulated time.
- ``rollouts/threads`` (``speedup``): ``rollouts_runs`` rollouts of a 6-DoF rod (two planar
  0.2 m sections of the octopus arm's material, random bent states and input sequences,
  ``rollouts_horizon`` s, 1 s also in ``--quick``: over 0.1 s the 256 rollouts are 70 ms of
  work, which the threads' start measures as much as the split; rk4 in compiled
  intervals) on 1 and 2 threads (build untimed, best of ``repeats``, at least 5);
  ``speedup`` = 1 thread / 2 threads of the batch's evaluation. Beside it,
  to tell a shared machine from a bottleneck: ``cpu_s`` (this process's CPU seconds over
  that evaluation, all threads: equal on 1 and 2 threads when threading adds no work, and
  above the wall time when the threads ran at once), ``others_cores`` (the mean number of
  cores the machine's other processes used during the whole call, from ``/proc/stat``) and
  ``call_seconds`` (the whole call: checks, step choice, evaluation, tip poses; the step is
  the default one, found once before and then given), ``workers_2_threads`` ([CPU s,
  s waiting for a CPU] of each thread of one more, untimed 2-thread evaluation, from
  ``/proc/self/task/*/schedstat``) and ``speedup_free_cores`` (the workers' CPU seconds
  over the busier worker's: the speedup of the split on two cores free of other processes;
  CPU seconds of one run are compared, not two runs': on a shared machine the same work
  costs a thread more CPU seconds when its core's sibling is busy).
"""

from __future__ import annotations

import tempfile
import time
from typing import Any

import numpy as np

from ..simulate import closed_loop, simulate
from .common import case, others_cores, say, worker_times
from .peers.pyelastica import _peer_rod_model
from .rods import DAMPED_HORIZON, damped_rod
from .settings import ATOL, RTOL, BenchSettings

__all__ = [
    "simulate_cases",
    "rollouts_cases",
    "first_result_case",
    "AUTO_ID",
    "FIRST_ID",
    "THREADS_ID",
]

AUTO_ID, FIRST_ID, THREADS_ID = "simulate/auto-vs-best", "simulate/first-result", "rollouts/threads"

#: The fewest repeats of ``rollouts/threads`` (each pair of runs is about 1 s).
ROLLOUT_REPEATS = 5
#: The adaptive candidates auto is compared against.
ADAPTIVE = ("cvodes", "adams", "bdf", "dopri5")
#: Quick mode: candidates estimated above this many times the fastest measured are not run.
QUICK_SKIP = 30.0


#: Short runs are repeated until they add up to this many seconds (at most MAX_REPEATS):
#: a 20 ms run on a shared machine needs more than the best of 2.
MIN_TOTAL_S, MAX_REPEATS = 0.5, 15


def _best_wall(loop: Any, T: float, method: str, repeats: int) -> tuple[float, Any]:
    runs: list[Any] = []
    while len(runs) < repeats or (
        sum(r.wall_time_s for r in runs) < MIN_TOTAL_S and len(runs) < MAX_REPEATS
    ):
        runs.append(simulate(loop, T, method=method, rtol=RTOL, atol=ATOL, dt_out=1e-2))
    tr = min(runs, key=lambda r: r.wall_time_s)
    if not tr.success:
        raise RuntimeError(f"{method}: {tr.message}")
    return tr.wall_time_s, tr


def _auto_vs_best(settings: BenchSettings, progress: bool) -> dict[str, Any]:
    from ..integrators import compile_embedded, compile_loop

    rods = {
        "damped": (damped_rod(), DAMPED_HORIZON),
        "undamped": (
            _peer_rod_model(settings.rod, settings.rod_sections, settings.rod_quadrature_points),
            settings.rod_horizon,
        ),
    }
    per_rod: dict[str, Any] = {}
    for name, (model, T) in rods.items():
        loop = closed_loop(model)
        say(progress, f"simulate/auto-vs-best: {name} rod, building its compiled loop (untimed)")
        compile_loop(loop)
        compile_embedded(loop)
        auto_s, auto = _best_wall(loop, T, "auto", settings.repeats)
        estimates = auto.extras["method_estimates_s"]
        times: dict[str, float] = {}
        not_run: dict[str, float] = {}
        tips = {}
        for m in sorted(ADAPTIVE, key=lambda m: estimates.get(m, np.inf)):
            fastest = min(times.values(), default=np.inf)
            if settings.quick and times and estimates.get(m, np.inf) > QUICK_SKIP * fastest:
                not_run[m] = estimates.get(m, np.inf)
                continue
            say(progress, f"simulate/auto-vs-best: {name} rod, {m}")
            times[m], tr = _best_wall(loop, T, m, settings.repeats)
            tips[m] = tr.tip_position[-1]
        best = min(times, key=times.__getitem__)
        per_rod[name] = {
            "horizon_s": T,
            "n": model.n,
            "auto_method": auto.extras["method_chosen"],
            "auto_seconds": auto_s,
            "auto_decision_s": auto.extras.get("decision_s"),
            "method_reason": auto.extras["method_reason"],
            "seconds": times,
            "estimates_s": estimates,
            "not_run": not_run,
            "fastest": best,
            "ratio": auto_s / times[best],
            "tip_spread_m": float(
                max(np.linalg.norm(tips[m] - auto.tip_position[-1]) for m in tips)
            ),
        }
    worst = max(per_rod, key=lambda k: per_rod[k]["ratio"])
    w = per_rod[worst]
    return case(
        "simulate: auto over the fastest method",
        w["auto_seconds"],
        f"the fastest adaptive method ({w['fastest']}) on the {worst} rod",
        w["seconds"][w["fastest"]],
        case_id=AUTO_ID,
        worst_rod=worst,
        rods=per_rod,
        rtol=RTOL,
        atol=ATOL,
    )


#: The fresh process of ``simulate/first-result``: imports, then times config → result.
_FIRST = """
import json, sys, time
t0 = time.perf_counter()
from pcs_sym.bench.rods import DAMPED_HORIZON, damped_rod_config
from pcs_sym.functions import build_model
from pcs_sym.simulate import DEFAULT_METHOD, simulate
t1 = time.perf_counter()
model = build_model(damped_rod_config())
t2 = time.perf_counter()
tr = simulate(model, DAMPED_HORIZON, method=DEFAULT_METHOD, dt_out=1e-2)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "model_build_s": t2 - t1, "simulate_s": t3 - t2,
    "success": bool(tr.success), "message": tr.message, "method": DEFAULT_METHOD,
    "method_chosen": tr.extras.get("method_chosen", tr.method), "n": model.n,
    "run_wall_time_s": tr.wall_time_s}))
"""


def first_result_case(progress: bool = False) -> dict[str, Any]:
    """``simulate/first-result`` (module docstring), in a fresh Python process (nothing built
    in memory either) with an empty ``$PCS_SYM_CACHE``; ``import_s`` is reported, not
    counted."""
    import json
    import os
    import subprocess
    import sys

    say(progress, "simulate/first-result: the damped 6-DoF rod, a fresh process, empty cache")
    with tempfile.TemporaryDirectory(prefix="pcs-first-") as root:
        env = dict(os.environ, PCS_SYM_CACHE=root)
        done = subprocess.run(
            [sys.executable, "-c", _FIRST], env=env, capture_output=True, text=True, check=False
        )
    if done.returncode != 0:
        lines = (done.stderr or "no output").strip().splitlines()
        raise RuntimeError(f"first result: the fresh process failed: {lines[-1]}")
    facts = json.loads(done.stdout.strip().splitlines()[-1])
    if not facts.pop("success"):
        raise RuntimeError(f"first result: {facts['message']}")
    seconds = facts["model_build_s"] + facts["simulate_s"]
    return case(
        "simulate: first result, empty cache",
        seconds,
        f"simulated time ({DAMPED_HORIZON:g} s)",
        DAMPED_HORIZON,
        case_id=FIRST_ID,
        **facts,
    )


def simulate_cases(settings: BenchSettings, progress: bool = False) -> list[dict[str, Any]]:
    """``simulate/auto-vs-best`` and ``simulate/first-result`` (module docstring)."""
    return [_auto_vs_best(settings, progress), first_result_case(progress)]


def rollouts_cases(settings: BenchSettings, progress: bool = False) -> list[dict[str, Any]]:
    """``rollouts/threads`` (module docstring)."""
    from ..batch_rollouts import rollouts
    from ..config import octopus_arm
    from ..functions import build_model

    model = build_model(octopus_arm(rod={"sections": 2, "length": 0.4, "strain_modes": "planar"}))
    B, T = settings.rollouts_runs, settings.rollouts_horizon
    rng = np.random.default_rng(26)
    X0 = np.zeros((B, 2 * model.n))
    X0[:, : model.n] = rng.normal(size=(B, model.n)) * np.tile([1.0, 0.02, 0.02], 2)
    K = int(round(T / 1e-2))
    U = 0.05 * rng.normal(size=(B, K, model.n_u))
    say(progress, f"rollouts/threads: {B} rollouts, building the interval (untimed)")
    dt = rollouts(model, X0, U, T, compiled=True).dt  # the default step; interval memoized

    def call(threads: int) -> Any:
        return rollouts(model, X0, U, T, dt=dt, threads=threads, compiled=True)

    def run(threads: int) -> tuple[Any, float, float | None]:
        """(the rollouts, the whole call's wall time, the other processes' cores meanwhile)."""
        start = time.perf_counter()
        r, others = others_cores(lambda: call(threads))
        return r, time.perf_counter() - start, others

    runs: dict[int, list[Any]] = {1: [], 2: []}
    # Best of at least 5 (a pair is ~1 s), alternated: a change of load meets both.
    for _ in range(max(settings.repeats, ROLLOUT_REPEATS)):
        for threads in (1, 2):
            runs[threads].append(run(threads))
    (r1, call1, others1), (r2, call2, others2) = (
        min(runs[k], key=lambda item: item[0].wall_time_s) for k in (1, 2)
    )
    # The workers' CPU and waiting times in one more, untimed run: the sampler (a Python
    # thread reading /proc every ms) takes a core's share from the workers it watches.
    _, workers = worker_times(lambda: call(2))
    one, two = r1.wall_time_s, r2.wall_time_s
    critical = max((w[0] for w in workers), default=0.0)
    work = sum(w[0] for w in workers)
    return [
        case(
            "rollouts: 2 threads over 1",
            two,
            "1 thread",
            one,
            case_id=THREADS_ID,
            speedup=one / two,
            cpu_s={"1_thread": r1.cpu_time_s, "2_threads": r2.cpu_time_s},
            others_cores={"1_thread": others1, "2_threads": others2},
            call_seconds={"1_thread": call1, "2_threads": call2},
            workers_2_threads=workers,
            speedup_free_cores=work / critical if critical > 0 else None,
            runs=B,
            horizon_s=T,
            dt=r1.dt,
            n=model.n,
            max_difference_1_vs_2_threads=float(np.max(np.abs(r1.x - r2.x))),
        )
    ]
