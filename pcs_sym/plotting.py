"""Figures and animations (matplotlib, Agg-safe).

Every file is written under a temporary name beside its target and renamed into place
(:mod:`pcs_sym.atomic`): a reader never sees half a figure. A path without a suffix gets
``.png``, as matplotlib's own default would.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from .atomic import atomic_path, save_figure

__all__ = ["plot_strains", "animate_backbone", "plot_backbones"]


def plot_strains(
    traj: Any,
    model: Any,
    *,
    component: str = "ey",
    rate: bool = False,
    reference: Any = None,
    title: str = "",
    path: str | Path | None = None,
    annotation: str = "",
) -> Any:
    """Per-section strain (or strain-rate) trajectories against the reference, time in seconds
    (the section mean of the component's deviation, from the model's strain basis)."""
    data = model.basis.section_means(traj.dq if rate else traj.q, component)
    fig, ax = plt.subplots(figsize=(7.0, 3.6), constrained_layout=True)
    styles = ["-.", "--", ":", (0, (3, 1, 1, 1))]
    for i in range(data.shape[1]):
        ax.plot(
            traj.t,
            data[:, i],
            linestyle=styles[i % len(styles)],
            lw=1.6,
            label=f"section {i + 1}",
        )
    if reference is not None:
        ref = np.asarray(reference)
        ref_t = ref if ref.ndim else np.full_like(traj.t, float(ref))
        ax.plot(traj.t, ref_t, color="tab:blue", lw=2.2, alpha=0.6, label="reference")
    symbol = {"ey": "ξ_y"}.get(component, component)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"d{symbol}/dt (1/s)" if rate else f"{symbol} deviation (–)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=3, loc="best")
    if annotation:
        ax.text(
            0.99,
            0.02,
            annotation,
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=8,
            bbox={"boxstyle": "round", "fc": "white", "alpha": 0.8},
        )
    if path is not None:
        save_figure(fig, _with_suffix(path), dpi=120)
        plt.close(fig)
    return fig


def _with_suffix(path: str | Path) -> Path:
    path = Path(path)
    return path if path.suffix else path.with_suffix(".png")


def _backbones(traj: Any, model: Any, frames: int) -> tuple[np.ndarray, np.ndarray]:
    k = np.unique(np.linspace(0, len(traj.t) - 1, frames).astype(int))
    bb = model.backbone.map(len(k))
    P = np.asarray(bb(traj.q[k].T))  # 3 × (points·frames)
    pts = P.shape[1] // len(k)
    return traj.t[k], P.reshape(3, len(k), pts).transpose(1, 0, 2)


def plot_backbones(
    traj: Any, model: Any, *, frames: int = 6, path: str | Path | None = None, title: str = ""
) -> Any:
    """Snapshots of the arm's shape (world x–y plane)."""
    t, shapes = _backbones(traj, model, frames)
    fig, ax = plt.subplots(figsize=(4.5, 4.5), constrained_layout=True)
    colors = plt.cm.viridis(np.linspace(0, 1, len(t)))
    for tk, P, c in zip(t, shapes, colors, strict=True):
        ax.plot(P[1], P[0], color=c, lw=2, label=f"t = {tk:.1f} s")
    ax.set_xlabel("world y (m)")
    ax.set_ylabel("world x (m)")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=10)
    if path is not None:
        save_figure(fig, _with_suffix(path), dpi=120)
        plt.close(fig)
    return fig


def animate_backbone(
    traj: Any, model: Any, path: str | Path, *, frames: int = 60, fps: int = 15, title: str = ""
) -> Path:
    """GIF of the arm's shape over time (matplotlib PillowWriter).

    Each frame is drawn once, straight into the writer (``FuncAnimation.save`` draws it
    twice, each time with constrained layout), in one layout: the limits, labels and title
    are fixed, so the layout is found once, before the first frame.
    """
    import matplotlib as mpl
    from matplotlib.animation import PillowWriter

    t, shapes = _backbones(traj, model, frames)
    lim = 1.1 * max(np.abs(shapes[:, :2]).max(), 1e-3)
    fig, ax = plt.subplots(figsize=(4.0, 4.0), constrained_layout=True)
    (line,) = ax.plot([], [], "o-", color="tab:orange", lw=3, ms=2)
    label = ax.text(0.02, 0.95, "", transform=ax.transAxes)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("world y (m)")
    ax.set_ylabel("world x (m)")
    ax.set_title(title, fontsize=9)
    # constrained layout with an equal aspect moves the axes a little at every draw (the
    # frames of FuncAnimation.save drifted by pixels): draw until it moves < 1e-5 of the
    # figure (0.004 px here), keep that layout
    where = np.full(4, np.inf)
    for _ in range(50):
        fig.canvas.draw()
        now = np.array(ax.get_position().bounds)
        if np.abs(now - where).max() < 1e-5:
            break
        where = now
    fig.set_layout_engine("none")
    writer = PillowWriter(fps=fps)
    path = Path(path)
    with (
        mpl.rc_context({"savefig.bbox": None}),
        atomic_path(path) as tmp,  # the temporary name keeps the suffix (.gif)
        writer.saving(fig, tmp, fig.dpi),
    ):
        for k in range(len(t)):
            line.set_data(shapes[k][1], shapes[k][0])
            label.set_text(f"t = {t[k]:.2f} s")
            writer.grab_frame()
    plt.close(fig)
    return path
