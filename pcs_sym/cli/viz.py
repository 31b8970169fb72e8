"""``pcs-sym render`` (one configuration in 3-D) and ``pcs-sym export`` (.casadi Functions)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ShapeError, SolverError
from .common import UsageError, cli_model

__all__ = ["register", "read_q"]


def register(sub: Any, common: Any) -> dict[str, Any]:
    """Add ``render`` and ``export``."""
    from ..render.mesh import FIELDS

    p = sub.add_parser("render", parents=[common], help="draw the arm in 3-D (PNG, PDF, SVG)")
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--q", metavar="FILE", help="configuration: .npy, .txt, .json list, or .npz with q"
    )
    src.add_argument("--statics", action="store_true", help="the equilibrium under the loads")
    p.add_argument("--out", required=True, metavar="FILE.png", help="output image")
    p.add_argument("--view", nargs=2, type=float, default=(-60.0, 25.0), metavar=("AZ", "EL"))
    p.add_argument("--color", default="section", help=f"one of {', '.join(FIELDS)}")
    p.add_argument(
        "--backend", default="matplotlib", help="matplotlib (default) or pyvista (PNG only)"
    )
    p = sub.add_parser(
        "export", parents=[common], help="save the model's CasADi Functions (.casadi + manifest)"
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    return {"render": cmd_render, "export": cmd_export}


def read_q(path: str, n: int) -> np.ndarray:
    """q from a file: .npy / .txt (a vector, or rows of a trajectory: the last one),
    .json (a list, or an object with "q" or "q_final"), .npz (array "q")."""
    file = Path(path)
    if not file.is_file():
        raise UsageError(f"--q: no such file {path}")
    try:
        if file.suffix == ".npy":
            arr = np.load(file)
        elif file.suffix == ".npz":
            with np.load(file) as data:
                if "q" not in data:
                    raise UsageError(f"--q: {path} has no array 'q'")
                arr = data["q"]
        elif file.suffix == ".json":
            obj = json.loads(file.read_text())
            if isinstance(obj, dict):
                obj = obj.get("q", obj.get("q_final"))
            arr = np.asarray(obj, dtype=float)
        else:
            arr = np.loadtxt(file, ndmin=1)
    except (ValueError, OSError) as exc:
        raise UsageError(f"--q: cannot read {path}: {exc}") from None
    arr = np.asarray(arr, dtype=float)
    if arr.ndim == 2:
        arr = arr[-1]
    if arr.shape != (n,):
        raise ShapeError(f"q: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ShapeError("q: expected finite numbers")
    return arr


def cmd_render(args: Any) -> dict[str, Any]:
    from ..render.mesh import FIELDS
    from ..render.scene import render
    from ..statics import solve_statics

    if args.color not in FIELDS:
        raise UsageError(f"--color: expected one of {', '.join(FIELDS)}, got {args.color!r}")
    if args.backend not in ("matplotlib", "pyvista"):
        raise UsageError(f"--backend: expected matplotlib or pyvista, got {args.backend!r}")
    out = Path(args.out)
    if args.backend == "pyvista" and out.suffix.lower() != ".png":
        raise UsageError(f"--out: the pyvista backend writes .png, got {args.out!r}")
    if out.suffix.lower() not in (".png", ".pdf", ".svg", ".jpg", ".jpeg"):
        raise UsageError(f"--out: expected a .png, .pdf, .svg or .jpg file, got {args.out!r}")
    if not out.parent.is_dir():
        raise UsageError(f"--out: no such folder {out.parent}")
    model = cli_model(args)
    source = "rest"
    q = model.zeros()
    if args.q:
        q, source = read_q(args.q, model.n), "file"
    elif args.statics:
        st = solve_statics(model)
        if not st.converged:
            raise SolverError(f"statics did not converge: {st.message}", state=st.as_dict())
        q, source = st.q, "statics"
    if args.backend == "pyvista":
        from ..render.pyvista_backend import render_pyvista

        render_pyvista(model, q, path=out, view=tuple(args.view), color=args.color)
    else:
        render(model, q, path=out, view=tuple(args.view), color=args.color)
    tip = np.asarray(model.tip_pose(q))[:3, 3]
    return {
        "figure": str(out),
        "configuration": source,
        "color": args.color,
        "backend": args.backend,
        "tip_position": tip,
    }


def cmd_export(args: Any) -> dict[str, Any]:
    from ..interop.export import export_functions

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out: expected a folder, got an existing file {out}")
    result = export_functions(cli_model(args), out)
    return {"functions": result["functions"], "manifest": result["manifest"]}


def write_run(
    traj: Any, model: Any, animation: str | None, vtk: str | None, *, progress: bool = False
) -> dict[str, Any]:
    """``simulate --animate FILE --vtk DIR``: the files of a run (keys animation, vtk)."""
    from ..render.animate import animate
    from ..render.vtk_export import export_vtk

    check_run_outputs(animation, vtk)
    out: dict[str, Any] = {}
    if animation:
        out["animation"] = str(animate(traj, model, animation, progress=progress))
    if vtk:
        out["vtk"] = str(export_vtk(traj, model, vtk))
    return out


def check_run_outputs(animation: str | None, vtk: str | None) -> None:
    """Reject ``--animate`` / ``--vtk`` values before a simulation runs (exit 2)."""
    import shutil

    if animation:
        target = Path(animation)
        if target.suffix.lower() not in (".gif", ".mp4"):
            raise UsageError(f"--animate: expected a .gif or .mp4 file, got {animation!r}")
        if not target.parent.is_dir():
            raise UsageError(f"--animate: no such folder {target.parent}")
        if target.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
            raise UsageError("--animate: writing .mp4 needs ffmpeg on PATH; use a .gif")
    if vtk:
        if Path(vtk).exists() and not Path(vtk).is_dir():
            raise UsageError(f"--vtk: expected a folder, got an existing file {vtk}")
        from ..render.vtk_export import require_vtk

        require_vtk()  # the vtk package is there
