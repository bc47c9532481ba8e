"""Euclidean farthest-point sampling."""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def farthest_points(points, count: int, start: int = 0) -> np.ndarray:
    """Greedy Euclidean farthest-point sampling.

    Starts at ``start`` and always takes the point farthest (straight-line distance) from
    those taken. (:func:`heartkit.space.handles.farthest_point_sampling` is the version along a
    surface's edges, used for the deformation space's handles.)

    Args:
        points: ``(n, 3)`` float, any frame. count: how many, in ``[1, n]``. start: first id.
    Returns:
        ``(count,)`` int64 ids into ``points``, in the order taken.
    """
    P = np.asarray(points, float)
    if not 1 <= count <= len(P):
        raise InputError(f"count: must be in [1, {len(P)}], got {count}")
    ids = [int(start)]
    d = np.linalg.norm(P - P[start], axis=1)
    for _ in range(count - 1):
        i = int(np.argmax(d))
        ids.append(i)
        d = np.minimum(d, np.linalg.norm(P - P[i], axis=1))
    return np.array(ids, np.int64)
