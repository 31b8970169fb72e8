"""``pcs-sym branches``: equilibrium branches in one config value, their stability, folds
and branch points (:mod:`pcs_sym.branches`)."""

from __future__ import annotations

import argparse
import time
from typing import Any

from ..atomic import write_json
from ..branch_diagram import DIAGRAM_OUTPUTS, plot_branches
from ..branch_parameter import check_path
from ..branch_shapes import write_special_shapes
from ..branches import check_options, continuation
from ..errors import SolverError
from .common import check_writable_dir, cli_model, to_jsonable

__all__ = ["register"]


def cmd_branches(args: argparse.Namespace) -> dict[str, Any]:
    check_path(args.param)
    check_options(
        args.start, args.stop, args.initial_step, args.max_step, args.max_points, args.switch
    )
    out_dir = None if args.out is None else check_writable_dir(args.out, "--out")
    model = cli_model(args)
    start = time.perf_counter()
    res = continuation(
        model,
        args.param,
        args.start,
        args.stop,
        initial_step=args.initial_step,
        max_step=args.max_step,
        max_points=args.max_points,
        switch=args.switch,
        free=args.free,
        progress=not args.json,
    )
    result = res.as_dict()
    result["wall_time_s"] = time.perf_counter() - start
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        figure, output = plot_branches(res, out_dir / "branches.png", output=args.output)
        result["figure"], result["output"] = str(figure), output
        shapes = write_special_shapes(model, res, out_dir)
        result["shapes"] = [str(path) for path in shapes]
        result["data"] = str(out_dir / "branches.json")
        write_json(out_dir / "branches.json", to_jsonable(result))
    if not res.success:
        ended = "; ".join(b["message"] for b in res.branches if not b["completed"])
        raise SolverError(f"continuation stopped early: {ended}", state=result)
    return result


def register(sub: Any, common: argparse.ArgumentParser) -> dict[str, Any]:
    """Add ``branches``."""
    p = sub.add_parser(
        "branches",
        parents=[common],
        help="equilibrium branches in one config value: stability, folds, branch points",
    )
    p.add_argument(
        "--param",
        required=True,
        metavar="PATH",
        help="the config value to follow: loads[i].force[j], loads[i].moment[j] (a tip load), "
        "u[k], environment.gravity[j], rod.youngs_modulus, rod.rest_strain[j], or "
        "tip_position[j] (the world tip coordinate held, with --free)",
    )
    p.add_argument(
        "--free",
        type=int,
        default=None,
        metavar="K",
        help="with --param tip_position[j]: the actuator input solved for (the others zero)",
    )
    p.add_argument("--from", dest="start", type=float, required=True, metavar="A")
    p.add_argument("--to", dest="stop", type=float, required=True, metavar="B")
    p.add_argument(
        "--out",
        metavar="DIR",
        help="write branches.png, branches.json and the shapes at the special points here",
    )
    p.add_argument(
        "--output",
        choices=DIAGRAM_OUTPUTS,
        default="auto",
        help="what the figure plots against the parameter (auto: the tip coordinate that "
        "varies most)",
    )
    p.add_argument(
        "--switch",
        type=int,
        default=1,
        metavar="N",
        help="follow the bifurcating branch at the first N branch points (default 1)",
    )
    p.add_argument(
        "--max-points", type=int, default=400, metavar="N", help="points per branch at most"
    )
    p.add_argument(
        "--initial-step",
        type=float,
        default=0.02,
        metavar="H",
        help="first arclength step (scaled: the parameter range is 1)",
    )
    p.add_argument("--max-step", type=float, default=0.05, metavar="H", help="largest step")
    p.add_argument(
        "--force",
        action="store_true",
        help="build a model even when its estimated build time is above the size guard's "
        "limit (600 s)",
    )
    return {"branches": cmd_branches}
