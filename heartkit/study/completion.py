"""Shape completion: cut an image above an axial plane, and how far that moves the predicted mesh."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..labels import STRUCTURES

__all__ = ["superior_axis", "crop_top", "vertex_shift_mm"]


def superior_axis(affine) -> tuple[int, bool]:
    """The voxel axis closest to world superior (+z of RAS), and whether its index grows upwards.

    Args:
        affine: ``(4, 4)`` voxel -> world mm (RAS).
    Returns:
        ``(axis, increasing)``.
    """
    A = np.asarray(affine, np.float64)[:3, :3]
    z = A[2] / np.linalg.norm(A, axis=0)
    axis = int(np.argmax(np.abs(z)))
    return axis, bool(z[axis] > 0)


def crop_top(image, affine, fraction: float):
    """Remove the top ``fraction`` of an image's superior-inferior extent (the kept voxels keep their world mm).

    A CT that does not reach the top of the heart: slices above an axial plane are missing, so
    ``fraction`` of the image volume is gone.

    Args:
        image: ``[I, J, K]`` array, voxel frame.
        affine: ``(4, 4)`` voxel -> world mm (RAS).
        fraction: in ``[0, 1)``.
    Returns:
        ``(cropped [I', J', K'] array, its (4, 4) affine)``; unchanged for ``fraction = 0``.
    """
    a = np.asarray(image)
    if a.ndim != 3:
        raise InputError(f"image: expected a 3D array, got shape {a.shape}")
    if not 0.0 <= float(fraction) < 1.0:
        raise InputError(f"fraction: expected a share in [0, 1), got {fraction}")
    axis, up = superior_axis(affine)
    n = a.shape[axis]
    cut = int(round(float(fraction) * n))
    if cut == 0:
        return a, np.asarray(affine, np.float64)
    keep = [slice(None)] * 3
    keep[axis] = slice(0, n - cut) if up else slice(cut, n)
    B = np.asarray(affine, np.float64).copy()
    if not up:  # the first ``cut`` slices go: shift the origin so every kept voxel keeps its position
        B[:3, 3] = B[:3, 3] + B[:3, axis] * cut
    return a[tuple(keep)], B


def vertex_shift_mm(moved, reference, region) -> dict[str, float]:
    """Mean point-to-point distance between two predictions of one template, per structure and whole heart.

    Args:
        moved, reference: ``(n, 3)`` float world mm, the same template's vertices (vertex ids correspond).
        region: ``(n,)`` int structure label of each vertex (1..7).
    Returns:
        ``{structure name: mm, ..., "WH": mm}``.
    """

    d = np.linalg.norm(np.asarray(moved, np.float64) - np.asarray(reference, np.float64), axis=1)
    r = np.asarray(region)
    out = {name: float(d[r == lab].mean()) for lab, name in STRUCTURES.items() if np.any(r == lab)}
    out["WH"] = float(d.mean())
    return out
