"""The markdown tables of the benchmark scripts, each printed from its stored JSON.

One function per kind of result file; :func:`render` picks it from the file's keys and
puts the command that regenerates the page, and the machine facts of the run, on top:

    python -m pcs_sym.bench.tables benchmarks/results/kernels.json

prints ``benchmarks/results/kernels.md`` (``tests/test_bench_tables.py`` checks that every
stored table is what this prints from its JSON).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .report import header, markdown_report

__all__ = [
    "codegen_options_table",
    "jac_fd_profile_table",
    "kernels_table",
    "kind",
    "main",
    "render",
    "sweep_table",
]


def _measured(meta: dict[str, Any]) -> str:
    """The machine facts of a script's run (``benchmarks/codegen_bench.py``'s ``_meta``)."""
    return (
        f"Measured {meta['date']} on {meta['cpu']} ({meta['cores']} cores, load average "
        f"{meta['load']}), CasADi {meta['casadi']}; command `{meta['command']}`."
    )


def kernels_table(result: dict[str, Any]) -> str:
    """Per N and variant of ``benchmarks/kernels_bench.py``: build seconds and per-call µs.

    Ratios are to ``inline -O1`` of the same N in the same run.
    """
    meta, rows = result["meta"], result["rows"]
    out = [
        _measured(meta),
        "",
        "| N | variant | build s | waited for kernels s | cl_f µs | jac_cl_f µs "
        "| build / inline | jac_cl_f / inline |",
        "|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    inline = {r["N"]: r for r in rows if r["variant"] == "inline -O1"}
    for r in rows:
        ref = inline[r["N"]]
        kern = r["kernels_wait_s"]
        out.append(
            f"| {r['N']} | {r['variant']} | {r['build_s']:.1f} | "
            f"{'—' if kern is None else f'{kern:.1f}'} | {r['cl_f_us']:.0f} | "
            f"{r['jac_cl_f_us']:.0f} | {r['build_s'] / ref['build_s']:.2f} | "
            f"{r['jac_cl_f_us'] / ref['jac_cl_f_us']:.2f} |"
        )
    return "\n".join(out)


def codegen_options_table(result: dict[str, Any]) -> str:
    """Per N and variant of ``benchmarks/codegen_bench.py --options``: sizes and times."""
    meta, rows = result["meta"], result["rows"]
    lines = [
        _measured(meta),
        "",
        "| N | n | variant | flags | C file (kB) | generate (s) | compile (s) | fd (µs) "
        "| jac_fd (µs) | jac_fd / fd (rounds' range) | closed loop + Jacobian ready (s) |",
        "|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lo, hi = r["jac_over_fd_range"]
        lines.append(
            f"| {r['N']} | {r['n']} | {r['variant']} | {r['flags']} | {r['source_kb']:.0f} "
            f"| {r['generate_s']:.1f} | {r['compile_s']:.1f} | {r['fd_us']:.1f} "
            f"| {r['jac_fd_us']:.1f} | {r['jac_over_fd']:.1f} ({lo:.1f}–{hi:.1f}) "
            f"| {r['closed_loop_ready_s']:.1f} |"
        )
    return "\n".join(lines)


#: The pieces of ``benchmarks/jac_fd_profile.py``, in the table's order.
PROFILE_PIECES = (
    "fd",
    "jac_fd_now",
    "jac_fd_before",
    "residual_jac_now",
    "residual_jac_before",
    "kernel_jacobian",
    "ldl_solves",
)


def jac_fd_profile_table(result: dict[str, Any]) -> str:
    """CPU µs per call of each piece of ``jac_fd`` (``benchmarks/jac_fd_profile.py``)."""
    meta, rows = result["meta"], result["rows"]
    names = PROFILE_PIECES
    lines = [
        f"Measured {meta['date']}, load average {meta['load']}; command `{meta['command']}`. "
        "CPU µs per call, medians of five rounds.",
        "",
        "| N | n | n_u | " + " | ".join(names) + " | jac_fd / fd now | before |",
        "|" + "---:|" * (len(names) + 5),
    ]
    for r in rows:
        lo, hi = r["jac_over_fd_range"]["now"]
        blo, bhi = r["jac_over_fd_range"]["before"]
        lines.append(
            f"| {r['N']} | {r['n']} | {r['n_u']} | "
            + " | ".join(f"{r['us'][k]:.1f}" for k in names)
            + f" | {r['jac_over_fd']['now']:.1f} ({lo:.1f}–{hi:.1f})"
            + f" | {r['jac_over_fd']['before']:.1f} ({blo:.1f}–{bhi:.1f}) |"
        )
    return "\n".join(lines)


def sweep_table(result: dict[str, Any]) -> str:
    """Jobs per second of ``benchmarks/sweep_bench.py`` per task and engine, and the
    engines' per-job overhead."""
    v = result.get("versions", {})
    over = result["overhead"]
    lines = [
        f"Measured by `{result['command']}` with load average {result['load_average']:.2f} "
        f"on {result['cores']} cores" + "".join(f", {k} {v[k]}" for k in sorted(v)) + ".",
        "",
        "| task | engine | jobs | jobs/s | ratio to serial | start-up s |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for r in result["throughput"]:
        lines.append(
            f"| {r['task']} | {r['engine']} | {r['jobs']} | {r['jobs_per_s']:.2f} "
            f"| {r['ratio_to_serial']:.2f} | {r['startup_s']:.2f} |"
        )
    lines += [
        "",
        f"Per-job overhead, {over['trivial_jobs']} no-op jobs on one warm worker: "
        f"Dask {over['dask_per_job_ms']:.2f} ms, process pool "
        f"{over['process_pool_per_job_ms']:.2f} ms, ratio {over['dask_over_pool']:.1f}.",
    ]
    return "\n".join(lines)


def kind(result: dict[str, Any]) -> str:
    """Which benchmark wrote ``result``: ``bench``, ``sweep``, ``kernels``,
    ``codegen-options``, ``jac-fd-profile`` or ``targets`` (a :class:`~pcs_sym.errors.UsageError`
    otherwise)."""
    from ..errors import UsageError

    if "cases" in result:
        return "bench"
    if "targets" in result:
        return "targets"
    if "throughput" in result:
        return "sweep"
    rows = result.get("rows") or [{}]
    if "meta" in result and "us" in rows[0]:
        return "jac-fd-profile"
    if "meta" in result and "cl_f_us" in rows[0]:
        return "kernels"
    if "meta" in result and "flags" in rows[0]:
        return "codegen-options"
    raise UsageError(
        "expected the JSON of pcs-sym bench, benchmarks/sweep_bench.py, kernels_bench.py, "
        "codegen_bench.py --options, jac_fd_profile.py or a targets file"
    )


def render(source: str | Path, root: Path | None = None) -> str:
    """The page of the stored result ``source`` (read relative to ``root``, default the
    working directory): title, regenerating command, machine facts, table(s)."""
    path = Path(source) if root is None else root / source
    try:
        result = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        from ..errors import UsageError

        raise UsageError(f"expected a benchmark result JSON file, got {source}: {e}") from e
    what = kind(result)
    if what == "bench":
        return markdown_report(result, source=str(source))
    if what == "targets":
        from .targets import targets_table

        body = targets_table(result, Path.cwd() if root is None else root)
        return header(str(source), what) + "\n" + body + "\n"
    body = {
        "sweep": sweep_table,
        "kernels": kernels_table,
        "codegen-options": codegen_options_table,
        "jac-fd-profile": jac_fd_profile_table,
    }[what](result)
    return header(str(source), what) + "\n" + body + "\n"


def main(argv: list[str] | None = None) -> int:
    """Print the page of each stored result given (``python -m pcs_sym.bench.tables``)."""
    import argparse
    import sys

    from ..errors import PcsSymError

    parser = argparse.ArgumentParser(
        prog="python -m pcs_sym.bench.tables",
        description="Print the markdown page of stored benchmark results (JSON).",
    )
    parser.add_argument("files", nargs="+", metavar="FILE.json")
    args = parser.parse_args(argv)
    try:
        pages = [render(f) for f in args.files]
    except PcsSymError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    sys.stdout.write("\n".join(pages))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
