"""Code-generation benchmark (not a test): compiled C vs CasADi's virtual machine from Python.

For N = 1, 2, 4, 8 sections (all six strain modes, 0.2 m each, the paper's material and
gravity) it builds the model, compiles a library holding fd, M and the regressor Y
(gcc -O2, per-point kernels, pcs_sym.codegen), and times per call, through
``Function.buffer`` (≈ 0.4 µs of Python overhead per call):

- ``compiled``: the loaded C function;
- ``casadi``: the model's SX Function (fd, M, Y: all by the recursion), evaluated by
  CasADi's virtual machine.

It also reports the SX instruction counts, the C file size and the compile time, what an
N = 10 build costs, the throughput of the threaded batch ``fd_map`` per thread, and with
``--before`` the direct (pre-recursion) fd of the 4-section arm compiled flat (the test
oracle, tests/oracles/direct.py).

    python benchmarks/codegen_bench.py [--sizes 1 2 4 8 10] [--before] [--json out.json]

Prints a markdown table. Machine load changes timings on a shared machine: the load
average is printed with the table.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

import pcs_sym
from pcs_sym.atomic import write_json
from pcs_sym.codegen import (
    BuildOptions,
    batch_throughput,
    compile_functions,
    compile_model,
    time_per_call,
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
    probe = time_per_call(f, args, calls=3, repeats=1)
    calls = int(np.clip(budget / 5 / max(probe, 1e-7), 3, 20000))
    return 1e6 * time_per_call(f, args, calls=calls, repeats=5)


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


def before(cache: Path) -> dict:
    """The direct assembly's fd of the 4-section arm, flat SX, compiled with -O2."""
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
        f"{meta['load']}), CasADi {meta['casadi']}, gcc -O2; command "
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
    args = parser.parse_args()
    cache = Path(tempfile.mkdtemp(prefix="pcs_codegen_bench_"))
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


if __name__ == "__main__":
    main()
