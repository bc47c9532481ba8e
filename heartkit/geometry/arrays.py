"""Validate triangle-mesh arrays."""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def check_mesh(vertices, faces, vname: str = "vertices", fname: str = "faces") -> tuple[np.ndarray, np.ndarray]:
    """Validate a triangle mesh.

    Args:
        vertices: ``(n, 3)`` float, any frame.
        faces: ``(f, 3)`` int vertex ids (integral floats are accepted).
        vname, fname: the arguments' names, for error messages.
    Returns:
        ``(vertices float64 (n, 3), faces int64 (f, 3))``, C-contiguous.
    Raises:
        InputError: wrong shapes, NaN/inf coordinates, ids that are not integers or out of range.
    """
    v = np.asarray(vertices)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise InputError(f"{vname}: must be an (n, 3) array, got shape {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3:
        raise InputError(f"{fname}: must be an (f, 3) array of triangles, got shape {f.shape}")
    if f.size and not np.issubdtype(f.dtype, np.integer):
        if not np.all(np.isfinite(f)) or not np.all(f == np.round(f)):
            raise InputError(f"{fname}: must hold integer vertex ids")
    try:
        v = np.ascontiguousarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{vname}: not numeric ({v.dtype})") from None
    f = np.ascontiguousarray(f, dtype=np.int64)
    bad = ~np.isfinite(v)
    if bad.any():
        raise InputError(f"{vname}: {int(bad.any(1).sum())} vertices have NaN or infinite coordinates")
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise InputError(f"{fname}: vertex ids must lie in [0, {len(v)}), got [{f.min()}, {f.max()}]")
    return v, f


def as_faces(faces, name: str = "faces") -> np.ndarray:
    """``(f, 3)`` integer triangles as int64 (no copy when already int64); InputError otherwise."""
    F = np.asarray(faces)
    if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype, np.integer):
        raise InputError(f"{name}: expected an (f, 3) integer triangle array, got {F.shape} {F.dtype}")
    return F.astype(np.int64, copy=False)
