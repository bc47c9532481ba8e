"""Triangle shape quality."""

from __future__ import annotations

import numpy as np


def triangle_min_angles(vertices, faces) -> np.ndarray:
    """``(f,)`` smallest interior angle of each triangle, degrees."""
    V = np.asarray(vertices, np.float64)
    F = np.asarray(faces, np.int64)
    out = np.full(len(F), 180.0)
    for k in range(3):
        a, b, c = V[F[:, k]], V[F[:, (k + 1) % 3]], V[F[:, (k + 2) % 3]]
        u, w = b - a, c - a
        cos = np.einsum("ij,ij->i", u, w) / np.maximum(np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1), 1e-300)
        out = np.minimum(out, np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return out
