"""Fit targets: per-structure points in the grid frame, from a surface, a label map or class probabilities.

:func:`heartkit.space.fit.fit_handles` takes ``{structure label: (m, 3) points}`` in the grid frame of
the cube the fitted mesh lives in (the cube the network read, :class:`~heartkit.frames.Cube`). These
helpers make that dictionary from what a user has:

* :func:`surface_targets`: a surface in world mm with a ``RegionId`` cell array (a phantom's
  ``truth.vtp``, a mesh of a segmentation);
* :func:`label_targets`: an integer label map with its voxel -> world affine (MMWHS raw values are
  understood);
* :func:`probability_targets`: per-class probabilities ``[C, I, J, K]`` (class 0 background), whose 0.5
  level sets give sub-voxel surfaces (the network's segmentation head).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..frames import Cube, voxel_to_world, world_to_grid
from ..geometry import mask_isosurface
from ..io import read_mesh
from ..labels import STRUCTURES, normalize_labels

__all__ = ["surface_targets", "label_targets", "probability_targets", "thin"]


def thin(points, max_points: int | None, seed: int = 0) -> np.ndarray:
    """At most ``max_points`` rows of ``(m, 3)`` points, drawn without replacement by a seeded generator."""
    p = np.asarray(points, np.float64)
    if max_points is None or len(p) <= max_points:
        return p
    idx = np.random.default_rng(seed).choice(len(p), int(max_points), replace=False)
    return p[np.sort(idx)]


def surface_targets(mesh, cube: Cube, structures=None, max_points: int | None = 4000) -> dict[int, np.ndarray]:
    """Target points from a surface in world mm with a ``RegionId`` cell array.

    Args:
        mesh: ``pyvista.PolyData`` (or a path to one), world mm (RAS), cell data ``RegionId`` (1..7).
        cube: the :class:`~heartkit.frames.Cube` whose grid frame the fit uses.
        structures: labels to keep (default every label present).
        max_points: at most this many points per structure (vertices, seeded thinning).
    Returns:
        structure label -> ``(m, 3)`` float64 points, grid frame of ``cube``.
    """
    import pyvista as pv

    m = read_mesh(mesh) if not isinstance(mesh, pv.DataSet) else mesh
    if "RegionId" not in m.cell_data:
        raise InputError("mesh: needs a cell array 'RegionId' (structure label of each face)")
    faces = m.faces.reshape(-1, 4)[:, 1:] if m.n_cells else np.zeros((0, 3), np.int64)
    region = np.asarray(m.cell_data["RegionId"]).astype(np.int64)
    pts = np.asarray(m.points, np.float64)
    want = [int(r) for r in np.unique(region) if r > 0] if structures is None else [int(r) for r in structures]
    out = {}
    for r in want:
        vids = np.unique(faces[region == r])
        if len(vids):
            out[r] = thin(world_to_grid(pts[vids], cube), max_points, seed=r)
    return out


def label_targets(labels, affine, cube: Cube, structures=None, max_points: int | None = 4000,
                  sigma: float = 0.0) -> dict[int, np.ndarray]:
    """Target points from a label map: the 0.5 level set of each structure's mask (marching cubes).

    Args:
        labels: ``[I, J, K]`` integer labels (0..7 or MMWHS raw), voxel frame.
        affine: ``(4, 4)`` voxel -> world mm.
        cube: the cube whose grid frame the fit uses.
        structures: labels to keep (default every structure present).
        max_points, sigma: thinning per structure; Gaussian blur of each mask in voxels before meshing.
    Returns:
        structure label -> ``(m, 3)`` float64 points, grid frame of ``cube``; a structure absent from the
        map is absent here (:func:`~heartkit.space.fit.fit_handles` then refuses it, naming it).
    """
    lab = normalize_labels(labels, "labels")
    if lab.ndim != 3:
        raise InputError(f"labels: expected a 3D label map, got shape {lab.shape}")
    want = [int(r) for r in np.unique(lab) if r > 0] if structures is None else [int(r) for r in structures]
    out = {}
    for r in want:
        mask = lab == r
        if not mask.any():
            continue
        V, _ = mask_isosurface(mask, affine, sigma=sigma, orient=False, name=STRUCTURES.get(r, str(r)))
        out[r] = thin(world_to_grid(V, cube), max_points, seed=r)
    return out


def probability_targets(prob, affine, cube: Cube, level: float = 0.5, max_points: int | None = 4000,
                        min_voxels: int = 8) -> dict[int, np.ndarray]:
    """Target points from per-class probabilities: the ``level`` set of each structure's probability.

    Args:
        prob: ``[C, I, J, K]`` float probabilities (softmax over C; class 0 background, class k structure k),
            voxel frame.
        affine: ``(4, 4)`` voxel -> world mm of the probability volume (the network's cube: ``cube.affine``).
        cube: the cube whose grid frame the fit uses.
        level: the iso-value (0.5).
        max_points: thinning per structure.
        min_voxels: a structure with fewer voxels above ``level`` is left out.
    Returns:
        structure label -> ``(m, 3)`` float64 points, grid frame of ``cube``.
    """
    from skimage.measure import marching_cubes

    p = np.asarray(prob, dtype=np.float32)
    if p.ndim != 4 or p.shape[0] < 2:
        raise InputError(f"prob: expected [C, I, J, K] class probabilities with C >= 2, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError("prob: holds NaN or infinite values")
    out = {}
    for r in range(1, p.shape[0]):
        pk = p[r]
        if int((pk > level).sum()) < min_voxels:
            continue
        padded = np.pad(pk, 1)                              # closed surfaces where a structure meets the border
        v, _, _, _ = marching_cubes(padded, level)
        out[r] = thin(world_to_grid(voxel_to_world(v - 1.0, affine), cube), max_points, seed=r)
    return out
