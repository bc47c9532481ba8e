"""Point sets and displacement fields: least-squares planes, an in-plane basis, farthest points, a deformation's reach."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .connectivity import mesh_edges

__all__ = ["fit_plane", "plane_distance", "plane_basis", "farthest_points", "deformation_spread"]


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


def plane_basis(normal) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ``(e1, e2)`` spanning the plane normal to ``normal``, with ``e1 x e2`` along ``normal``.

    ``e1 = unit(n x a)`` with ``a`` the x axis, or the y axis when ``n`` is within 30 degrees of x
    (``|n x x| < 0.5``); ``e2 = n x e1``.

    Args:
        normal: ``(3,)`` float unit vector, any frame.
    Returns:
        ``(e1 (3,), e2 (3,))`` float64, the frame of ``normal``.
    """
    n = np.asarray(normal, np.float64).reshape(3)
    a = np.cross(n, [1.0, 0.0, 0.0])
    if np.linalg.norm(a) < 0.5:
        a = np.cross(n, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    return a, np.cross(n, a)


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


def deformation_spread(rest, deformed, center, faces=None, threshold: float = 0.05) -> dict:
    """How far a deformation's displacement reaches from where it was applied.

    Args:
        rest: ``(n, 3)`` float rest vertex positions (any frame, e.g. grid or world mm).
        deformed: ``(n, 3)`` float deformed positions, same frame.
        center: ``(3,)`` the point the deformation was applied at (same frame).
        faces: optional ``(f, 3)`` int triangles, for the edge-gradient measure.
        threshold: a vertex counts as moved when ``|u| > threshold * peak``.
    Returns:
        dict of floats, lengths in the input's units:
        ``peak`` (max ``|u|``), ``at_center`` (``|u|`` at the vertex nearest ``center``),
        ``mean_distance`` (displacement-weighted mean distance from ``center``:
        ``sum |u_i| d_i / sum |u_i|``), ``r_half`` (95th percentile distance from
        ``center`` of vertices with ``|u| >= peak / 2``), ``moved_fraction``
        (fraction of vertices with ``|u| > threshold * peak``), and with ``faces``
        ``max_gradient`` (max over edges of ``|u_i - u_j| / |x_i - x_j|``, unitless:
        how sharply the displacement changes).
    """
    X = np.asarray(rest, dtype=np.float64)
    Y = np.asarray(deformed, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] != 3 or Y.shape != X.shape:
        raise InputError(f"deformed: expected the shape of rest {X.shape}, got {Y.shape}")
    c = np.asarray(center, dtype=np.float64).reshape(3)
    u = Y - X
    mag = np.linalg.norm(u, axis=1)
    d = np.linalg.norm(X - c, axis=1)
    peak = float(mag.max()) if len(mag) else 0.0
    out = {"peak": peak, "at_center": float(mag[np.argmin(d)])}
    if peak <= 0:
        out.update(mean_distance=0.0, r_half=0.0, moved_fraction=0.0)
    else:
        out["mean_distance"] = float((mag * d).sum() / mag.sum())
        out["r_half"] = float(np.percentile(d[mag >= 0.5 * peak], 95))
        out["moved_fraction"] = float((mag > threshold * peak).mean())
    if faces is not None:
        e = mesh_edges(faces)
        le = np.linalg.norm(X[e[:, 0]] - X[e[:, 1]], axis=1)
        du = np.linalg.norm(u[e[:, 0]] - u[e[:, 1]], axis=1)
        ok = le > 0
        out["max_gradient"] = float((du[ok] / le[ok]).max()) if ok.any() else 0.0
    return out
