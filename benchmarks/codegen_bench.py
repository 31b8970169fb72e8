"""Code-generation benchmark (not a test): compiled C vs CasADi's virtual machine from Python.

For N = 1, 2, 4, 8 sections (all six strain modes, 0.2 m each, the paper's material and
gravity) it builds the model, compiles a library holding fd, M and the regressor Y
(gcc -O1, the default of pcs_sym.codegen, per-point kernels), and times per call, through
``Function.buffer`` (≈ 0.4 µs of Python overhead per call):

- ``compiled``: the loaded C function;
- ``casadi``: the model's SX Function (fd, M, Y: all by the recursion), evaluated by
  CasADi's virtual machine.

It also reports the SX instruction counts, the C file size and the compile time, what an
N = 10 build costs, the throughput of the threaded batch ``fd_map`` per thread, and with
``--before`` the direct (pre-recursion) fd of the 4-section arm compiled flat (the test
oracle, tests/oracles/direct.py).

    python benchmarks/codegen_bench.py [--sizes 1 2 4 8 10] [--before] [--json out.json]

``--options`` measures the build options instead, for each N of ``--sizes``: flat SX vs
per-point kernels, ``-O1`` vs ``-O2`` vs ``-O3 -march=native``, ``jac_fd`` by the forward
sweep (pcs_sym.algorithms.dual) vs n adjoint sweeps, and ``kernels-O1-sweep-reference``
(the sweep built as before issue 13's work, a same-run baseline); per variant the build (Python
graph + C generation) and compile seconds, fd and jac_fd per call (CPU time; five rounds that visit
the variants of one N in turn: medians) and their ratio with the rounds' range, and
the seconds until the closed loop's exact Jacobian (composed from the compiled jac_fd,
:func:`pcs_sym.algorithms.derivatives.closed_loop_jacobian`) has been evaluated once:

    python benchmarks/codegen_bench.py --options --sizes 1 2 4 [--variants kernels-O1-sweep]

Prints a markdown table. Machine load changes timings on a shared machine: the load
average is printed with the table.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

import pcs_sym
from pcs_sym.atomic import write_json
from pcs_sym.bench.tables import codegen_options_table
from pcs_sym.codegen import (
    BuildOptions,
    batch_throughput,
    buffered_time_per_call,
    compile_functions,
    compile_model,
)


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def _per_call(f: ca.Function, args: list[np.ndarray], budget: float = 0.4) -> float:
    """Median µs per call, batches sized to about ``budget`` seconds in total."""
    probe = buffered_time_per_call(f, args, calls=3, repeats=1)
    calls = int(np.clip(budget / 5 / max(probe, 1e-7), 3, 20000))
    return 1e6 * buffered_time_per_call(f, args, calls=calls, repeats=5)


def case(N: int, cache: Path, budget: float) -> dict:
    cfg = pcs_sym.octopus_arm(rod={"sections": N, "length": 0.2 * N})
    start = time.perf_counter()
    model = pcs_sym.build_model(cfg)
    build_s = time.perf_counter() - start
    n = model.n
    Y_sx = model.Y  # the recursive regressor, flat SX
    options = BuildOptions(regressor=True, functions=("fd", "M", "Y", "fd_map", "fd_map_serial"))
    start = time.perf_counter()
    cm = compile_model(model, options, cache=cache, force=True)
    total_s = time.perf_counter() - start
    rng = np.random.default_rng(0)
    x = [0.3 * rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)]
    row = {
        "N": N,
        "n": n,
        "build_s": build_s,
        "compile_s": cm.compile_time_s,
        "generate_compile_s": total_s,
        "source_kb": cm.source.stat().st_size / 1024,
        "instructions": {
            "fd": int(model.fd.n_instructions()),
            "M": int(model.M.n_instructions()),
            "Y": int(Y_sx.n_instructions()),
        },
    }
    for name, ref, args in (
        ("fd", model.fd, x),
        ("M", model.M, x[:1]),
        ("Y", Y_sx, x),
    ):
        row[name] = {
            "compiled_us": _per_call(cm.functions[name], args, budget),
            "casadi_us": _per_call(ref, args, budget),
        }
        err = np.max(np.abs(np.asarray(cm.functions[name](*args)) - np.asarray(ref(*args))))
        row[name]["max_abs_error"] = float(err)
    row["batch"] = batch_throughput(cm, repeats=3)
    return row


#: name → (structure, native, opt, jacobian) of the ``--options`` table; the first is
#: the default of :class:`pcs_sym.codegen.BuildOptions`
VARIANTS = {
    "kernels-O1-sweep": ("kernels", False, "-O1", "sweep"),
    "kernels-O2-sweep": ("kernels", False, "-O2", "sweep"),
    "kernels-native-sweep": ("kernels", True, "-O2", "sweep"),
    "flat-O1-sweep": ("flat", False, "-O1", "sweep"),
    "kernels-O1-adjoint": ("kernels", False, "-O1", "adjoint"),
    "kernels-O2-adjoint": ("kernels", False, "-O2", "adjoint"),
    "kernels-O1-sweep-reference": ("kernels", False, "-O1", "sweep"),
}
#: the variant built under :func:`pcs_sym.algorithms.derivatives.reference_products`: the
#: sweep as it was before issue 13's work, the same-run baseline
REFERENCE_VARIANT = "kernels-O1-sweep-reference"


def options_case(N: int, variant: str, cache: Path, budget: float) -> dict:
    """One row of the ``--options`` table (module docstring)."""
    from pcs_sym.algorithms.derivatives import closed_loop_jacobian

    structure, native, opt, jacobian = VARIANTS[variant]
    cfg = pcs_sym.octopus_arm(rod={"sections": N, "length": 0.2 * N})
    start = time.perf_counter()
    model = pcs_sym.build_model(cfg)
    options = BuildOptions(
        structure=structure,
        native=native,
        opt=opt,
        jacobian=jacobian,
        functions=("fd", "jac_fd"),
    )
    from pcs_sym.algorithms.derivatives import reference_products

    with reference_products() if variant == REFERENCE_VARIANT else contextlib.nullcontext():
        # a cache of its own: the reference has the same cache key (and a library loaded
        # from the same path would be the one already loaded)
        cm = compile_model(model, options, cache=cache / variant, force=True)
    # the closed loop (PD on every actuator) with its exact Jacobian, from compiled pieces
    n, n_u = model.n, model.n_u
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 2 * n)
    P = ca.DM(np.eye(n_u, n))
    u = -10.0 * ca.mtimes(P, x[:n]) - 1.0 * ca.mtimes(P, x[n:])
    J = closed_loop_jacobian(
        cm.functions["jac_fd"],
        ca.Function("u", [t, x], [u]),
        ca.Function("z_dot", [t, x], [ca.SX(0, 1)]),
        n,
    )
    J(0.0, np.zeros(2 * n))
    ready_s = time.perf_counter() - start
    rng = np.random.default_rng(0)
    args = [0.3 * rng.normal(size=n), rng.normal(size=n), rng.normal(size=n_u)]
    return {
        "N": N,
        "n": n,
        "variant": variant,
        "flags": " ".join(options.flags()[:2] if native else options.flags()[:1]),
        "generate_s": cm.generate_time_s,
        "compile_s": cm.compile_time_s,
        "source_kb": cm.source.stat().st_size / 1024,
        "closed_loop_ready_s": ready_s,
        "_timed": (cm.functions["fd"], args, cm.functions["jac_fd"], [*args, np.zeros(n)]),
    }


def time_interleaved(rows: list[dict], budget: float, rounds: int = 5) -> None:
    """fd and jac_fd of every row, CPU seconds per call (``time.thread_time``: other
    processes' time does not enter), in ``rounds`` rounds that visit the rows in turn (so
    the remaining load, shared caches, hits them alike): medians, and the range of the
    rounds' jac_fd / fd."""
    samples: list[list[tuple[float, float]]] = [[] for _ in rows]
    for _ in range(rounds):
        for k, r in enumerate(rows):
            fd, fd_args, jac, jac_args = r["_timed"]
            us = []
            for f, a in ((fd, fd_args), (jac, jac_args)):
                probe = buffered_time_per_call(f, a, calls=3, repeats=1)
                calls = int(np.clip(budget / rounds / max(probe, 1e-7), 3, 20000))
                us.append(1e6 * buffered_time_per_call(f, a, calls, 1, clock=time.thread_time))
            samples[k].append((us[0], us[1]))
    for r, sm in zip(rows, samples, strict=True):
        del r["_timed"]
        ratios = [j / f for f, j in sm]
        r["fd_us"] = float(np.median([f for f, _ in sm]))
        r["jac_fd_us"] = float(np.median([j for _, j in sm]))
        r["jac_over_fd"] = float(np.median(ratios))
        r["jac_over_fd_range"] = [min(ratios), max(ratios)]


def before(cache: Path) -> dict:
    """The direct assembly's fd of the 4-section arm, flat SX, compiled with the default flags."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.oracles.direct import direct_functions  # the direct assembly (test oracle)

    f = direct_functions(pcs_sym.build_model(pcs_sym.octopus_arm()))["fd"]
    flat = ca.Function("fd", f.sx_in(), f.call(f.sx_in()), f.name_in(), f.name_out())
    with tempfile.TemporaryDirectory(dir=cache) as tmp:
        loaded, seconds = compile_functions({"fd": flat}, tmp, name="direct_fd")
        rng = np.random.default_rng(0)
        x = [0.3 * rng.normal(size=24), rng.normal(size=24), rng.normal(size=24)]
        return {
            "instructions": int(flat.n_instructions()),
            "compile_s": seconds,
            "compiled_us": _per_call(loaded["fd"], x),
            "casadi_us": _per_call(flat, x),
        }


def markdown(rows: list[dict], old: dict | None, meta: dict) -> str:
    lines = [
        f"Measured {meta['date']} on {meta['cpu']} ({meta['cores']} cores, load average "
        f"{meta['load']}), CasADi {meta['casadi']}, gcc {BuildOptions().opt}; command "
        f"`{meta['command']}`.",
        "",
        "| N | n | fd compiled (µs) | fd CasADi VM (µs) | M compiled | M VM | Y compiled | Y VM "
        "| SX instr. fd / M / Y | C file (kB) | compile (s) | build (s) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|",
    ]
    for r in rows:
        i = r["instructions"]
        lines.append(
            f"| {r['N']} | {r['n']} | {r['fd']['compiled_us']:.1f} | {r['fd']['casadi_us']:.0f} "
            f"| {r['M']['compiled_us']:.1f} | {r['M']['casadi_us']:.0f} "
            f"| {r['Y']['compiled_us']:.1f} | {r['Y']['casadi_us']:.0f} "
            f"| {i['fd']} / {i['M']} / {i['Y']} | {r['source_kb']:.0f} | {r['compile_s']:.1f} "
            f"| {r['build_s']:.1f} |"
        )
    batch = rows[0]["batch"]["batch"] if rows else 0
    lines += ["", f"Batched fd (`fd_map`, {batch} states per call):", ""]
    lines += ["| N | serial (µs/eval) | 2 threads (µs/eval) | per thread (evals/s) | speedup |"]
    lines += ["|---:|---:|---:|---:|---:|"]
    for r in rows:
        b = r["batch"]
        lines.append(
            f"| {r['N']} | {b['serial']['us_per_evaluation']:.1f} "
            f"| {b['threaded']['us_per_evaluation']:.1f} "
            f"| {b['threaded']['evaluations_per_s_per_thread']:.0f} | {b['speedup']:.2f} |"
        )
    if old:
        lines += [
            "",
            f"Before (direct assembly, flat SX, N = 4): fd {old['instructions']} instructions, "
            f"{old['compiled_us']:.0f} µs compiled vs {old['casadi_us']:.0f} µs in the VM, "
            f"compiled in {old['compile_s']:.0f} s.",
        ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 4, 8, 10])
    parser.add_argument("--before", action="store_true", help="also compile the direct fd")
    parser.add_argument("--budget", type=float, default=0.4, help="seconds per timing")
    parser.add_argument("--json", help="write the measurements here")
    parser.add_argument("--options", action="store_true", help="the build-options table")
    parser.add_argument("--variants", nargs="+", choices=sorted(VARIANTS), default=list(VARIANTS))
    args = parser.parse_args()
    cache = Path(tempfile.mkdtemp(prefix="pcs_codegen_bench_"))
    if args.options:
        _options_main(args, cache)
        return
    rows = []
    for N in args.sizes:
        rows.append(case(N, cache, args.budget))
        r = rows[-1]
        print(
            f"N={N}: fd {r['fd']['compiled_us']:.1f} µs compiled, "
            f"{r['fd']['casadi_us']:.0f} µs VM; compile {r['compile_s']:.1f} s",
            flush=True,
        )
    old = before(cache) if args.before else None
    meta = {
        "date": time.strftime("%Y-%m-%d"),
        "cpu": _cpu(),
        "cores": os.cpu_count(),
        "load": ", ".join(f"{x:.1f}" for x in os.getloadavg()),
        "casadi": getattr(ca, "__version__", "?"),
        "command": "python benchmarks/codegen_bench.py"
        + (" --before" if args.before else "")
        + (f" --sizes {' '.join(map(str, args.sizes))}" if args.sizes != [1, 2, 4, 8, 10] else ""),
    }
    print()
    print(markdown(rows, old, meta))
    if args.json:
        write_json(args.json, {"meta": meta, "rows": rows, "before": old}, indent=1)


def _meta(command: str) -> dict:
    return {
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "cpu": _cpu(),
        "cores": os.cpu_count(),
        "load": ", ".join(f"{x:.1f}" for x in os.getloadavg()),
        "casadi": getattr(ca, "__version__", "?"),
        "command": command,
    }


def _options_main(args: argparse.Namespace, cache: Path) -> None:
    rows: list[dict] = []
    for N in args.sizes:
        built = [options_case(N, variant, cache, args.budget) for variant in args.variants]
        time_interleaved(built, args.budget)
        for r in built:
            print(
                f"N={N} {r['variant']}: compile {r['compile_s']:.1f} s, fd {r['fd_us']:.1f} µs, "
                f"jac_fd {r['jac_fd_us']:.1f} µs ({r['jac_over_fd']:.1f}×), "
                f"closed loop ready {r['closed_loop_ready_s']:.1f} s",
                flush=True,
            )
        rows += built
        if args.json:
            write_json(args.json, {"rows": rows}, indent=1)
    command = "python benchmarks/codegen_bench.py --options --sizes " + " ".join(
        map(str, args.sizes)
    )
    if args.variants != list(VARIANTS):
        command += " --variants " + " ".join(args.variants)
    meta = _meta(command)
    print()
    print(codegen_options_table({"meta": meta, "rows": rows}))
    if args.json:
        write_json(args.json, {"meta": meta, "rows": rows}, indent=1)


if __name__ == "__main__":
    main()
