"""The branch diagram: a parameter against a chosen output, stable solid, unstable dashed,
branch points ■ and folds ▲ (the results of :func:`pcs_sym.branches.continuation`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .branches import BranchPoint, ContinuationResult, SpecialPoint
from .errors import UsageError

__all__ = ["plot_branches", "DIAGRAM_OUTPUTS"]

#: Outputs a branch diagram can plot against the parameter ("auto": the tip coordinate
#: that varies most).
DIAGRAM_OUTPUTS = ("auto", "tip_x", "tip_y", "tip_z", "tip_angle")


def plot_branches(
    result: ContinuationResult, path: str | Path, *, output: str = "auto", title: str = ""
) -> tuple[Path, str]:
    """Parameter vs ``output`` (:data:`DIAGRAM_OUTPUTS`): stable solid, unstable dashed,
    folds ▲ and branch points ■; written atomically. Returns (path, the output plotted)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .atomic import save_figure

    if output not in DIAGRAM_OUTPUTS:
        raise UsageError(f"--output: expected one of {', '.join(DIAGRAM_OUTPUTS)}, got {output!r}")
    tips = np.array([p.tip_position for p in result.points])
    if output == "auto":
        ranges = np.ptp(tips, axis=0) if len(tips) else np.zeros(3)
        output = ("tip_x", "tip_y", "tip_z")[int(np.argmax(ranges))]

    def value(pt: BranchPoint | SpecialPoint) -> float:
        if output == "tip_angle":
            return float(np.degrees(pt.tip_angle))
        return float(pt.tip_position["xyz".index(output[-1])])

    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    # the special points joined into their branch's polyline, each segment drawn with the
    # stability of its regular end
    inserted: dict[int, list[SpecialPoint]] = {}
    for sp in result.special_points:
        inserted.setdefault(sp.after_point, []).append(sp)
    for b in sorted({p.branch for p in result.points}):
        color = colors[b % len(colors)]
        xs: list[float] = []
        ys: list[float] = []
        flags: list[bool | None] = []
        for i, pt in enumerate(result.points):
            if pt.branch != b:
                continue
            xs.append(pt.parameter)
            ys.append(value(pt))
            flags.append(pt.stable)
            for sp in sorted(inserted.get(i, []), key=lambda sp: abs(sp.parameter - pt.parameter)):
                xs.append(sp.parameter)
                ys.append(value(sp))
                flags.append(None)
        for i in range(len(xs) - 1):
            ends = [f for f in (flags[i], flags[i + 1]) if f is not None]
            ax.plot(
                xs[i : i + 2],
                ys[i : i + 2],
                color=color,
                ls="-" if all(ends) else "--",
                lw=1.6,
                label=f"branch {b}" if i == 0 else None,
            )
    for kind, marker in (("branch_point", "s"), ("fold", "^")):
        sps = [sp for sp in result.special_points if sp.kind == kind]
        if sps:
            ax.plot(
                [sp.parameter for sp in sps],
                [value(sp) for sp in sps],
                marker,
                color="k",
                ms=6,
                label=kind.replace("_", " "),
            )
    ax.plot([], [], "k-", label="stable")
    ax.plot([], [], "k--", label="unstable")
    ax.set_xlabel(f"{result.parameter} ({result.unit})")
    ax.set_ylabel("tip rotation (deg)" if output == "tip_angle" else f"{output} (m)")
    ax.set_title(title or f"equilibrium branches in {result.parameter}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    out = save_figure(fig, path, dpi=110)
    plt.close(fig)
    return out, output
