"""``pcs-sym validate``: the reference suite (:mod:`pcs_sym.validation_suite`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..errors import SolverError, UsageError
from ..validation_peers import peer_status
from ..validation_rod_peers import rod_peer_status
from ..validation_suite import (
    CASES,
    DEFAULT_SECTIONS,
    GROUPS,
    QUICK_SECTIONS,
    Settings,
    run_suite,
    select_cases,
)
from .common import check_writable_dir

__all__ = ["register"]


def cmd_validate(args: argparse.Namespace) -> dict[str, Any]:
    cases = select_cases(args.cases, peers=args.peers)
    if not args.tolerance_scale > 0:
        raise UsageError(
            f"--tolerance-scale: expected a positive number, got {args.tolerance_scale}"
        )
    sections = (
        tuple(args.sections)
        if args.sections
        else (QUICK_SECTIONS if args.quick else DEFAULT_SECTIONS)
    )
    if min(sections) < 1:
        raise UsageError(
            f"--sections: expected positive integers, got {' '.join(map(str, sections))}"
        )
    out_dir = None if args.out is None else check_writable_dir(args.out, "--out")
    status: dict[str, str] = {}
    if args.peers and args.cases:  # --peers adds the live cases to the ones named
        cases += [c for c in select_cases(["peers"]) if c not in cases]
    if any(c.group == "peers" for c in cases):  # --peers, or a live case named
        status = {**peer_status(), **rod_peer_status()}
        missing = [p for p, v in status.items() if v == "not installed"]
        for peer in missing:  # never skipped silently: one line, and ``peers`` in the JSON
            sys.stderr.write(f"pcs-sym validate: {peer}: not installed\n")
        cases = [c for c in cases if c.group != "peers" or c.peer not in missing]
    settings = Settings(
        sections=sections,
        rtol=1e-6 if args.quick else 1e-8,
        atol=1e-8 if args.quick else 1e-10,
        tolerance_scale=args.tolerance_scale,
    )

    def progress(case_id: str) -> None:
        if not args.json:
            sys.stderr.write(f"pcs-sym validate: {case_id}\n")

    results = run_suite(cases, settings, progress)
    rows = [r.as_dict() for r in results]
    result: dict[str, Any] = {
        "cases": rows,
        "passed": all(r.passed for r in results),
        "failed": [r.id for r in results if not r.passed],
        "sections": list(sections),
    }
    if status:
        result["peers"] = status
    from ..validation_report import summary_table, write_report

    if not args.json:
        sys.stderr.write(summary_table(results) + "\n")
    if out_dir is not None:
        result.update(write_report(results, out_dir, status or None))
    if not result["passed"]:
        failing = [row for row in rows if not row["passed"]]
        raise SolverError(
            f"{len(failing)} case(s) failed: {', '.join(result['failed'])}",
            state={**result, "failing": failing},
        )
    return result


def register(sub: Any, common: argparse.ArgumentParser) -> dict[str, Any]:
    """Add ``validate``."""
    p = sub.add_parser(
        "validate",
        help="the reference suite: analytic solutions and other simulators' published runs",
    )
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.add_argument(
        "--cases",
        nargs="+",
        metavar="ID",
        help=f"case ids ({', '.join(CASES)}) or groups ({', '.join(GROUPS)}); default all",
    )
    p.add_argument(
        "--peers",
        action="store_true",
        help="also run the live peers (SoRoMoX: the extra 'peers'; PyElastica, MuJoCo's cable: "
        "the extra 'test'): 'not installed' if absent",
    )
    p.add_argument("--out", metavar="DIR", help="write report.md and validation.png here")
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"sections {' '.join(map(str, QUICK_SECTIONS))} and simulation rtol 1e-6",
    )
    p.add_argument("--sections", type=int, nargs="+", metavar="N", help="section counts")
    p.add_argument(
        "--tolerance-scale",
        type=float,
        default=1.0,
        metavar="F",
        help="multiply every tolerance by F (F < 1 tightens them)",
    )
    return {"validate": cmd_validate}
