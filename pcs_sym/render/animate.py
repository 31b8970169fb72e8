"""A trajectory as a 3-D tube animation (matplotlib ``FuncAnimation``).

GIF through Pillow (always available); MP4 through ffmpeg, only when ``ffmpeg`` is on
PATH. Time is in the title, the colour scale is fixed over the run, the camera and the
axes limits too, and writing shows a tqdm progress bar.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_path
from ..errors import UsageError
from .constraint_marks import draw_constraints
from .mesh import Tube
from .scene import (
    draw_arm,
    draw_bodies,
    draw_obstacles,
    field_range,
    new_figure,
    scene_limits,
    style_axes,
)

__all__ = ["animate", "frame_indices"]


def frame_indices(count: int, frames: int | None) -> np.ndarray:
    """At most ``frames`` indices spread evenly over ``count`` samples (first and last kept)."""
    if frames is None or frames >= count:
        return np.arange(count)
    return np.unique(np.linspace(0, count - 1, max(frames, 2)).round().astype(int))


def animate(
    traj: Any,
    model: Any,
    path: str | Path,
    *,
    frames: int | None = 60,
    fps: int = 15,
    color: str = "section",
    view: tuple[float, float] = (-60.0, 25.0),
    title: str = "",
    progress: bool = True,
    tube: Tube | None = None,
    dpi: int = 90,
) -> Path:
    """Write a GIF or MP4 of ``traj`` (a :class:`pcs_sym.simulate.Trajectory`).

    Parameters
    ----------
    traj : Trajectory
        Uses ``t``, ``q`` and ``dq``.
    model : PCSModel
    path : str or Path
        ``.gif`` (Pillow) or ``.mp4`` (needs ``ffmpeg`` on PATH).
    frames : int or None
        Frames drawn, evenly spread over the samples (None: every sample).
    color : str
        Field of :data:`pcs_sym.render.mesh.FIELDS`.

    Returns
    -------
    Path
    """
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise UsageError(f"--animate: expected a .gif or .mp4 file, got {str(path)!r}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise UsageError("--animate: writing .mp4 needs ffmpeg on PATH; install it or use .gif")
    if len(traj.t) == 0:
        raise UsageError("traj: expected at least one sample")
    tube = tube or Tube(model, per_section=8, points_around=16)
    # a tree of rods (docs/bodies.md): each rod body's tube too, on one colour scale
    rods = [
        Tube(model, per_section=8, points_around=16, rod=k) for k in range(1, len(model.model.rods))
    ]
    idx = frame_indices(len(traj.t), frames)
    meshes = [tube.mesh(traj.q[k], traj.dq[k]) for k in idx]
    others = [[r.mesh(traj.q[k], traj.dq[k]) for r in rods] for k in idx]
    every = meshes + [m for frame in others for m in frame]
    sections = model.model.sections
    norm = field_range(every, color, sections)
    centre, half = scene_limits(model, every)
    fig, ax = new_figure((5.5, 4.6))
    head = f"{title}  " if title else ""
    mappable = draw_arm(ax, model, meshes[0], color=color, norm=norm)
    cbar = fig.colorbar(mappable, ax=ax, shrink=0.6, label=color)
    if color == "section":
        cbar.set_ticks(range(1, sections + 1))

    def update(j: int) -> list[Any]:
        ax.cla()
        draw_arm(ax, model, meshes[j], color=color, norm=norm)
        for other in others[j]:
            draw_arm(ax, model, other, color=color, norm=norm, frames=False, loads=False)
        draw_obstacles(ax, model, centre, half)
        draw_bodies(ax, model, traj.q[idx[j]])
        draw_constraints(ax, model, traj.q[idx[j]])
        style_axes(ax, centre, half, view)
        ax.set_title(f"{head}t = {traj.t[idx[j]]:.2f} s", fontsize=10)
        return []

    anim = FuncAnimation(fig, update, frames=len(idx), blit=False)
    writer = PillowWriter(fps=fps) if suffix == ".gif" else FFMpegWriter(fps=fps)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(idx), unit="frame", desc=target.name)
    try:
        with atomic_path(target) as tmp:
            anim.save(
                str(tmp),
                writer=writer,
                dpi=dpi,
                progress_callback=(lambda i, n: bar.update(1)) if bar is not None else None,
            )
    finally:
        if bar is not None:
            bar.close()
    return target
