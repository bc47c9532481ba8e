"""Self-intersecting faces of one surface, with libigl's exact CGAL predicates."""

from __future__ import annotations

import numpy as np

from .mesh import check_mesh


def self_intersecting_pairs(vertices, faces) -> np.ndarray:
    """Pairs of faces of one surface that cross each other.

    Faces that only share an edge or a vertex as the mesh connects them do not count
    (``igl.copyleft.cgal.remesh_self_intersections`` with ``detect_only=True``).

    Args:
        vertices: ``(n, 3)`` float, any frame. faces: ``(f, 3)`` int.
    Returns:
        ``(k, 2)`` int64 face-id pairs.
    """
    import igl.copyleft.cgal as cgal

    v, f = check_mesh(vertices, faces)
    if len(f) < 2:
        return np.zeros((0, 2), np.int64)
    return np.asarray(cgal.remesh_self_intersections(v, f, detect_only=True)[2], np.int64).reshape(-1, 2)


def self_intersecting_faces(vertices, faces) -> np.ndarray:
    """``(f,)`` bool: which faces of one surface cross another of its faces (see :func:`self_intersecting_pairs`)."""
    hit = np.zeros(len(np.asarray(faces)), bool)
    hit[self_intersecting_pairs(vertices, faces).ravel()] = True
    return hit
