"""How a scanner stores the phantom: voxel sizes per axis (thick slices) and axis codes.

The phantom is rendered on an isotropic RAS grid (:mod:`.subject`). Real images are
not: CT and MR have their own in-plane and slice spacings, and NIfTI files come in
many axis orders (LPS from DICOM, LAS from many converters, ...). This module takes
the rendered image and label map to what a scanner would have written:

1. **Thick slices.** Along an axis whose physical spacing (``params["scanner"]``)
   is coarser than the render grid's, the image is blurred by the slice profile
   (a Gaussian of FWHM one slice) and resampled at the slice centres; labels are
   taken at the nearest render voxel (a label map drawn on those slices). Axes finer
   than the render grid keep the render spacing: the render grid is the finest
   detail the phantom has.
2. **Axis codes.** The arrays are reoriented (:func:`heartkit.frames.reorient`: flips and
   permutations only) and the affine follows, so that every voxel keeps
   its world position (mm, RAS+).

World coordinates never change, so caps and ground-truth meshes (world mm) need
no conversion.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..frames import reorient

__all__ = ["physical_spacing", "thick_slices", "apply_scanner"]

#: FWHM -> Gaussian sigma
_FWHM = 2.0 * np.sqrt(2.0 * np.log(2.0))


def physical_spacing(scanner: dict, modality: str) -> np.ndarray:
    """``(3,)`` mm: the scanner's spacing along the render grid's ``(i, j, k)`` axes.

    CT slices are axial (along ``k``); an MR stack is taken along ``scanner["slice_axis"]``.
    """
    inplane, sl = scanner[f"{modality}_inplane_mm"], scanner[f"{modality}_slice_mm"]
    axis = 2 if modality == "ct" else int(scanner.get("slice_axis", 2))
    out = np.full(3, float(inplane))
    out[axis] = float(sl)
    return out


def thick_slices(image: np.ndarray, labels: np.ndarray, affine: np.ndarray, spacing) -> tuple:
    """Resample the axes whose wanted spacing is coarser than the grid's.

    Args:
        image: ``(I, J, K)`` float32 rendered image (voxel frame of ``affine``).
        labels: ``(I, J, K)`` uint8 label map on the same grid.
        affine: ``(4, 4)`` voxel -> world mm, axis-aligned (RAS render grid).
        spacing: ``(3,)`` wanted spacing (mm) per voxel axis.
    Returns:
        ``(image, labels, affine)``: fewer voxels along the coarse axes, the same first and
        last voxel centres (the field of view is kept), the affine's columns rescaled.
    """
    A = np.array(affine, float)
    grid = np.linalg.norm(A[:3, :3], axis=0)
    img, lab = image, labels
    for ax in range(3):
        want = float(spacing[ax])
        if want <= grid[ax] * 1.05:
            continue
        n = img.shape[ax]
        m = max(int(round((n - 1) * grid[ax] / want)) + 1, 2)
        pos = np.linspace(0.0, n - 1.0, m)  # new slice centres, in render voxels
        sigma = [0.0, 0.0, 0.0]
        sigma[ax] = (want / grid[ax]) / _FWHM
        blurred = ndimage.gaussian_filter(img, sigma, mode="nearest")
        lo = np.floor(pos).astype(int).clip(0, n - 2)
        t = (pos - lo).reshape([-1 if a == ax else 1 for a in range(3)])
        img = (np.take(blurred, lo, axis=ax) * (1 - t) + np.take(blurred, lo + 1, axis=ax) * t).astype(image.dtype)
        lab = np.take(lab, np.rint(pos).astype(int), axis=ax)
        A[:3, ax] *= (n - 1.0) / (m - 1.0)
    return img, lab, A


def apply_scanner(image, labels, affine, scanner: dict, modality: str) -> tuple:
    """Thick slices, then axis codes: ``(image, labels, affine)`` as the scanner stores them."""
    img, lab, aff = thick_slices(image, labels, affine, physical_spacing(scanner, modality))
    (img, lab), aff = reorient([img, lab], aff, scanner.get("axcodes", "RAS"))  # world positions kept
    return img, lab, aff
