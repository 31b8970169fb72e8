"""Targets against stored runs: a table of one quantity per bench case, first and latest run.

A targets file (``benchmarks/results/issue26/targets.json``) names, per row, a case ``id``
(or its older ``name``), the ``key`` read from it (a dotted path: ``compute_ms.median``),
the target (``["<=", 0.1]`` or ``[">=", 1.8]``) and the stored runs it is read from:
``before`` (the first stored run of the case, or null when none was stored) and ``after``
(the latest), each ``{"file": …, "case": …, "key": …}`` (``case``/``key`` default to the
row's). The table prints the two values, the target and whether the latest meets it; the
sources' dates and commands follow. Nothing is typed by hand: every number is read from the
JSON of a ``pcs-sym bench`` run.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = ["targets_table", "value_of"]

_COMPARE = {"<=": lambda x, b: x <= b, ">=": lambda x, b: x >= b}


def _case(run: dict[str, Any], case: str) -> dict[str, Any]:
    from ..errors import UsageError

    for c in run["cases"]:
        if case in (c.get("id"), c.get("name")):
            return c
    raise UsageError(f"targets: expected a case {case!r} in the run, got none")


def value_of(run: dict[str, Any], case: str, key: str) -> float:
    """The number at ``key`` (dotted) of ``case`` (an id or a name) of a bench run."""
    from ..errors import UsageError

    x: Any = _case(run, case)
    for part in key.split("."):
        if not isinstance(x, dict) or part not in x:
            raise UsageError(f"targets: expected {key!r} in case {case!r}")
        x = x[part]
    return float(x)


def _fmt(x: float | None) -> str:
    return "—" if x is None else format(x, ".3g")


def targets_table(result: dict[str, Any], root: Path) -> str:
    """The table of ``result["targets"]`` (files read relative to ``root``)."""
    runs: dict[str, dict[str, Any]] = {}

    def read(ref: dict[str, Any] | None, row: dict[str, Any]) -> float | None:
        if ref is None:
            return None
        file = ref["file"]
        if file not in runs:
            runs[file] = json.loads((root / file).read_text())
        return value_of(runs[file], ref.get("case", row["id"]), ref.get("key", row["key"]))

    spec = result["targets"]
    out = [
        spec["title"],
        "",
        "| case | quantity | first stored run | latest run | target | met |",
        "|---|---|---:|---:|---|---|",
    ]
    for row in spec["rows"]:
        before, after = read(row.get("before"), row), read(row["after"], row)
        op, bound = row["target"]
        met = "yes" if after is not None and _COMPARE[op](after, bound) else "no"
        quantity = row.get("label", row["key"])
        out.append(
            f"| `{row['id']}` | {quantity} | {_fmt(before)} | {_fmt(after)} | "
            f"{op.replace('<=', '≤').replace('>=', '≥')} {bound:g} | {met} |"
        )
    out += ["", "The runs:", ""]
    for file, run in runs.items():
        date = run.get("machine", {}).get("date", "")
        out.append(f"- `{file}`: {date}, `{run.get('command', '')}`")
    return "\n".join(out)
