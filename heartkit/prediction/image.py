"""Turn an image file or array into the network's input cube (Kong & Shadden 2022)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..frames import Cube
from ..io.layout import SUBJECT
from ..data.preprocess import BACKGROUND, guess_modality, normalize_intensity, sample_volume


@dataclass
class PreparedImage:
    """A volume ready for the network, with the way back to millimetres.

    Attributes:
        tensor: ``[1, 1, N, N, N]`` float32 torch tensor in ``[-1, 1]`` (cube array ``[i, j, k]``).
        cube: the :class:`~heartkit.frames.Cube` (grid frame <-> world mm).
        shape: the source image's 3D shape.
        affine: ``(4, 4)`` the source image's voxel -> world mm affine.
        modality: ``"ct"`` or ``"mr"``.
        name: where it came from (file name or "array").
    """

    tensor: "torch.Tensor"  # noqa: F821
    cube: Cube
    shape: tuple
    affine: np.ndarray
    modality: str
    name: str


def prepare_array(image, affine, size: int, modality: str | None = None, name: str = "image", fit: str = "max",
                  cube: Cube | None = None) -> PreparedImage:
    """Normalise and resample a 3D image array onto the model's input cube.

    Args:
        image: ``[I, J, K]`` float array, voxel frame (CT in HU, MR in a.u.).
        affine: ``(4, 4)`` voxel -> world mm (RAS).
        size: the model's input size ``N``.
        modality: ``"ct"`` / ``"mr"`` (default: guessed from the intensities).
        name: how errors refer to the image.
        fit: cube fit (:meth:`heartkit.frames.Cube.for_image`).
        cube: the cube to read instead (world mm, e.g. around a located heart, :mod:`heartkit.roi`);
            its size must be ``size``; voxels outside the image read as background.
    Returns:
        a :class:`PreparedImage`.
    """
    import torch

    a = np.asarray(image)
    if a.ndim != 3:
        raise InputError(f"{name}: expected a 3D image, got {a.ndim}D with shape {a.shape}")
    if modality is None:
        modality = guess_modality(a)
    norm = normalize_intensity(a, modality, name=name)
    if cube is None:
        cube = Cube.for_image(a.shape, affine, size, fit=fit)
    elif cube.size != size:
        raise InputError(f"cube: has {cube.size} voxels per axis, the model takes {size}")
    vol = sample_volume(norm, affine, cube, order=1, cval=BACKGROUND)
    t = torch.from_numpy(np.ascontiguousarray(vol, dtype=np.float32))[None, None]
    return PreparedImage(t, cube, tuple(a.shape), np.asarray(affine, np.float64), modality, name)


def read_modality(image_path) -> str | None:
    """The modality recorded in a phantom's ``subject.json`` next to ``image_path`` (or None)."""
    import json

    p = Path(image_path).parent / SUBJECT
    if p.exists():
        try:
            m = json.loads(p.read_text()).get("modality")
            return str(m).lower() if m else None
        except (OSError, ValueError):
            return None
    return None
