"""A trajectory as ParaView files: one ``.vtp`` per frame and a ``.pvd`` collection.

Each ``.vtp`` (VTK XML PolyData, zlib-compressed binary, written by ``vtk``'s
``vtkXMLPolyDataWriter``) holds the tube's triangles and the centreline as one polyline;
its points are the tube vertices (P rings of K) followed by the P centreline points,
with point data ``X`` (m along the rod), ``section`` (1 … N), ``strain`` (ξ − ξ0, 6),
``velocity`` (ṗ_W, m/s), ``internal_wrench`` (the constitutive stress resultant
Σ (ξ − ξ0) + Υ ξ̇ in the body frame, (m, f)); a tube vertex carries its ring's values.
On a tree of rods each rod body's tube is a file of its own (``<name>_rod<k>_*.vtp``, k the
rod's index in ``[[bodies]]`` order of the rods, 1 for the first rod body), and the rigid
bodies' shapes (:func:`pcs_sym.render.scene.body_surfaces`, as quads) one more
(``<name>_rigid_*.vtp``, point data ``body``: 1 … the bodies, moving then static), each a
``part`` of the same time step (rod names stay out of file names: any string is a name).
The ``.pvd`` lists the files with their times. meshio 5.3 writes neither ``.vtp`` nor
``.pvd`` (its XML writer is ``.vtu`` only), hence ``vtk`` for the frames; the ``.pvd`` is a
four-tag index, written with ``xml.etree``. Every file is written atomically.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_path, write_text
from ..errors import UsageError
from .animate import frame_indices
from .mesh import Tube, TubeMesh

__all__ = ["export_vtk", "require_vtk", "POINT_DATA", "bodies_polydata", "frame_polydata"]

#: Point-data arrays of every frame.
POINT_DATA = ("X", "section", "strain", "velocity", "internal_wrench")


def require_vtk() -> Any:
    try:
        from vtkmodules.util import numpy_support
        from vtkmodules.vtkCommonCore import vtkPoints
        from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
        from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter
    except ImportError:
        raise UsageError(
            "VTK export needs the 'vtk' package: pip install vtk (or pcs-sym[viz])"
        ) from None
    return numpy_support, vtkPoints, vtkCellArray, vtkPolyData, vtkXMLPolyDataWriter


def _point_data(mesh: TubeMesh) -> dict[str, np.ndarray]:
    """Per-point arrays on the tube vertices then the centreline points."""
    K = mesh.ring_size
    ring = {
        "X": mesh.X,
        "section": mesh.section.astype(float) + 1.0,
        "strain": mesh.fields["strain"],
        "velocity": mesh.v_W,
        "internal_wrench": mesh.fields["internal_wrench"],
    }
    return {k: np.concatenate([np.repeat(v, K, axis=0), v]) for k, v in ring.items()}


def frame_polydata(mesh: TubeMesh) -> Any:
    """The tube and centreline of one mesh as a ``vtkPolyData``."""
    ns, vtkPoints, vtkCellArray, vtkPolyData, _ = require_vtk()
    P = len(mesh.X)
    xyz = np.ascontiguousarray(np.vstack([mesh.points, mesh.p_W]), dtype=float)
    points = vtkPoints()
    points.SetData(ns.numpy_to_vtk(xyz, deep=True))

    def cells(offsets: np.ndarray, connectivity: np.ndarray) -> Any:
        arr = vtkCellArray()
        arr.SetData(
            ns.numpy_to_vtkIdTypeArray(np.ascontiguousarray(offsets, dtype=np.int64), deep=True),
            ns.numpy_to_vtkIdTypeArray(
                np.ascontiguousarray(connectivity, dtype=np.int64), deep=True
            ),
        )
        return arr

    T = len(mesh.triangles)
    polys = cells(np.arange(0, 3 * T + 1, 3), mesh.triangles.ravel())
    start = len(mesh.points)
    lines = cells(np.array([0, P]), np.arange(start, start + P))
    poly = vtkPolyData()
    poly.SetPoints(points)
    poly.SetPolys(polys)
    poly.SetLines(lines)
    for name, values in _point_data(mesh).items():
        arr = ns.numpy_to_vtk(np.ascontiguousarray(values, dtype=float), deep=True)
        arr.SetName(name)
        poly.GetPointData().AddArray(arr)
    return poly


def bodies_polydata(model: Any, q: Any) -> Any:
    """The rigid bodies' shapes at q as one ``vtkPolyData`` of quads (the surface grids that
    :func:`pcs_sym.render.scene.draw_bodies` draws), point data ``body`` (1, 2, …)."""
    from .adapter import bodies_in_world
    from .scene import body_surfaces

    ns, vtkPoints, vtkCellArray, vtkPolyData, _ = require_vtk()
    L = float(model.config.rod.length)
    xyz, quads, label = [], [], []
    start = 0
    for i, (body, g_WB) in enumerate(bodies_in_world(model, q)):
        for grid in body_surfaces(body, g_WB, 0.04 * L):
            a, b = grid.shape[1:]
            xyz.append(grid.reshape(3, -1).T)
            k = start + np.arange(a * b).reshape(a, b)
            quads.append(
                np.stack([k[:-1, :-1], k[1:, :-1], k[1:, 1:], k[:-1, 1:]], -1).reshape(-1, 4)
            )
            label.append(np.full(a * b, i + 1.0))
            start += a * b
    points = vtkPoints()
    points.SetData(ns.numpy_to_vtk(np.ascontiguousarray(np.vstack(xyz), dtype=float), deep=True))
    conn = np.vstack(quads)
    polys = vtkCellArray()
    polys.SetData(
        ns.numpy_to_vtkIdTypeArray(np.arange(0, 4 * len(conn) + 1, 4, dtype=np.int64), deep=True),
        ns.numpy_to_vtkIdTypeArray(np.ascontiguousarray(conn.ravel(), dtype=np.int64), deep=True),
    )
    poly = vtkPolyData()
    poly.SetPoints(points)
    poly.SetPolys(polys)
    arr = ns.numpy_to_vtk(np.concatenate(label), deep=True)
    arr.SetName("body")
    poly.GetPointData().AddArray(arr)
    return poly


def _write_vtp(poly: Any, path: Path) -> None:
    *_, vtkXMLPolyDataWriter = require_vtk()
    with atomic_path(path) as tmp:
        writer = vtkXMLPolyDataWriter()
        writer.SetFileName(str(tmp))
        writer.SetInputData(poly)
        writer.SetDataModeToBinary()
        if writer.Write() != 1:
            raise OSError(f"vtk could not write {path}")


def export_vtk(
    traj: Any,
    model: Any,
    folder: str | Path,
    *,
    frames: int | None = None,
    name: str = "arm",
    tube: Tube | None = None,
) -> Path:
    """Write ``folder/<name>_00000.vtp`` … and ``folder/<name>.pvd`` for a trajectory.

    Parameters
    ----------
    traj : Trajectory
        Uses ``t``, ``q``, ``dq``.
    model : PCSModel
    folder : str or Path
        Created if missing.
    frames : int or None
        At most this many frames, evenly spread (None: every output sample).

    Returns
    -------
    Path
        The ``.pvd`` collection (open it in ParaView).
    """
    out = Path(folder)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--vtk: expected a folder, got an existing file {out}")
    require_vtk()
    out.mkdir(parents=True, exist_ok=True)
    tube = tube or Tube(model, per_section=8, points_around=16)
    rods = model.model.rods  # a tree: the [rod] first, then each rod body
    tubes = [("", tube)] + [
        (f"_rod{r}", Tube(model, per_section=8, points_around=16, rod=r))
        for r in range(1, len(rods))
    ]
    has_bodies = bool(model.model.bodies or model.model.static_bodies)
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    collection = ET.SubElement(root, "Collection")
    for j, k in enumerate(frame_indices(len(traj.t), frames)):
        written = []
        for suffix, t in tubes:
            file = f"{name}{suffix}_{j:05d}.vtp"
            _write_vtp(frame_polydata(t.mesh(traj.q[k], traj.dq[k])), out / file)
            written.append(file)
        if has_bodies:
            file = f"{name}_rigid_{j:05d}.vtp"
            _write_vtp(bodies_polydata(model, traj.q[k]), out / file)
            written.append(file)
        for part, file in enumerate(written):
            ET.SubElement(
                collection,
                "DataSet",
                timestep=repr(float(traj.t[k])),
                group="",
                part=str(part),
                file=file,
            )
    ET.indent(root)
    pvd = out / f"{name}.pvd"
    write_text(pvd, '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n")
    return pvd
