"""One configuration of the arm in 3-D with matplotlib (mplot3d, off-screen Agg canvas).

The tube (:mod:`pcs_sym.render.mesh`) is drawn as shaded triangles coloured by a field,
with the world axes, the base frame g_r, the tip frame g_WT, the cables at their offsets
(p_W(X) + R_W(X) d for X up to the cable's end) and the loads as arrows (forces solid,
moments dashed; frames as in the config: base, world or body).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LightSource, ListedColormap, Normalize
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from ..atomic import save_figure
from ..errors import UsageError
from .adapter import base_pose, bodies_in_world, world_poses_function
from .constraint_marks import draw_constraints
from .mesh import FIELDS, Tube, TubeMesh
from .tendons import tendon_polylines

__all__ = [
    "render",
    "draw_arm",
    "new_figure",
    "field_range",
    "scene_limits",
    "style_axes",
    "load_vectors",
    "check_field",
    "draw_bodies",
    "body_surfaces",
]

_AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")


def new_figure(size: tuple[float, float] = (6.0, 5.0)) -> tuple[Figure, Any]:
    """A figure on an Agg canvas (never a window) with one 3-D axes."""
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    return fig, ax


def check_field(name: str) -> None:
    if name not in FIELDS:
        raise UsageError(f"--color: expected one of {', '.join(FIELDS)}, got {name!r}")


def _colormap(name: str, sections: int) -> Any:
    import matplotlib

    if name == "section":
        base = matplotlib.colormaps["tab10"]
        return ListedColormap([base(i % 10) for i in range(sections)])
    return matplotlib.colormaps["viridis"]


def field_range(meshes: list[TubeMesh], name: str, sections: int) -> Normalize:
    """A colour scale covering ``name`` over all meshes (sections: 1 … N)."""
    if name == "section":
        return Normalize(0.5, sections + 0.5)
    values = np.concatenate([np.asarray(m.fields[name]).ravel() for m in meshes])
    lo, hi = float(values.min()), float(values.max())
    if hi - lo < 1e-12 * max(1.0, abs(hi)):
        lo, hi = lo - 0.5, hi + 0.5
    return Normalize(lo, hi)


def scene_limits(model: Any, meshes: list[TubeMesh]) -> tuple[np.ndarray, float]:
    """Centre and half-width of a cube holding every mesh, the base and the world origin."""
    pts = np.vstack([m.points for m in meshes] + [np.zeros((1, 3)), base_pose(model)[None, :3, 3]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    half = 0.5 * float(np.max(hi - lo)) * 1.1 + 0.1 * float(model.config.rod.length)
    return 0.5 * (lo + hi), half


def _triad(ax: Any, g: np.ndarray, length: float, label: str, **kw: Any) -> None:
    o = g[:3, 3]
    for j in range(3):
        e = o + length * g[:3, j]
        ax.plot([o[0], e[0]], [o[1], e[1]], [o[2], e[2]], color=_AXIS_COLORS[j], lw=2, **kw)
    ax.text(*(o + 0.35 * length * (g[:3, 0] + g[:3, 1])), label, fontsize=8)


def load_vectors(model: Any, mesh: TubeMesh) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(point, force, moment) of every load, world frame, at the configuration ``mesh.q``:
    on the ``[rod]`` or on any rod of a tree (its point's pose through the tree's kinematics;
    dead loads as given, follower loads turned with their point's frame)."""
    loads = model.model.loads
    if not loads:
        return []
    q = mesh.q
    where = sorted({(int(ld.section), float(ld.s)) for ld in loads})
    poses = model.cached("render_load_points", lambda: world_poses_function(model, [], where))
    g_W = np.asarray(poses(q, np.zeros(int(model.n)))[0])
    R_WB = base_pose(model)[:3, :3]
    out = []
    for ld in loads:
        j = where.index((int(ld.section), float(ld.s)))
        g = g_W[:, 4 * j : 4 * j + 4]
        if ld.body is not None:  # a follower wrench (m, f) in the point's body frame
            m, f = g[:3, :3] @ np.asarray(ld.body[:3]), g[:3, :3] @ np.asarray(ld.body[3:])
        else:  # a dead wrench, held in the base frame
            m, f = R_WB @ np.asarray(ld.moment_base), R_WB @ np.asarray(ld.force_base)
        out.append((g[:3, 3].copy(), f, m))
    return out


def obstacle_surfaces(obstacle: Any, centre: np.ndarray, half: float) -> list[np.ndarray]:
    """Grids (3, a, b) of points on an obstacle's surface, for ``plot_surface``.

    A plane is a square of side 1.6 ``half`` around the projection of the scene's centre; a
    sphere a (u, v) grid; a capsule a cylinder around a–b with hemispherical ends.
    """
    u = np.linspace(0.0, 2 * np.pi, 25)
    if obstacle.kind == "plane":
        n = np.asarray(obstacle.normal, dtype=float)
        p0 = np.asarray(obstacle.point, dtype=float)
        c = centre - np.dot(centre - p0, n) * n
        e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        s = np.linspace(-0.8 * half, 0.8 * half, 2)
        S, T = np.meshgrid(s, s)
        return [c[:, None, None] + e1[:, None, None] * S + e2[:, None, None] * T]
    r = float(obstacle.radius)
    v = np.linspace(0.0, np.pi, 13)
    sphere = np.stack(
        [
            np.outer(np.cos(u), np.sin(v)),
            np.outer(np.sin(u), np.sin(v)),
            np.outer(np.ones_like(u), np.cos(v)),
        ]
    )
    if obstacle.kind == "sphere":
        return [np.asarray(obstacle.center, dtype=float)[:, None, None] + r * sphere]
    a, b = np.asarray(obstacle.a, dtype=float), np.asarray(obstacle.b, dtype=float)
    axis = (b - a) / np.linalg.norm(b - a)
    e1 = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    t = np.linspace(0.0, 1.0, 2)
    ring = np.cos(u)[:, None] * e1 + np.sin(u)[:, None] * e2  # (25, 3)
    cylinder = (a + np.outer(t, b - a))[None, :, :] + r * ring[:, None, :]  # (25, 2, 3)
    w = np.linspace(0.0, np.pi / 2, 7)  # the outer hemispheres of the two ends
    side = np.einsum("ui,w->iuw", ring, np.sin(w))
    cap = [
        end[:, None, None] + r * (side + sign * axis[:, None, None] * np.cos(w))
        for end, sign in ((a, -1.0), (b, 1.0))
    ]
    return [np.moveaxis(cylinder, 2, 0), *cap]


def draw_obstacles(ax: Any, model: Any, centre: np.ndarray, half: float) -> None:
    """The config's ``[[obstacles]]`` as translucent grey surfaces."""
    for ob in getattr(model.config, "obstacles", ()):
        for X, Y, Z in obstacle_surfaces(ob, centre, half):
            ax.plot_surface(X, Y, Z, color="0.6", alpha=0.35, linewidth=0, shade=True)


def body_surfaces(body: Any, g_WB: np.ndarray, default_size: float) -> list[np.ndarray]:
    """Grids (3, a, b) on a rigid body's ``shape`` (sphere or box, centred at its centre of
    mass, body axes), or a sphere of ``default_size`` without one."""
    shape = dict(body.shape) or {"kind": "sphere", "radius": default_size}
    R, c = g_WB[:3, :3], g_WB[:3, :3] @ body.com + g_WB[:3, 3]
    if shape["kind"] == "sphere":
        u, v = np.linspace(0.0, 2 * np.pi, 25), np.linspace(0.0, np.pi, 13)
        unit = np.stack(
            [
                np.outer(np.cos(u), np.sin(v)),
                np.outer(np.sin(u), np.sin(v)),
                np.outer(np.ones_like(u), np.cos(v)),
            ]
        )
        return [c[:, None, None] + float(shape["radius"]) * unit]
    half = 0.5 * np.asarray(shape["size"], dtype=float)
    faces = []
    s = np.array([-1.0, 1.0])
    for axis in range(3):
        a, b = [k for k in range(3) if k != axis]
        for side in (-1.0, 1.0):
            A, B = np.meshgrid(s, s)
            local = np.zeros((3, 2, 2))
            local[axis], local[a], local[b] = side * half[axis], A * half[a], B * half[b]
            faces.append(c[:, None, None] + np.einsum("ij,jab->iab", R, local))
    return faces


def draw_bodies(ax: Any, model: Any, q: Any) -> None:
    """The rigid bodies (``[[bodies]]``) at q as shaded surfaces, with their frames (the
    static bodies, fixed to the world, at their world pose)."""
    L = float(model.config.rod.length)
    for body, g_WB in bodies_in_world(model, q):
        for X, Y, Z in body_surfaces(body, g_WB, 0.04 * L):
            ax.plot_surface(X, Y, Z, color="tab:purple", alpha=0.8, linewidth=0, shade=True)
        _triad(ax, g_WB, 0.1 * L, body.name)


def draw_arm(
    ax: Any,
    model: Any,
    mesh: TubeMesh,
    *,
    color: str = "section",
    norm: Normalize | None = None,
    frames: bool = True,
    cables: bool = True,
    loads: bool = True,
) -> ScalarMappable:
    """Draw the tube and its decorations on a 3-D axes; returns the colour mapping."""
    check_field(color)
    sections = model.model.sections  # all rods of a tree
    has_cables = any(a.kind not in ("generalized", "joint") for a in model.config.actuators)
    alpha = 0.55 if cables and has_cables else 0.95  # cables run inside the tube
    cmap = _colormap(color, sections)
    norm = norm or field_range([mesh], color, sections)
    K, start = mesh.ring_size, len(mesh.points) - mesh.ring_size
    # end caps as triangle fans in the same collection (depth-sorted with the tube; equal
    # polygon sizes: mplot3d pads ragged polygon lists with uninitialised values)
    j = np.arange(1, K - 1)
    fan_base = np.column_stack([np.zeros_like(j), j + 1, j])
    fan_tip = start + np.column_stack([np.zeros_like(j), j, j + 1])
    verts = mesh.points[np.vstack([mesh.triangles, fan_base, fan_tip])]
    face = cmap(norm(mesh.face_values(color)))
    facecolors = np.vstack([face, np.repeat(face[:1], K - 2, 0), np.repeat(face[-1:], K - 2, 0)])
    poly = Poly3DCollection(
        verts,
        facecolors=facecolors,
        edgecolors=facecolors,
        linewidths=0.3,
        shade=True,
        lightsource=LightSource(azdeg=225, altdeg=45),
        alpha=alpha,
    )
    ax.add_collection3d(poly)
    L = float(model.config.rod.length)
    p = mesh.p_W
    ax.plot(p[:, 0], p[:, 1], p[:, 2], color="k", lw=0.8, alpha=0.6)
    if frames:
        _triad(ax, np.eye(4), 0.3 * L, "W", alpha=0.5)
        _triad(ax, base_pose(model), 0.2 * L, "B", linestyle="--")
        g_WT = np.eye(4)
        g_WT[:3, :3], g_WT[:3, 3] = mesh.R_W[-1], p[-1]
        _triad(ax, g_WT, 0.2 * L, "T")
    if cables:
        on = "rod"  # the rod this tube draws (each rod's cables on its own tube)
        for part in model.model.rods:
            if int(mesh.section[0]) in part.sections:
                on = part.name
        for act in model.config.actuators:
            if act.kind in ("generalized", "tendon", "joint") or act.rod != on:
                continue
            d = np.asarray(act.offset, dtype=float)
            sel = mesh.X <= act.until * (1 + 1e-12)
            c = p[sel] + np.einsum("pij,j->pi", mesh.R_W[sel], d)
            ax.plot(c[:, 0], c[:, 1], c[:, 2], color="tab:orange", lw=1.5)
        for c in tendon_polylines(model, mesh) if on == "rod" else ():  # every tendon, once
            ax.plot(c[:, 0], c[:, 1], c[:, 2], color="tab:orange", lw=1.5, marker="o", ms=3)
    if loads:
        vectors = load_vectors(model, mesh)
        scale = max((np.linalg.norm(v) for _, f, m in vectors for v in (f, m)), default=0.0)
        for point, f, m in vectors:
            for vec, style in ((f, "solid"), (m, "dashed")):
                if scale > 0 and np.linalg.norm(vec) > 0:
                    a = 0.3 * L * vec / scale
                    ax.quiver(*point, *a, color="tab:red", linestyle=style, arrow_length_ratio=0.25)
    return ScalarMappable(norm=norm, cmap=cmap)


def style_axes(ax: Any, centre: np.ndarray, half: float, view: tuple[float, float]) -> None:
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set_xlabel("world x (m)")
    ax.set_ylabel("world y (m)")
    ax.set_zlabel("world z (m)")
    ax.view_init(elev=view[1], azim=view[0])


def render(
    model: Any,
    q: Any = None,
    *,
    dq: Any = None,
    path: str | Path | None = None,
    view: tuple[float, float] = (-60.0, 25.0),
    color: str = "section",
    title: str | None = None,
    tube: Tube | None = None,
    dpi: int = 120,
) -> Figure:
    """Draw the arm at q (default q = 0, the rest shape) and optionally save it.

    Parameters
    ----------
    model : PCSModel
    q : array_like, optional
        Configuration (n,).
    view : (azimuth, elevation)
        Camera angles, degrees.
    color : str
        One of :data:`pcs_sym.render.mesh.FIELDS` ("section", "curvature", "speed", or a
        strain component "kx" … "ez" as the deviation ξ − ξ0).
    path : str or Path, optional
        Where to write the figure (format from the suffix, written atomically).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import pcs_sym
    >>> from pcs_sym.render import render
    >>> m = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 2, "strain_modes": "planar"}))
    >>> fig = render(m, [1.0, 0, 0, -1.0, 0, 0], color="kz")
    >>> len(fig.axes)
    2
    """
    check_field(color)
    tube = tube or Tube(model)
    q = model.zeros() if q is None else q
    mesh = tube.mesh(q, dq)
    # a tree of rods (docs/bodies.md): each rod body's tube too, on one colour scale
    others = [Tube(model, rod=k).mesh(q, dq) for k in range(1, len(model.model.rods))]
    fig, ax = new_figure()
    norm = field_range([mesh, *others], color, model.model.sections)
    mappable = draw_arm(ax, model, mesh, color=color, norm=norm)
    for other in others:
        draw_arm(ax, model, other, color=color, norm=norm, frames=False, loads=False)
    centre, half = scene_limits(model, [mesh, *others])
    draw_obstacles(ax, model, centre, half)
    draw_bodies(ax, model, q)
    draw_constraints(ax, model, model.zeros() if q is None else q)
    style_axes(ax, centre, half, view)
    bar = fig.colorbar(mappable, ax=ax, shrink=0.6, label=color)
    if color == "section":
        bar.set_ticks(range(1, model.model.sections + 1))
    ax.set_title(title if title is not None else model.config.name, fontsize=10)
    if path is not None:
        save_figure(fig, path, dpi=dpi)
    return fig
