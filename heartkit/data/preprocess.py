"""Pre-processing to the model's cube: resampling and intensity normalisation (Kong & Shadden 2022).

Resampling goes cube voxel -> grid -> (optional augmentation map) -> world mm ->
image voxel and reads the image there with :func:`scipy.ndimage.map_coordinates`
(linear for images, nearest for label maps), so an image is interpolated once
whatever augmentation is applied.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..frames import Cube, world_to_grid
from ..frames import check_affine

__all__ = [
    "CT_WINDOW",
    "MR_PERCENTILES",
    "BACKGROUND",
    "MODALITIES",
    "normalize_intensity",
    "cube_grid_points",
    "sample_volume",
    "sample_at",
    "grid_to_voxel_coords",
    "points_to_grid",
    "cube_for_box",
    "guess_modality",
]

#: CT window in HU mapped to [-1, 1].
CT_WINDOW = (-750.0, 750.0)
#: MR: percentiles of the image mapped to [-1, 1].
MR_PERCENTILES = (20.0, 99.0)
#: normalised value of "no image here" (outside the field of view, cropped away).
BACKGROUND = -1.0
MODALITIES = ("ct", "mr")


def check_modality(modality, name: str = "modality") -> str:
    m = str(modality).lower()
    if m not in MODALITIES:
        raise InputError(f"{name}: expected one of {MODALITIES}, got {modality!r}")
    return m


def normalize_intensity(image, modality: str, name: str = "image") -> np.ndarray:
    """Map raw intensities to ``[-1, 1]``.

    CT: clip HU to :data:`CT_WINDOW` ([-750, 750]) and scale linearly.
    MR: clip to the image's 20th-99th percentiles and scale linearly.

    Args:
        image: ``[I, J, K]`` array, voxel frame; CT in HU, MR in arbitrary units.
        modality: ``"ct"`` or ``"mr"``.
        name: what to call the image in errors (a file name).
    Returns:
        ``[I, J, K]`` float32 in ``[-1, 1]``.
    """
    a = np.asarray(image, dtype=np.float32)
    if a.ndim != 3:
        raise InputError(f"{name}: expected a 3D image, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: {int((~np.isfinite(a)).sum())} voxels are NaN or infinite")
    m = check_modality(modality)
    if m == "ct":
        lo, hi = CT_WINDOW
    else:
        lo, hi = (float(v) for v in np.percentile(a, MR_PERCENTILES))
        if not hi > lo:
            raise InputError(f"{name}: MR image has no contrast between its {MR_PERCENTILES} percentiles ({lo} .. {hi})")
    out = (np.clip(a, lo, hi) - lo) * np.float32(2.0 / (hi - lo)) - np.float32(1.0)
    return out.astype(np.float32, copy=False)


def guess_modality(image) -> str:
    """Best guess of the modality of a raw image: CT when it holds air-like HU (min <= -500), else MR."""
    return "ct" if float(np.min(image)) <= -500.0 else "mr"


def cube_grid_points(size: int) -> np.ndarray:
    """Grid-frame coordinates of a cube's voxel centres.

    Args:
        size: voxels per axis.
    Returns:
        ``(size**3, 3)`` float64, grid frame, in C order of an ``[size, size, size]`` array
        (so ``values.reshape(size, size, size)`` is indexed ``[i, j, k]``).
    """
    t = np.linspace(-1.0, 1.0, int(size))
    g = np.stack(np.meshgrid(t, t, t, indexing="ij"), axis=-1)
    return g.reshape(-1, 3)


def grid_to_voxel_coords(grid_points, cube: Cube, affine) -> np.ndarray:
    """Grid-frame points of ``cube`` -> continuous voxel indices of an image with ``affine``.

    One composed affine map (grid -> world mm -> voxel), so it is cheap for a whole cube.

    Args:
        grid_points: ``(n, 3)`` float, grid frame of ``cube``.
        cube: the :class:`~heartkit.frames.Cube`.
        affine: ``(4, 4)`` voxel -> world mm of the image.
    Returns:
        ``(3, n)`` float64 voxel coordinates (the layout ``map_coordinates`` takes).
    """

    A = check_affine(affine)
    Ainv = np.linalg.inv(A[:3, :3])
    M = Ainv * (cube.extent / 2.0)  # grid -> voxel linear part
    t = Ainv @ (np.asarray(cube.center) - A[:3, 3])
    g = np.asarray(grid_points, dtype=np.float64)
    return M @ g.T + t[:, None]


def sample_at(volume, vox, order: int = 1, cval: float = 0.0, dtype=None) -> np.ndarray:
    """Read ``volume`` at voxel coordinates ``vox`` (``(3, n)``): linear (``order=1``) or nearest (0).

    Returns ``(n,)`` values; float32 for ``order > 0``, ``volume``'s dtype for 0 unless ``dtype``.
    """
    from scipy.ndimage import map_coordinates

    vol = np.asarray(volume)
    if dtype is None:
        dtype = np.float32 if order > 0 else vol.dtype
    src = vol.astype(np.float32, copy=False) if order > 0 else vol
    return map_coordinates(src, vox, order=order, mode="constant", cval=cval, prefilter=False, output=dtype)


def sample_volume(volume, affine, cube: Cube, grid_points=None, order: int = 1, cval: float = 0.0, dtype=None) -> np.ndarray:
    """Read ``volume`` at grid-frame points of ``cube`` (default: the cube's voxel centres).

    Args:
        volume: ``[I, J, K]`` array, voxel frame of ``affine``.
        affine: ``(4, 4)`` voxel -> world mm of ``volume``.
        cube: the :class:`~heartkit.frames.Cube` whose grid frame ``grid_points`` use.
        grid_points: ``(cube.size**3, 3)`` float grid-frame points (e.g. mapped through an
            augmentation); default :func:`cube_grid_points` ``(cube.size)``.
        order: 1 linear (images), 0 nearest (label maps).
        cval: value outside the volume.
        dtype: output dtype (default: float32 for ``order > 0``, ``volume``'s dtype for 0).
    Returns:
        ``[N, N, N]`` array on the cube (``N = cube.size``), indexed ``[i, j, k]``.
    """
    vol = np.asarray(volume)
    if vol.ndim != 3:
        raise InputError(f"volume: expected a 3D array, got shape {vol.shape}")
    N = cube.size
    g = cube_grid_points(N) if grid_points is None else np.asarray(grid_points, dtype=np.float64)
    if g.shape != (N**3, 3):
        raise InputError(f"grid_points: expected ({N**3}, 3) for a {N}^3 cube, got {g.shape}")
    return sample_at(vol, grid_to_voxel_coords(g, cube, affine), order, cval, dtype).reshape(N, N, N)


def cube_for_box(lo, hi, size: int) -> Cube:
    """The isotropic cube centred on a world-mm box (covering its longest side).

    Args:
        lo, hi: ``(3,)`` world mm (RAS) corners of the box (voxel centres to cover).
        size: voxels per axis.
    Returns:
        a :class:`~heartkit.frames.Cube` (use instead of ``Cube.for_image`` to crop to a region).
    """
    lo = np.asarray(lo, np.float64)
    hi = np.asarray(hi, np.float64)
    if lo.shape != (3,) or hi.shape != (3,) or not np.all(hi > lo):
        raise InputError(f"box: expected two (3,) corners with hi > lo, got {lo.tolist()} / {hi.tolist()}")
    return Cube(tuple((lo + hi) / 2.0), float(np.max(hi - lo)), int(size))


def points_to_grid(points_world, cube: Cube) -> np.ndarray:
    """World mm points -> the grid frame of ``cube`` (float32).

    Args:
        points_world: ``(m, 3)`` world mm (RAS).
        cube: the sample's :class:`~heartkit.frames.Cube`.
    Returns:
        ``(m, 3)`` float32 grid frame.
    """
    return world_to_grid(points_world, cube).astype(np.float32)
