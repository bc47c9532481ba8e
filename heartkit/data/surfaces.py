"""Ground-truth surfaces of a case: from its ``truth.vtp`` or, when absent, from its label map."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._log import get_logger
from ..errors import FileFormatError
from ..geometry import polydata_faces, region_ids

log = get_logger(__name__)

__all__ = ["read_truth", "truth_from_labels", "subsample"]


def read_truth(path):
    """Read a ground-truth surface file (world mm, point ``RegionId`` and ``Normals``).

    Args:
        path: a ``.vtp`` (or any mesh pyvista reads) in world mm.
    Returns:
        ``(points, normals, region)``: ``(m, 3)`` float64 world mm, ``(m, 3)`` float64
        unit outward normals, ``(m,)`` int64 structure labels.
    Raises:
        FileFormatError naming the file when it is unreadable, has no ``RegionId``,
        or says it is not in the world frame.
    """
    from ..io.mesh import read_mesh

    path = Path(path)
    mesh = read_mesh(path)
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

    Uses :func:`heartkit.geometry.label_surfaces.label_surfaces` (marching cubes per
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
    from ..errors import InputError
    from ..geometry.label_surfaces import label_surfaces

    try:
        mesh = label_surfaces(np.asarray(labels), affine)
    except InputError as e:
        raise FileFormatError(f"{name}: cannot make ground-truth surfaces ({e})") from None
    pts = np.asarray(mesh.points, np.float64)
    nrm = np.asarray(mesh.point_data["Normals"], np.float64)
    nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    return pts, nrm, np.asarray(mesh.point_data["RegionId"]).astype(np.int64)


def subsample(n: int, max_points: int | None, key: str) -> np.ndarray | None:
    """Indices of a reproducible random subset of ``max_points`` out of ``n`` (``None``: keep all).

    Seeded from ``key`` (e.g. the case's path) so a case always keeps the same points.
    """
    if not max_points or n <= max_points:
        return None
    import hashlib

    seed = int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "little")
    return np.sort(np.random.default_rng(seed).choice(n, int(max_points), replace=False))
