"""``pcs-sym reach`` (inverse statics) and ``pcs-sym workspace`` (the sampled tip workspace)."""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from ..body_point import body_point
from ..errors import SolverError
from ..inverse_statics import inverse_statics
from ..workspace import plot_workspace, sample_workspace
from .common import UsageError, check_writable_dir, cli_model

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
    if not args.tol > 0:
        raise UsageError(f"--tol: expected a positive tolerance, got {args.tol:g}")
    model = cli_model(args)
    named = args.body is not None or args.at is not None or args.point is not None
    point = body_point(model, args.body, args.at, args.point) if named else None
    start = time.perf_counter()
    ws = sample_workspace(
        model, args.samples, seed=args.seed, progress=not args.json, target=point, tol=args.tol
    )
    out.mkdir(parents=True, exist_ok=True)  # after the checks: bad input leaves no folder
    data = ws.save(out / "workspace.npz")
    result: dict[str, Any] = {
        "samples": int(len(ws.u)),
        "reachable_fraction": ws.reachable_fraction,
        "planar": ws.planar,
        "data": str(data),
        "tip_min": _nan_extreme(np.nanmin, ws.tip_positions),
        "tip_max": _nan_extreme(np.nanmax, ws.tip_positions),
        "unreachable": ws.failures(),
    }
    if point is not None:
        result.update(
            body=point.body,
            at=point.at,
            point=list(point.point),
            point_min=_nan_extreme(np.nanmin, ws.points),
            point_max=_nan_extreme(np.nanmax, ws.points),
        )
    if model.n_lambda:
        assert ws.violation is not None
        solved = ws.violation[np.isfinite(ws.violation)]
        result["constraint_violation_max"] = float(solved.max()) if solved.size else None
    if not ws.converged.any():  # exit 1 with the samples' reasons, nothing to draw
        result["wall_time_s"] = time.perf_counter() - start
        raise SolverError(
            f"workspace: none of the {len(ws.u)} samples is reachable "
            f"(first: {ws.failures()[0]['reason']})",
            state=result,
        )
    # the cloud just sampled gives the warm starts of the reach solution (of the same point)
    reach = None
    if target is not None:
        reach = inverse_statics(
            model, target, at=args.at, body=args.body, point=args.point, workspace=ws
        )
    figure = plot_workspace(ws, out / "workspace.png", model=model, reach=reach, target=target)
    result["figure"] = str(figure)
    if reach is not None:
        result["reach"] = reach.as_dict()
    result["wall_time_s"] = time.perf_counter() - start
    return result


def _nan_extreme(f: Any, points: np.ndarray) -> list[float] | None:
    """Per axis min or max of the reachable points (NaN rows skipped); None: none reached."""
    finite = points[np.all(np.isfinite(points), axis=1)]
    return f(finite, axis=0).tolist() if len(finite) else None


def register(sub: Any, common: argparse.ArgumentParser) -> dict[str, Any]:
    """Add ``reach`` and ``workspace``."""
    p = sub.add_parser(
        "reach", parents=[common], help="inverse statics: the actuation that holds a point there"
    )
    p.add_argument("--target", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"))
    p.add_argument(
        "--rotation", nargs=9, type=float, metavar="R", help="target rotation, 9 numbers by rows"
    )
    add_point_options(p)
    p.add_argument(
        "--starts", type=int, default=8, help="most warm starts tried (default 8, at least 1)"
    )
    p = sub.add_parser(
        "workspace", parents=[common], help="sample the actuator box: a point's workspace"
    )
    p.add_argument("--samples", type=int, default=256, help="Sobol samples (default 256)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="folder for workspace.npz and workspace.png")
    p.add_argument(
        "--target", nargs=3, type=float, metavar=("X", "Y", "Z"), help="draw a reach solution"
    )
    add_point_options(p)
    p.add_argument(
        "--tol",
        type=float,
        default=1e-9,
        help="statics tolerance (N, N·m) and largest constraint violation (m, rad) of a "
        "reachable sample (default 1e-9)",
    )
    return {"reach": cmd_reach, "workspace": cmd_workspace}


def add_point_options(p: argparse.ArgumentParser) -> None:
    """``--body``, ``--at``, ``--point``: the point placed (reach), drawn (workspace) or
    controlled (mpc)."""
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
