"""Meshes to label maps on an image grid, by generalised winding numbers.

A voxel belongs to a structure when its centre has winding number
``|w| > 0.5`` with respect to that structure's closed surface (the kit's one
voxeliser, :func:`heartkit.geometry.inside_mask`: libigl's ``fast_winding_number``).
Winding numbers stay right for slightly open, self-intersecting or inverted
meshes, where ray casting and stencils fail. Only the voxels inside each
structure's bounding box are evaluated.

Overlaps (a voxel inside two structures' surfaces) are resolved by a
priority: by default the **smaller** structure (fewer inside voxels) wins, so
a blood pool enclosed by a wall surface keeps its label, as label maps are
drawn. A list of labels (highest priority first) fixes the order instead;
:data:`ORIGINAL_PRIORITY` is the order the original HeartDeformNets' converter
ends up with (later regions overwrite earlier ones, PA only fills background).
"""

from __future__ import annotations

import numpy as np

from .._log import get_logger
from ..errors import InputError
from ..frames import check_affine
from ..geometry import check_mesh, inside_mask
from .surface import face_labels

log = get_logger(__name__)

__all__ = ["mesh_to_labels", "ORIGINAL_PRIORITY"]

#: The original code's effective priority, highest first: Ao, RV, RA, LV, LA, Myo, PA.
ORIGINAL_PRIORITY = (6, 5, 4, 3, 2, 1, 7)


def mesh_to_labels(vertices_world, faces, region, shape, affine, structures=None,
                   priority="volume", threshold: float = 0.5) -> np.ndarray:
    """Rasterise a multi-structure surface mesh onto an image grid.

    Args:
        vertices_world: ``(n, 3)`` float, **world mm** (RAS).
        faces: ``(f, 3)`` int triangles; each structure's faces should form a closed surface.
        region: ``(f,)`` per-face or ``(n,)`` per-vertex structure labels (1..7).
        shape: ``(I, J, K)`` of the target grid (e.g. the ground-truth label map).
        affine: ``(4, 4)`` voxel -> world mm of that grid; voxel centres at
            integer indices (:func:`heartkit.frames.voxel_to_world`).
        structures: labels to rasterise (default: every label > 0 in ``region``).
        priority: ``"volume"`` (smaller inside volume wins an overlap) or a
            sequence of labels, highest priority first (labels not listed come
            after, by volume).
        threshold: ``|winding number|`` above which a voxel centre is inside.
    Returns:
        ``[I, J, K]`` uint8 label map (voxel frame), 0 = background.
    Raises:
        InputError: bad shapes, NaN vertices, a bad affine or priority.
    """
    v, f = check_mesh(vertices_world, faces, "vertices_world")
    fr = face_labels(region, len(v), f, "region")
    shape = tuple(int(s) for s in shape)
    if len(shape) != 3 or min(shape) < 1:
        raise InputError(f"shape: expected a 3D grid shape, got {shape}")
    check_affine(affine)
    labels = sorted({int(r) for r in np.unique(fr) if r > 0}) if structures is None else [int(s) for s in structures]
    bad = [s for s in labels if not 0 < s < 256]
    if bad:
        raise InputError(f"structures: labels must lie in 1..255, got {bad}")
    masks = {}
    for s in labels:
        fs = f[fr == s]
        if len(fs) == 0:
            log.warning("mesh_to_labels: structure %d has no faces; left empty", s)
            continue
        box, m = inside_mask(v, fs, shape, affine, threshold)
        if box is not None:
            masks[s] = (box, m)
    volume = {s: int(m.sum()) for s, (_, m) in masks.items()}
    if isinstance(priority, str):
        if priority != "volume":
            raise InputError(f"priority: expected 'volume' or a sequence of labels, got {priority!r}")
        order = sorted(masks, key=lambda s: (volume[s], s))
    else:
        listed = [int(p) for p in priority]
        order = [s for s in listed if s in masks] + sorted((s for s in masks if s not in listed), key=lambda s: (volume[s], s))
    out = np.zeros(shape, np.uint8)
    for s in reversed(order):  # lowest priority first; higher ones overwrite
        box, m = masks[s]
        out[box][m] = s
    return out
