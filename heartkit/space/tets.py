"""Tetrahedralise a closed manifold surface with TetGen (through libigl), keeping the surface.

The original HeartDeformNets called TetGen with ``q0.5a5e-7YV`` in its
``[0, 1]`` frame: a maximum tet volume of about one voxel of its 128 grid,
and ``Y`` so that no Steiner point is added on the surface. In the grid frame
(``g = 2 x - 1``) that voxel is ``(2 / 128)^3 = 3.8e-6``, the default here.

The method: docs/method.md §3.2 (why a tet mesh).
"""

from __future__ import annotations

import os
import tempfile

import numpy as np

from ..errors import InputError, MeshError
from ..geometry import check_surface, signed_volume, tet_volumes
from .._log import get_logger

log = get_logger(__name__)

#: one voxel of a 128 grid over [-1, 1]^3, in grid units cubed
DEFAULT_MAX_VOLUME = (2.0 / 128.0) ** 3


def max_volume_for(vertices, faces, target_vertices: int) -> float:
    """A TetGen maximum tet volume that gives about ``target_vertices`` tet vertices.

    Empirical (TetGen ``q1.414``, ``Y``): the mean tet volume is about 0.57 of
    the maximum and there are about 0.145 interior vertices per tet.

    Args:
        vertices / faces: the closed surface (``(n, 3)`` float, ``(f, 3)`` int).
        target_vertices: wanted total (surface + interior) vertex count.
    Returns:
        max tet volume in the vertices' units cubed.
    """
    V = np.asarray(vertices, dtype=np.float64)
    vol = abs(signed_volume(V, faces))
    interior = max(int(target_vertices) - len(V), len(V) // 4, 1)
    return vol / (0.57 * interior / 0.145)


def tetrahedralize(
    vertices,
    faces,
    max_volume: float | None = None,
    quality: float = 1.414,
    name: str = "surface",
    target_vertices: int | None = None,
    points=None,
):
    """Tet mesh of the solid bounded by a closed manifold surface.

    Args:
        vertices: ``(n, 3)`` float64 surface vertices (grid frame for heartkit).
        faces: ``(f, 3)`` int64 triangles; one closed, manifold, outward surface
            (several disjoint closed surfaces also work).
        max_volume: largest tet volume, in the vertices' units cubed
            (default :data:`DEFAULT_MAX_VOLUME`, one 128-grid voxel in the grid frame).
        quality: TetGen's radius-edge bound (``q``); ``0`` turns quality refinement off.
        name: what the surface is, for error messages.
        target_vertices: when ``max_volume`` is ``None``, choose it to get about
            this many tet vertices (:func:`max_volume_for`).
        points: optional ``(p, 3)`` float64 points strictly inside the surface
            that must be tet vertices (heartkit's handles): TetGen inserts them.
    Returns:
        ``(TV, TT)``: ``(t, 3)`` float64 tet vertices and ``(m, 4)`` int64
        positively oriented tets. ``TV`` starts with the surface's vertices,
        then ``points``, unchanged and in order (``TV[n + i] == points[i]``).
    Raises:
        MeshError: the surface is open, non-manifold or inconsistently oriented
            (the message names the edges), or TetGen fails (self-intersections).
    """
    import igl.copyleft.tetgen as tg

    V = np.ascontiguousarray(vertices, dtype=np.float64)
    F = np.ascontiguousarray(faces, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3:
        raise InputError(f"vertices: expected (n, 3), got {V.shape}")
    if max_volume is None:
        max_volume = max_volume_for(V, F, target_vertices) if target_vertices else DEFAULT_MAX_VOLUME
    max_volume = float(max_volume)
    if not max_volume > 0:
        raise InputError(f"max_volume: must be > 0, got {max_volume}")
    check_surface(V, F, name=name, genus=None, components=None)
    P = np.zeros((0, 3)) if points is None else np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    if len(P):
        import igl

        w = np.asarray(igl.fast_winding_number(V, F, P))
        out = np.flatnonzero(w < 0.5)
        if len(out):
            raise MeshError(f"points: {len(out)} points lie outside the {name} (e.g. index {out[:5].tolist()}); they cannot be tet vertices")
    n_keep = len(V) + len(P)
    flags = f"pq{quality:g}a{max_volume:.6g}YQ" if quality else f"pa{max_volume:.6g}YQ"
    cwd = os.getcwd()
    try:
        with tempfile.TemporaryDirectory(prefix="heartkit-tetgen-") as tmp:
            os.chdir(tmp)  # TetGen drops debug files into the working folder when it fails
            try:
                out = tg.tetrahedralize(np.vstack([V, P]), F, flags=flags)
            finally:
                os.chdir(cwd)
    except Exception as e:  # TetGen raises on self-intersections and the like
        raise MeshError(f"{name}: TetGen failed ({type(e).__name__}: {e}); the surface may self-intersect: remesh it") from None
    TV, TT = np.asarray(out[0], np.float64), np.asarray(out[1], np.int64)
    if len(TT) == 0 or len(TV) < n_keep:
        raise MeshError(f"{name}: TetGen produced no tets (flags {flags!r}); the surface may self-intersect: remesh it")
    if not np.array_equal(TV[:n_keep], np.vstack([V, P])):
        raise MeshError(f"{name}: TetGen moved input vertices (flags {flags!r}); expected Y to keep them")
    neg = tet_volumes(TV, TT) < 0
    TT[neg] = TT[neg][:, [0, 2, 1, 3]]
    used = np.zeros(len(TV), bool)
    used[TT.ravel()] = True
    if not used[:n_keep].all():
        bad = np.flatnonzero(~used[:n_keep])
        raise MeshError(f"{name}: TetGen left input vertices {bad[:5].tolist()} out of every tet (duplicates or points too close?)")
    if not used.all():  # drop Steiner vertices no tet uses
        new = np.cumsum(used) - 1
        TV, TT = TV[used], new[TT]
    log.info("tetrahedralize %s: %d vertices, %d tets (flags %s)", name, len(TV), len(TT), flags)
    return TV, TT
