"""The same scene as :func:`pcs_sym.render.render` drawn by PyVista (VTK), off-screen.

Optional (``pip install pyvista`` or the ``viz`` extra). VTK renders without a display
through EGL or OSMesa when its build has them; when it cannot, :func:`render_pyvista`
raises a one-line :class:`pcs_sym.errors.UsageError` saying so (use the matplotlib
backend then).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_path
from ..errors import UsageError
from .adapter import base_pose, bodies_in_world
from .mesh import Tube
from .scene import (
    body_surfaces,
    check_field,
    field_range,
    load_vectors,
    obstacle_surfaces,
    scene_limits,
)
from .tendons import tendon_polylines

__all__ = ["render_pyvista"]


def _pyvista() -> Any:
    try:
        import pyvista
    except ImportError:
        raise UsageError(
            "--backend pyvista needs pyvista: pip install pyvista (or pcs-sym[viz])"
        ) from None
    return pyvista


def _tube_surface(pv: Any, mesh: Any, color: str) -> Any:
    """A tube mesh as PyVista PolyData with its end caps, ``color`` as cell data."""
    K, P = mesh.ring_size, len(mesh.X)
    tri = np.hstack([np.full((len(mesh.triangles), 1), 3), mesh.triangles])
    caps = np.array([[K, *range(K)], [K, *range((P - 1) * K, P * K)]])
    surface = pv.PolyData(mesh.points, faces=np.concatenate([tri.ravel(), caps.ravel()]))
    ring = np.asarray(mesh.fields[color])
    surface.cell_data[color] = np.concatenate([mesh.face_values(color), ring[[0, -1]]])
    return surface


def render_pyvista(
    model: Any,
    q: Any = None,
    *,
    path: str | Path,
    view: tuple[float, float] = (-60.0, 25.0),
    color: str = "section",
    tube: Tube | None = None,
    window_size: tuple[int, int] = (800, 640),
) -> Path:
    """Write a PNG of the arm at q with PyVista (every rod's tube, the rigid bodies' shapes,
    frames, cables, tendons, loads, the ``[[obstacles]]``).

    ``view`` = (azimuth, elevation) in degrees, as matplotlib's: the camera looks at the
    scene's centre from direction (cos el cos az, cos el sin az, sin el).
    """
    check_field(color)
    pv = _pyvista()
    tube = tube or Tube(model)
    q = model.zeros() if q is None else q
    mesh = tube.mesh(q)
    # a tree of rods (docs/bodies.md): each rod body's tube too, on one colour scale
    rods = model.model.rods
    others = [Tube(model, rod=k).mesh(q) for k in range(1, len(rods))]
    names = ["rod", *(rods[k].name for k in range(1, len(rods)))]
    meshes = [mesh, *others]
    norm = field_range(meshes, color, model.model.sections)
    L = float(model.config.rod.length)
    cabled = any(a.kind not in ("generalized", "joint") for a in model.config.actuators)
    try:
        plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
        cmap = "tab10" if color == "section" else "viridis"
        for k, each in enumerate(meshes):
            plotter.add_mesh(
                _tube_surface(pv, each, color),
                scalars=color,
                cmap=cmap,
                clim=(norm.vmin, norm.vmax),
                smooth_shading=True,
                opacity=0.6 if cabled else 1.0,
                scalar_bar_args={"title": color},
                show_scalar_bar=k == 0,
            )
        centre, half = scene_limits(model, meshes)
        for ob in model.config.obstacles:  # translucent, as the matplotlib backend's
            for X, Y, Z in obstacle_surfaces(ob, centre, half):
                plotter.add_mesh(pv.StructuredGrid(X, Y, Z), color="grey", opacity=0.3)
        for body, g_WB in bodies_in_world(model, q):
            for X, Y, Z in body_surfaces(body, g_WB, 0.04 * L):
                plotter.add_mesh(pv.StructuredGrid(X, Y, Z), color="purple", smooth_shading=True)
        g_WT = np.eye(4)
        g_WT[:3, :3], g_WT[:3, 3] = mesh.R_W[-1], mesh.p_W[-1]
        for g, length in ((np.eye(4), 0.3 * L), (base_pose(model), 0.2 * L), (g_WT, 0.2 * L)):
            for j, c in enumerate(("red", "green", "blue")):
                o = g[:3, 3]
                plotter.add_lines(np.array([o, o + length * g[:3, j]]), color=c, width=4)
        for act in model.config.actuators:  # each cable along its own rod's tube
            if act.kind in ("generalized", "tendon", "joint"):
                continue
            on = meshes[names.index(act.rod)]
            sel = on.X <= act.until * (1 + 1e-12)
            pts = on.p_W[sel] + np.einsum("pij,j->pi", on.R_W[sel], np.asarray(act.offset))
            plotter.add_mesh(pv.lines_from_points(pts), color="orange", line_width=4)
        for pts in tendon_polylines(model, mesh):
            plotter.add_mesh(pv.lines_from_points(pts), color="orange", line_width=4)
        vectors = load_vectors(model, mesh)
        scale = max((np.linalg.norm(v) for _, f, m in vectors for v in (f, m)), default=0.0)
        for point, f, m in vectors:
            for vec, c in ((f, "red"), (m, "purple")):
                if scale > 0 and np.linalg.norm(vec) > 0:
                    arrow = pv.Arrow(
                        start=point,
                        direction=vec / np.linalg.norm(vec),
                        scale=0.3 * L * np.linalg.norm(vec) / scale,
                    )
                    plotter.add_mesh(arrow, color=c)
        az, el = np.radians(view[0]), np.radians(view[1])
        direction = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        plotter.camera_position = [tuple(centre + 4.0 * half * direction), tuple(centre), (0, 0, 1)]
        target = Path(path)
        with atomic_path(target, suffix=".png") as tmp:
            plotter.screenshot(str(tmp))
        plotter.close()
    except (RuntimeError, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UsageError(
            f"pyvista cannot render off-screen here ({first}); use --backend matplotlib"
        ) from None
    return target
