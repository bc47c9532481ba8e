"""Face normals and areas."""

from __future__ import annotations

import numpy as np


def face_normals(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (right-hand rule over each triangle's vertex order) and areas.

    Args:
        vertices: ``(n, 3)`` float, any frame. faces: ``(f, 3)`` int.
    Returns:
        ``(normals (f, 3) float64, areas (f,) float64)``; a zero-area face gets a zero normal.
    """
    V = np.asarray(vertices, np.float64)
    F = np.asarray(faces, np.int64)
    c = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    a = np.linalg.norm(c, axis=1)
    return c / np.maximum(a, 1e-300)[:, None], 0.5 * a
