"""``pcs-sym bench``: benchmarks as ratios against baselines measured in the same run."""

from __future__ import annotations

import sys
from dataclasses import replace
from typing import Any

from ..bench import CASE_GROUPS, BenchSettings, jsonable, run_benchmarks
from ..config import load_config
from .common import UsageError, check_writable_dir

__all__ = ["register"]


def register(sub: Any, common: Any) -> dict[str, Any]:
    """Add ``pcs-sym bench [--quick] [--out DIR] [--cases ...]``."""
    p = sub.add_parser(
        "bench",
        parents=[common],
        help="benchmarks: real time, scaling, PyElastica, the paper's code",
    )
    p.add_argument("--quick", action="store_true", help="smaller cases (1 s horizon, N ≤ 4)")
    p.add_argument(
        "--out", default="bench_out", help="folder for bench.json, bench.md, scaling.png"
    )
    p.add_argument(
        "--cases",
        nargs="+",
        default=list(CASE_GROUPS),
        metavar="GROUP",
        help=f"some of {', '.join(CASE_GROUPS)}",
    )
    return {"bench": cmd_bench}


def cmd_bench(args: Any) -> dict[str, Any]:
    """Run :func:`run_benchmarks` from parsed arguments."""
    bad = [c for c in args.cases if c not in CASE_GROUPS]
    if bad:
        raise UsageError(f"--cases: expected some of {', '.join(CASE_GROUPS)}, got {bad[0]!r}")
    check_writable_dir(args.out, "--out")  # before the runs, not after them
    settings = BenchSettings.quick_settings() if args.quick else BenchSettings.full()
    settings = replace(settings, cases=tuple(args.cases))
    base = None
    if args.config:
        base = load_config(args.config)
    command = "pcs-sym " + " ".join(sys.argv[1:]) if sys.argv else "pcs-sym bench"
    return jsonable(
        run_benchmarks(settings, base=base, out=args.out, progress=not args.json, command=command)
    )
