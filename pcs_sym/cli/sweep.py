"""``pcs-sym sweep SPEC.toml --out DIR``: a parameter sweep on processes or a Dask cluster."""

from __future__ import annotations

import argparse
import os
import sys
import tomllib
from pathlib import Path
from typing import Any

from .common import UsageError, check_writable_dir

__all__ = ["register"]


def cmd_sweep(args: argparse.Namespace) -> dict[str, Any]:
    from ..sweep import load_spec, spec_from_dict, sweep

    if args.workers is not None and args.scheduler is not None:
        raise UsageError("--workers and --scheduler: give one (the cluster has its workers)")
    if args.workers is not None and args.workers < 0:
        raise UsageError(f"--workers: expected a non-negative integer, got {args.workers}")
    if args.limit is not None and args.limit < 0:
        raise UsageError(f"--limit: expected a non-negative integer, got {args.limit}")
    if args.config:  # --config replaces the spec's base config
        file = Path(args.spec)
        try:
            data = tomllib.loads(file.read_text())
        except FileNotFoundError:
            raise UsageError(f"{file}: sweep spec not found") from None
        except tomllib.TOMLDecodeError as exc:
            raise UsageError(f"{file}: invalid TOML: {exc}") from None
        data["config"] = os.path.abspath(args.config)
        data.setdefault("name", file.stem)
        spec = spec_from_dict(data, file.parent)
    else:
        spec = load_spec(args.spec)
    check_writable_dir(args.out, "--out")
    result = sweep(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        engine=args.engine,
        retry_failed=args.retry_failed,
        progress=not args.no_progress and sys.stderr.isatty(),
        table_format=args.format,
        limit=args.limit,
    )
    return result.as_dict()


def register(sub: Any, common: argparse.ArgumentParser) -> dict[str, Any]:
    """Add ``sweep``."""
    p = sub.add_parser(
        "sweep",
        parents=[common],
        help="run a parameter sweep (statics, modes, simulate, check) resumably",
    )
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep spec")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder (resumable)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="0: serial in this process; N: a Dask LocalCluster of N processes (default: cores)",
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler, e.g. tcp://host:8786")
    p.add_argument(
        "--engine",
        choices=["dask", "processes", "serial"],
        default=None,
        help="dask (default), processes (a plain process pool) or serial",
    )
    p.add_argument("--retry-failed", action="store_true", help="rerun the jobs recorded as failed")
    p.add_argument(
        "--format", choices=["auto", "parquet", "csv"], default="auto", help="results table"
    )
    p.add_argument("--limit", type=int, default=None, help="run at most N pending jobs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return {"sweep": cmd_sweep}
