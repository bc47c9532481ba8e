"""``pyvista.PolyData`` <-> ``(vertices, faces)`` arrays."""

from __future__ import annotations

import numpy as np


def to_polydata(vertices, faces):
    """A triangle ``pyvista.PolyData`` from ``(n, 3)`` float vertices and ``(f, 3)`` int faces (same frame)."""
    import pyvista as pv

    F = np.asarray(faces, np.int64)
    return pv.PolyData(np.asarray(vertices, np.float64), np.hstack([np.full((len(F), 1), 3), F]).ravel())


def polydata_faces(mesh) -> np.ndarray:
    """``(f, 3)`` int64 triangles of an all-triangle ``pyvista.PolyData`` (call ``mesh.triangulate()`` first otherwise)."""
    return np.asarray(mesh.faces).reshape(-1, 4)[:, 1:].astype(np.int64)


def polydata_arrays(mesh, triangulate: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (n, 3) float64, faces (f, 3) int64)`` of a ``pyvista.PolyData`` (its frame).

    Args:
        mesh: the PolyData. triangulate: triangulate polygons first (else it must be all triangles).
    """
    if triangulate and not mesh.is_all_triangles:
        mesh = mesh.triangulate()
    return np.asarray(mesh.points, np.float64), polydata_faces(mesh)
