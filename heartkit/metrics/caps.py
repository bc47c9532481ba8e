"""Cap quality for simulation meshes: coplanarity and cap-wall orthogonality (Kong & Shadden 2022).

A cap is the set of faces with one ``(face_region, cap_id)`` pair, ``cap_id > 0``;
its wall is the faces of the same structure with ``wall_id == cap_id``
(``Side_ID``), or, when a mesh has no such faces, the ``rings`` rings of
non-cap faces of the same structure around the cap (Kong & Shadden 2022 uses 4).
Keys are ``"<structure>-<cap id>"``, e.g. ``"LA-1"``.

Normals: a face's unit normal is ``(v1 - v0) x (v2 - v0)`` normalised (outward
for outward-oriented meshes). A *mean* normal is area-weighted:
``unit(sum_f area_f n_f) = unit(sum_f (v1 - v0) x (v2 - v0))``.

- **Coplanarity (mm)**: mean distance of the cap's vertices to their
  least-squares plane (SVD of the centred vertices; the normal is the right
  singular vector of the smallest singular value). 0 for a flat cap.
- **Cap-wall orthogonality** (dimensionless, 0 = perfect), ``form="normal"``
  (default): ``sum_f area_f |<n_f, n_cap>| / sum_f area_f`` over the wall faces,
  ``n_cap`` the cap's mean normal: the mean |cosine| between wall faces and the
  cap normal, as the original code's cap loss measures it. The paper's text
  writes ``1 - <mean wall normal, mean cap normal>``; taken literally with
  outward wall normals it is ~1 for a perfect cylinder end (the wall normals
  average to ~0 around the ring), so it cannot give the paper's 0.01-0.04; we
  read "wall normal" face by face as above. ``form="centroid"`` is the paper's
  caption: ``1 - |<unit(c_cap - c_wall), n_cap>|`` with area-weighted centroids
  (the vessel axis near the cap against the cap normal). Both are 0 for a wall
  at right angles to its cap; for a cone of half-angle ``a`` the normal form is
  ``sin a``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry import face_area_vectors, face_rings, plane_distance
from ..labels import STRUCTURES
from .surface import as_surface

__all__ = ["cap_coplanarity", "cap_wall_orthogonality", "plane_distance", "cap_faces", "wall_faces"]


def _unit(x: np.ndarray, name: str) -> np.ndarray:
    n = float(np.linalg.norm(x))
    if not n > 1e-300:
        raise InputError(f"{name}: degenerate (zero-area) faces, no normal defined")
    return x / n


def _key(region: int, cap: int) -> str:
    return f"{STRUCTURES.get(region, str(region))}-{cap}"


def cap_faces(surface) -> dict[str, np.ndarray]:
    """``{"<structure>-<cap id>": (g,) int64 face ids}`` of every cap of a surface, sorted by (region, cap)."""
    s = as_surface(surface)
    pairs = sorted({(int(r), int(c)) for r, c in zip(s.face_region, s.cap_id) if c > 0})
    return {_key(r, c): np.flatnonzero((s.face_region == r) & (s.cap_id == c)) for r, c in pairs}


def wall_faces(surface, key: str, rings: int = 4) -> np.ndarray:
    """Face ids of the wall of cap ``key`` (``Side_ID`` faces, else ``rings`` face rings around the cap)."""
    s = as_surface(surface)
    caps = cap_faces(s)
    if key not in caps:
        raise InputError(f"key: no cap {key!r} (caps: {list(caps)})")
    return _wall(s, caps[key], rings)


def _wall(s, cf: np.ndarray, rings: int) -> np.ndarray:
    r, c = int(s.face_region[cf[0]]), int(s.cap_id[cf[0]])
    same = s.face_region == r
    wall = np.flatnonzero(same & (s.wall_id == c) & (s.cap_id == 0))
    if len(wall):
        return wall
    if rings < 1:
        raise InputError(f"rings: must be >= 1, got {rings}")
    return np.flatnonzero(face_rings(s.faces, cf, rings, candidates=same & (s.cap_id == 0)))


def cap_coplanarity(vertices_world, faces, cap_id, face_region=None) -> dict[str, float]:
    """Mean distance (mm) of each cap's vertices to their best-fit plane.

    Args:
        vertices_world: ``(n, 3)`` float, world mm.
        faces: ``(f, 3)`` int.
        cap_id: ``(f,)`` int, 0 = not a cap (``Face_ID``).
        face_region: ``(f,)`` (or ``(n,)`` per vertex) structure labels; default all 0.
    Returns:
        ``{"<structure>-<cap id>": mm}``, empty when the mesh has no caps.
    """
    s = as_surface((vertices_world, faces, np.zeros(len(faces), np.int32) if face_region is None else face_region, cap_id))
    return {k: plane_distance(s.vertices[np.unique(s.faces[f])]) for k, f in cap_faces(s).items()}


def cap_wall_orthogonality(vertices_world, faces, cap_id, wall_id=None, face_region=None,
                           form: str = "normal", rings: int = 4) -> dict[str, float]:
    """Cap-wall orthogonality per cap (0 = wall at right angles to the cap).

    Args:
        vertices_world: ``(n, 3)`` float, world mm.
        faces: ``(f, 3)`` int, outward oriented.
        cap_id: ``(f,)`` int (``Face_ID``).
        wall_id: ``(f,)`` int (``Side_ID``), or ``None`` to use ``rings`` face rings.
        face_region: ``(f,)`` (or ``(n,)``) structure labels; default all 0.
        form: ``"normal"`` (mean area-weighted |cos| between wall faces and the
            mean cap normal) or ``"centroid"`` (``1 - |<unit(c_cap - c_wall), n_cap>|``).
        rings: wall width in face rings when ``wall_id`` has none for a cap.
    Returns:
        ``{"<structure>-<cap id>": value in [0, 1]}``.
    """
    if form not in ("normal", "centroid"):
        raise InputError(f"form: expected 'normal' or 'centroid', got {form!r}")
    s = as_surface((vertices_world, faces, np.zeros(len(faces), np.int32) if face_region is None else face_region, cap_id, wall_id))
    cr = face_area_vectors(s.vertices, s.faces)  # (f, 3) unit normal x area
    area = np.linalg.norm(cr, axis=1)
    cent = s.vertices[s.faces].mean(1)
    out = {}
    for key, cf in cap_faces(s).items():
        wf = _wall(s, cf, rings)
        if len(wf) == 0:
            raise InputError(f"wall_id: cap {key} has no wall faces")
        n_cap = _unit(cr[cf].sum(0), f"cap {key}")
        if form == "normal":
            a = area[wf]
            if not a.sum() > 0:
                raise InputError(f"wall of cap {key}: degenerate (zero-area) faces")
            nf = cr[wf] / np.maximum(a, 1e-300)[:, None]
            out[key] = float((a * np.abs(nf @ n_cap)).sum() / a.sum())
        else:
            cc = (area[cf, None] * cent[cf]).sum(0) / area[cf].sum()
            cw = (area[wf, None] * cent[wf]).sum(0) / area[wf].sum()
            out[key] = float(1.0 - abs(_unit(cc - cw, f"axis of cap {key}") @ n_cap))
    return out
