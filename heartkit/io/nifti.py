"""NIfTI volumes with clear errors. Arrays are indexed ``a[i, j, k]`` (voxel frame)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError, MissingFileError
from .atomic import atomic_path


def _load(path: Path):
    """The nibabel image of ``path`` (header read, voxel data not yet), with heartkit's errors."""
    import nibabel as nib

    if not path.exists():
        raise MissingFileError(f"{path}: no such file")
    try:
        return nib.load(str(path))
    except Exception as e:  # nibabel raises many kinds; all mean "not a readable NIfTI"
        raise FileFormatError(f"{path}: not a readable NIfTI file ({type(e).__name__}: {e})") from None


@dataclass(frozen=True)
class NiftiHeader:
    """What a NIfTI header says, without the voxel data.

    Attributes:
        shape: stored voxel counts ``(I, J, K)`` or ``(I, J, K, T)`` as ints (a trailing 4th axis of 1 is kept).
        affine: ``(4, 4)`` float64 voxel -> world (mm, RAS) map.
        time_step_s: seconds between frames of a 4D file (``pixdim[4]`` in its ``xyzt_units``);
            ``None`` when not positive or the unit is unknown.
    """

    shape: tuple
    affine: np.ndarray
    time_step_s: float | None


def read_nifti_header(path) -> NiftiHeader:
    """Read a NIfTI file's header alone (no voxel data), with :func:`read_nifti`'s errors.

    Args:
        path: ``.nii`` or ``.nii.gz`` file.
    Returns:
        :class:`NiftiHeader`.
    Raises:
        MissingFileError, FileFormatError (unreadable or truncated header).
    """
    path = Path(path)
    img = _load(path)
    try:
        shape = tuple(int(s) for s in img.shape)
        affine = np.asarray(img.affine, np.float64)
        dt = float(img.header["pixdim"][4])
        scale = {"sec": 1.0, "msec": 1e-3, "usec": 1e-6}.get(img.header.get_xyzt_units()[1])
    except Exception as e:  # nibabel raises many kinds; all mean "not a readable NIfTI"
        raise FileFormatError(f"{path}: not a readable NIfTI file ({type(e).__name__}: {e})") from None
    return NiftiHeader(shape, affine, dt * scale if dt > 0 and scale is not None else None)


def read_nifti(path, ndim: int | tuple[int, ...] = 3, dtype=None, allow_nonfinite: bool = False):
    """Read a NIfTI file.

    Args:
        path: ``.nii`` or ``.nii.gz`` file.
        ndim: accepted dimensionalities (3, or (3, 4) for a 4D series).
        dtype: cast the data to this dtype (default: keep the stored one, scaled).
        allow_nonfinite: accept NaN / inf voxels (default: refuse them).
    Returns:
        ``(data, affine)``: ``data`` an array indexed ``[i, j, k(, t)]``;
        ``affine`` the ``(4, 4)`` float64 voxel -> world (mm, RAS) map.
    Raises:
        MissingFileError, FileFormatError (unreadable, truncated, wrong
        dimensionality, non-finite voxels).
    """
    path = Path(path)
    img = _load(path)
    try:
        data = np.asanyarray(img.dataobj)
    except Exception as e:  # nibabel raises many kinds; all mean "not a readable NIfTI"
        raise FileFormatError(f"{path}: not a readable NIfTI file ({type(e).__name__}: {e})") from None
    dims = (ndim,) if isinstance(ndim, int) else tuple(ndim)
    if data.ndim == 4 and data.shape[3] == 1 and 3 in dims:
        data = data[..., 0]
    if data.ndim not in dims:
        raise FileFormatError(f"{path}: expected a {' or '.join(map(str, dims))}D image, got {data.ndim}D with shape {data.shape}")
    if dtype is not None:
        data = data.astype(dtype)
    if not allow_nonfinite and np.issubdtype(data.dtype, np.floating) and not np.all(np.isfinite(data)):
        n = int((~np.isfinite(data)).sum())
        raise FileFormatError(f"{path}: {n} voxels are NaN or infinite")
    affine = np.asarray(img.affine, dtype=np.float64)
    if not np.all(np.isfinite(affine)) or abs(np.linalg.det(affine[:3, :3])) < 1e-12:
        raise FileFormatError(f"{path}: its affine is not a finite invertible matrix")
    return data, affine


def write_nifti(path, data, affine, dtype=None) -> Path:
    """Write ``data`` with ``affine`` (voxel -> world mm, RAS) to ``path`` atomically.

    Args:
        path: destination (``.nii.gz`` compresses).
        data: array ``[i, j, k(, t)]``.
        affine: ``(4, 4)``.
        dtype: stored dtype (e.g. ``np.int16`` for CT HU, ``np.uint8`` for labels).
    """
    import nibabel as nib

    data = np.asarray(data)
    if data.ndim not in (3, 4):
        raise InputError(f"data: expected a 3D or 4D array, got shape {data.shape}")
    affine = np.asarray(affine, dtype=np.float64)
    if affine.shape != (4, 4):
        raise InputError(f"affine: expected 4x4, got {affine.shape}")
    if dtype is not None:
        data = data.astype(dtype)
    img = nib.Nifti1Image(data, affine)
    img.set_qform(affine, code=1)
    img.set_sform(affine, code=1)
    img.header.set_xyzt_units("mm", "sec")
    with atomic_path(path) as tmp:
        nib.save(img, str(tmp))
    return Path(path)
