"""Make each predicted phase simulation-ready: planar caps, no self-intersections.

* :func:`snap_caps` moves every cap's vertices onto the cap's least-squares plane (the
  vertices of the cap's rim move with it, so the wall follows). A cap that is folded
  (its faces do not all face one way after the projection) or far from flat (vertices
  further than ``max_rel`` x its radius from the plane) cannot be made planar: MeshError.
* :func:`remove_self_intersections` finds crossing faces with libigl's exact predicates and
  smooths the vertices of those faces and ``rings`` rings around them (umbrella Laplacian,
  cap vertices held), a few rounds, until none cross; it reports the faces it touched.
"""

from __future__ import annotations

import numpy as np

from .._log import get_logger
from ..errors import MeshError
from ..geometry import face_normals, fit_plane, plane_distance, vertex_neighbors
from ..geometry import self_intersecting_faces

log = get_logger(__name__)

__all__ = ["snap_caps", "remove_self_intersections", "cap_planarity"]


def cap_planarity(vertices, faces, face_id) -> dict[int, float]:
    """``{ModelFaceID: max distance (vertices' units) of the cap's vertices to their least-squares plane}`` for ids >= 2."""
    V, F, fid = np.asarray(vertices, np.float64), np.asarray(faces), np.asarray(face_id)
    return {int(k): plane_distance(V[np.unique(F[fid == k])], "max") for k in np.unique(fid) if k >= 2}


def snap_caps(vertices, faces, face_id, names=None, where: str = "mesh", max_rel: float = 0.25):
    """Project each cap (``ModelFaceID >= 2``) onto its best-fit plane.

    Args:
        vertices: ``(n, 3)`` float64, world mm.
        faces: ``(f, 3)`` int64; face_id: ``(f,)`` int ModelFaceID (1 = wall).
        names: face names by ModelFaceID - 1 (for messages).
        where: what the mesh is (e.g. ``"phase 3"``), for messages.
        max_rel: largest allowed distance to the plane, as a fraction of the cap's RMS radius.
    Returns:
        ``(V (n, 3) snapped copy, {name: max distance before, mm})``.
    Raises:
        MeshError: a cap that cannot be made planar (folded, or too far from any plane).
    """
    V = np.array(vertices, np.float64)
    F, fid = np.asarray(faces, np.int64), np.asarray(face_id)
    before = {}
    for k in sorted(int(x) for x in np.unique(fid) if x >= 2):
        nm = names[k - 1] if names is not None and k - 1 < len(names) else f"cap {k}"
        ids = np.unique(F[fid == k])
        c, n = fit_plane(V[ids])
        dev = plane_distance(V[ids], "max")
        D = V[ids] - c
        radius = float(np.sqrt(np.mean(np.sum(D ** 2, 1) - (D @ n) ** 2)))
        if not dev <= max_rel * radius:
            raise MeshError(f"{where}: cap {nm!r} cannot be made planar: its vertices lie up to {dev:.3g} mm from "
                            f"their best-fit plane, more than {max_rel:g} x its radius {radius:.3g} mm")
        V[ids] -= np.outer((V[ids] - c) @ n, n)
        dots = face_normals(V, F[fid == k])[0] @ n
        if not (np.all(dots > 0) or np.all(dots < 0)):
            raise MeshError(f"{where}: cap {nm!r} cannot be made planar: {int(min((dots > 0).sum(), (dots < 0).sum()))} "
                            "of its faces fold over when projected onto its best-fit plane")
        before[nm] = dev
    return V, before


def remove_self_intersections(vertices, faces, fixed=None, rings: int = 2, rounds: int = 8, where: str = "mesh"):
    """Smooth away self-intersections locally.

    Args:
        vertices: ``(n, 3)`` float64, world mm. faces: ``(f, 3)`` int64.
        fixed: ``(n,)`` bool, vertices never moved (the caps).
        rings: how many vertex rings around the crossing faces are smoothed too.
        rounds: at most this many detect-and-smooth rounds.
    Returns:
        ``(V (n, 3) copy, {"before": faces crossing, "after": faces crossing, "touched_faces": faces moved})``.
    """

    V = np.array(vertices, np.float64)
    F = np.asarray(faces, np.int64)
    fixed = np.zeros(len(V), bool) if fixed is None else np.asarray(fixed, bool)
    hit = self_intersecting_faces(V, F)
    before = int(hit.sum())
    touched = np.zeros(len(F), bool)
    if before:
        nbr = vertex_neighbors(F, len(V))
        for r in range(rounds):
            if not hit.any():
                break
            sel = np.zeros(len(V), bool)
            sel[F[hit].ravel()] = True
            for _ in range(rings + r // 2):
                sel = sel | np.array([sel[nb].any() for nb in nbr])
            move = np.flatnonzero(sel & ~fixed)
            for _ in range(5):
                V[move] = 0.5 * V[move] + 0.5 * np.array([V[nbr[k]].mean(0) for k in move])
            touched |= sel[F].any(1)
            hit = self_intersecting_faces(V, F)
    after = int(hit.sum())
    if before:
        log.info("%s: %d self-intersecting faces -> %d after local smoothing (%d faces touched)",
                 where, before, after, int(touched.sum()))
    return V, {"before": before, "after": after, "touched_faces": int(touched.sum())}
