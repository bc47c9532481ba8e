"""Enclosed volume of closed triangle surfaces (divergence theorem)."""

from __future__ import annotations

import numpy as np

from ..geometry import signed_volume


def mesh_volume(vertices, faces) -> float:
    """Signed volume enclosed by a closed, outward-oriented triangle surface (:func:`heartkit.geometry.signed_volume`).

    Args:
        vertices: ``(n, 3)`` float, any frame (mm^3 for world-mm vertices). faces: ``(f, 3)`` int.
    """
    return signed_volume(vertices, faces)


def structure_volumes_ml(vertices_world, faces, face_region) -> dict[int, float]:
    """Per-structure enclosed volume in mL of a multi-structure surface in world mm.

    Args:
        vertices_world: ``(n, 3)`` float world mm.
        faces: ``(f, 3)`` int.
        face_region: ``(f,)`` int structure label of each face.
    Returns:
        ``{label: volume_mL}`` (1 mL = 1000 mm^3).
    """
    F = np.asarray(faces)
    R = np.asarray(face_region)
    return {int(r): mesh_volume(vertices_world, F[R == r]) / 1000.0 for r in np.unique(R)}
