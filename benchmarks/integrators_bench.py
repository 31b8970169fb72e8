"""Compiled integrators (pcs_sym.integrators) against today's paths, ratios in one run.

    PYTHONPATH=$PWD python benchmarks/integrators_bench.py [--quick]

1. The paper's arm (b2: gravity-compensated PD, paper reading, 4 sections, 24 strains),
   T s at rtol 1e-7 / atol 1e-9, output every 10 ms: wall / simulated for the compiled
   loop (``bdf``, ``auto``, ``idas-dae``), CVODES with the compiled fd (the ``--compiled``
   path) and the symbolic CVODES run; the largest state difference to the symbolic run.
2. The undamped PyElastica benchmark rod (pcs_sym.bench.settings, 8 planar sections),
   0.5 s: pcs-sym ``rk4`` / ``rk38`` at the default step (0.9 × the stability limit) and
   ``auto`` against PyElastica (position Verlet, 50 elements), each code's wall time and
   pcs-sym's maximum tip error against a tight reference (CVODES Adams, rtol 1e-12), in L.

Compiles (cached under $PCS_SYM_CACHE/loops) and the numba warm-up are not timed; each
timing is the best of ``repeats``. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def _best(run, repeats: int):
    return min((run() for _ in range(repeats)), key=lambda tr: tr.wall_time_s)


def arm(T: float, repeats: int) -> dict:
    import pcs_sym
    from pcs_sym.codegen import compile_model
    from pcs_sym.paper import EXPERIMENTS, controller_for, experiment_config
    from pcs_sym.simulate import closed_loop, simulate

    exp = EXPERIMENTS["b2"]
    model = pcs_sym.build_model(experiment_config(exp, None))
    ctrl = controller_for(exp, model, "paper")
    loop = closed_loop(model, ctrl)
    loop_fd = closed_loop(model, ctrl, compiled=compile_model(model))
    start = time.perf_counter()
    simulate(loop, 0.01, method="bdf")  # generate + compile (or load) the loop library
    build = time.perf_counter() - start
    simulate(loop, 0.01, method="idas-dae")  # and the DAE library (not timed)
    runs = {}
    for name, lp, method in (
        ("bdf", loop, "bdf"),
        ("auto", loop, "auto"),
        ("idas_dae", loop, "idas-dae"),
        ("cvodes_compiled_fd", loop_fd, "cvodes"),
        ("cvodes_symbolic", loop, "cvodes"),
    ):
        runs[name] = _best(
            lambda lp=lp, method=method: simulate(
                lp, T, method=method, rtol=1e-7, atol=1e-9, dt_out=1e-2
            ),
            repeats,
        )
    ref = runs["cvodes_symbolic"].x
    return {
        "horizon_s": T,
        "loop_build_s": build,
        **{
            name: {
                "wall_s": tr.wall_time_s,
                "wall_over_simulated": tr.wall_time_s / T,
                "steps": tr.n_steps,
                "rhs_evaluations": tr.n_rhs,
                "method_chosen": tr.extras.get("method_chosen"),
                "max_state_difference_to_symbolic": float(np.max(np.abs(tr.x - ref))),
            }
            for name, tr in runs.items()
        },
    }


def rod(quick: bool, repeats: int) -> dict:
    try:
        import elastica as ea
    except ImportError:
        return {"skipped": "PyElastica not installed"}
    from pcs_sym.bench.peers.pyelastica import _peer_rod_model, _pyelastica_run
    from pcs_sym.bench.settings import BenchSettings
    from pcs_sym.simulate import closed_loop, simulate

    s = BenchSettings()
    T, L = (0.2 if quick else s.rod_horizon), s.rod.length
    loop = closed_loop(_peer_rod_model(s.rod, s.rod_sections, s.rod_quadrature_points))
    for method in ("rk4", "rk38", "auto"):
        simulate(loop, 0.01, method=method, dt_out=1e-3)  # compile or load
    ref = simulate(loop, T, method="adams", rtol=1e-12, atol=1e-14, dt_out=1e-3)
    _pyelastica_run(ea, s.rod, 10, 1e-3)  # numba warm-up
    pe = min(
        (_pyelastica_run(ea, s.rod, s.pyelastica_elements, T) for _ in range(repeats)),
        key=lambda r: r["wall_s"],
    )
    tip_pe = np.column_stack([np.interp(ref.t, pe["t"], pe["tip"][:, k]) for k in range(3)])
    out = {
        "horizon_s": T,
        "pyelastica_wall_s": pe["wall_s"],
        "pyelastica_steps": pe["steps"],
        "pyelastica_tip_gap_L": float(
            np.max(np.linalg.norm(ref.tip_position - tip_pe, axis=1)) / L
        ),
    }
    for method, kw in (("rk4", {}), ("rk38", {}), ("auto", {"rtol": 1e-7, "atol": 1e-9})):
        tr = _best(lambda m=method, kw=kw: simulate(loop, T, method=m, dt_out=1e-3, **kw), repeats)
        err = np.max(np.linalg.norm(tr.tip_position - ref.tip_position, axis=1)) / L
        out[method] = {
            "wall_s": tr.wall_time_s,
            "ratio_to_pyelastica": tr.wall_time_s / pe["wall_s"],
            "tip_error_L": float(err),
            "steps": tr.n_steps,
            "dt": tr.extras.get("dt"),
            "dt_limit_s": tr.extras.get("stability", {}).get("dt_limit_s"),
            "method_chosen": tr.extras.get("method_chosen"),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="2 s arm, 0.2 s rod, one repeat")
    args = p.parse_args(argv)
    repeats = 1 if args.quick else 3
    result = {
        "arm_b2": arm(2.0 if args.quick else 10.0, repeats),
        "pyelastica_rod": rod(args.quick, repeats),
    }
    json.dump(result, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
