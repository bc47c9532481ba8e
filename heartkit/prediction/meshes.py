"""Predicted vertex positions (grid frame) -> world-mm meshes with the template's ids."""

from __future__ import annotations

import numpy as np

from ..frames import Cube, grid_to_world
from ..template.core import Template


def to_world_mesh(vertices_grid, template: Template, cube: Cube, faces=None):
    """A predicted surface as a ``pyvista.PolyData`` in world mm.

    Args:
        vertices_grid: ``(n, 3)`` float, grid frame of ``cube`` (a network output row).
        template: gives faces and ids (``RegionId`` point/cell, ``Face_ID``, ``Side_ID``).
        cube: the input image's cube.
        faces: override the template's faces (same vertex count).
    Returns:
        ``pyvista.PolyData`` with ``field_data["heartkit_frame"] = "world"``.
    """
    t = template
    if faces is not None:
        t = Template(np.asarray(vertices_grid), faces, t.region, t.face_region, t.cap_id, t.wall_id, cube, t.caps, t.name)
    else:
        t = t.moved(vertices_grid, cube)
    mesh = t.to_polydata(frame="world")
    mesh.point_data["GlobalNodeID"] = np.arange(1, t.n_vertices + 1, dtype=np.int32)
    return mesh


def world_vertices(vertices_grid, cube: Cube) -> np.ndarray:
    """``(n, 3)`` grid frame -> ``(n, 3)`` world mm (float64)."""
    return grid_to_world(np.asarray(vertices_grid, np.float64), cube)
