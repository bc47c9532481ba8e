"""Volume mesh of the first phase with TetGen (libigl 2.6.3's ``igl.copyleft.tetgen``) and its quality.

TetGen runs with ``p`` (a piecewise-linear complex: the closed surface), ``q`` (radius-edge
bound), ``a`` (maximum volume, from ``--edge-mm``: the volume of a regular tetrahedron of that
edge, ``h^3 / (6 sqrt 2)``) and ``Y`` (no Steiner point on the surface), so the surface vertices
are the volume mesh's first nodes, unchanged, in order, and every surface triangle is a tet face.
"""

from __future__ import annotations

import numpy as np

from .._log import get_logger
from ..geometry import tet_volumes
from ..space.tets import tetrahedralize

log = get_logger(__name__)

__all__ = ["max_volume_for_edge", "tet_mesh", "tet_quality", "tets_of_faces"]


def max_volume_for_edge(edge_mm: float) -> float:
    """mm^3: the volume of a regular tetrahedron with edges ``edge_mm`` (mm)."""
    return float(edge_mm) ** 3 / (6.0 * np.sqrt(2.0))


def tet_mesh(vertices, faces, edge_mm: float, quality: float = 1.5, name: str = "surface"):
    """Tetrahedralise a closed surface.

    Args:
        vertices: ``(n, 3)`` float64 world mm; faces: ``(f, 3)`` int64, closed, manifold, outward.
        edge_mm: target edge length (sets the maximum tet volume).
        quality: TetGen's radius-edge ratio bound ``q``.
    Returns:
        ``(TV (t, 3) float64 world mm, TT (m, 4) int64 positively oriented)``, ``TV[:n] == vertices``.
    Raises:
        MeshError: an open or non-manifold surface, TetGen fails or moves the surface
            (:func:`heartkit.space.tets.tetrahedralize`, the kit's one TetGen call).
    """

    return tetrahedralize(vertices, faces, max_volume=max_volume_for_edge(edge_mm), quality=quality, name=name)


def tet_quality(TV, TT) -> dict:
    """Dihedral angles (degrees) and radius-edge ratios (circumradius / shortest edge) of a tet mesh."""
    TV, TT = np.asarray(TV, np.float64), np.asarray(TT, np.int64)
    P = TV[TT]  # (m, 4, 3)
    faces = [(1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1)]  # outward for positive tets, opposite vertex i
    N = np.stack([np.cross(P[:, j] - P[:, i], P[:, k] - P[:, i]) for i, j, k in faces], 1)
    N /= np.linalg.norm(N, axis=2, keepdims=True)
    dih = []
    for p in range(4):
        for q in range(p + 1, 4):
            dih.append(180.0 - np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", N[:, p], N[:, q]), -1, 1))))
    dih = np.stack(dih, 1)
    a = P[:, 0]
    B = P[:, 1:] - a[:, None]
    rhs = 0.5 * np.sum(B ** 2, 2)
    cc = np.linalg.solve(B, rhs[..., None])[..., 0]
    R = np.linalg.norm(cc, axis=1)
    edges = [np.linalg.norm(P[:, i] - P[:, j], axis=1) for i in range(4) for j in range(i + 1, 4)]
    ratio = R / np.min(np.stack(edges, 1), 1)
    return {"tets": int(len(TT)), "nodes": int(len(TV)),
            "min_dihedral_deg": float(dih.min()), "median_dihedral_deg": float(np.median(dih)),
            "max_dihedral_deg": float(dih.max()),
            "radius_edge_ratio_max": float(ratio.max()), "radius_edge_ratio_median": float(np.median(ratio)),
            "total_volume_mm3": float(tet_volumes(TV, TT).sum())}


def tets_of_faces(TT, faces) -> np.ndarray:
    """``(f,)`` int64: for each boundary triangle (node ids), the index of the tet it bounds (-1 if none)."""
    TT = np.asarray(TT, np.int64)
    F = np.asarray(faces, np.int64)
    onsurf = np.zeros(int(max(TT.max(), F.max())) + 1, bool)
    onsurf[F.ravel()] = True
    cand = np.flatnonzero(onsurf[TT].sum(1) >= 3)
    lut = {}
    for i, j, k in ((1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)):
        key = np.sort(TT[cand][:, [i, j, k]], 1)
        for t, kk in zip(cand.tolist(), map(tuple, key.tolist())):
            lut.setdefault(kk, t)
    return np.array([lut.get(tuple(sorted(f)), -1) for f in np.asarray(faces).tolist()], np.int64)
