"""Shared pieces of the command line: the config and model of ``--config``, JSON output."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from ..config import RobotConfig, load_config, octopus_arm
from ..errors import UsageError

__all__ = ["UsageError", "cli_config", "cli_model", "to_jsonable", "print_table"]


def cli_config(args: argparse.Namespace) -> RobotConfig:
    return load_config(args.config) if args.config else octopus_arm()


def cli_model(args: argparse.Namespace):
    from ..dynamics import build_model

    return build_model(cli_config(args))


def to_jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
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


def print_table(result: dict[str, Any]) -> None:
    width = max((len(k) for k in result), default=0)
    for key, value in result.items():
        if isinstance(value, dict):
            print(f"{key}:")
            for k2, v2 in value.items():
                print(f"  {k2:<{width}}  {_fmt(v2)}")
        else:
            print(f"{key:<{width}}  {_fmt(value)}")
