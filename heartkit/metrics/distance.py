"""Surface distances in mm: Hausdorff distance and average symmetric surface distance.

Convention (point-to-surface, vertex-sampled): the directed distances from A
to B are the Euclidean distances from every **vertex** of A to the nearest
point of B's **triangles** (libigl ``point_mesh_squared_distance``, an AABB
tree), and likewise from B to A.

- ``HD = max(max_a d(a, B), max_b d(b, A))``
- ``ASSD = (sum_a d(a, B) + sum_b d(b, A)) / (|A| + |B|)`` (mean of all directed
  distances; vertices are not area-weighted).

Point-to-surface distances do not grow with mesh coarseness the way
vertex-to-vertex distances do: two identical surfaces meshed differently are
at distance ~0.
"""

from __future__ import annotations

import numpy as np

from .._log import get_logger
from ..errors import InputError
from ..geometry import check_mesh
from .surface import as_surface, structure_names

log = get_logger(__name__)

__all__ = ["directed_distances", "surface_distances", "hausdorff", "assd", "structure_distances"]


def directed_distances(points, vertices, faces) -> np.ndarray:
    """Distance from each point to a triangle surface.

    Args:
        points: ``(m, 3)`` float, world mm.
        vertices: ``(n, 3)`` float, world mm.
        faces: ``(f, 3)`` int, ``f >= 1``.
    Returns:
        ``(m,)`` float64 distances in mm.
    """
    import igl

    p, _ = check_mesh(points, np.zeros((0, 3), np.int64), "points")
    v, f = check_mesh(vertices, faces)
    if len(f) == 0:
        raise InputError("faces: the target surface has no triangles")
    d2, _, _ = igl.point_mesh_squared_distance(p, v, f)
    return np.sqrt(np.maximum(d2, 0.0))


def surface_distances(va, fa, vb, fb) -> dict[str, float]:
    """HD and ASSD (mm) between two surfaces, both directions computed once.

    Args:
        va, fa: surface A, ``(n, 3)`` float world mm and ``(f, 3)`` int.
        vb, fb: surface B, same.
    Returns:
        ``{"hd": mm, "assd": mm}``.
    """
    va, fa = check_mesh(va, fa, "va", "fa")
    vb, fb = check_mesh(vb, fb, "vb", "fb")
    da = directed_distances(va[np.unique(fa)], vb, fb)
    db = directed_distances(vb[np.unique(fb)], va, fa)
    return {"hd": float(max(da.max(), db.max())), "assd": float((da.sum() + db.sum()) / (len(da) + len(db)))}


def hausdorff(va, fa, vb, fb) -> float:
    """Symmetric Hausdorff distance (mm), point-to-surface convention (see module docstring)."""
    return surface_distances(va, fa, vb, fb)["hd"]


def assd(va, fa, vb, fb) -> float:
    """Average symmetric surface distance (mm), point-to-surface convention (see module docstring)."""
    return surface_distances(va, fa, vb, fb)["assd"]


def structure_distances(pred, truth, structures=None) -> dict[str, dict[str, float]]:
    """HD and ASSD per structure between a predicted and a ground-truth surface.

    Args:
        pred: :class:`~heartkit.metrics.surface.Surface` (or anything
            :func:`~heartkit.metrics.surface.as_surface` takes), world mm.
        truth: the same, world mm.
        structures: ``{label: name}``, labels or names (default all seven).
    Returns:
        ``{"hd": {name: mm}, "assd": {name: mm}}``; ``nan`` (logged) for a
        structure missing from either surface.
    """
    pred = as_surface(pred, "pred")
    truth = as_surface(truth, "truth")
    out = {"hd": {}, "assd": {}}
    for lab, name in structure_names(structures).items():
        has_p = bool(np.any(pred.face_region == lab))
        has_t = bool(np.any(truth.face_region == lab))
        if not (has_p and has_t):
            if has_p or has_t:
                log.warning("distances: %s is missing from the %s surface (nan)", name, "predicted" if has_t else "true")
            out["hd"][name] = out["assd"][name] = float("nan")
            continue
        d = surface_distances(*pred.part(lab), *truth.part(lab))
        out["hd"][name] = d["hd"]
        out["assd"][name] = d["assd"]
    return out
