"""Kernel-library benchmark (not a test): the closed loop's kernels inlined vs linked.

For each N of ``--sizes`` (the paper's arm split into N sections, all six strain modes, the
b2 experiment's PD law with gravity compensation, as in ``pcs-sym bench``) it builds the
closed loop's library (``cl_f`` and ``jac_cl_f``, MX over the section kernels) three ways, each
cold in an empty cache:

- ``inline -O1``: the kernels' code inside the loop's C file (the design before the kernel
  library), all at -O1;
- ``linked, kernels -O1``: the default (:mod:`pcs_sym.kernel_library`): the kernels compiled
  once into libraries of their own at -O1, several at once, the skeleton at -O1 and linked
  against them;
- ``linked, kernels -O0``: the same with the kernels at -O0 (faster to compile, slower calls);

and for the linked builds once more with the kernels already in the cache (``kernels cached``).
Per build: wall seconds of the build (graphs, C generation, compilation), of the kernels'
compilation, and the per-call time of ``cl_f`` and ``jac_cl_f`` (compiled, through
``Function.buffer``), with ratios to ``inline -O1`` measured in the same run.

    python benchmarks/kernels_bench.py [--sizes 8 16] [--json out.json]

Prints a markdown table with the machine's load average (timings on a shared machine vary).
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from codegen_bench import _meta  # the same machine facts as the options table

from pcs_sym import integrators
from pcs_sym.atomic import write_json
from pcs_sym.bench.realtime import _arm_experiment, _pd_loop
from pcs_sym.bench.tables import kernels_table
from pcs_sym.codegen import buffered_time_per_call
from pcs_sym.config import config_from_dict, octopus_arm
from pcs_sym.functions import build_model
from pcs_sym.kernel_library import KERNEL_FLAGS, KernelLibrary

VARIANTS = ("inline -O1", "linked, kernels -O1", "linked, kernels -O0")


def _per_call_us(f: ca.Function, args: list[np.ndarray], budget: float = 0.5) -> float:
    probe = buffered_time_per_call(f, args, calls=3, repeats=1)
    calls = int(np.clip(budget / 5 / max(probe, 1e-7), 3, 20000))
    return 1e6 * buffered_time_per_call(f, args, calls=calls, repeats=5)


def _loop(N: int) -> Any:
    base = octopus_arm()
    arm = config_from_dict(
        {"rod": {"sections": N, "length": base.rod.length}, "loads": []}, base=base
    )
    cfg, exp = _arm_experiment(arm)
    return _pd_loop(build_model(cfg), exp)


def _build(N: int, variant: str, cache: Path) -> dict[str, Any]:
    loop = _loop(N)
    zf = integrators._law_z(loop)

    def make() -> dict[str, ca.Function]:
        return {
            "cl_f": integrators._loop_kernels(loop, zf),
            "jac_cl_f": integrators._loop_jacobian(loop, zf, integrators.JACOBIAN),
        }

    start = time.perf_counter()
    kernels = None
    if variant == "inline -O1":
        functions = make()
    else:
        flags = [variant.rsplit(" ", 1)[-1], *KERNEL_FLAGS[1:]]
        kernels = KernelLibrary(cache / "kernels", flags=flags)
        functions = kernels.build(make)
    ext, _, _, compile_s = integrators._compiled(functions, cache, kernels=kernels)
    wall = time.perf_counter() - start
    rng = np.random.default_rng(0)
    x = 0.05 * rng.standard_normal(loop.nx)
    xdot = np.asarray(ext["cl_f"](0.1, x)).ravel()
    f_ref = np.asarray(loop.f(0.1, x)).ravel()
    return {
        "N": N,
        "n": loop.model.n,
        "variant": variant,
        "build_s": wall,
        "skeleton_compile_s": compile_s,
        "kernels_wait_s": kernels.wait_s if kernels is not None else None,
        "kernels_compiled": len(kernels.compiled) if kernels is not None else None,
        "cl_f_us": _per_call_us(ext["cl_f"], [np.array([0.1]), x]),
        "jac_cl_f_us": _per_call_us(ext["jac_cl_f"], [np.array([0.1]), x, xdot]),
        "max_rel_error_f": float(np.max(np.abs(xdot - f_ref)) / np.max(np.abs(f_ref))),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[8, 16])
    parser.add_argument("--json", help="write the measurements here")
    args = parser.parse_args()
    rows = []
    for N in args.sizes:
        with tempfile.TemporaryDirectory(prefix="pcs-kernels-bench-") as tmp:
            for variant in VARIANTS:
                cache = Path(tmp) / variant.replace(" ", "").replace(",", "-")
                rows.append(_build(N, variant, cache))
                print(f"N={N} {variant}: {rows[-1]['build_s']:.1f} s", flush=True)
                if variant != "inline -O1":
                    warm = Path(tmp) / (cache.name + "-cached")
                    shutil.copytree(cache / "kernels", warm / "kernels")
                    rows.append({**_build(N, variant, warm), "variant": variant + ", cached"})
                    print(f"N={N} {variant}, cached: {rows[-1]['build_s']:.1f} s", flush=True)
    meta = _meta("python benchmarks/kernels_bench.py --sizes " + " ".join(map(str, args.sizes)))
    print()
    print(kernels_table({"meta": meta, "rows": rows}))
    if args.json:
        write_json(args.json, {"meta": meta, "rows": rows}, indent=1)


if __name__ == "__main__":
    main()
