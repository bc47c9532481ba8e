"""Simulation templates (``lv``, ``lh``) built by code from the whole-heart template.

A simulation template is one closed, manifold blood-pool surface whose inlets and
outlets are closed by exactly planar caps, in the **grid frame** of the whole-heart
template's cube (so the trained model deforms it through W interpolated onto its
vertices, :func:`heartkit.space.space_onto`). The recipe (``docs/cfd.md``):

1. voxelise the structures' closed surfaces (winding numbers) on a ``spacing_mm`` grid of
   world mm; ``lh`` takes the union of LA, LV and Ao and closes it morphologically so the
   mitral and aortic junctions become open necks;
2. remove, beyond each cap plane, the connected piece of the mask on the far side that
   touches the cap (a vessel end, the arch, the part of the LV inside the LA);
3. marching cubes (scikit-image), windowed-sinc smoothing, quadric decimation to about
   ``edge_mm`` edges;
4. trim each opening ``trim_mm`` inside its plane (the faces of the far-side piece go),
   project the new boundary loop onto the plane, even out its spacing and relax the two
   rings of wall next to it;
5. close each loop with a planar cap: a constrained-in-practice Delaunay triangulation
   (scipy) of the loop and a hexagonal lattice of interior points, relaxed in the plane.

Cap planes:

* ``lv``: ``mitral`` and ``aortic``, the least-squares planes of the curves where the LV
  surface enters the LA and the Ao surfaces (sign changes of the signed distance along LV edges);
* ``lh``: ``lspv``, ``lipv``, ``rspv``, ``ripv``, the whole-heart template's own vein cap planes
  moved ``trim_mm`` into the vein, and ``aorta``, a plane across the ascending aorta about
  30 mm above the aortic-valve plane, normal along the vessel.

Files carry the SimVascular arrays: cell ``ModelFaceID`` (1 = wall, 2.. = caps in the order of
``FACE_NAMES``), cell ``GlobalElementID`` and point ``GlobalNodeID`` (1-based), field
``ModelFaceNames`` (name of ModelFaceID ``k`` at index ``k - 1``), besides heartkit's template
arrays (``RegionId``, ``Face_ID`` = ModelFaceID - 1, caps, cube, frame). Rebuild the committed files::

    heartkit cfd-template lv --out templates/lv_sim.vtp --overwrite
    heartkit cfd-template lh --out templates/lh_sim.vtp --overwrite
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._log import get_logger
from ..errors import InputError, MeshError
from ..frames import grid_to_world, world_to_grid
from ..template.core import Template
from ..geometry import (boundary_edges, boundary_loops, check_surface, face_normals, fit_plane, mask_isosurface,
                        mesh_edges, plane_basis, plane_distance, polydata_faces, remove_unreferenced,
                        self_intersecting_faces, signed_volume, surfaces_mask, to_polydata, triangle_min_angles,
                        vertex_adjacency, vertex_neighbors, vertex_normals)

from ..io.mesh import write_mesh
from ..template.core import read_template
from ..template.defaults import default_template

log = get_logger(__name__)

__all__ = ["SIM_KINDS", "FACE_NAMES", "TEMPLATES_DIR", "CutPlane", "build_simulation_template",
           "simulation_template", "sim_polydata", "face_ids", "face_names", "write_simulation_template"]

SIM_KINDS = ("lv", "lh")
#: face names per kind, in ModelFaceID order (1 = wall)
FACE_NAMES = {"lv": ("wall", "mitral", "aortic"), "lh": ("wall", "lspv", "lipv", "rspv", "ripv", "aorta")}
TEMPLATES_DIR = Path(__file__).resolve().parents[2] / "templates"
_STRUCTURES = {"lv": (3,), "lh": (2, 3, 6)}


@dataclass
class CutPlane:
    """One opening: the plane (world mm) the blood pool is cut at and where the cut is anchored.

    Attributes:
        name: the face name.
        centre: ``(3,)`` world mm, a point of the plane near the opening's centre.
        normal: ``(3,)`` unit, pointing out of the blood pool (towards the part removed).
        trim_mm: the final cap lies this far inside ``centre`` along ``-normal``.
        anchor_mm: the removed piece must reach within this distance of ``centre``.
        radius_mm: when set, only what lies within this in-plane distance of ``centre`` is removed
            (openings on a nearly flat wall, where a plane alone would cut too much).
    """

    name: str
    centre: np.ndarray
    normal: np.ndarray
    trim_mm: float = 1.0
    anchor_mm: float = 10.0
    radius_mm: float | None = None

    def within(self, X) -> np.ndarray:
        """``(p,)`` bool: points (world mm) inside the opening's cylinder (all, without ``radius_mm``)."""
        if self.radius_mm is None:
            return np.ones(len(X), bool)
        D = X - self.centre
        D = D - np.outer(D @ self.normal, self.normal)
        return np.linalg.norm(D, axis=1) < self.radius_mm


def _part(base: Template, r: int):
    s = base.submesh([r])
    return s.world_vertices(), s.faces


def _rim_plane(V, F, W, G):
    """Plane (world mm) of the curve where surface (V, F) enters the closed surface (W, G); normal towards (W, G)."""
    import igl

    d = np.asarray(igl.signed_distance(V, W, G)[0]).ravel()
    e = mesh_edges(F)
    cross = e[(d[e[:, 0]] < 0) != (d[e[:, 1]] < 0)]
    if len(cross) < 6:
        raise MeshError("template: the structures do not meet (no contact curve to place a cap on)")
    t = d[cross[:, 0]] / (d[cross[:, 0]] - d[cross[:, 1]])
    P = V[cross[:, 0]] + t[:, None] * (V[cross[:, 1]] - V[cross[:, 0]])
    c, n = fit_plane(P)
    inside = V[d < 0].mean(0)
    if n @ (inside - c) < 0:
        n = -n
    D = P - c
    D = D - np.outer(D @ n, n)
    return c, n, float(np.linalg.norm(D, axis=1).max())


def cut_planes(kind: str, base: Template) -> list[CutPlane]:
    """The openings of a simulation template (world mm of ``base``'s cube), in ModelFaceID order (2, 3, ...)."""
    if kind == "lv":
        lv, la, ao = _part(base, 3), _part(base, 2), _part(base, 6)
        cm, nm, rm = _rim_plane(*lv, *la)
        ca, na, ra = _rim_plane(*lv, *ao)
        return [CutPlane("mitral", cm, nm, 0.4, 12.0, rm + 0.5), CutPlane("aortic", ca, na, 0.4, 12.0, ra + 0.5)]
    if kind == "lh":
        out = []
        for nmx in ("lspv", "lipv", "rspv", "ripv"):
            cap = next((c for c in base.caps if c["name"] == nmx), None)
            if cap is None:
                raise InputError(f"template: {base.name} has no {nmx!r} cap to place the lh inlet on")
            c = grid_to_world(np.asarray(cap["center"], np.float64)[None], base.cube)[0]
            n = np.asarray(cap["normal"], np.float64)
            out.append(CutPlane(nmx, c, n / np.linalg.norm(n), 2.0, 6.0))
        lv, ao = _part(base, 3), _part(base, 6)
        ca, na, _ = _rim_plane(*lv, *ao)
        A = ao[0]
        r = np.linalg.norm(A - ca, axis=1)
        ring = A[(r > 25) & (r < 35) & ((A - ca) @ na > 0)]
        if len(ring) < 6:
            raise MeshError("template: cannot find the ascending aorta 30 mm above the aortic valve")
        co = ring.mean(0)
        no = (co - ca) / np.linalg.norm(co - ca)
        out.append(CutPlane("aorta", co, no, 1.5, 12.0))
        return out
    raise InputError(f"kind: expected one of {SIM_KINDS}, got {kind!r}")


def _mask(parts, spacing: float, margin: float = 8.0):
    """Union of closed surfaces (world mm) as a voxel mask: ``(mask [I, J, K] bool, origin (3,) world mm, centres (p, 3))``."""
    allv = np.vstack([v for v, _ in parts])
    lo = np.floor((allv.min(0) - margin) / spacing) * spacing
    hi = allv.max(0) + margin
    axes = [np.arange(a, b + spacing, spacing) for a, b in zip(lo, hi)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    A = np.diag([spacing, spacing, spacing, 1.0])
    A[:3, 3] = lo
    return surfaces_mask(parts, [len(a) for a in axes], A), lo, pts


def _remove_beyond(mask, pts, plane: CutPlane) -> np.ndarray:
    """The mask without the connected pieces on the far side of the plane that reach the opening."""
    from scipy import ndimage

    s = ((pts - plane.centre) @ plane.normal).reshape(mask.shape)
    beyond = mask & (s > 0) & plane.within(pts).reshape(mask.shape)
    lab, _ = ndimage.label(beyond)
    near = (np.linalg.norm(pts - plane.centre, axis=1) < plane.anchor_mm).reshape(mask.shape)
    ids = np.unique(lab[near & beyond])
    ids = ids[ids > 0]
    if len(ids) == 0:
        log.info("opening %s: nothing beyond the plane to remove", plane.name)
        return mask
    return mask & ~np.isin(lab, ids)


def _surface_from_mask(mask, origin, spacing: float, edge_mm: float):
    """Marching cubes, smoothing, decimation: ``(V (n, 3) world mm, F (f, 3))``, closed, outward."""
    from scipy import ndimage

    lab, k = ndimage.label(mask)
    if k > 1:  # keep the biggest piece
        sizes = ndimage.sum(mask, lab, range(1, k + 1))
        mask = lab == (1 + int(np.argmax(sizes)))
    A = np.diag([spacing, spacing, spacing, 1.0])
    A[:3, 3] = origin
    v, f = mask_isosurface(mask, A, margin=0, clamp=True, pad=2, sigma=0.8, allow_degenerate=True, orient=False,
                           name="simulation template mask")
    m = to_polydata(v, f).clean()
    m = m.connectivity("largest").extract_surface(algorithm=None).clean()
    m = m.smooth_taubin(n_iter=40, pass_band=0.05)
    area = m.area
    target = area / (np.sqrt(3) / 4 * edge_mm ** 2)
    red = float(np.clip(1.0 - target / m.n_cells, 0.0, 0.98))
    m = m.decimate(red, volume_preservation=True).clean()
    m = m.smooth_taubin(n_iter=20, pass_band=0.1)
    V = np.asarray(m.points, np.float64)
    F = polydata_faces(m)
    if signed_volume(V, F) < 0:
        F = F[:, ::-1].copy()
    return V, F


def _trim(V, F, plane: CutPlane):
    """Remove the faces at and beyond ``plane`` moved ``trim_mm`` inward, near the opening; returns (V, F)."""
    import scipy.sparse.csgraph as cg

    c = plane.centre - plane.trim_mm * plane.normal
    s = (V - c) @ plane.normal
    beyond = (s > 0) & plane.within(V)
    A = vertex_adjacency(F, len(V))
    idx = np.flatnonzero(beyond)
    if len(idx) == 0:
        raise MeshError(f"opening {plane.name}: the surface does not reach its plane")
    _, lab = cg.connected_components(A[idx][:, idx], directed=False)
    near = np.linalg.norm(V[idx] - plane.centre, axis=1) < plane.anchor_mm + 2 * plane.trim_mm
    if not near.any():
        raise MeshError(f"opening {plane.name}: no surface beyond its plane near its centre")
    rm = np.zeros(len(V), bool)
    rm[idx[np.isin(lab, np.unique(lab[near]))]] = True
    keep = ~rm[F].any(1)
    F = F[keep]
    # a clean, simple boundary: drop faces that pinch it, keep the largest piece
    for _ in range(20):
        bnd = boundary_edges(F)
        cnt = np.bincount(bnd[:, 0], minlength=len(V)) if len(bnd) else np.zeros(len(V), int)
        fb = np.zeros(len(F), int)  # boundary edges per face
        ekey = {tuple(x): i for i, x in enumerate(bnd.tolist())}
        for k in range(3):
            ab = F[:, [k, (k + 1) % 3]]
            fb += np.array([tuple(x) in ekey for x in ab.tolist()], int)
        bad = (cnt[F] > 1).any(1) | (fb >= 2)
        if not bad.any():
            break
        F = F[~bad]
    A2 = vertex_adjacency(F, len(V))
    _, vlab = cg.connected_components(A2, directed=False)
    flab = vlab[F[:, 0]]
    big = np.bincount(flab).argmax()
    F = F[flab == big]
    return V, F


def _tangential_relax(V, F, fixed, iterations: int = 30, step: float = 0.5):
    """Even out the wall's triangles: move free vertices towards their neighbours' centroid within the tangent plane.

    ``V`` ``(n, 3)`` world mm, ``F`` ``(f, 3)``, ``fixed`` ``(n,)`` bool (the loops). Returns a new ``V``.
    """
    import scipy.sparse as sp

    A = vertex_adjacency(F, len(V))
    deg = np.asarray(A.sum(1)).ravel()
    Dinv = sp.diags(1.0 / np.maximum(deg, 1))
    M = Dinv @ A
    V = V.copy()
    free = ~fixed
    for _ in range(iterations):
        N = vertex_normals(V, F)
        d = M @ V - V
        d -= np.einsum("ij,ij->i", d, N)[:, None] * N
        V[free] += step * d[free]
    return V


def _resample_loop(P) -> np.ndarray:
    """Loop points (closed polyline, (m, 3)) moved along it to equal arc-length spacing."""
    Q = np.vstack([P, P[:1]])
    seg = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    t = np.concatenate([[0], np.cumsum(seg)])
    want = np.linspace(0, t[-1], len(P) + 1)[:-1]
    return np.stack([np.interp(want, t, Q[:, k]) for k in range(3)], 1)


def cap_loop(V, loop, centre, normal, edge_mm: float, relax: int = 8):
    """Triangulate a planar loop: ``(new_points (q, 3), cap_faces (g, 3))`` with ids ``< n`` = ``loop``'s
    vertices and ``n + i`` = ``new_points[i]`` (``n = len(V)``); faces oriented along ``normal``.

    Args:
        V: ``(n, 3)`` float64 vertices (world mm), ``loop`` ``(m,)`` ids already on the plane.
        centre, normal: the plane (world mm, unit normal pointing out of the solid).
        edge_mm: spacing of the interior points.
    """
    from matplotlib.path import Path as MPath
    from scipy.spatial import Delaunay, cKDTree

    e1, e2 = plane_basis(normal)
    L = V[loop] - centre
    uv = np.stack([L @ e1, L @ e2], 1)
    h = float(np.mean(np.linalg.norm(np.roll(uv, -1, 0) - uv, axis=1)))
    h = min(h, edge_mm) if edge_mm else h
    lo, hi = uv.min(0) - h, uv.max(0) + h
    ys = np.arange(lo[1], hi[1], h * np.sqrt(3) / 2)
    grid = [np.stack([np.arange(lo[0] + (i % 2) * h / 2, hi[0], h), np.full(len(np.arange(lo[0] + (i % 2) * h / 2, hi[0], h)), y)], 1)
            for i, y in enumerate(ys)]
    G = np.vstack(grid) if grid else np.zeros((0, 2))
    poly = MPath(uv)
    G = G[poly.contains_points(G)] if len(G) else G
    if len(G):
        G = G[cKDTree(uv).query(G)[0] > 0.7 * h]
    allp = np.vstack([uv, G])
    m = len(uv)
    for _ in range(3):
        tri = Delaunay(allp).simplices
        cen = allp[tri].mean(1)
        tri = tri[poly.contains_points(cen)]
        # every loop edge must be a triangle edge
        edges = {tuple(e) for e in mesh_edges(tri).tolist()}
        missing = [k for k in range(m) if tuple(sorted((k, (k + 1) % m))) not in edges]
        if not missing:
            break
        # interior points too close to a missing edge block it: drop them and retry
        mid = np.array([(uv[k] + uv[(k + 1) % m]) / 2 for k in missing])
        if len(allp) == m:
            break
        d = cKDTree(mid).query(allp[m:])[0]
        allp = np.vstack([uv, allp[m:][d > 0.9 * h]])
    else:
        missing = missing
    if missing:
        raise MeshError(f"cap: cannot triangulate its boundary loop of {m} vertices (edges {missing[:5]} not recovered)")
    # relax the interior points in the plane (umbrella), loop fixed
    nbr = vertex_neighbors(tri, len(allp))
    for _ in range(relax):
        for k in range(m, len(allp)):
            allp[k] = allp[nbr[k]].mean(0)
    # orientation: normals along +normal (u x v = +n)
    a, b, c = allp[tri[:, 0]], allp[tri[:, 1]], allp[tri[:, 2]]
    z = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    tri = np.where((z < 0)[:, None], tri[:, [0, 2, 1]], tri)
    n = len(V)
    ids = np.concatenate([loop, n + np.arange(len(allp) - m)])
    new = centre + allp[m:, :1] * e1 + allp[m:, 1:] * e2
    return new, ids[tri]


def build_simulation_template(kind: str, base: Template | None = None, spacing_mm: float = 1.0,
                              edge_mm: float = 2.5) -> Template:
    """Build the ``lv`` or ``lh`` simulation template from a whole-heart template (default: the kit's ``wh``).

    Args:
        kind: ``"lv"`` or ``"lh"``.
        base: the whole-heart template (grid frame, with a cube and, for ``lh``, the vein caps).
        spacing_mm: voxel size of the intermediate mask (world mm).
        edge_mm: target surface edge length (world mm).
    Returns:
        a :class:`~heartkit.template.Template` in ``base``'s grid frame: ``region`` the nearest
        structure, ``cap_id`` = ModelFaceID - 1, ``caps`` (name, centre, normal in the grid frame).
    Raises:
        MeshError: the result is not closed, manifold, self-intersection-free or planar-capped.
    """
    import igl

    if kind not in SIM_KINDS:
        raise InputError(f"kind: expected one of {SIM_KINDS}, got {kind!r}")
    base = base if base is not None else default_template("wh")
    if base.cube is None:
        raise InputError(f"base: template {base.name} has no cube (its world frame is unknown)")
    planes = cut_planes(kind, base)
    parts = [_part(base, r) for r in _STRUCTURES[kind]]
    mask, origin, pts = _mask(parts, spacing_mm)
    if kind == "lh":
        from scipy import ndimage

        r = int(round(3.0 / spacing_mm))
        ball = np.linalg.norm(np.mgrid[-r:r + 1, -r:r + 1, -r:r + 1], axis=0) <= r
        mask = ndimage.binary_closing(np.pad(mask, r + 1), ball)[(slice(r + 1, -r - 1),) * 3]
    for p in planes:
        mask = _remove_beyond(mask, pts, p)
    V, F = _surface_from_mask(mask, origin, spacing_mm, edge_mm)
    for p in planes:
        V, F = _trim(V, F, p)
    V, F = remove_unreferenced(V, F)
    loops = boundary_loops(F)
    if len(loops) != len(planes):
        raise MeshError(f"{kind}: trimming left {len(loops)} openings, expected {len(planes)} ({[p.name for p in planes]})")
    final = [(p.centre - p.trim_mm * p.normal, p.normal) for p in planes]
    which = [int(np.argmin([np.abs((V[lp] - c) @ n).mean() for c, n in final])) for lp in loops]
    if sorted(which) != list(range(len(planes))):
        raise MeshError(f"{kind}: the openings do not match the cap planes one to one")
    # project each loop onto its plane, even it out, relax the wall next to it
    nbr = vertex_neighbors(F, len(V))
    fixed = np.zeros(len(V), bool)
    for lp, w in zip(loops, which):
        c, n = final[w]
        P = V[lp] - np.outer((V[lp] - c) @ n, n)
        V[lp] = _resample_loop(P)
        V[lp] -= np.outer((V[lp] - c) @ n, n)
        fixed[lp] = True
    ring = fixed.copy()
    for _ in range(2):
        ring = ring | np.array([ring[nb].any() for nb in nbr])
    movable = np.flatnonzero(ring & ~fixed)
    for _ in range(10):
        for k in movable:
            V[k] = 0.5 * V[k] + 0.5 * V[nbr[k]].mean(0)
    V = _tangential_relax(V, F, fixed, iterations=30)
    # caps
    face_id = np.ones(len(F), np.int32)
    allF = [F]
    for lp, w in zip(loops, which):
        c, n = final[w]
        new, cf = cap_loop(V, lp[::-1] if False else lp, c, n, edge_mm)
        V = np.vstack([V, new])
        allF.append(cf)
        face_id = np.concatenate([face_id, np.full(len(cf), w + 2, np.int32)])
    F = np.vstack(allF)
    # loops run with the wall's orientation; cap faces must run against them
    for w in range(len(planes)):
        sel = face_id == w + 2
        if (face_normals(V, F[sel])[0] @ final[w][1]).mean() < 0:
            F[sel] = F[sel][:, [0, 2, 1]]
    order = np.argsort(face_id, kind="stable")
    F, face_id = F[order], face_id[order]
    check_surface(V, F, name=f"{kind} simulation template", genus=0, components=1)
    hits = int(self_intersecting_faces(V, F).sum())
    if hits:
        raise MeshError(f"{kind} simulation template: {hits} self-intersecting faces")
    diag = float(np.linalg.norm(V.max(0) - V.min(0)))
    for w, p in enumerate(planes):
        ids = np.unique(F[face_id == w + 2])
        dev = plane_distance(V[ids], "max")
        if dev > 1e-6 * diag:
            raise MeshError(f"{kind}: cap {p.name} is not planar ({dev:.3g} mm)")
    # region: nearest structure
    dists = np.stack([np.abs(np.asarray(igl.signed_distance(V, v, f)[0]).ravel()) for v, f in parts], 1)
    region = np.asarray(_STRUCTURES[kind], np.int32)[np.argmin(dists, 1)]
    face_region = region[F[:, 0]]
    G = world_to_grid(V, base.cube)
    caps = []
    scale = 2.0 / base.cube.extent
    for w, p in enumerate(planes):
        ids = np.unique(F[face_id == w + 2])
        caps.append({"region": int(np.bincount(region[ids]).argmax()), "name": p.name,
                     "center": (G[ids].mean(0)).tolist(), "normal": p.normal.tolist()})
    del scale
    t = Template(G, F, region, face_region, face_id - 1, np.zeros(len(F), np.int32), base.cube, caps, f"{kind}_sim")
    ang = triangle_min_angles(V, F)
    log.info("%s simulation template: %d vertices, %d faces, %.1f mL, min angle %.1f deg (median %.1f)",
             kind, len(V), len(F), signed_volume(V, F) / 1000, ang.min(), np.median(ang))
    return t


def face_ids(template: Template) -> np.ndarray:
    """``(f,)`` int32 ModelFaceID of a simulation template (1 = wall, 2.. = caps)."""
    return template.cap_id.astype(np.int32) + 1


def face_names(template: Template) -> list[str]:
    """Face names in ModelFaceID order: ``wall`` then the caps' names."""
    return ["wall"] + [str(c.get("name", f"cap_{k + 1}")) for k, c in enumerate(template.caps)]


def sim_polydata(template: Template, frame: str = "grid"):
    """The template as PolyData with the SimVascular arrays (``ModelFaceID``, ``GlobalElementID``,
    ``GlobalNodeID``, ``ModelFaceNames``) added to heartkit's template arrays."""
    m = template.to_polydata(frame)
    m.cell_data["ModelFaceID"] = face_ids(template)
    m.cell_data["GlobalElementID"] = np.arange(1, template.faces.shape[0] + 1, dtype=np.int32)
    m.point_data["GlobalNodeID"] = np.arange(1, template.n_vertices + 1, dtype=np.int32)
    m.field_data["ModelFaceNames"] = np.array(face_names(template))
    return m


def write_simulation_template(path, template: Template) -> Path:
    """Write a simulation template ``.vtp`` (grid frame) atomically."""

    return write_mesh(path, sim_polydata(template, "grid"))


def simulation_template(kind_or_path) -> Template:
    """The committed ``lv`` / ``lh`` simulation template (``templates/<kind>_sim.vtp``) or one read from a path."""

    s = str(kind_or_path)
    if s in SIM_KINDS:
        return read_template(TEMPLATES_DIR / f"{s}_sim.vtp")
    return read_template(s)
