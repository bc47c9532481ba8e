"""One closed, manifold, outward surface around all structures of a template.

The biharmonic weights are solved on a tet mesh of the *union* of the heart's
structures. Boolean mesh unions of touching, overlapping surfaces are fragile;
this module goes through a voxel grid instead:

1. inside mask = union over structures of the kit's voxeliser
   (:func:`heartkit.geometry.surfaces_mask`, generalised winding numbers; one
   structure at a time so overlaps do not cancel),
2. a signed distance: exact (``igl.point_mesh_squared_distance``) in a narrow
   band around the level set, Euclidean distance transform of the mask
   elsewhere, and its level set ``margin`` voxels *outside* the structures by
   marching cubes (scikit-image), so that every template vertex falls inside a
   tet and barycentric interpolation of W keeps linear precision,
3. largest component, windowed-sinc smoothing (VTK; skipped where it would
   make the sheets of a narrow gap intersect), edge-collapse decimation
   (libigl, blocking collapses that would self-intersect) to ``target_vertices``,
4. checks: closed, manifold, outward (:func:`heartkit.geometry.check_surface`),
   no self-intersection (libigl/CGAL), and every template vertex inside (generalised winding number > 1/2); if one
   is outside, the margin grows by 1.5x and the surface is remade.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, MeshError
from ..geometry import (check_surface, largest_component, self_intersecting_pairs, signed_volume,
                        surfaces_mask, to_polydata)
from .._log import get_logger

log = get_logger(__name__)
_ATTEMPTS = 4


def _pieces(template, TF):
    """Face subsets that are each closed surfaces: the structures, else the connected components."""
    import igl

    fr = getattr(template, "face_region", None)
    if fr is not None and len(np.unique(fr)) > 1:
        return [TF[fr == r] for r in np.unique(fr)]
    _, comp = igl.facet_components(TF)
    comp = np.asarray(comp).ravel()
    return [TF[comp == c] for c in np.unique(comp)]


def _inside_mask(TV, pieces, origin, h, shape) -> np.ndarray:
    """``[I, J, K]`` bool: voxels (spacing ``h``, voxel 0 at ``origin``, the template's frame) inside any piece."""
    A = np.diag([h, h, h, 1.0])
    A[:3, 3] = origin
    return surfaces_mask([(TV, F) for F in pieces], shape, A)


def _signed_distance(TV, TF, mask, origin, h, lo, hi):
    """Signed distance in voxels (+ outside): exact where the mask's distance lies in ``[lo, hi]``."""
    import igl
    from scipy import ndimage

    dout = ndimage.distance_transform_edt(~mask)
    din = ndimage.distance_transform_edt(mask)
    phi = np.where(mask, 0.5 - din, dout - 0.5)
    near = (phi >= lo) & (phi <= hi)
    Q = origin + h * np.argwhere(near)
    d2, _, _ = igl.point_mesh_squared_distance(Q, TV, TF)
    phi[near] = np.where(mask[near], -1.0, 1.0) * np.sqrt(d2) / h
    return phi


def _surface_at(phi, level, origin, h):
    from skimage.measure import marching_cubes

    verts, faces, _, _ = marching_cubes(phi, level=level, spacing=(h, h, h), allow_degenerate=False, method="lewiner")
    V = verts + origin
    F = faces.astype(np.int64)
    return largest_component(V, F)


def union_surface(
    template,
    resolution: int = 80,
    margin: float = 1.5,
    target_vertices: int | None = 5000,
    smooth_iterations: int = 20,
    pass_band: float = 0.1,
):
    """A closed manifold outward surface enclosing every structure of ``template``.

    Args:
        template: a :class:`~heartkit.template.Template` (grid frame), or a pair
            ``(vertices (n, 3) float, faces (f, 3) int)`` of closed outward surfaces.
        resolution: voxels along the longest side of the template's bounding box
            (80: about 1.5 voxels of the original's 128 grid for a whole-heart template).
        margin: offset of the surface outside the structures, in voxels.
        target_vertices: decimate to about this many vertices (``None``: keep
            the marching-cubes resolution).
        smooth_iterations / pass_band: windowed-sinc smoothing (VTK) settings.
    Returns:
        ``(V, F)``: ``(u, 3)`` float64 vertices in the template's frame (grid)
        and ``(g, 3)`` int64 outward triangles; one component, closed, manifold.
    Raises:
        InputError for bad arguments; MeshError (naming the bad edges) when no
        clean surface comes out.
    """
    import igl

    if hasattr(template, "vertices") and hasattr(template, "faces"):
        TV, TF = template.vertices, template.faces
    else:
        try:
            TV, TF = template
        except (TypeError, ValueError):
            raise InputError("template: expected a Template or a (vertices, faces) pair") from None
    TV = np.ascontiguousarray(TV, dtype=np.float64)
    TF = np.ascontiguousarray(TF, dtype=np.int64)
    if TV.ndim != 2 or TV.shape[1] != 3 or TF.ndim != 2 or TF.shape[1] != 3 or len(TF) == 0:
        raise InputError(f"template: expected (n, 3) vertices and (f, 3) faces, got {TV.shape} and {TF.shape}")
    if int(resolution) < 16:
        raise InputError(f"resolution: must be >= 16 voxels, got {resolution}")
    if margin <= 0:
        raise InputError(f"margin: must be > 0 voxels, got {margin}")

    lo, hi = TV.min(0), TV.max(0)
    h = float((hi - lo).max()) / int(resolution)
    max_margin = margin * 1.5 ** (_ATTEMPTS - 1)
    pad = int(np.ceil(max_margin + 4))
    origin = lo - pad * h
    shape = np.ceil((hi - lo) / h).astype(int) + 2 * pad + 1
    mask = _inside_mask(TV, _pieces(template, TF), origin, h, shape)
    if not mask.any():
        raise MeshError("template: no voxel is inside its surfaces (are they closed? is resolution too low?)")
    n_out = 0
    for _ in range(_ATTEMPTS):
        # exact distances near the level set (the mask's distance is within a voxel of the true one)
        phi = _signed_distance(TV, TF, mask, origin, h, margin - 2.0, margin + 2.0)
        V, F = _surface_at(phi, margin, origin, h)
        if smooth_iterations:
            mesh = to_polydata(V, F).smooth_taubin(n_iter=smooth_iterations, pass_band=pass_band, boundary_smoothing=False)
            Vs = np.asarray(mesh.points, np.float64)
            if len(self_intersecting_pairs(Vs, F)) == 0:  # smoothing can push the sheets of a narrow gap together
                V = Vs
            else:
                log.info("union surface: smoothing made the surface self-intersect; keeping the marching-cubes surface")
        if target_vertices and len(V) > target_vertices:
            args = (np.asfortranarray(V), np.asfortranarray(F.astype(np.int32)), int(2 * target_vertices - 4))
            U, G, _, _ = igl.decimate(*args)
            U, G = largest_component(U, G)
            if len(self_intersecting_pairs(U, G)):
                # redo, refusing edge collapses that make the surface self-intersect (narrow gaps; slower)
                U, G, _, _ = igl.decimate(*args, block_intersections=True)
                U, G = largest_component(U, G)
            V, F = U, G
        if signed_volume(V, F) < 0:
            F = np.ascontiguousarray(F[:, ::-1])
        check_surface(V, F, name="union surface", genus=None, components=1)
        bad = self_intersecting_pairs(V, F)
        if len(bad):
            raise MeshError(
                f"union surface: {len(bad)} pairs of faces intersect (e.g. {bad[:3].tolist()}); "
                "raise resolution or margin, or turn smoothing off"
            )
        n_out = int((np.asarray(igl.fast_winding_number(V, F, TV)) < 0.5).sum())
        if n_out == 0:
            log.info("union surface: %d vertices, %d faces (voxel %.4g, margin %.3g voxels)", len(V), len(F), h, margin)
            return V, F
        log.info("union surface: %d template vertices outside at margin %.3g voxels; retrying with a larger margin", n_out, margin)
        margin *= 1.5
    raise MeshError(f"union surface: {n_out} template vertices stay outside the union surface; raise resolution or margin")
