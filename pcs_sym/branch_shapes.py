"""The rod's shape at each special point of a branch (a fold, a branch point), in 3-D.

Each shape is the tube of :mod:`pcs_sym.render` at the special point's q (world frame),
drawn with matplotlib's mplot3d (coloured by curvature); the title names the kind and the
parameter.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from .branches import ContinuationResult, SpecialPoint
from .functions import PCSModel
from .render import Tube, render

__all__ = ["shape_figure", "write_special_shapes"]


def shape_figure(
    model: PCSModel, result: ContinuationResult, index: int, tube: Tube | None = None
) -> Figure:
    """The 3-D figure of the rod at special point ``index`` of ``result``."""
    sp: SpecialPoint = result.special_points[index]
    kind = sp.kind.replace("_", " ")
    double = f" (multiplicity {sp.multiplicity})" if sp.multiplicity > 1 else ""
    title = f"{kind} {index}{double}: {result.parameter} = {sp.parameter:.6g} {result.unit}"
    return render(model, sp.q, tube=tube or _tube(model), title=title, color="curvature")


def write_special_shapes(model: PCSModel, result: ContinuationResult, folder: Path) -> list[Path]:
    """``shape_<index>_<kind>.png`` in ``folder`` for every special point (atomically, in
    the order of ``result.special_points``); their paths."""
    from .atomic import save_figure

    tube, paths = _tube(model), []
    for i, sp in enumerate(result.special_points):
        fig = shape_figure(model, result, i, tube)  # an Agg canvas, not pyplot's
        paths.append(save_figure(fig, Path(folder) / f"shape_{i}_{sp.kind}.png", dpi=100))
    return paths


def _tube(model: PCSModel) -> Tube:
    # a coarse tube: the shape matters here, not the surface
    per_section = max(1, 64 // max(1, model.config.rod.sections))
    return Tube(model, per_section=per_section, points_around=12)
