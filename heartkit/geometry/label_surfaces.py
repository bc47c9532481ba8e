"""Surfaces of a label volume: one closed surface per structure, as the original makes its ground truth.

Per structure: marching cubes (scikit-image) on the structure's binary mask,
windowed-sinc smoothing (VTK's ``vtkWindowedSincPolyDataFilter``, which is
pyvista's ``smooth_taubin``), points moved to world millimetres with the
affine, faces oriented so normals point **out** of the structure. The seven
surfaces are appended into one ``PolyData`` with point and cell ``RegionId``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, MeshError
from .isosurface import mask_isosurface
from .polydata import to_polydata
from .topology import is_closed_manifold
from .volume import signed_volume
from ..labels import STRUCTURES
from .._log import get_logger

log = get_logger(__name__)

__all__ = ["label_surfaces", "mask_surface"]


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
