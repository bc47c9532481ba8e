"""Integer per-point / per-cell arrays of a mesh (``RegionId``, ``Face_ID``, ``Side_ID``)."""

from __future__ import annotations

import numpy as np


def int_cell_array(mesh, name: str, default: int | None = 0) -> np.ndarray | None:
    """A cell array of ``mesh`` rounded to int32, or ``default`` repeated (``None``: return None) when absent."""
    if name in mesh.cell_data:
        return np.rint(np.asarray(mesh.cell_data[name])).astype(np.int32)
    return None if default is None else np.full(mesh.n_cells, default, np.int32)


def region_ids(mesh, faces, name: str = "RegionId") -> tuple[np.ndarray, np.ndarray] | None:
    """Per-vertex and per-face region labels of a mesh, from its point or cell array ``name``.

    The rule (one place, every reader uses it): the per-vertex labels are the point array, else
    each face's cell label spread to its vertices; the per-face labels are the cell array, else
    each face's first vertex's point label.

    Args:
        mesh: a ``pyvista.PolyData`` (any frame). faces: its ``(f, 3)`` int triangles.
        name: the array's name.
    Returns:
        ``(point_region (n,) int32, face_region (f,) int32)``, or None when the mesh has no such array.
    """
    F = np.asarray(faces, np.int64)
    point = np.rint(np.asarray(mesh.point_data[name])).astype(np.int32) if name in mesh.point_data else None
    cell = np.rint(np.asarray(mesh.cell_data[name])).astype(np.int32) if name in mesh.cell_data else None
    if point is None and cell is None:
        return None
    if point is None:
        point = np.zeros(mesh.n_points, np.int32)
        point[F.ravel()] = np.repeat(cell, 3)
    if cell is None:
        cell = point[F[:, 0]] if len(F) else np.zeros(0, np.int32)
    return point, cell
