"""Signed enclosed volume of a closed triangle surface."""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def signed_volume(vertices, faces) -> float:
    """Signed volume enclosed by a closed triangle surface (divergence theorem).

    ``vol = sum_f v0 . (v1 x v2) / 6``: positive when the faces are oriented outward.

    Args:
        vertices: ``(n, 3)`` float, any frame (the result is in that frame's unit cubed: mm^3 in world mm).
        faces: ``(f, 3)`` int triangle vertex ids.
    Returns:
        the volume (float); 0.0 for no faces.
    Raises:
        InputError: wrong shapes.
    """
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
        raise InputError(f"vertices/faces: expected (n, 3) and (f, 3), got {V.shape} and {F.shape}")
    F = F.astype(np.int64, copy=False)
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
