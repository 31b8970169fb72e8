"""IPOPT (and fatrop) on the MPC's NLP: CasADi's virtual machine vs the compiled library.

The setpoint task of ``pcs-sym mpc`` (planar 4-section arm, four cables, horizon 10,
sample time 0.1 s, Radau collocation of degree 2). For each solver it builds the VM
solver and the compiled one (``OCPSolver(compiled=True)``: the NLP's Functions as one
library of the OCP cache, ``ocp.compiled_nlp``; the one-time generate and compile
seconds are reported, or ``cached``), then in the same run:

- ``cold``: one solve from the initial guess at the task's initial state (the MPC's
  first solve), timed for both, ``--repeats`` times, the median;
- ``mpc``: ``--time`` seconds of the closed loop (``tasks.compare``, the MPC law only,
  the same plant) with each, the median and largest wall time of the whole law call
  per step (warm-started IPOPT from the shifted plan).

Ratios are VM / compiled (above 1: the compiled library is faster). Prints a markdown
table and, with ``--json``, writes the numbers.

    python benchmarks/ocp_nlp_bench.py [--solvers ipopt fatrop] [--time 1.0] [--repeats 3]
        [--json out.json]
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

import numpy as np

import ocp
from ocp import tasks
from pcs_sym.atomic import write_json
from pcs_sym.functions import build_model


def _cold(solver: ocp.OCPSolver, task: Any, ref: np.ndarray, repeats: int) -> dict[str, Any]:
    times, sols = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        sol = solver.solve(task.x0, ref)
        times.append(time.perf_counter() - start)
        sols.append(sol)
    sol = sols[-1]
    return {
        "median_ms": 1e3 * float(np.median(times)),
        "status": sol.status,
        "iterations": sol.iterations,
        "cost": sol.cost,
        "w": sol.w,
    }


def _loop(task: Any, problem: Any, solver: str, compiled: bool) -> dict[str, Any]:
    res = tasks.compare(task, problem, laws=("MPC",), solver=solver, compiled=compiled)["MPC"]
    run = res["run"]
    return {
        "median_ms": run.compute_time_ms["median"],
        "max_ms": run.compute_time_ms["max"],
        "steps": len(run.steps),
        "failed_steps": run.failed_steps,
        "tip_error_rms_m": res["tip_error_rms_m"],
    }


def bench(solvers: list[str], duration: float, repeats: int) -> dict[str, Any]:
    model = build_model(tasks.default_config())
    task = tasks.setpoint_task(model, duration=duration)
    problem = tasks.setpoint_ocp(task)
    ref = tasks.mpc_reference(task, problem)(0.0)
    tr = ocp.transcribe(problem, "collocation", degree=2)
    out: dict[str, Any] = {"load_average": os.getloadavg(), "n_w": tr.n_w, "n_g": tr.n_g}
    for name in solvers:
        vm = ocp.OCPSolver(tr, name)
        start = time.perf_counter()
        comp = ocp.OCPSolver(tr, name, compiled=True)
        build_s = time.perf_counter() - start
        cold_vm = _cold(vm, task, ref, repeats)
        cold_c = _cold(comp, task, ref, repeats)
        w_vm, w_c = cold_vm.pop("w"), cold_c.pop("w")
        loop_vm = _loop(task, problem, name, False)
        loop_c = _loop(task, problem, name, True)
        out[name] = {
            "compile": {**(comp.compile_facts or {}), "build_s": build_s},
            "cold": {
                "vm": cold_vm,
                "compiled": cold_c,
                "ratio": cold_vm["median_ms"] / cold_c["median_ms"],
                "w_relative_difference": float(
                    np.max(np.abs(w_c - w_vm)) / max(1e-300, float(np.max(np.abs(w_vm))))
                ),
            },
            "mpc": {
                "vm": loop_vm,
                "compiled": loop_c,
                "ratio": loop_vm["median_ms"] / loop_c["median_ms"],
            },
        }
    return out


def table(res: dict[str, Any]) -> str:
    rows = [
        "| solver | cold solve VM (ms) | compiled (ms) | ratio | iterations VM / compiled "
        "| MPC step VM median / max (ms) | compiled | ratio | compile (s) |",
        "|---|---:|---:|---:|---|---:|---:|---:|---:|",
    ]
    for name, r in res.items():
        if not isinstance(r, dict) or "cold" not in r:
            continue
        c, m, k = r["cold"], r["mpc"], r["compile"]
        compile_s = "cached" if k.get("cached") else f"{k.get('compile_s', float('nan')):.0f}"
        rows.append(
            f"| {name} | {c['vm']['median_ms']:.0f} | {c['compiled']['median_ms']:.0f} "
            f"| {c['ratio']:.2f} | {c['vm']['iterations']} / {c['compiled']['iterations']} "
            f"| {m['vm']['median_ms']:.0f} / {m['vm']['max_ms']:.0f} "
            f"| {m['compiled']['median_ms']:.0f} / {m['compiled']['max_ms']:.0f} "
            f"| {m['ratio']:.2f} | {compile_s} |"
        )
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solvers", nargs="+", default=["ipopt"], choices=["ipopt", "fatrop"])
    ap.add_argument("--time", type=float, default=1.0, help="closed-loop seconds per variant")
    ap.add_argument("--repeats", type=int, default=3, help="cold solves per variant")
    ap.add_argument("--json", default=None, help="write the numbers here")
    args = ap.parse_args()
    res = bench(args.solvers, args.time, args.repeats)
    print(table(res))
    print(f"load average {res['load_average']}, n_w {res['n_w']}, n_g {res['n_g']}")
    if args.json:
        write_json(args.json, res, indent=1)


if __name__ == "__main__":
    main()
