"""Barycentric interpolation of tet-vertex values onto arbitrary points, as a sparse matrix.

A point inside the tet mesh gets the barycentric coordinates of its tet (found
with libigl's AABB tree, ``igl.in_element``): a linear function on the tet
vertices is reproduced exactly, so W interpolated this way keeps partition of
unity and linear precision. A point outside gets the nearest tet's weights:
``outside="clamp"`` (default, as the original) uses the barycentrics of the
closest point on the tet mesh's boundary (non-negative, bounded, but linear
precision is lost there by the distance to the mesh); ``"extrapolate"`` uses
the nearest boundary tet's unclamped barycentrics (linear precision kept,
weights may grow with the distance).

The method: docs/method.md §3.7.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .._log import get_logger

log = get_logger(__name__)


def tet_barycentric(points, a, b, c, d) -> np.ndarray:
    """Barycentric coordinates of ``points`` ``(m, 3)`` in tets with corners ``a..d`` ``(m, 3)`` -> ``(m, 4)``."""
    M = np.stack([b - a, c - a, d - a], axis=-1)  # (m, 3, 3)
    lam = np.linalg.solve(M, (points - a)[..., None])[..., 0]
    return np.column_stack([1.0 - lam.sum(1), lam])


def barycentric_matrix(tet_vertices, tets, points, outside: str = "clamp"):
    """Sparse interpolation matrix from tet-mesh vertices to points.

    Args:
        tet_vertices: ``(t, 3)`` float64 (grid frame for heartkit).
        tets: ``(m, 4)`` int64.
        points: ``(p, 3)`` float64, same frame.
        outside: ``"clamp"`` or ``"extrapolate"`` for points outside every tet.
    Returns:
        ``(B, info)``: ``B`` ``(p, t)`` scipy CSR float64 with 4 entries per row
        summing to 1 (``B @ f`` interpolates per-vertex values ``f``), and
        ``info`` = ``{"outside": int count, "max_outside_distance": float}``.
    """
    import igl
    import scipy.sparse as sp

    if outside not in ("clamp", "extrapolate"):
        raise InputError(f"outside: must be 'clamp' or 'extrapolate', got {outside!r}")
    TV = np.ascontiguousarray(tet_vertices, dtype=np.float64)
    TT = np.ascontiguousarray(tets, dtype=np.int64)
    P = np.ascontiguousarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3:
        raise InputError(f"points: expected (p, 3), got {P.shape}")
    if not np.all(np.isfinite(P)):
        raise InputError("points: contain NaN or infinite values")
    tree = igl.AABB()
    tree.init(TV, TT)
    tet = np.asarray(igl.in_element(TV, TT, P, tree), dtype=np.int64).ravel()
    out = np.flatnonzero(tet < 0)
    q = P.copy()
    maxd = 0.0
    if len(out):
        BF, J, _ = igl.boundary_facets(TT)
        BF, J = np.asarray(BF, np.int64), np.asarray(J, np.int64).ravel()
        d2, fi, closest = igl.point_mesh_squared_distance(P[out], TV, BF)
        tet[out] = J[np.asarray(fi).ravel()]
        maxd = float(np.sqrt(np.max(d2)))
        if outside == "clamp":
            q[out] = closest
    corners = TT[tet]
    lam = tet_barycentric(q, *(TV[corners[:, i]] for i in range(4)))
    if len(out) and outside == "clamp":
        lam[out] = np.clip(lam[out], 0.0, None)
        lam[out] /= lam[out].sum(1, keepdims=True)
    rows = np.repeat(np.arange(len(P)), 4)
    B = sp.csr_matrix((lam.ravel(), (rows, corners.ravel())), shape=(len(P), len(TV)))
    if len(out):
        log.info("barycentric interpolation: %d of %d points outside the tet mesh (at most %.3g away), %s", len(out), len(P), maxd, outside)
    return B, {"outside": int(len(out)), "max_outside_distance": maxd}
