"""Ground-truth surfaces of a case: from its ``truth.vtp`` or, when absent, from its label map."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._log import get_logger
from ..errors import FileFormatError, InputError
from ..geometry import (label_surfaces, polydata_faces, region_ids, structure_volumes, voxel_count_volumes,
                        voxel_volume_mm3, triangles_with_regions)
from ..io.mesh import read_mesh

log = get_logger(__name__)

__all__ = ["read_truth", "truth_from_labels", "truth_volumes", "label_volumes", "subsample"]

#: length of the per-case volume vector: index = heartkit label (0 = background, always nan)
N_LABELS = 8


def read_truth(path, mesh=None):
    """Read a ground-truth surface file (world mm, point ``RegionId`` and ``Normals``).

    Args:
        path: a ``.vtp`` (or any mesh pyvista reads) in world mm.
        mesh: the file already read (``pyvista.PolyData``), so that a caller who also needs
            :func:`truth_volumes` reads it once; ``path`` then only names it in messages.
    Returns:
        ``(points, normals, region)``: ``(m, 3)`` float64 world mm, ``(m, 3)`` float64
        unit outward normals, ``(m,)`` int64 structure labels.
    Raises:
        FileFormatError naming the file when it is unreadable, has no ``RegionId``,
        or says it is not in the world frame.
    """
    path = Path(path)
    mesh = read_mesh(path) if mesh is None else mesh
    fd = mesh.field_data
    if "heartkit_frame" in fd and str(fd["heartkit_frame"][0]) != "world":
        raise FileFormatError(f"{path}: ground truth must be in the world frame, file says {fd['heartkit_frame'][0]!r}")
    ids = region_ids(mesh, polydata_faces(mesh.triangulate() if not mesh.is_all_triangles else mesh))
    if ids is None:
        raise FileFormatError(f"{path}: no RegionId array (point or cell)")
    region = ids[0].astype(np.int64)
    if "Normals" in mesh.point_data:
        normals = np.asarray(mesh.point_data["Normals"], dtype=np.float64)
    else:
        normals = np.asarray(
            mesh.compute_normals(point_normals=True, cell_normals=False, auto_orient_normals=False, split_vertices=False).point_data["Normals"],
            dtype=np.float64,
        )
    pts = np.asarray(mesh.points, dtype=np.float64)
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(normals))):
        raise FileFormatError(f"{path}: points or normals contain NaN or infinite values")
    normals = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    return pts, normals, region


def truth_from_labels(labels, affine, name: str = "labels"):
    """Surfaces of every structure of a label map, made as the phantom makes its ``truth.vtp``.

    Uses :func:`heartkit.geometry.voxels.label_surfaces` (marching cubes per
    structure + windowed-sinc smoothing, outward normals), so ground truth taken
    from labels matches the phantom's files.

    Args:
        labels: ``[I, J, K]`` uint8 heartkit labels (0..7), voxel frame.
        affine: ``(4, 4)`` voxel -> world mm.
        name: what to call the label map in messages (its file).
    Returns:
        ``(points, normals, region)`` as :func:`read_truth`: ``(m, 3)`` float64 world mm
        vertices, ``(m, 3)`` outward unit normals, ``(m,)`` int64 structure labels.
    Raises:
        FileFormatError naming ``name`` when the map holds no structure.
    """
    try:
        mesh = label_surfaces(np.asarray(labels), affine)
    except InputError as e:
        raise FileFormatError(f"{name}: cannot make ground-truth surfaces ({e})") from None
    pts = np.asarray(mesh.points, np.float64)
    nrm = np.asarray(mesh.point_data["Normals"], np.float64)
    nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    return pts, nrm, np.asarray(mesh.point_data["RegionId"]).astype(np.int64)


def truth_volumes(path, mesh=None) -> np.ndarray:
    """Enclosed volume of every structure of a ground-truth surface file.

    Each structure's faces (cell ``RegionId``) are a closed, outward-oriented surface
    (the phantom's ``truth.vtp`` is never clipped), so :func:`heartkit.geometry.structure_volumes`
    gives their volumes.

    Args:
        path: a ``.vtp`` in world mm (as :func:`read_truth`).
        mesh: the file already read (``pyvista.PolyData``); ``path`` then only names it in messages.
    Returns:
        ``(8,)`` float64 mm^3 indexed by heartkit label; ``nan`` for the background and for
        structures the file does not have.
    Raises:
        FileFormatError naming the file when it is unreadable or has no ``RegionId``.
    """
    path = Path(path)
    mesh = read_mesh(path) if mesh is None else mesh
    tri, F, ids = triangles_with_regions(mesh, str(path))
    out = np.full(N_LABELS, np.nan)
    for r, v in structure_volumes(np.asarray(tri.points, np.float64), F, ids[1]).items():
        if 0 < r < N_LABELS:
            out[r] = v
    return out


def label_volumes(labels, affine) -> np.ndarray:
    """Volume of every structure of a label map, where the map holds all of it.

    A structure with a voxel on the array's border may be clipped by the field of view,
    so its volume is unknown (``nan``): a volume loss must not pull the mesh towards a
    cut-off chamber.

    Args:
        labels: ``[I, J, K]`` uint8 heartkit labels (0..7), voxel frame.
        affine: ``(4, 4)`` voxel -> world mm.
    Returns:
        ``(8,)`` float64 mm^3 (voxel count x voxel volume) indexed by label; ``nan`` for the
        background, absent structures and structures touching the border.
    """
    lab = np.asarray(labels)
    out = voxel_count_volumes(lab, voxel_volume_mm3(affine), N_LABELS)
    border = np.zeros(N_LABELS, bool)
    for ax in range(3):
        for sl in (0, -1):
            on_face = np.unique(np.take(lab, sl, axis=ax))
            border[on_face[on_face < N_LABELS]] = True
    out[(out == 0) | border] = np.nan
    out[0] = np.nan
    return out


def subsample(n: int, max_points: int | None, key: str) -> np.ndarray | None:
    """Indices of a reproducible random subset of ``max_points`` out of ``n`` (``None``: keep all).

    Seeded from ``key`` (e.g. the case's path) so a case always keeps the same points.
    """
    if not max_points or n <= max_points:
        return None
    import hashlib

    seed = int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "little")
    return np.sort(np.random.default_rng(seed).choice(n, int(max_points), replace=False))
