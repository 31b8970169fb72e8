"""``pcs-sym cache info|clear``: the compiled-library cache (:mod:`pcs_sym.cache`)."""

from __future__ import annotations

import argparse
from typing import Any

from .. import cache

__all__ = ["register"]


def cmd_cache(args: argparse.Namespace) -> dict[str, Any]:
    root = cache.cache_root()
    if args.action == "clear":
        return cache.clear(root)
    rows = cache.entries(root)
    if not args.json:  # one line per entry; the totals follow as the usual table
        for r in rows:
            print(
                f"{r['kind']:<7} {r['key'][:24]}  {r['size']:>11} B  "
                f"{r['created'] or '-':<20}  {r['check']}"
            )
    result: dict[str, Any] = {
        "cache": str(root),
        "count": len(rows),
        "total_bytes": sum(r["size"] for r in rows),
        "unsound": sum(not r["sound"] for r in rows),
    }
    if args.json:
        result["entries"] = rows
    return result


def register(sub: Any, common: argparse.ArgumentParser) -> dict[str, Any]:
    """Add ``cache``."""
    p = sub.add_parser(
        "cache", help="list (info) or empty (clear) the compiled-library cache ($PCS_SYM_CACHE)"
    )
    p.add_argument("action", choices=("info", "clear"), help="info: list entries; clear: remove")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    return {"cache": cmd_cache}
