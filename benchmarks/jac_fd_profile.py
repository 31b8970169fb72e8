"""Where the compiled ``jac_fd`` spends its time (not a test): its pieces compiled alone.

On the paper's arm in the b2 experiment (N = 4, n = 24, 24 actuators) or the default arm
of N sections, one library holds fd, ``jac_fd``, ``pcs_residual_jac`` (r, ∂r/∂q, ∂r/∂q̇ by
the forward sweep), one call of the section kernel's Jacobian (the dual kernel of
:mod:`pcs_sym.algorithms.dual`) and M's ``ldl`` solve of 2n + n_u right-hand sides, each
as it is now and as before issue 13's derivative work
(:func:`pcs_sym.algorithms.derivatives.reference_products`). CPU time per call of the
calling thread (``time.thread_time``), medians of five rounds that visit every function in
turn; the C driver is ``Function.buffer`` (≈ 0.4 µs per call).

    python benchmarks/jac_fd_profile.py [--sizes 4 16] [--json out.json]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import tempfile
import time

import casadi as ca
import numpy as np

import pcs_sym
from pcs_sym.algorithms import derivatives, dual
from pcs_sym.algorithms.sweeps import Sweep
from pcs_sym.atomic import write_json
from pcs_sym.bench.tables import jac_fd_profile_table
from pcs_sym.codegen import (
    BuildOptions,
    buffered_time_per_call,
    compile_functions,
    library_functions,
)


def _arm(N: int) -> pcs_sym.RobotConfig:
    if N == 4:
        from pcs_sym.paper import EXPERIMENTS, experiment_config

        return experiment_config(EXPERIMENTS["b2"], None)
    return pcs_sym.octopus_arm(rod={"sections": N, "length": 0.2 * N})


def _renamed(f: ca.Function, name: str) -> ca.Function:
    return ca.Function(name, f.mx_in(), f.call(f.mx_in()), f.name_in(), f.name_out())


def pieces(model: pcs_sym.PCSModel) -> tuple[dict[str, ca.Function], dict[str, list]]:
    """The functions (name → Function) and their numeric arguments."""
    n, n_u = model.n, model.n_u
    fns: dict[str, ca.Function] = {}
    for tag, context in (("now", None), ("before", derivatives.reference_products)):
        with context() if context else contextlib.nullcontext():
            lib = library_functions(model, BuildOptions(functions=("fd", "jac_fd")))
            fns[f"jac_fd_{tag}"] = _renamed(lib["jac_fd"], f"jac_fd_{tag}")
            rj = derivatives.residual_jacobian(model)
            fns[f"residual_jac_{tag}"] = _renamed(rj, f"residual_jac_{tag}")
    fns["fd"] = lib["fd"]
    kernel = dual.dual_kernel(Sweep(model.model, None, "hybrid").kernels_of(0).rnea).f
    fns["kernel_jacobian"] = ca.Function(
        "kernel_jacobian", kernel.sx_in(), kernel.call(kernel.sx_in())
    )
    M, R = ca.MX.sym("M", n, n), ca.MX.sym("R", n, 2 * n + n_u)
    fns["ldl_solves"] = ca.Function("ldl_solves", [M, R], [ca.solve(M, R, "ldl")])
    rng = np.random.default_rng(0)
    q, dq, u = 0.3 * rng.normal(size=n), rng.normal(size=n), rng.normal(size=n_u)
    A = rng.normal(size=(n, n))
    args = {
        "fd": [q, dq, u],
        "kernel_jacobian": [rng.normal(size=kernel.size_in(i)) for i in range(kernel.n_in())],
        "ldl_solves": [A @ A.T + n * np.eye(n), rng.normal(size=(n, 2 * n + n_u))],
    }
    for tag in ("now", "before"):
        args[f"jac_fd_{tag}"] = [q, dq, u, np.zeros(n)]
        args[f"residual_jac_{tag}"] = [q, dq, dq, u]
    return fns, args


def profile(N: int, rounds: int = 5, budget: float = 0.05) -> dict:
    model = pcs_sym.build_model(_arm(N))
    fns, args = pieces(model)
    with tempfile.TemporaryDirectory(prefix="pcs_jac_profile_") as d:
        loaded, compile_s = compile_functions(fns, d, name="jac_profile")
        samples: dict[str, list[float]] = {k: [] for k in loaded}
        for _ in range(rounds):
            for k, f in loaded.items():
                probe = buffered_time_per_call(f, args[k], calls=3, repeats=1)
                calls = int(np.clip(budget / max(probe, 1e-7), 3, 20000))
                samples[k].append(
                    1e6 * buffered_time_per_call(f, args[k], calls, 1, time.thread_time)
                )
    us = {k: float(np.median(v)) for k, v in samples.items()}
    ratio = {
        tag: [j / f for j, f in zip(samples[f"jac_fd_{tag}"], samples["fd"], strict=True)]
        for tag in ("now", "before")
    }
    return {
        "N": N,
        "n": model.n,
        "n_u": model.n_u,
        "compile_s": compile_s,
        "us": us,
        "jac_over_fd": {t: float(np.median(r)) for t, r in ratio.items()},
        "jac_over_fd_range": {t: [min(r), max(r)] for t, r in ratio.items()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[4])
    parser.add_argument("--json", help="write the measurements here")
    args = parser.parse_args()
    rows = []
    for N in args.sizes:
        rows.append(profile(N))
        print(f"N={N}: {rows[-1]['us']}", flush=True)
    command = "python benchmarks/jac_fd_profile.py --sizes " + " ".join(map(str, args.sizes))
    meta = {
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "load": ", ".join(f"{x:.1f}" for x in os.getloadavg()),
        "command": command,
    }
    print()
    print(jac_fd_profile_table({"meta": meta, "rows": rows}))
    if args.json:
        write_json(args.json, {"meta": meta, "rows": rows}, indent=1)


if __name__ == "__main__":
    main()
