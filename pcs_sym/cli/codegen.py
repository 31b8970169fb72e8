"""``pcs-sym codegen``: generate, compile, load, verify and time the C dynamics."""

from __future__ import annotations

import math
from typing import Any

from ..atomic import copy_file
from ..codegen import (
    BuildOptions,
    batch_throughput,
    benchmark,
    compile_model,
    instruction_counts,
    verify,
)
from ..errors import CodegenError
from .common import check_writable_dir, cli_model

__all__ = ["register"]


def register(sub: Any, common: Any) -> dict[str, Any]:
    """Add ``pcs-sym codegen --out DIR`` (generate, compile, verify, time)."""
    p = sub.add_parser(
        "codegen", parents=[common], help="generate, compile, verify and time C dynamics"
    )
    p.add_argument("--out", required=True, help="folder for pcs_dynamics.{c,h,so}")
    p.add_argument("--opt", default="-O1", help="optimization flag (default -O1)")
    p.add_argument("--native", action="store_true", help="-O3 -march=native instead")
    p.add_argument("--regressor", action="store_true", help="include Y (large)")
    p.add_argument("--structure", default="kernels", help="kernels (default) or flat")
    p.add_argument("--force", action="store_true", help="rebuild even if cached")
    p.add_argument("--samples", type=int, default=3, help="random inputs per function")
    p.add_argument("--budget", type=float, default=0.4, help="seconds per timing")
    p.add_argument("--no-bench", action="store_true", help="skip the timings")
    return {"codegen": cmd_codegen}


def cmd_codegen(args: Any) -> dict[str, Any]:
    if args.samples < 1:
        raise CodegenError(f"--samples: expected a positive integer, got {args.samples}")
    if not (math.isfinite(args.budget) and args.budget > 0):
        raise CodegenError(f"--budget: expected a positive number of seconds, got {args.budget}")
    if not args.opt.startswith("-O"):
        raise CodegenError(f"--opt: expected a flag like -O2, got {args.opt!r}")
    out = check_writable_dir(args.out, "--out")  # checked, not made: bad input leaves none
    model = cli_model(args)
    options = BuildOptions(
        opt=args.opt, native=args.native, regressor=args.regressor, structure=args.structure
    )
    cm = compile_model(model, options, force=args.force)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CodegenError(f"--out: cannot write into {out} ({exc.strerror})") from None
    for path in (cm.source, cm.header, cm.library):
        # a new file renamed into place: a process that has the old library loaded keeps it
        copy_file(path, out / path.name)
    check = verify(cm, samples=args.samples)
    timing = {} if args.no_bench else benchmark(cm, budget_s=args.budget)
    return {
        "library": str((out / cm.library.name).resolve()),
        "source": str((out / cm.source.name).resolve()),
        "cached": cm.cached,
        "rebuilt": cm.rebuilt,
        "cache": str(cm.directory),
        "compile_time_s": cm.meta.get("compile_time_s", cm.compile_time_s),
        "compile_time_this_run_s": cm.compile_time_s,
        "generate_time_s": cm.meta.get("generate_time_s", cm.generate_time_s),
        "flags": options.flags(),
        "max_abs_error": check["max_abs_error"],
        "max_rel_error": check["max_rel_error"],
        "model_max_abs_error": check["model_max_abs_error"],
        "model_max_rel_error": check["model_max_rel_error"],
        "errors": check["functions"],
        "eval_time_us": timing,
        "batch": None if args.no_bench else batch_throughput(cm),
        "n_instructions": instruction_counts(model, cm.functions),
        "source_bytes": cm.source.stat().st_size,
        "library_bytes": cm.library.stat().st_size,
    }
