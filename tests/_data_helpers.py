"""Helpers shared by the data and training tests: tiny synthetic cases with exact ground truth.

(No tests here; pytest collects the module and finds none.)
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

SHAPE = (30, 34, 26)
SPACING = (1.3, 1.1, 1.5)


def case_affine(spacing=SPACING, origin=(-20.0, -15.0, 10.0), flip_i=True) -> np.ndarray:
    """A non-trivial voxel -> world affine: anisotropic, offset, first axis flipped (LAS-like)."""
    A = np.diag([*spacing, 1.0])
    A[:3, 3] = origin
    if flip_i:
        A[0, 0] = -A[0, 0]
    return A


def case_labels(shape=SHAPE, shift=(0.0, 0.0, 0.0)) -> np.ndarray:
    """An ellipsoid LV (3) and a ball LA (2), uint8 ``[I, J, K]``."""
    i, j, k = np.meshgrid(*[np.arange(s, dtype=float) for s in shape], indexing="ij")
    c = np.array(shape, float) / 2 + np.array(shift)
    lab = np.zeros(shape, np.uint8)
    lv = ((i - c[0]) / 8.5) ** 2 + ((j - c[1] + 3) / 7.0) ** 2 + ((k - c[2]) / 6.0) ** 2 <= 1
    la = ((i - c[0] + 1) ** 2 + (j - c[1] - 8.0) ** 2 + (k - c[2] - 1) ** 2) <= 4.5**2
    lab[lv] = 3
    lab[la & ~lv] = 2
    return lab


def label_truth(labels, affine):
    """Marching cubes at 0.5 of each structure's mask: points exactly on the label boundary.

    Returns a pyvista PolyData in world mm with point ``RegionId`` and outward ``Normals``.
    """
    import pyvista as pv
    from skimage.measure import marching_cubes

    from heartkit.frames import voxel_to_world

    meshes = []
    for lab in sorted(set(np.unique(labels)) - {0}):
        m = np.pad((labels == lab).astype(np.float32), 1)
        v, f, _, _ = marching_cubes(m, 0.5)
        v = v - 1.0
        w = voxel_to_world(v, affine)
        mesh = pv.PolyData(w, np.hstack([np.full((len(f), 1), 3), f]).ravel())
        mesh = mesh.compute_normals(point_normals=True, cell_normals=False, auto_orient_normals=True, split_vertices=False)
        mesh.point_data["RegionId"] = np.full(mesh.n_points, int(lab), np.int32)
        meshes.append(mesh)
    out = meshes[0].merge(meshes[1:]) if len(meshes) > 1 else meshes[0]
    out.field_data["heartkit_frame"] = np.array(["world"])
    return out


def write_case(folder, seed=0, modality="ct", shift=(0.0, 0.0, 0.0), truth=True, shape=SHAPE) -> Path:
    """Write one phantom-layout case (image.nii.gz, label.nii.gz, truth.vtp, subject.json)."""
    from heartkit.io import atomic_write_json, write_mesh, write_nifti

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    A = case_affine()
    lab = case_labels(shape, shift)
    if modality == "ct":
        img = np.where(lab > 0, 320.0, -820.0) + rng.normal(0, 20, shape)
        write_nifti(folder / "image.nii.gz", img, A, dtype=np.int16)
    else:
        img = np.where(lab > 0, 900.0, 120.0) + rng.normal(0, 15, shape)
        write_nifti(folder / "image.nii.gz", img.astype(np.float32), A, dtype=np.float32)
    write_nifti(folder / "label.nii.gz", lab, A, dtype=np.uint8)
    if truth:
        write_mesh(folder / "truth.vtp", label_truth(lab, A))
    atomic_write_json(folder / "subject.json", {"seed": seed, "params": {"modality": modality}})
    return folder


def write_cohort(root, n=3, modality="ct", seed=0) -> Path:
    root = Path(root)
    rng = np.random.default_rng(seed)
    for c in range(n):
        write_case(root / f"case_{c:03d}", seed=seed + c, modality=modality, shift=tuple(rng.uniform(-1.5, 1.5, 3)))
    (root / "manifest.json").write_text(json.dumps({"n": n}))
    return root


def boundary_distance_vox(points_grid, labels, structure=None) -> np.ndarray:
    """Distance (in cube voxels) from grid-frame points to the 0.5 iso-surface of a cube label map.

    Args:
        points_grid: ``(m, 3)`` grid frame of the cube the ``[S, S, S]`` ``labels`` live on.
        labels: ``[S, S, S]`` label map; ``structure`` picks one label (``None``: foreground).
    Returns:
        ``(m,)`` distances in voxels (point-to-triangle, libigl).
    """
    import igl
    from skimage.measure import marching_cubes

    lab = np.asarray(labels)
    S = lab.shape[0]
    mask = (lab > 0) if structure is None else (lab == structure)
    v, f, _, _ = marching_cubes(np.pad(mask.astype(np.float32), 1), 0.5)
    v = v - 1.0
    p = (np.asarray(points_grid, np.float64) + 1.0) * 0.5 * (S - 1)  # grid -> cube voxel
    d2, _, _ = igl.point_mesh_squared_distance(p, v.astype(np.float64), f.astype(np.int64))
    return np.sqrt(d2)
