"""Least-squares plane of a point set."""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def fit_plane(points) -> tuple[np.ndarray, np.ndarray]:
    """The least-squares plane through ``points``: centroid and unit normal.

    The normal is the right singular vector of the centred points with the smallest singular
    value (total least squares); its sign is arbitrary.

    Args:
        points: ``(m, 3)`` float, ``m >= 3``, any frame.
    Returns:
        ``(centroid (3,), normal (3,))`` float64, the frame of ``points``.
    Raises:
        InputError: fewer than three points or a wrong shape.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 3:
        raise InputError(f"points: need an (m >= 3, 3) array, got shape {p.shape}")
    c = p.mean(0)
    n = np.linalg.svd(p - c, full_matrices=False)[2][-1]
    return c, n


def plane_distance(points, reduce: str = "mean") -> float:
    """Distance of ``(m, 3)`` points (``m >= 3``) to their least-squares plane, same units as the points.

    Args:
        points: ``(m, 3)`` float, any frame. reduce: ``"mean"`` (planarity) or ``"max"`` (worst point).
    """
    if reduce not in ("mean", "max"):
        raise InputError(f"reduce: expected 'mean' or 'max', got {reduce!r}")
    c, n = fit_plane(points)
    d = np.abs((np.asarray(points, np.float64) - c) @ n)
    return float(d.mean() if reduce == "mean" else d.max())
