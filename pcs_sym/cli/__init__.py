"""`pcs-sym` command line (interface contract in ``docs/``).

Every command takes ``--config FILE.toml`` (default: the paper's octopus arm; the file is
read once, so pipes and ``/dev/stdin`` work) and ``--json`` (exactly one JSON object on
stdout). Exit status:

- 0: success;
- 1: the computation ran and failed (a solver, divergence, non-convergence): one line
  ``pcs-sym: failed: ...`` on stderr, and the JSON (or table) of the state reached is still
  printed, with ``success: false`` (``q_final`` is the last state reached);
- 2: bad input (an option, a NaN or inf number, a config value, an unwritable output
  folder): exactly one line ``pcs-sym: error: ...`` on stderr, no traceback, nothing on
  stdout, checked before any computation.

The command line is a layer on top of the library: it imports the library, never the
reverse, and every command group is registered here, in :data:`COMMAND_MODULES`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import re
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from .. import __version__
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
    "pcs_sym.cli.sweep",
    "pcs_sym.cli.viz",
    "pcs_sym.cli.branches",
    "pcs_sym.cli.cache",
    "pcs_sym.cli.validation",
    "ocp.cli",
)

COMMANDS: dict[str, Callable[[argparse.Namespace], dict[str, Any]]] = {}


#: Option values that start with a dash: a negative number, e-notation and ``-inf`` included
#: (argparse's own pattern takes ``-1e3`` for an option name), and a compiler's optimization
#: flag (``codegen --opt -O2``; no pcs-sym option is spelled like one).
_DASHED_VALUE = re.compile(
    r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-inf(inity)?$|^-nan$|^-O([0-3sgz]|fast)?$", re.I
)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _DASHED_VALUE

    def error(self, message: str) -> NoReturn:  # one line, exit 2
        sys.stderr.write(f"pcs-sym: error: {message}\n")
        raise SystemExit(2)


def _check_finite(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Every float option of every command is finite (NaN or inf: one line, exit 2)."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    actions = sub.choices[args.command]._actions
    for action in actions:
        value = getattr(args, action.dest, None)
        values = value if isinstance(value, (list, tuple)) else [value]
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                name = action.option_strings[-1] if action.option_strings else action.dest
                shown = " ".join(str(x) for x in values)
                parser.error(f"{name}: expected finite numbers, got {shown}")


def build_parser() -> argparse.ArgumentParser:
    common = _Parser(add_help=False)
    common.add_argument(
        "--config", metavar="FILE.toml", help="robot configuration (default: the paper's arm)"
    )
    common.add_argument("--json", action="store_true", help="print exactly one JSON object")
    parser = _Parser(prog="pcs-sym", description="Symbolic PCS soft-robot models (CasADi)")
    parser.add_argument("--version", action="version", version=f"pcs-sym {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in COMMAND_MODULES:
        for name, func in importlib.import_module(module).register(sub, common).items():
            COMMANDS[name] = func
    return parser


def _warn(result: dict[str, Any]) -> None:
    """The result's ``warnings`` on stderr, one line each (they are in the JSON too)."""
    for warning in result.get("warnings") or []:
        sys.stderr.write(f"pcs-sym: warning: {warning}\n")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _check_finite(parser, args)
    try:
        result = COMMANDS[args.command](args)
    except UsageError as exc:  # bad input (ConfigError, ShapeError, CodegenError too)
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        sys.stderr.write(f"pcs-sym: error: {message}\n")
        return 2
    except SolverError as exc:  # the computation ran and failed: the state reached, exit 1
        state = {"success": False, "error": str(exc), **exc.state}
        _warn(state)  # what was seen on the way (an overlapping obstacle, say) explains it
        sys.stderr.write(f"pcs-sym: failed: {str(exc).splitlines()[0] if str(exc) else ''}\n")
        if args.json:
            sys.stdout.write(json.dumps(to_jsonable(state)) + "\n")
        else:
            print_table(to_jsonable(state))
        return 1
    except KeyboardInterrupt:
        sys.stderr.write("pcs-sym: interrupted\n")
        return 130
    _warn(result)
    if args.json:
        sys.stdout.write(json.dumps(to_jsonable(result)) + "\n")
    else:
        print_table(to_jsonable(result))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
