"""`pcs-sym` command line (interface contract in ``docs/``).

Every command takes ``--config FILE.toml`` (default: the paper's octopus arm)
and ``--json`` (exactly one JSON object on stdout). Bad input exits with status 2
and one line on stderr, no traceback. The command line is a layer on top of the
library: it imports the library, never the reverse, and every command group is
registered here, in :data:`COMMAND_MODULES`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from ..errors import SolverError, UsageError
from .common import print_table, to_jsonable

__all__ = ["main", "build_parser", "UsageError", "COMMAND_MODULES"]

#: Every command group, each a module with ``register(sub, common) -> {name: fn}``.
COMMAND_MODULES = (
    "pcs_sym.cli.model",
    "pcs_sym.cli.simulate",
    "pcs_sym.cli.properties",
    "pcs_sym.cli.codegen",
    "pcs_sym.cli.bench",
    "pcs_sym.cli.reach",
    "ocp.cli",
)

COMMANDS: dict[str, Callable[[argparse.Namespace], dict[str, Any]]] = {}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        sys.stderr.write(f"pcs-sym: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    common = _Parser(add_help=False)
    common.add_argument(
        "--config", metavar="FILE.toml", help="robot configuration (default: the paper's arm)"
    )
    common.add_argument("--json", action="store_true", help="print exactly one JSON object")
    parser = _Parser(prog="pcs-sym", description="Symbolic PCS soft-robot models (CasADi)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in COMMAND_MODULES:
        for name, func in importlib.import_module(module).register(sub, common).items():
            COMMANDS[name] = func
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = COMMANDS[args.command](args)
    except UsageError as exc:  # bad input (ConfigError, ShapeError, CodegenError too)
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        sys.stderr.write(f"pcs-sym: error: {message}\n")
        return 2
    except SolverError as exc:  # the computation ran and failed: the state reached, exit 1
        sys.stderr.write(f"pcs-sym: failed: {str(exc).splitlines()[0] if str(exc) else ''}\n")
        state = {"success": False, "error": str(exc), **exc.state}
        if args.json:
            sys.stdout.write(json.dumps(to_jsonable(state)) + "\n")
        else:
            print_table(to_jsonable(state))
        return 1
    except KeyboardInterrupt:
        sys.stderr.write("pcs-sym: interrupted\n")
        return 130
    if args.json:
        sys.stdout.write(json.dumps(to_jsonable(result)) + "\n")
    else:
        print_table(to_jsonable(result))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
