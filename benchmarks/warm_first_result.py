"""``simulate``'s first result from a warm cache, each time in a fresh process.

    PYTHONPATH=$PWD python benchmarks/warm_first_result.py [--runs 3] [--method bdf]

The damped 6-DoF rod of :mod:`pcs_sym.bench.rods` over its 3 s horizon with a compiled
method: one process fills the cache (``$PCS_SYM_CACHE``; untimed), then ``runs`` fresh
processes each time model build, closed loop and ``simulate`` (the imports, ``import_s``,
not counted; ``compile_loop_s`` is the part spent loading the cached loop). Prints one JSON
object with the CPU seconds of the run's process beside its wall time and the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = """
import json, time
t0 = time.perf_counter()
from pcs_sym.bench.rods import DAMPED_HORIZON, damped_rod
from pcs_sym.integrators import compile_loop
from pcs_sym.simulate import closed_loop, simulate
t1, c1 = time.perf_counter(), time.process_time()
loop = closed_loop(damped_rod())
t2 = time.perf_counter()
compile_loop(loop)
t3 = time.perf_counter()
tr = simulate(loop, DAMPED_HORIZON, method={method!r})
t4, c4 = time.perf_counter(), time.process_time()
print(json.dumps({{"import_s": t1 - t0, "seconds": t4 - t1, "cpu_s": c4 - c1,
    "compile_loop_s": t3 - t2, "cached": tr.extras.get("cached"), "success": tr.success}}))
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--method", default="bdf", choices=["bdf", "adams", "rk4"])
    args = ap.parse_args()
    code = CHILD.format(method=args.method)

    def child() -> dict[str, object]:
        out = subprocess.run(
            [sys.executable, "-P", "-c", code], capture_output=True, text=True, check=True
        )
        return dict(json.loads(out.stdout.strip().splitlines()[-1]))

    child()  # fills the cache (-P: the package from the path, not the working folder)
    runs = [child() for _ in range(args.runs)]
    print(
        json.dumps(
            {
                "method": args.method,
                "runs": runs,
                "best_seconds": min(float(str(r["seconds"])) for r in runs),
                "load_average": list(os.getloadavg()),
            }
        )
    )


if __name__ == "__main__":
    main()
