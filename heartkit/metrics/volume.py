"""Per-structure enclosed volumes in mL: the millilitre view of :func:`heartkit.geometry.structure_volumes`.

The volume itself is computed once, in :mod:`heartkit.geometry.measures`; this module only states the
unit (1 mL = 1000 mm^3) the metrics, the predictor and notebook 07 report.
"""

from __future__ import annotations

from ..geometry import structure_volumes

__all__ = ["structure_volumes_ml"]


def structure_volumes_ml(vertices_world, faces, face_region) -> dict[int, float]:
    """Per-structure enclosed volume in mL of a multi-structure surface in world mm.

    Args:
        vertices_world: ``(n, 3)`` float world mm.
        faces: ``(f, 3)`` int; each structure's faces a closed, outward surface.
        face_region: ``(f,)`` int structure label of each face.
    Returns:
        ``{label: volume_mL}`` (:func:`heartkit.geometry.structure_volumes` / 1000).
    """
    return {r: v / 1000.0 for r, v in structure_volumes(vertices_world, faces, face_region).items()}
