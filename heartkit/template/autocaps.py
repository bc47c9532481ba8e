"""Find vessel caps without centres: where a vessel label ends in a flat cut.

A segmentation stops a vessel somewhere: at a plane the annotator cut it
(MMWHS-style truncation), or at the image border. There the label's surface
is a flat disc facing background, with a crease all around it where the
surface turns into the vessel wall, and the vessel behind it is no wider than
the disc. :func:`find_caps` looks for exactly that, per vessel-bearing
structure, on a fine surface of the label (marching cubes at the label's own
resolution, lightly smoothed, not decimated); ``h`` is the largest voxel
spacing:

1. *flatness* of each face: length of the area-weighted mean normal of the
   faces within ``1.5 h``; 1 on a plane;
2. seeds, flattest first (flatness >= 0.97), whose outside (``h`` along the
   normal) is background; from each, the connected faces within 25 degrees of
   the patch normal and within ``h / 2`` of its plane (normal and plane
   refined to the patch's, three times); faces join one patch only;
3. a patch is a cap when all of
   * *size*: its equal-area disc radius ``R`` is at least ``1.2 h``;
   * *rim*: the crease is sharp all around: split the faces two to four rings
     outside the patch into 8 angular sectors around ``n0``; the largest
     sector mean of ``n . n0`` is below ``rim_cos`` (0.65). Beyond a cut end
     the wall is perpendicular to the cap; beyond a flat patch of a chamber
     wall the surface goes on at a shallow angle in some direction;
   * *end*: on rings of radius ``1.35 R`` and ``1.7 R``, ``h`` and ``2 h``
     behind the patch, at least ``min_ring_outside`` (0.75) of the points are
     not the structure: the vessel ends here, while behind a flat patch of a
     vessel's side or a chamber the structure goes on sideways. A very sharp
     rim (below ``sharp_rim_cos``, 0.35) needs only half the ring outside
     (``sharp_min_ring_outside``): a short, thin vein next to its neighbours
     or the atrium has them inside its rings;
   * *background*: at least ``min_outside`` (0.5) of the probes ``h`` and
     ``2 h`` beyond the patch are background (``0`` or outside the image): a
     valve plane or a contact with another structure is not a cap.

The thresholds were chosen on the flat patches of sixteen phantoms (1.5 to
2.3 mm voxels); on eight fresh phantoms at 1.5 mm it finds 64 of their 72
caps, centres 0.37 mm from the truth on average (docs/caps.md). Small veins
are lost on coarse labels: use voxels under a third of the smallest vessel
radius. ``tests/test_template_autocaps.py`` checks the reference phantom's
nine caps are found within 2 mm of their true centres.

Caps are named by structure and position: the direction from the
structure's centroid to the cap, in anatomical words (RAS world axes: right/
left, anterior/posterior, superior/inferior), using the fewest axes that tell
the caps of one structure apart (``LA_left_superior``, ``RA_inferior``,
``PA_right``, ``Ao_superior``).
"""

from __future__ import annotations

import numpy as np

from .._log import get_logger
from ..errors import InputError
from ..frames import world_to_voxel
from ..geometry import face_adjacency, face_normals, plane_basis, vertex_face_incidence
from ..labels import STRUCTURES
from .surface import label_volume, structure_surface

log = get_logger(__name__)

__all__ = ["VESSEL_STRUCTURES", "find_caps", "cap_candidates", "position_names"]

#: structures whose vessels a segmentation cuts: LA (pulmonary veins), RA (venae cavae), Ao, PA
VESSEL_STRUCTURES = (2, 4, 6, 7)

_WORDS = (("left", "right"), ("posterior", "anterior"), ("inferior", "superior"))  # -/+ along R, A, S


def _label_at(labels, affine, points):
    """Nearest-voxel label at world points ``(n, 3)`` mm; 0 outside the volume."""
    ijk = np.rint(world_to_voxel(points, affine)).astype(np.int64)
    ok = np.all((ijk >= 0) & (ijk < np.asarray(labels.shape)), axis=1)
    out = np.zeros(len(points), np.int64)
    out[ok] = labels[tuple(ijk[ok].T)]
    return out


def _neighbourhood_normals(C, N, area, radius):
    """Area-weighted mean normal of the faces within ``radius`` of each face centroid (not normalised)."""
    import scipy.sparse as sp
    from scipy.spatial import cKDTree

    tree = cKDTree(C)
    pairs = tree.query_pairs(radius, output_type="ndarray")
    n = len(C)
    i = np.concatenate([pairs[:, 0], pairs[:, 1], np.arange(n)])
    j = np.concatenate([pairs[:, 1], pairs[:, 0], np.arange(n)])
    M = sp.csr_matrix((area[j], (i, j)), shape=(n, n))
    s = np.asarray(M.sum(1)).ravel()
    return (M @ N) / s[:, None]


def _worst_sector(d, cos, w, n0, sectors: int = 8) -> float:
    """Largest area-weighted mean of ``cos`` over ``sectors`` angular sectors around ``n0``.

    ``d``: ``(m, 3)`` offsets of the rim faces from the patch centre; a sector without faces counts as 1
    (no crease there).
    """
    if len(d) == 0:
        return 1.0
    a, b = plane_basis(n0)
    theta = np.arctan2(d @ b, d @ a)
    k = np.minimum(((theta + np.pi) / (2 * np.pi) * sectors).astype(np.int64), sectors - 1)
    sw = np.bincount(k, weights=w, minlength=sectors)
    sc = np.bincount(k, weights=w * cos, minlength=sectors)
    per = np.where(sw > 0, sc / np.maximum(sw, 1e-300), 1.0)
    return float(per.max())


def _ring_outside(labels, affine, region, p0, n0, radius, h, angles: int = 16) -> float:
    """Fraction of points on rings just behind a patch (depths h, 2h; radii 1.35 R, 1.7 R) outside ``region``.

    Behind a cut vessel end the vessel is only as wide as the cap: the rings lie outside it. Behind a flat
    patch of a chamber wall or of a vessel's side, the structure goes on sideways: the rings lie inside.
    """
    a, b = plane_basis(n0)
    t = np.linspace(0, 2 * np.pi, angles, endpoint=False)
    u = np.cos(t)[:, None] * a + np.sin(t)[:, None] * b
    pts = [p0 - n0 * d + u * (f * radius) for d in (h, 2 * h) for f in (1.35, 1.7)]
    return float((_label_at(labels, affine, np.concatenate(pts)) != region).mean())


def cap_candidates(labels, affine, region: int, patch_angle: float = 25.0, min_radius: float = 1.2,
                   flat_radius: float = 1.5, min_flatness: float = 0.97, mask_sigma: float = 0.75,
                   smooth_iterations: int = 20) -> list[dict]:
    """Every flat patch of one structure's surface that faces background, with its scores (steps 1-2 above).

    Args:
        labels: ``[I, J, K]`` heartkit labels 0..7 (uint8), voxel frame.
        affine: ``(4, 4)`` voxel -> world mm (RAS).
        region: the structure label.
        patch_angle: degrees; a patch face's normal is within this of the patch normal.
        min_radius: patches smaller than this (equal-area disc radius, in voxels ``h``) are skipped.
        flat_radius: neighbourhood radius of the flatness (voxels ``h``).
        min_flatness: seeds are faces at least this flat.
        mask_sigma, smooth_iterations: the fine surface (see :func:`heartkit.template.surface.structure_surface`).
    Returns:
        per patch ``{"region", "center" (3,) world mm, "normal" (3,) unit, out of the structure,
        "radius_mm", "rim_cos", "ring_outside", "outside", "faces"}`` (scores of step 3), flattest seed first.
    """
    from scipy.sparse.csgraph import connected_components

    A = np.asarray(affine, np.float64)
    h = float(np.linalg.norm(A[:3, :3], axis=0).max())
    V, F = structure_surface(labels == region, A, target_vertices=None, smooth_iterations=smooth_iterations,
                             mask_sigma=mask_sigma, name=f"structure {region} ({STRUCTURES.get(region, '?')})")
    N, area = face_normals(V, F)
    C = V[F].mean(1)
    adj = face_adjacency(F)
    inc = vertex_face_incidence(F, len(V)).tocsc()
    m = _neighbourhood_normals(C, N, area, flat_radius * h)
    flat = np.linalg.norm(m, axis=1)
    facing_bg = _label_at(labels, A, C + N * h) == 0
    cos_p = np.cos(np.radians(patch_angle))
    used = np.zeros(len(F), bool)
    out = []
    for seed in np.argsort(-flat):
        if flat[seed] < min_flatness:
            break
        if used[seed] or not facing_bg[seed]:
            continue
        n0, p0 = m[seed] / flat[seed], C[seed]
        cap = np.array([seed])
        for _ in range(3):
            ok = ~used & (N @ n0 >= cos_p) & (np.abs((C - p0) @ n0) <= 0.5 * h)
            ok[seed] = True
            sel = np.flatnonzero(ok)
            _, comp = connected_components(adj[sel][:, sel], directed=False)
            cap = sel[comp == comp[np.searchsorted(sel, seed)]]
            w = area[cap, None]
            n0 = (N[cap] * w).sum(0)
            n0 /= np.linalg.norm(n0)
            p0 = (C[cap] * w).sum(0) / w.sum()
        used[cap] = True
        radius = float(np.sqrt(area[cap].sum() / np.pi))
        if radius < min_radius * h:
            continue
        # faces 2..4 rings (by shared vertices) outside the patch
        mark = np.zeros(len(F), bool)
        mark[cap] = True
        front, rim = cap, []
        for ring in range(4):
            touch = np.unique(inc[:, np.unique(F[front])].indices)
            touch = touch[~mark[touch]]
            mark[touch] = True
            if ring >= 1:
                rim.append(touch)
            front = touch
        rim = np.concatenate(rim) if rim else np.zeros(0, np.int64)
        rim_cos = _worst_sector(C[rim] - p0, N[rim] @ n0, area[rim], n0)
        ring_out = _ring_outside(labels, A, region, p0, n0, radius, h)
        probe = np.concatenate([C[cap] + n0 * s * h for s in (1.0, 2.0)])
        outside = float((_label_at(labels, A, probe) == 0).mean())
        out.append({"region": int(region), "center": p0, "normal": n0, "radius_mm": radius,
                    "rim_cos": rim_cos, "outside": outside, "ring_outside": ring_out, "faces": int(len(cap))})
    return out


def position_names(region: int, centers, centroid) -> list[str]:
    """Names ``<structure>_<words>`` for caps of one structure, by their direction from its centroid.

    Args:
        region: structure label. centers: ``(m, 3)`` world mm (RAS). centroid: ``(3,)`` world mm.
    Returns:
        ``m`` unique names, using the fewest axes (largest spread of the unit
        directions first) that tell the caps apart; ``_2``, ``_3`` appended if
        three axes do not.
    """
    P = np.asarray(centers, np.float64).reshape(-1, 3)
    d = P - np.asarray(centroid, np.float64)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    base = STRUCTURES.get(int(region), str(region))
    if len(P) == 1:
        axes = [int(np.abs(d[0]).argmax())]
    else:
        spread = d.max(0) - d.min(0)
        order = list(np.argsort(-spread))
        axes = []
        for a in order:
            axes.append(int(a))
            words = [tuple(_WORDS[x][int(di[x] > 0)] for x in sorted(axes)) for di in d]
            if len(set(words)) == len(words):
                break
        else:  # no axes tell them apart: the main direction of the first cap, and numbers
            axes = [int(np.abs(d[0]).argmax())]
    names = ["_".join([base, *(_WORDS[x][int(di[x] > 0)] for x in sorted(axes))]) for di in d]
    seen: dict[str, int] = {}
    out = []
    for nm in names:
        seen[nm] = seen.get(nm, 0) + 1
        out.append(nm if names.count(nm) == 1 else f"{nm}_{seen[nm]}")
    return out


def find_caps(labels, affine, structures=VESSEL_STRUCTURES, rim_cos: float = 0.65, min_ring_outside: float = 0.75,
              sharp_rim_cos: float = 0.35, sharp_min_ring_outside: float = 0.5, min_outside: float = 0.5,
              **options) -> list[dict]:
    """Caps of a label volume, found where its vessel labels end in a flat cut.

    Args:
        labels: ``[I, J, K]`` integer label volume (heartkit 0..7 or raw MMWHS values), voxel frame.
        affine: ``(4, 4)`` voxel -> world mm (RAS).
        structures: labels to search (default LA, RA, Ao, PA); a structure
            absent from the volume is skipped with a log line.
        rim_cos, min_ring_outside, sharp_rim_cos, sharp_min_ring_outside, min_outside: the
            thresholds of step 3 (module docstring).
        options: passed to :func:`cap_candidates` (``patch_angle``, ``min_radius``, ...).
    Returns:
        list of ``{"region", "name", "center" (3,) world mm, "normal" (3,) unit, "frame": "world",
        "radius_mm"}`` (the form :func:`heartkit.template.caps.apply_caps` takes), in structure order.
        A searched structure with no flat end gets a WARNING naming it.
    """
    lab, A = label_volume(labels, affine)
    caps = []
    for r in structures:
        r = int(r)
        if r not in STRUCTURES:
            raise InputError(f"structures: unknown label {r} (expected values in 1..7)")
        if not (lab == r).any():
            log.info("caps auto: structure %d (%s) is not in the label volume; skipped", r, STRUCTURES[r])
            continue
        cands = cap_candidates(lab, A, r, **options)
        found = [c for c in cands if c["outside"] >= min_outside and (
            (c["rim_cos"] < rim_cos and c["ring_outside"] >= min_ring_outside)
            or (c["rim_cos"] < sharp_rim_cos and c["ring_outside"] >= sharp_min_ring_outside))]
        if not found:
            log.warning("caps auto: structure %d (%s) has no flat end facing background; no cap on it", r, STRUCTURES[r])
            continue
        centroid = np.argwhere(lab == r).mean(0)
        centroid = A[:3, :3] @ centroid + A[:3, 3]
        names = position_names(r, [c["center"] for c in found], centroid)
        for c, nm in zip(found, names):
            caps.append({"region": r, "name": nm, "center": c["center"].tolist(), "normal": c["normal"].tolist(),
                         "frame": "world", "radius_mm": c["radius_mm"]})
            log.info("caps auto: %s (region %d) at %s mm, radius %.1f mm, rim cos %.2f",
                     nm, r, np.round(c["center"], 1).tolist(), c["radius_mm"], c["rim_cos"])
    return caps
