"""Between meshes and voxels: the one mesh voxeliser, a mask's isosurface, and a label map's ground-truth surfaces.

* :func:`inside_mask`: the voxels of a grid inside one closed surface, by generalised winding numbers
  (libigl's ``fast_winding_number``; right for slightly open, self-intersecting or inverted meshes);
  :func:`surfaces_mask` the union of several.
* :func:`mask_isosurface`: a binary mask's 0.5 level set (marching cubes, scikit-image) in world mm.
* :func:`label_surfaces`: one closed surface per structure, as the original makes its ground truth.
  Per structure: marching cubes on the structure's binary mask, windowed-sinc smoothing (VTK's
  ``vtkWindowedSincPolyDataFilter``, which is pyvista's ``smooth_taubin``), points moved to world
  millimetres with the affine, faces oriented so normals point **out** of the structure. The seven
  surfaces are appended into one ``PolyData`` with point and cell ``RegionId``.

Affines are ``(4, 4)`` voxel -> world mm (RAS), voxel centres at integer indices.
"""

from __future__ import annotations

import numpy as np

from .._log import get_logger
from ..errors import InputError, MeshError
from ..labels import STRUCTURES
from .connectivity import is_closed_manifold
from .measures import signed_volume
from .mesh import check_mesh, to_polydata

log = get_logger(__name__)

__all__ = ["inside_mask", "surfaces_mask", "mask_window", "mask_isosurface", "mask_surface", "label_surfaces"]


def inside_mask(vertices_world, faces, shape, affine, threshold: float = 0.5):
    """Voxels of a grid whose centres lie inside one closed surface (``|winding number| > threshold``).

    Only the voxels in the surface's bounding box are evaluated.

    Args:
        vertices_world: ``(n, 3)`` float, world mm (the frame ``affine`` maps voxels to).
        faces: ``(f, 3)`` int.
        shape: ``(I, J, K)`` of the image grid.
        affine: ``(4, 4)`` voxel -> world mm of that grid.
        threshold: ``|winding number|`` above which a centre is inside.
    Returns:
        ``(box, mask)``: ``box`` a tuple of 3 slices into the grid (the surface's
        bounding box, clipped to the grid), ``mask`` a bool array of the box's
        shape; ``(None, None)`` when the surface misses the grid.
    """
    import igl

    v, f = check_mesh(vertices_world, faces, "vertices_world")
    if len(f) == 0:
        return None, None
    A = np.asarray(affine, np.float64)
    shape = tuple(int(s) for s in shape)
    ijk = np.linalg.solve(A[:3, :3], (v[np.unique(f)] - A[:3, 3]).T).T
    lo = np.maximum(np.floor(ijk.min(0)).astype(int), 0)
    hi = np.minimum(np.ceil(ijk.max(0)).astype(int) + 1, shape)
    if np.any(hi <= lo):
        return None, None
    axes = [np.arange(a, b, dtype=np.float64) for a, b in zip(lo, hi)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    w = igl.fast_winding_number(v, f, centres @ A[:3, :3].T + A[:3, 3])
    box = tuple(slice(a, b) for a, b in zip(lo, hi))
    return box, (np.abs(w) > threshold).reshape(hi - lo)


def surfaces_mask(surfaces, shape, affine, threshold: float = 0.5) -> np.ndarray:
    """The voxels of a grid inside any of several closed surfaces (:func:`inside_mask` of each, or-ed).

    One surface at a time, so that overlapping surfaces do not cancel.

    Args:
        surfaces: iterable of ``(vertices (n, 3) float world mm, faces (f, 3) int)`` pairs.
        shape: ``(I, J, K)`` of the grid. affine: ``(4, 4)`` voxel -> world mm of that grid.
        threshold: as :func:`inside_mask`.
    Returns:
        ``[I, J, K]`` bool, voxel frame.
    """
    shape = tuple(int(s) for s in shape)
    mask = np.zeros(shape, bool)
    for v, f in surfaces:
        box, m = inside_mask(v, f, shape, affine, threshold)
        if box is not None:
            mask[box] |= m
    return mask


def mask_window(mask, margin: int, clamp: bool = True, pad: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Crop a mask to its bounding box plus a margin, as a float32 array with zeros around it.

    The window is ``[min - margin, max + 1 + margin)`` per axis; with ``clamp`` it is cut to the
    volume first; then ``pad`` zero voxels are added on every side. Voxels of the window outside
    the volume are zero. With ``margin + pad >= 1`` the mask's surface is always closed.

    Args:
        mask: ``[I, J, K]`` bool, voxel frame, not empty.
        margin, clamp, pad: as above (voxels).
    Returns:
        ``(sub, origin)``: the float32 window and ``(3,)`` int64 voxel index of its element ``[0, 0, 0]``.
    """
    m = np.asarray(mask, bool)
    idx = np.argwhere(m)
    lo, hi = idx.min(0) - margin, idx.max(0) + 1 + margin
    if clamp:
        lo, hi = np.maximum(lo, 0), np.minimum(hi, m.shape)
    sub = np.zeros(tuple(hi - lo), np.float32)
    s_lo, s_hi = np.maximum(lo, 0), np.minimum(hi, m.shape)
    sub[tuple(slice(a - b, c - b) for a, c, b in zip(s_lo, s_hi, lo))] = m[tuple(slice(a, c) for a, c in zip(s_lo, s_hi))]
    if pad:
        sub = np.pad(sub, int(pad))
    return sub, lo - int(pad)


def mask_isosurface(mask, affine, margin: int = 3, clamp: bool = False, pad: int = 0, sigma: float = 0.0,
                    min_peak: float | None = None, allow_degenerate: bool = False, orient: bool = True,
                    name: str = "mask"):
    """The 0.5 level set of a (blurred) binary mask as a triangle surface in world mm, oriented outward.

    Steps: crop (:func:`mask_window`), optional Gaussian blur of ``sigma`` voxels (zeros outside),
    marching cubes at 0.5 (scikit-image), voxel -> world mm through ``affine`` and, with ``orient``,
    faces flipped when the enclosed signed volume is negative.

    Args:
        mask: ``[I, J, K]`` bool, voxel frame.
        affine: ``(4, 4)`` voxel -> world mm (RAS).
        margin, clamp, pad: the crop (:func:`mask_window`).
        sigma: Gaussian sigma in voxels (0: none).
        min_peak: with a blur, raise :class:`~heartkit.errors.MeshError` when the blurred peak is at or
            below this (a structure too thin to survive the blur); ``None``: no check.
        allow_degenerate: keep marching cubes' zero-area triangles.
        orient: make the faces outward here (callers that smooth or clean first orient afterwards).
        name: the structure, for messages.
    Returns:
        ``(V (n, 3) float64 world mm, F (f, 3) int64)``; may hold several components.
    Raises:
        InputError: an empty mask. MeshError: too thin (``min_peak``).
    """
    from scipy import ndimage
    from skimage.measure import marching_cubes

    m = np.asarray(mask, bool)
    if m.ndim != 3:
        raise InputError(f"{name}: expected a 3D mask, got shape {m.shape}")
    if not m.any():
        raise InputError(f"{name}: the mask has no voxels")
    sub, origin = mask_window(m, margin, clamp, pad)
    if sigma > 0:
        sub = ndimage.gaussian_filter(sub, sigma, mode="constant")
        if min_peak is not None and sub.max() <= min_peak:
            raise MeshError(f"{name} is too thin to give a surface after smoothing the mask (sigma {sigma} voxels)")
    v, f, _, _ = marching_cubes(sub, 0.5, allow_degenerate=allow_degenerate)
    A = np.asarray(affine, np.float64)
    V = (v + origin) @ A[:3, :3].T + A[:3, 3]
    F = f.astype(np.int64)
    if orient and signed_volume(V, F) < 0:
        F = np.ascontiguousarray(F[:, ::-1])
    return V, F


def mask_surface(mask: np.ndarray, affine: np.ndarray, n_iter: int = 30, pass_band: float = 0.05,
                 reduction: float = 0.5, sigma: float = 0.5):
    """One closed, outward-oriented surface of a binary mask, in world mm.

    Args:
        mask: ``(I, J, K)`` bool, voxel frame.
        affine: ``(4, 4)`` voxel -> world mm (RAS).
        n_iter: windowed-sinc iterations (0 = no smoothing).
        pass_band: windowed-sinc pass band (smaller = smoother).
        reduction: fraction of triangles removed by quadric decimation after smoothing
            (0 = keep the marching-cubes density, about one vertex per voxel face).
    Returns:
        ``pyvista.PolyData`` (triangles, world mm, point ``Normals`` outward), or ``None`` for an empty mask.
    """
    if not np.any(mask):
        return None
    # one voxel of margin inside the volume, then two of zero padding: the surface is always closed
    kw = dict(margin=1, clamp=True, pad=2, orient=False, name="mask")
    try:
        xyz, faces = mask_isosurface(mask, affine, sigma=sigma, min_peak=0.55, **kw)
    except MeshError:  # a structure one voxel thin everywhere would vanish under the blur
        log.debug("mask too thin for a %.1f-voxel blur; meshing it unblurred", sigma)
        xyz, faces = mask_isosurface(mask, affine, **kw)
    mesh = to_polydata(xyz, faces)
    mesh = mesh.connectivity("largest")
    mesh = mesh.clean()
    if n_iter > 0:
        mesh = mesh.smooth_taubin(n_iter=n_iter, pass_band=pass_band, normalize_coordinates=True,
                                  boundary_smoothing=False, feature_smoothing=False)
    if reduction > 0:
        dec = mesh.decimate(reduction, volume_preservation=True)
        if is_closed_manifold(dec.regular_faces):  # quadric decimation can, rarely, pinch an edge
            mesh = dec
        else:
            log.debug("decimation broke the surface; keeping the undecimated one")
    # outward orientation: the enclosed signed volume must be positive
    if signed_volume(np.asarray(mesh.points), mesh.regular_faces) < 0:
        mesh = mesh.flip_faces() if hasattr(mesh, "flip_faces") else mesh.flip_normals()
    mesh = mesh.compute_normals(cell_normals=False, point_normals=True, split_vertices=False,
                                consistent_normals=False, auto_orient_normals=False)
    return mesh


def label_surfaces(labels: np.ndarray, affine: np.ndarray, structures=None, n_iter: int = 30,
                   pass_band: float = 0.05, reduction: float = 0.5):
    """Ground-truth surfaces of every structure in a label volume, merged.

    Args:
        labels: ``(I, J, K)`` integer labels 0..7 (voxel frame).
        affine: ``(4, 4)`` voxel -> world mm (RAS).
        structures: labels to mesh (default: all of 1..7 that are present).
        n_iter, pass_band: windowed-sinc smoothing.
        reduction: quadric decimation after smoothing (see :func:`mask_surface`).
    Returns:
        ``pyvista.PolyData`` in world mm with point and cell ``RegionId`` (int32),
        point ``Normals`` (outward) and ``field_data["heartkit_frame"] = "world"``. Points are
        float32 rounded to 1/256 mm and normals to 1/1024 (so files stay small and what is
        written is exactly what is returned).
    """
    import pyvista as pv

    labels = np.asarray(labels)
    if labels.ndim != 3:
        raise InputError(f"labels: expected a 3D label volume, got shape {labels.shape}")
    structures = sorted(STRUCTURES) if structures is None else list(structures)
    parts = []
    for l in structures:
        m = mask_surface(labels == l, affine, n_iter=n_iter, pass_band=pass_band, reduction=reduction)
        if m is None:
            log.debug("structure %d absent: no surface", l)
            continue
        m.point_data["RegionId"] = np.full(m.n_points, l, np.int32)
        m.cell_data["RegionId"] = np.full(m.n_cells, l, np.int32)
        parts.append(m)
    if not parts:
        raise InputError("labels: no structure (1..7) present, nothing to mesh")
    out = pv.merge(parts, merge_points=False) if len(parts) > 1 else parts[0]
    keep = {"RegionId", "Normals"}
    for k in list(out.point_data.keys()):
        if k not in keep:
            del out.point_data[k]
    for k in list(out.cell_data.keys()):
        if k not in keep:
            del out.cell_data[k]
    out.points = _quantise(out.points, 8)
    out.point_data["Normals"] = _quantise(out.point_data["Normals"], 10)
    out.GetPolys().ConvertTo32BitStorage()
    out.field_data["heartkit_frame"] = np.array(["world"])
    return out


def _quantise(a, bits: int) -> np.ndarray:
    """Round to multiples of ``2**-bits`` (exact in float32: compresses well, reads back identical)."""
    return (np.round(np.asarray(a, np.float64) * 2.0**bits) / 2.0**bits).astype(np.float32)
