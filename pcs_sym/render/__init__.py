"""3-D rendering and export of the arm: tube meshes, figures, animations, VTK files."""

from .animate import animate
from .mesh import FIELDS, Tube, TubeMesh, section_outline
from .scene import draw_arm, render
from .vtk_export import export_vtk

__all__ = [
    "animate",
    "export_vtk",
    "FIELDS",
    "Tube",
    "TubeMesh",
    "section_outline",
    "draw_arm",
    "render",
]
