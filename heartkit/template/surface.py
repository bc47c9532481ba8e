"""One structure's closed surface from a label mask: the per-structure half of :func:`heartkit.template.build_template`.

1. the structure's binary mask, largest connected component, lightly smoothed
   (Gaussian, ``mask_sigma`` voxels) and padded so that a structure cut by the
   volume border still closes (with a flat end: where vessel caps grow);
2. marching cubes at level 0.5 (scikit-image), mapped to world mm by the affine;
3. windowed-sinc smoothing (``vtkWindowedSincPolyDataFilter`` through pyvista's
   ``smooth_taubin``, ``smooth_iterations`` iterations);
4. quadric decimation (``vtkQuadricDecimation``) to ``target_vertices``
   vertices; libigl's ``qslim`` is the fallback should VTK's result not be a
   closed manifold.

:func:`label_volume` checks a label volume and its affine. Both :mod:`heartkit.template.build` and
:mod:`heartkit.template.autocaps` (the fine surface caps are found on) use this module.
"""

from __future__ import annotations

import numpy as np

from .._log import get_logger
from ..errors import InputError, MeshError
from ..geometry import (largest_component, mask_isosurface, polydata_arrays, remove_unreferenced, signed_volume,
                        surface_report, to_polydata)
from ..labels import normalize_labels

log = get_logger(__name__)

#: vertices per structure of the default templates (the original used 3,260)
DEFAULT_TARGET_VERTICES = 800
#: windowed-sinc iterations, per structure and again on the assembled mesh
DEFAULT_SMOOTH_ITERATIONS = 50

__all__ = ["DEFAULT_TARGET_VERTICES", "DEFAULT_SMOOTH_ITERATIONS", "structure_surface", "smooth_surface", "label_volume"]


def smooth_surface(V, F, iterations: int, pass_band: float):
    """Windowed-sinc smoothing of a surface: ``V`` ``(n, 3)`` float64 (any frame), ``F`` ``(f, 3)`` int64 ->
    ``(n, 3)`` float64 in the same frame (``iterations <= 0``: ``V`` unchanged)."""
    if iterations <= 0:
        return V
    m = to_polydata(V, F).smooth_taubin(
        n_iter=int(iterations), pass_band=pass_band, boundary_smoothing=True,
        feature_smoothing=False, non_manifold_smoothing=False, normalize_coordinates=True,
    )
    return np.asarray(m.points, np.float64)


def _closed_ok(V, F, genus: int = 0) -> bool:
    r = surface_report(V, F)
    return r["closed"] and r["manifold"] and r["oriented"] and r["components"] == 1 and r["genus"] == genus


def _decimate(V, F, target: int, name: str, genus: int = 0):
    """Decimate a closed surface of genus ``genus`` to about ``target`` vertices (F = 2 V - 4 + 4 genus)."""
    import igl

    n = len(V)
    while n < 1.2 * target:  # too coarse: refine first (loop subdivision keeps it closed and smooth)
        m = to_polydata(V, F).subdivide(1, "loop")
        V, F = polydata_arrays(m)
        n = len(V)
    target_faces = 2 * target - 4 + 4 * genus
    red = 1.0 - target_faces / len(F)
    m = to_polydata(V, F).decimate(red, volume_preservation=True)
    V2, F2 = polydata_arrays(m)
    if _closed_ok(V2, F2, genus) and abs(len(V2) - target) <= 0.05 * target:
        return V2, F2
    log.info("%s: vtkQuadricDecimation gave %d vertices or a broken surface; using libigl qslim", name, len(V2))
    out = igl.qslim(np.asfortranarray(V), np.asfortranarray(F, dtype=np.int32), int(target_faces))
    return remove_unreferenced(out[0], out[1])


def structure_surface(
    mask,
    affine,
    target_vertices: int = DEFAULT_TARGET_VERTICES,
    smooth_iterations: int = DEFAULT_SMOOTH_ITERATIONS,
    pass_band: float = 0.1,
    mask_sigma: float = 0.75,
    name: str = "structure",
    genus: int = 0,
):
    """One structure's closed surface from its binary mask.

    Args:
        mask: ``[I, J, K]`` bool, voxel frame.
        affine: ``(4, 4)`` voxel -> world mm (RAS).
        target_vertices: vertex count after decimation (``None`` or 0: no decimation).
        smooth_iterations: windowed-sinc iterations before decimation.
        pass_band: windowed-sinc pass band (smaller smooths more).
        mask_sigma: Gaussian sigma (voxels) applied to the mask before marching cubes.
        name: for messages.
        genus: the genus the surface must have (0 for every MMWHS structure;
            a myocardium with separate mitral and aortic openings has genus 1).
    Returns:
        ``(V, F)``: ``(n, 3)`` float64 world mm, ``(f, 3)`` int64, outward oriented.
    Raises:
        InputError if the mask is empty; MeshError if no closed genus-0 surface results.
    """
    from scipy import ndimage

    m = np.asarray(mask, bool)
    if not m.any():
        raise InputError(f"labels: {name} has no voxels")
    lab, nl = ndimage.label(m)
    if nl > 1:
        sizes = np.bincount(lab.ravel())
        sizes[0] = 0
        m = lab == sizes.argmax()
    # zero padding beyond the volume: a structure cut by the border closes with a flat end
    V, F = mask_isosurface(m, affine, margin=3, clamp=False, sigma=mask_sigma, min_peak=0.5, orient=False,
                           name=f"labels: {name}")
    V, F = largest_component(V, F)
    m0 = to_polydata(V, F).clean()
    V, F = polydata_arrays(m0)
    if signed_volume(V, F) < 0:
        F = F[:, ::-1].copy()
    V = smooth_surface(V, F, smooth_iterations, pass_band)
    if not _closed_ok(V, F, genus):
        r = surface_report(V, F)
        raise MeshError(
            f"labels: {name} does not give one closed genus-{genus} surface after marching cubes "
            f"(closed {r['closed']}, manifold {r['manifold']}, components {r['components']}, genus {r['genus']}); "
            "smooth or close the label mask"
        )
    if target_vertices:
        V, F = _decimate(V, F, int(target_vertices), name, genus)
    return V, F


def label_volume(labels, affine) -> tuple[np.ndarray, np.ndarray]:
    """A label volume and its affine, checked: ``(labels (I, J, K) uint8 heartkit 0..7, affine (4, 4) float64)``.

    Raises:
        InputError naming ``labels`` (unknown values, not 3D) or ``affine`` (not 4 x 4).
    """
    lab = normalize_labels(labels)
    if lab.ndim != 3:
        raise InputError(f"labels: expected a 3D volume, got shape {lab.shape}")
    A = np.asarray(affine, np.float64)
    if A.shape != (4, 4):
        raise InputError(f"affine: expected a 4x4 matrix, got shape {A.shape}")
    return lab, A
