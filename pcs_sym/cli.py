"""`pcs-sym` command line (interface contract in DESIGN.md).

Every command takes ``--config FILE.toml`` (default: the paper's octopus arm)
and ``--json`` (exactly one JSON object on stdout). User errors exit with
status 2 and one line on stderr, no traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

import numpy as np

from .config import RobotConfig, load_config, octopus_arm
from .errors import ConfigError, ShapeError, UsageError

__all__ = ["main", "UsageError"]


def _config(args: argparse.Namespace) -> RobotConfig:
    return load_config(args.config) if args.config else octopus_arm()


def _model(args: argparse.Namespace):
    from .dynamics import build_model

    return build_model(_config(args))


def _to_jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _to_jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return value if np.isfinite(value) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, float) for v in value):
        return "[" + ", ".join(f"{v:.6g}" for v in value) + "]"
    return str(value)


def _print_table(result: dict[str, Any]) -> None:
    width = max((len(k) for k in result), default=0)
    for key, value in result.items():
        if isinstance(value, dict):
            print(f"{key}:")
            for k2, v2 in value.items():
                print(f"  {k2:<{width}}  {_fmt(v2)}")
        else:
            print(f"{key:<{width}}  {_fmt(value)}")


# ---------------------------------------------------------------- commands


def cmd_info(args: argparse.Namespace) -> dict[str, Any]:
    cfg = _config(args)
    model = _model(args)
    return {
        "name": cfg.name,
        "n": model.n,
        "n_u": model.n_u,
        "sections": cfg.rod.sections,
        "strain_modes": list(cfg.rod.strain_modes),
        "length": cfg.rod.length,
        "mass": cfg.rod.mass,
        "section_lengths": list(cfg.rod.section_lengths),
        "quadrature": f"{cfg.rod.quadrature} ({cfg.rod.quadrature_points} points per section)",
        "loads": [
            f"{ld.kind} at {ld.at:g} m, force {list(ld.force)} N, frame {ld.frame}"
            for ld in cfg.loads
        ],
        "actuators": [a.kind for a in cfg.actuators],
        "instructions": {
            name: int(model._functions[name].n_instructions()) for name in ("M", "bias", "fd")
        },
    }


def cmd_statics(args: argparse.Namespace) -> dict[str, Any]:
    from .statics import solve_statics

    model = _model(args)
    force = args.tip_force
    if args.frame == "body" and force is not None:
        raise UsageError(
            "--frame: a body-frame (follower) tip force belongs in the config's [[loads]]"
        )
    start = time.perf_counter()
    st = solve_statics(model, tip_force=force, frame=args.frame)
    out = st.as_dict()
    out["wall_time_s"] = time.perf_counter() - start
    out["strains"] = model.strains(st.q).tolist()
    return out


def cmd_modes(args: argparse.Namespace) -> dict[str, Any]:
    from .modal import natural_modes

    if args.count is not None and args.count < 1:
        raise UsageError(f"--count: expected a positive integer, got {args.count}")
    model = _model(args)
    md = natural_modes(model, count=args.count)
    return {
        "frequencies_hz": md.frequencies_hz.tolist(),
        "stable": md.stable,
        "about": "static equilibrium under the config's loads" if np.any(md.q) else "straight rod",
    }


COMMANDS: dict[str, Callable[[argparse.Namespace], dict[str, Any]]] = {
    "info": cmd_info,
    "statics": cmd_statics,
    "modes": cmd_modes,
}


def _extra_commands(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    """Commands contributed by later modules (properties, simulation, codegen, …)."""
    import importlib

    for module in (
        "pcs_sym.properties",
        "pcs_sym.simulate",
        "pcs_sym.paper",
        "pcs_sym.bench",
        "pcs_sym.codegen",
        "ocp.cli",
    ):
        try:
            mod = importlib.import_module(module)
        except ImportError:
            continue
        register = getattr(mod, "register_cli", None)
        if register is not None:
            for name, func in register(sub, common).items():
                COMMANDS[name] = func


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
    sub.add_parser("info", parents=[common], help="model size and configuration")
    p = sub.add_parser(
        "statics", parents=[common], help="static equilibrium under the config's loads"
    )
    p.add_argument(
        "--tip-force", nargs=3, type=float, metavar=("FX", "FY", "FZ"), help="extra tip force, N"
    )
    p.add_argument(
        "--frame", choices=["base", "world", "body"], default="base", help="frame of --tip-force"
    )
    p = sub.add_parser("modes", parents=[common], help="natural frequencies about the equilibrium")
    p.add_argument("--count", type=int, default=None, help="how many (ascending)")
    _extra_commands(sub, common)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = COMMANDS[args.command](args)
    except (ConfigError, UsageError, ShapeError) as exc:
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        sys.stderr.write(f"pcs-sym: error: {message}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("pcs-sym: interrupted\n")
        return 130
    if args.json:
        sys.stdout.write(json.dumps(_to_jsonable(result)) + "\n")
    else:
        _print_table(_to_jsonable(result))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
