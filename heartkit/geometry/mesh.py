"""Triangle-mesh arrays: validating ``(V, F)``, ``pyvista.PolyData`` <-> arrays, and a mesh's integer arrays.

``RegionId``, ``Face_ID`` and ``Side_ID`` are read with one rule (:func:`region_ids`, :func:`int_cell_array`).
"""

from __future__ import annotations

import numpy as np

from ..errors import FileFormatError, InputError

__all__ = ["check_mesh", "as_faces", "to_polydata", "polydata_faces", "polydata_arrays", "int_cell_array", "region_ids",
           "triangles_with_regions"]


def check_mesh(vertices, faces, vname: str = "vertices", fname: str = "faces") -> tuple[np.ndarray, np.ndarray]:
    """Validate a triangle mesh.

    Args:
        vertices: ``(n, 3)`` float, any frame.
        faces: ``(f, 3)`` int vertex ids (integral floats are accepted).
        vname, fname: the arguments' names, for error messages.
    Returns:
        ``(vertices float64 (n, 3), faces int64 (f, 3))``, C-contiguous.
    Raises:
        InputError: wrong shapes, NaN/inf coordinates, ids that are not integers or out of range.
    """
    v = np.asarray(vertices)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise InputError(f"{vname}: must be an (n, 3) array, got shape {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3:
        raise InputError(f"{fname}: must be an (f, 3) array of triangles, got shape {f.shape}")
    if f.size and not np.issubdtype(f.dtype, np.integer):
        if not np.all(np.isfinite(f)) or not np.all(f == np.round(f)):
            raise InputError(f"{fname}: must hold integer vertex ids")
    try:
        v = np.ascontiguousarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{vname}: not numeric ({v.dtype})") from None
    f = np.ascontiguousarray(f, dtype=np.int64)
    bad = ~np.isfinite(v)
    if bad.any():
        raise InputError(f"{vname}: {int(bad.any(1).sum())} vertices have NaN or infinite coordinates")
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise InputError(f"{fname}: vertex ids must lie in [0, {len(v)}), got [{f.min()}, {f.max()}]")
    return v, f


def as_faces(faces, name: str = "faces") -> np.ndarray:
    """``(f, 3)`` integer triangles as int64 (no copy when already int64); InputError otherwise."""
    F = np.asarray(faces)
    if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype, np.integer):
        raise InputError(f"{name}: expected an (f, 3) integer triangle array, got {F.shape} {F.dtype}")
    return F.astype(np.int64, copy=False)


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


def triangles_with_regions(mesh, source: str):
    """A polydata's triangles and its ``RegionId`` labels, the one reading every loader of a labelled mesh shares.

    Args:
        mesh: a ``pyvista.PolyData`` (any frame; non-triangles are triangulated). source: names it in errors.
    Returns:
        ``(tri, faces, (point_region, face_region))``: the triangulated mesh, its ``(f, 3)`` int64 faces and
        :func:`region_ids`' pair.
    Raises:
        FileFormatError: the mesh has no ``RegionId`` array.
    """
    tri = mesh if mesh.is_all_triangles else mesh.triangulate()
    faces = polydata_faces(tri)
    ids = region_ids(tri, faces)
    if ids is None:
        raise FileFormatError(f"{source}: has no RegionId array (cell or point)")
    return tri, faces, ids
