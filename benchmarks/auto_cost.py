"""The measurements behind ``auto``'s cost model (pcs_sym.method_cost), one JSON object.

    PYTHONPATH=$PWD python benchmarks/auto_cost.py [--rtol 1e-7 ...]

On the two bench rods of ``pcs_sym.bench.rods`` (the damped 6-DoF rod, 3 s; the undamped
PyElastica rod with 4 planar sections, 0.2 s), for each candidate (``cvodes`` in the VM,
the compiled ``adams``, ``bdf``, ``dopri5``, ``rk4`` at its default step) and each rtol: steps, RHS
evaluations, wall time (best of 2, compiles not timed), the build seconds of the first
compile, and auto's estimate of the same run (cache warm) beside it.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from pcs_sym.bench.peers.pyelastica import _peer_rod_model
from pcs_sym.bench.rods import DAMPED_HORIZON, damped_rod
from pcs_sym.bench.settings import PeerRod
from pcs_sym.integrators import choose_auto
from pcs_sym.simulate import closed_loop, simulate


def measure(rtols: list[float]) -> dict:
    rods = {
        "damped": (damped_rod(), DAMPED_HORIZON),
        "undamped": (_peer_rod_model(PeerRod(), 4, 3), 0.2),
    }
    out: dict = {}
    for name, (model, T) in rods.items():
        loop = closed_loop(model)
        x0 = np.zeros(loop.nx)
        rows = []
        for rtol in rtols:
            for method in ("cvodes", "adams", "bdf", "dopri5", "rk4"):
                if method == "rk4" and rtol != rtols[0]:
                    continue
                kw = {} if method == "rk4" else {"rtol": rtol, "atol": rtol * 1e-2}
                runs = [simulate(loop, T, method=method, dt_out=1e-2, **kw) for _ in range(2)]
                tr = min(runs, key=lambda r: r.wall_time_s)
                rows.append(
                    {
                        "method": method,
                        "rtol": None if method == "rk4" else rtol,
                        "steps": tr.n_steps,
                        "rejected": tr.extras.get("rejected_steps"),
                        "rhs": tr.n_rhs,
                        "wall_s": tr.wall_time_s,
                        "build_s": runs[0].extras.get("build_s"),
                        "tip": tr.tip_position[-1].tolist(),
                    }
                )
            _, _, costs = choose_auto(loop, x0, T, rtol)
            rows.append({"rtol": rtol, "estimates_s": {c.method: c.total_s for c in costs}})
        out[name] = {"n": model.n, "instructions": model.fd.n_instructions(), "rows": rows}
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rtol", type=float, nargs="+", default=[1e-5, 1e-7, 1e-9])
    print(json.dumps(measure(p.parse_args().rtol), indent=1))


if __name__ == "__main__":
    main()
