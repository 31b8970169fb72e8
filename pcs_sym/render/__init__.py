"""3-D rendering and export of the arm: tube meshes, figures, animations, VTK files."""

from .mesh import FIELDS, Tube, TubeMesh, section_outline
from .scene import draw_arm, render

__all__ = ["FIELDS", "Tube", "TubeMesh", "section_outline", "draw_arm", "render"]
