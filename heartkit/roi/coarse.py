"""The localiser's input: the whole image on a coarse isotropic cube, anti-aliased."""

from __future__ import annotations

import numpy as np

from ..frames import Cube
from ..data.preprocess import sample_volume

__all__ = ["COARSE_SIZE", "coarse_cube", "coarse_volume"]

#: voxels per axis of the localiser's cube (8.5 mm voxels over a 400 mm field)
COARSE_SIZE = 48


def coarse_cube(shape, affine, size: int = COARSE_SIZE) -> Cube:
    """The cube over an image's whole field of view (its longest extent), ``size`` voxels per axis.

    Args:
        shape: the image's 3D shape. affine: ``(4, 4)`` voxel -> world mm (RAS). size: voxels per axis.
    Returns:
        :class:`~heartkit.frames.Cube` (world mm, RAS axes).
    """
    return Cube.for_image(shape, affine, size, fit="max")


def coarse_volume(volume, affine, cube: Cube, order: int = 1, cval: float = -1.0) -> np.ndarray:
    """Resample a volume onto a coarse cube: block means first (no aliasing of fine detail), then trilinear.

    Along each image axis, blocks of ``floor(cube spacing / voxel spacing)`` voxels are averaged
    (a box filter about one coarse voxel wide; none where the image is already as coarse), then the
    block grid is sampled at the cube's voxel centres. Block means keep the pass fast on a full CT
    (one pass over the voxels: ``benchmarks/inference.py``), and the same function makes the
    localiser's training inputs, so it sees the same kind of input at any resolution.

    Args:
        volume: ``[I, J, K]`` float array (normalised intensities, or a 0/1 mask), voxel frame of ``affine``.
        affine: ``(4, 4)`` voxel -> world mm (RAS).
        cube: the coarse :class:`~heartkit.frames.Cube`.
        order: interpolation order (1 linear).
        cval: value outside the image (the normalised background, -1).
    Returns:
        ``[N, N, N]`` float32 on ``cube``'s array ``[i, j, k]``.
    """

    v = np.asarray(volume, np.float32)
    A = np.asarray(affine, np.float64)
    spacing = np.linalg.norm(A[:3, :3], axis=0)
    f = np.maximum(1, np.floor(cube.spacing / spacing)).astype(np.int64)
    f = np.minimum(f, np.maximum(1, np.array(v.shape) // 2))
    if np.any(f > 1):
        n = (np.array(v.shape) // f) * f
        for ax in (0, 1, 2):  # one axis at a time, leading axis first: the big first sum reads contiguous slabs
            v = v[(slice(None),) * ax + (slice(0, int(n[ax])),)]
            if f[ax] > 1:
                shape = v.shape[:ax] + (n[ax] // f[ax], int(f[ax])) + v.shape[ax + 1:]
                v = np.ascontiguousarray(v).reshape(shape).sum(axis=ax + 1, dtype=np.float32)
        v = v / float(np.prod(f))
        B = A.copy()
        B[:3, :3] = A[:3, :3] * f  # block (a, b, c) spans voxels f * (a, b, c) .. f * (a, b, c) + f - 1
        B[:3, 3] = A[:3, :3] @ ((f - 1) / 2.0) + A[:3, 3]
        A = B
    return sample_volume(v, A, cube, order=order, cval=cval, dtype=np.float32)
