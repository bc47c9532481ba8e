"""A binary mask's level-set surface (marching cubes), in world mm."""

from __future__ import annotations

import numpy as np

from ..errors import InputError, MeshError


def mask_window(mask, margin: int, clamp: bool = True, pad: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Crop a mask to its bounding box plus a margin, as a float32 array with zeros around it.

    The window is ``[min - margin, max + 1 + margin)`` per axis; with ``clamp`` it is cut to the
    volume first; then ``pad`` zero voxels are added on every side. Voxels of the window outside
    the volume are zero. With ``margin + pad >= 1`` the mask's surface is always closed.

    Args:
        mask: ``[I, J, K]`` bool, voxel frame, not empty.
        margin, clamp, pad: as above (voxels).
    Returns:
        ``(sub, origin)``: the float32 window and ``(3,)`` int64 voxel index of its element ``[0, 0, 0]``.
    """
    m = np.asarray(mask, bool)
    idx = np.argwhere(m)
    lo, hi = idx.min(0) - margin, idx.max(0) + 1 + margin
    if clamp:
        lo, hi = np.maximum(lo, 0), np.minimum(hi, m.shape)
    sub = np.zeros(tuple(hi - lo), np.float32)
    s_lo, s_hi = np.maximum(lo, 0), np.minimum(hi, m.shape)
    sub[tuple(slice(a - b, c - b) for a, c, b in zip(s_lo, s_hi, lo))] = m[tuple(slice(a, c) for a, c in zip(s_lo, s_hi))]
    if pad:
        sub = np.pad(sub, int(pad))
    return sub, lo - int(pad)


def mask_isosurface(mask, affine, margin: int = 3, clamp: bool = False, pad: int = 0, sigma: float = 0.0,
                    min_peak: float | None = None, allow_degenerate: bool = False, orient: bool = True,
                    name: str = "mask"):
    """The 0.5 level set of a (blurred) binary mask as a triangle surface in world mm, oriented outward.

    Steps: crop (:func:`mask_window`), optional Gaussian blur of ``sigma`` voxels (zeros outside),
    marching cubes at 0.5 (scikit-image), voxel -> world mm through ``affine`` and, with ``orient``,
    faces flipped when the enclosed signed volume is negative.

    Args:
        mask: ``[I, J, K]`` bool, voxel frame.
        affine: ``(4, 4)`` voxel -> world mm (RAS).
        margin, clamp, pad: the crop (:func:`mask_window`).
        sigma: Gaussian sigma in voxels (0: none).
        min_peak: with a blur, raise :class:`~heartkit.errors.MeshError` when the blurred peak is at or
            below this (a structure too thin to survive the blur); ``None``: no check.
        allow_degenerate: keep marching cubes' zero-area triangles.
        orient: make the faces outward here (callers that smooth or clean first orient afterwards).
        name: the structure, for messages.
    Returns:
        ``(V (n, 3) float64 world mm, F (f, 3) int64)``; may hold several components.
    Raises:
        InputError: an empty mask. MeshError: too thin (``min_peak``).
    """
    from scipy import ndimage
    from skimage.measure import marching_cubes

    from .volume import signed_volume

    m = np.asarray(mask, bool)
    if m.ndim != 3:
        raise InputError(f"{name}: expected a 3D mask, got shape {m.shape}")
    if not m.any():
        raise InputError(f"{name}: the mask has no voxels")
    sub, origin = mask_window(m, margin, clamp, pad)
    if sigma > 0:
        sub = ndimage.gaussian_filter(sub, sigma, mode="constant")
        if min_peak is not None and sub.max() <= min_peak:
            raise MeshError(f"{name} is too thin to give a surface after smoothing the mask (sigma {sigma} voxels)")
    v, f, _, _ = marching_cubes(sub, 0.5, allow_degenerate=allow_degenerate)
    A = np.asarray(affine, np.float64)
    V = (v + origin) @ A[:3, :3].T + A[:3, 3]
    F = f.astype(np.int64)
    if orient and signed_volume(V, F) < 0:
        F = np.ascontiguousarray(F[:, ::-1])
    return V, F
