"""Check a 4D series before predicting it: every phase on one voxel grid, at least two phases.

A series is either a folder of phase folders (``phase_00/image.nii.gz``,
``phase_01/image.nii.gz`` ..., as the phantom writes them) or one 4D NIfTI file
``[I, J, K, T]``. :func:`check_series` reads only the NIfTI headers (no voxel
data), so a bad series is refused before a network runs or anything is written
(:meth:`heartkit.prediction.Predictor.predict_series` calls it first, and
``heartkit predict`` writes its ``--out`` folder only after every input is predicted).

Refused, with a one-line error naming the offending file:

* a phase folder (``phase_<digits>``) without ``image.nii.gz`` (:class:`~heartkit.errors.MissingFileError`);
* a phase image that is unreadable or not 3D (:class:`~heartkit.errors.FileFormatError`);
* a phase whose shape or affine (voxel -> world mm, RAS) differs from the first
  phase's (:class:`~heartkit.errors.MismatchError`);
* fewer than two phases: one phase folder, or a 4D NIfTI with one frame
  (:class:`~heartkit.errors.InputError`, resp. :class:`~heartkit.errors.FileFormatError`).

A plain 3D NIfTI is accepted as a one-phase "series" (what ``predict_series`` has always done).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError, MismatchError, MissingFileError
from ..io.layout import IMAGE, phase_folders
from ..io.reading import existing
from ..io.nifti import read_nifti_header

__all__ = ["SeriesInfo", "check_series", "AFFINE_TOL_MM"]

#: largest difference (mm, any affine entry) between two phases' affines that still counts as the same grid
AFFINE_TOL_MM = 1e-4


@dataclass(frozen=True)
class SeriesInfo:
    """A checked series.

    Attributes:
        source: the folder or NIfTI file.
        kind: ``"folder"`` (phase folders), ``"nifti4d"`` or ``"nifti3d"`` (one volume).
        files: the phase images in phase order (``folder``), else ``(source,)``.
        n_phases: number of phases ``T``.
        shape: ``(I, J, K)`` voxels of every phase.
        affine: ``(4, 4)`` voxel -> world mm (RAS) of every phase (the first phase's).
    """

    source: Path
    kind: str
    files: tuple
    n_phases: int
    shape: tuple
    affine: np.ndarray


def _header(path: Path):
    h = read_nifti_header(path)
    return h.shape, h.affine


def _phase_dirs(folder: Path, image: str) -> list[Path]:
    phases = phase_folders(folder)
    if not phases:  # older layouts: any sub-folder holding an image
        phases = sorted(p for p in folder.iterdir() if p.is_dir() and (p / image).exists())
    return phases


def check_series(source, image: str = IMAGE, min_phases: int = 2) -> SeriesInfo:
    """Validate a series (folder of phase folders, or a 4D / 3D NIfTI) from its headers.

    Args:
        source: a folder holding ``phase_XX/<image>``, or a ``.nii`` / ``.nii.gz`` file.
        image: the image file name inside each phase folder.
        min_phases: fewest phases a folder or 4D file must have (a 3D file is always one phase).
    Returns:
        :class:`SeriesInfo`.
    Raises:
        MissingFileError: no such source, no phase folders, or a phase folder without its image.
        FileFormatError: an unreadable image, a phase image that is not 3D, a 4D file with too few frames.
        MismatchError: a phase whose shape or affine differs from the first phase's.
        InputError: a folder with fewer than ``min_phases`` phases.
    """
    source = existing(source)
    if source.is_dir():
        phases = _phase_dirs(source, image)
        if not phases:
            raise MissingFileError(f"{source}: no phase folders holding {image}")
        files = []
        for p in phases:
            f = p / image
            if not f.exists():
                raise MissingFileError(f"{f}: no such file (every phase folder of the series {source} needs its {image})")
            files.append(f)
        if len(files) < min_phases:
            raise InputError(f"{source}: a series needs at least {min_phases} phases, it has {len(files)} ({files[0]})")
        shape0 = affine0 = None
        for f in files:
            shape, affine = _header(f)
            if len(shape) == 4 and shape[3] == 1:
                shape = shape[:3]
            if len(shape) != 3:
                raise FileFormatError(f"{f}: a phase image must be 3D, got shape {shape}")
            if shape0 is None:
                shape0, affine0 = shape, affine
                continue
            if shape != shape0:
                raise MismatchError(f"{f}: shape {shape} differs from {files[0]}'s {shape0}; "
                                    "every phase of a series must share one voxel grid")
            d = float(np.abs(affine - affine0).max())
            if not d <= AFFINE_TOL_MM:
                raise MismatchError(f"{f}: affine differs from {files[0]}'s by up to {d:.4g} mm; "
                                    "every phase of a series must share one voxel grid")
        return SeriesInfo(source, "folder", tuple(files), len(files), shape0, affine0)
    shape, affine = _header(source)
    if len(shape) == 4:
        if shape[3] < min_phases:
            raise FileFormatError(f"{source}: a 4D NIfTI with {shape[3]} frame{'s' if shape[3] != 1 else ''} "
                                  f"(shape {shape}) is not a series; it needs at least {min_phases} frames "
                                  "(pass a single volume as a 3D image)")
        return SeriesInfo(source, "nifti4d", (source,), shape[3], shape[:3], affine)
    if len(shape) == 3:
        return SeriesInfo(source, "nifti3d", (source,), 1, shape, affine)
    raise FileFormatError(f"{source}: expected a 3D or 4D image, got {len(shape)}D with shape {shape}")
