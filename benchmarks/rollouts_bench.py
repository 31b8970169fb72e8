"""Batched rollouts (pcs_sym.rollouts): 2 threads over 1, and one batch over single runs.

    PYTHONPATH=$PWD python benchmarks/rollouts_bench.py [--runs 256] [--time 0.2]

``runs`` rollouts of a 6-DoF rod (two planar sections of 0.2 m, the octopus arm's
material), each from its own random bent state under its own random input sequence, rk4 at
the default step, output every 10 ms. Timed in one run, best of ``repeats``: the batch with
compiled intervals on 1 and on 2 threads (``speedup`` = 1 thread / 2 threads; the same in
the VM: ``speedup_vm``; builds not timed), and ``simulate(method="rk4")``
once per initial state (the compiled loop, u = 0; its build is not timed). Prints one JSON
object; the largest difference between the 1- and 2-thread results is in it too.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=256)
    ap.add_argument("--time", type=float, default=0.2)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()

    import pcs_sym
    from pcs_sym.simulate import closed_loop, simulate

    cfg = pcs_sym.octopus_arm(rod={"sections": 2, "length": 0.4, "strain_modes": "planar"})
    model = pcs_sym.build_model(cfg)
    rng = np.random.default_rng(26)
    X0 = np.zeros((args.runs, 2 * model.n))
    X0[:, : model.n] = rng.normal(size=(args.runs, model.n)) * np.tile([1.0, 0.02, 0.02], 2)
    K = int(round(args.time / 1e-2))
    U = 0.05 * rng.normal(size=(args.runs, K, model.n_u))

    def best(threads: int, compiled: bool) -> tuple[float, object]:
        runs = [
            pcs_sym.rollouts(model, X0, U, args.time, threads=threads, compiled=compiled)
            for _ in range(args.repeats)
        ]
        return min(r.wall_time_s for r in runs), runs[0]

    vm_one, _ = best(1, False)
    vm_two, _ = best(2, False)
    pcs_sym.rollouts(model, X0[:1], U[:1], args.time, compiled=True)  # build, untimed
    one, r1 = best(1, True)
    two, r2 = best(2, True)
    loop = closed_loop(model)
    simulate(loop, args.time, X0[0], method="rk4", dt=r1.dt, dt_out=1e-2)  # build, untimed
    start = time.perf_counter()
    for x0 in X0:
        simulate(loop, args.time, x0, method="rk4", dt=r1.dt, dt_out=1e-2)
    singles = time.perf_counter() - start
    print(
        json.dumps(
            {
                "id": "rollouts/threads",
                "runs": args.runs,
                "horizon_s": args.time,
                "dt": r1.dt,
                "steps_per_sample": r1.steps_per_sample,
                "seconds_1_thread": one,
                "seconds_2_threads": two,
                "speedup": one / two,
                "seconds_vm_1_thread": vm_one,
                "seconds_vm_2_threads": vm_two,
                "speedup_vm": vm_one / vm_two,
                "seconds_single_simulate_rk4": singles,
                "batch_over_singles": one / singles,
                "max_difference_1_vs_2_threads": float(np.max(np.abs(r1.x - r2.x))),
                "cpus": os.cpu_count(),
            }
        )
    )


if __name__ == "__main__":
    main()
