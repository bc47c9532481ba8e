"""Intersecting faces, with libigl's exact CGAL predicates.

- **Self-intersection (%)** per structure: the faces of one structure's surface
  that cross another face of the *same* surface (``remesh_self_intersections``
  with ``detect_only=True``; faces that only share an edge or a vertex as the
  mesh connects them do not count), over that structure's face count, x 100.
  ``WH`` pools the counts of all structures (each surface tested on its own),
  so contacts between structures are not self-intersections.
- **Intersecting another structure (%)** per structure: the faces of structure
  A that cross any face of the other structures (``intersect_other`` of A
  against the union of the rest), over A's face count, x 100. ``WH`` pools the
  counts. Surfaces that merely touch with coincident triangles also count.

The original HeartDeformNets counted self-intersections with TetGen ``-d`` per
connected component; the exact predicates here find the same crossings.
"""

from __future__ import annotations

import numpy as np

from ..geometry import remove_unreferenced, self_intersecting_faces

from .surface import Surface, structure_names

__all__ = ["self_intersecting_faces", "self_intersection_pct", "intersect_other_pct"]


def _parts(vertices, faces, region, structures):
    s = Surface(vertices, faces, np.zeros(len(np.asarray(faces)), np.int32) if region is None else region)
    names = structure_names(structures) if region is not None else {0: "all"}
    return s, {lab: name for lab, name in names.items() if np.any(s.face_region == lab)}


def _pct(hits: int, total: int) -> float:
    return 100.0 * hits / total if total else float("nan")


def self_intersection_pct(vertices_world, faces, face_region=None, structures=None) -> dict[str, float]:
    """Percentage of self-intersecting faces per structure and pooled (``"WH"``).

    Args:
        vertices_world: ``(n, 3)`` float, world mm.
        faces: ``(f, 3)`` int.
        face_region: ``(f,)`` (or ``(n,)``) structure labels; ``None`` tests the
            whole mesh as one surface (key ``"all"``).
        structures: ``{label: name}``, labels or names (default all seven);
            structures absent from the mesh are left out of the result.
    Returns:
        ``{name: % in [0, 100], ..., "WH": %}``.
    """
    s, names = _parts(vertices_world, faces, face_region, structures)
    out, hits, total = {}, 0, 0
    for lab, name in names.items():
        v, f = s.part(lab) if face_region is not None else (s.vertices, s.faces)
        h = int(self_intersecting_faces(v, f).sum())
        out[name] = _pct(h, len(f))
        hits, total = hits + h, total + len(f)
    if face_region is not None:
        out["WH"] = _pct(hits, total)
    return out


def intersect_other_pct(vertices_world, faces, face_region, structures=None) -> dict[str, float]:
    """Percentage of each structure's faces that cross another structure's surface, and pooled (``"WH"``).

    Args:
        vertices_world: ``(n, 3)`` float, world mm.
        faces: ``(f, 3)`` int.
        face_region: ``(f,)`` (or ``(n,)``) structure labels.
        structures: ``{label: name}``, labels or names (default all seven);
            structures absent from the mesh are left out.
    Returns:
        ``{name: % in [0, 100], ..., "WH": %}``; 0 for a lone structure.
    """
    import igl.copyleft.cgal as cgal

    s, names = _parts(vertices_world, faces, face_region, structures)
    out, hits, total = {}, 0, 0
    for lab, name in names.items():
        va, fa = s.part(lab)
        rest = s.face_region != lab
        h = 0
        if rest.any():
            vb, fb = remove_unreferenced(s.vertices, s.faces[rest])
            pairs = np.asarray(cgal.intersect_other(va, fa, vb, fb, detect_only=True)[0], np.int64)
            h = len(np.unique(pairs[:, 0])) if pairs.size else 0
        out[name] = _pct(h, len(fa))
        hits, total = hits + h, total + len(fa)
    out["WH"] = _pct(hits, total)
    return out
