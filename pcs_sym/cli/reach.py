"""``pcs-sym reach`` (inverse statics) and ``pcs-sym workspace`` (the sampled tip workspace)."""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from ..inverse_statics import inverse_statics
from ..workspace import plot_workspace, sample_workspace
from .common import check_writable_dir, cli_model

__all__ = ["register"]


def cmd_reach(args: argparse.Namespace) -> dict[str, Any]:
    # non-finite numbers are refused while parsing (pcs_sym.cli), for every float option
    target = np.asarray(args.target, dtype=float)
    rotation = None if args.rotation is None else np.asarray(args.rotation, dtype=float)
    model = cli_model(args)
    start = time.perf_counter()
    res = inverse_statics(
        model,
        target,
        None if rotation is None else rotation.reshape(3, 3),
        at=args.at,
        body=args.body,
        point=args.point,
        starts=args.starts,
    )
    out = res.as_dict()
    out["target"] = target.tolist()
    out["wall_time_s"] = time.perf_counter() - start
    return out


def cmd_workspace(args: argparse.Namespace) -> dict[str, Any]:
    out = check_writable_dir(args.out, "--out")
    target = None if args.target is None else np.asarray(args.target, dtype=float)
    model = cli_model(args)
    start = time.perf_counter()
    ws = sample_workspace(model, args.samples, seed=args.seed, progress=not args.json)
    # the cloud just sampled gives the warm starts of the reach solution
    reach = None if target is None else inverse_statics(model, target, workspace=ws)
    out.mkdir(parents=True, exist_ok=True)  # after the checks: bad input leaves no folder
    data = ws.save(out / "workspace.npz")
    figure = plot_workspace(ws, out / "workspace.png", model=model, reach=reach, target=target)
    result: dict[str, Any] = {
        "samples": int(len(ws.u)),
        "reachable_fraction": ws.reachable_fraction,
        "planar": ws.planar,
        "figure": str(figure),
        "data": str(data),
        "tip_min": np.nanmin(ws.tip_positions, axis=0).tolist(),
        "tip_max": np.nanmax(ws.tip_positions, axis=0).tolist(),
        "wall_time_s": time.perf_counter() - start,
    }
    if reach is not None:
        result["reach"] = reach.as_dict()
    return result


def register(sub: Any, common: argparse.ArgumentParser) -> dict[str, Any]:
    """Add ``reach`` and ``workspace``."""
    p = sub.add_parser(
        "reach", parents=[common], help="inverse statics: the actuation that holds a point there"
    )
    p.add_argument("--target", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"))
    p.add_argument(
        "--rotation", nargs=9, type=float, metavar="R", help="target rotation, 9 numbers by rows"
    )
    p.add_argument(
        "--body",
        default=None,
        help='the body of the point: "rod" (default), a rod body or a movable rigid body',
    )
    p.add_argument(
        "--at", type=float, default=None, help="arc length of the point on the rod (default tip)"
    )
    p.add_argument(
        "--point",
        nargs=3,
        type=float,
        default=None,
        metavar=("X", "Y", "Z"),
        help="offset of the point in the body's frame, m (default its origin)",
    )
    p.add_argument(
        "--starts", type=int, default=8, help="most warm starts tried (default 8, at least 1)"
    )
    p = sub.add_parser(
        "workspace", parents=[common], help="sample the actuator box: the tip workspace"
    )
    p.add_argument("--samples", type=int, default=256, help="Sobol samples (default 256)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="folder for workspace.npz and workspace.png")
    p.add_argument(
        "--target", nargs=3, type=float, metavar=("X", "Y", "Z"), help="draw a reach solution"
    )
    return {"reach": cmd_reach, "workspace": cmd_workspace}
