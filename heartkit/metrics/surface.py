"""The metrics' mesh container: a triangle surface in world mm with per-face structure, cap and wall ids.

Every metric in :mod:`heartkit.metrics` takes plain arrays; :class:`Surface`
bundles them, checks them once, and converts from what the rest of heartkit
writes (``pyvista.PolyData`` with ``RegionId`` / ``Face_ID`` / ``Side_ID``,
``.vtp`` files, label maps).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, MeshError, MismatchError
from ..geometry import check_mesh, mask_isosurface, region_ids, remove_unreferenced, triangles_with_regions
from ..labels import STRUCTURES
from ..io.mesh import read_mesh
from ..labels import LABELS

__all__ = ["Surface", "as_surface", "check_mesh", "face_labels", "surface_from_labels", "read_surface"]


def face_labels(region, n_vertices: int, faces: np.ndarray, name: str = "region") -> np.ndarray:
    """Per-face integer labels from a per-face or per-vertex array.

    Args:
        region: ``(f,)`` per-face labels, or ``(n,)`` per-vertex labels (a face
            takes its first vertex's label). When ``f == n`` the array is read
            as per-face.
        n_vertices: ``n``.
        faces: ``(f, 3)`` int64.
    Returns:
        ``(f,)`` int32.
    """
    r = np.asarray(region)
    if r.ndim != 1 or r.shape[0] not in (len(faces), n_vertices):
        raise InputError(f"{name}: expected shape ({len(faces)},) per face or ({n_vertices},) per vertex, got {r.shape}")
    if not np.issubdtype(r.dtype, np.integer):
        if not np.all(np.isfinite(r)):
            raise InputError(f"{name}: contains NaN or infinite values")
        r = np.rint(r)
    r = r.astype(np.int32)
    if r.shape[0] == len(faces):
        return r
    return r[faces[:, 0]] if len(faces) else np.zeros(0, np.int32)


@dataclass
class Surface:
    """A triangle surface, one closed sub-surface per structure.

    Attributes:
        vertices: ``(n, 3)`` float64, **world mm** (RAS).
        faces: ``(f, 3)`` int64.
        face_region: ``(f,)`` int32 structure label (1..7, see :data:`heartkit.labels.STRUCTURES`).
        cap_id: ``(f,)`` int32, 0 = not a cap, k > 0 = cap k (``Face_ID``); caps are
            identified by ``(face_region, cap_id)``, so per-structure numbering
            (the original's) and global numbering (heartkit's) both work.
        wall_id: ``(f,)`` int32, 0 = none, k > 0 = wall ring of cap k (``Side_ID``).
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_region: np.ndarray
    cap_id: np.ndarray | None = None
    wall_id: np.ndarray | None = None

    def __post_init__(self):
        self.vertices, self.faces = check_mesh(self.vertices, self.faces)
        nf = len(self.faces)
        self.face_region = face_labels(self.face_region, len(self.vertices), self.faces, "region")
        for nm in ("cap_id", "wall_id"):
            a = getattr(self, nm)
            a = np.zeros(nf, np.int32) if a is None else face_labels(a, len(self.vertices), self.faces, nm)
            if a.shape != (nf,):
                raise InputError(f"{nm}: expected one value per face ({nf},), got {a.shape}")
            setattr(self, nm, a)

    @property
    def structures(self) -> list[int]:
        """Structure labels present (> 0), sorted."""
        return sorted(int(r) for r in np.unique(self.face_region) if r > 0)

    def part(self, label: int) -> tuple[np.ndarray, np.ndarray]:
        """The sub-mesh of one structure.

        Returns:
            ``(vertices (m, 3) float64 world mm, faces (g, 3) int64)`` with only the
            vertices its faces use (renumbered).
        """
        return remove_unreferenced(self.vertices, self.faces[self.face_region == label])


def from_polydata(mesh, source: str = "mesh") -> Surface:
    """A :class:`Surface` from a pyvista mesh in world mm.

    ``RegionId`` is read from the cell data, else from the point data (a face
    takes its first vertex's id); ``Face_ID`` and ``Side_ID`` are optional cell
    arrays. A mesh whose ``field_data["heartkit_frame"]`` says ``"grid"`` is
    refused: metrics need world millimetres.
    """
    fd = mesh.field_data
    if "heartkit_frame" in fd and str(fd["heartkit_frame"][0]) != "world":
        raise MismatchError(f"{source}: is in the {str(fd['heartkit_frame'][0])!r} frame; metrics need world mm")
    mesh, faces, ids = triangles_with_regions(mesh, source)
    cap, wall = (region_ids(mesh, faces, name) for name in ("Face_ID", "Side_ID"))
    try:
        return Surface(np.asarray(mesh.points), faces, ids[1], None if cap is None else cap[1],
                       None if wall is None else wall[1])
    except InputError as e:
        raise MeshError(f"{source}: {e}") from None


def read_surface(path) -> Surface:
    """Read a ``.vtp`` (or any pyvista-readable surface) in world mm as a :class:`Surface`."""

    return from_polydata(read_mesh(path), source=str(path))


def as_surface(mesh, name: str = "mesh") -> Surface:
    """Accept a :class:`Surface`, a ``pyvista.PolyData``, a path, or a tuple ``(vertices, faces, region[, cap_id, wall_id])``."""
    if isinstance(mesh, Surface):
        return mesh
    if isinstance(mesh, (str, Path)):
        return read_surface(mesh)
    if isinstance(mesh, (tuple, list)):
        if not 3 <= len(mesh) <= 5:
            raise InputError(f"{name}: a tuple must be (vertices, faces, region[, cap_id, wall_id])")
        return Surface(*mesh)
    if hasattr(mesh, "faces") and hasattr(mesh, "points"):
        return from_polydata(mesh, source=name)
    raise InputError(f"{name}: expected a Surface, pyvista.PolyData, path or (vertices, faces, region) tuple, got {type(mesh).__name__}")


def surface_from_labels(labels, affine, structures=None) -> Surface:
    """Ground-truth surfaces from a label map: marching cubes per structure, no smoothing.

    Each structure's surface is the 0.5 level set of its binary mask
    (:func:`heartkit.geometry.mask_isosurface`, zero-padded so it closes at the image
    border), mapped to world mm by the affine and oriented outward. Myo is the boundary of
    the myocardium voxels, as heartkit's templates build it.

    Args:
        labels: ``[I, J, K]`` integer label map (voxel frame), values 0..7.
        affine: ``(4, 4)`` voxel -> world mm.
        structures: labels to extract (default: all present, > 0).
    Returns:
        :class:`Surface` in world mm (no caps).
    """
    lab = np.asarray(labels)
    if lab.ndim != 3:
        raise InputError(f"labels: expected a 3D label map, got shape {lab.shape}")
    present = [int(v) for v in np.unique(lab) if v > 0]
    structures = present if structures is None else [int(s) for s in structures if int(s) in present]
    vs, fs, rs, off = [], [], [], 0
    for s in structures:
        v, f = mask_isosurface(lab == s, affine, margin=1, clamp=True, pad=1, allow_degenerate=True,
                               name=f"labels: structure {s}")
        vs.append(v)
        fs.append(f + off)
        rs.append(np.full(len(f), s, np.int32))
        off += len(v)
    if not vs:
        raise InputError("labels: no foreground structure to make a surface from")
    return Surface(np.vstack(vs), np.vstack(fs), np.concatenate(rs))


def structure_names(structures=None) -> dict[int, str]:
    """Normalise a ``structures`` argument to ``{label: name}``.

    Accepts ``None`` (all of :data:`~heartkit.labels.STRUCTURES`), a dict
    ``{label: name}``, or an iterable of labels or names.
    """
    if structures is None:
        return dict(STRUCTURES)
    if isinstance(structures, dict):
        return {int(k): str(v) for k, v in structures.items()}

    out = {}
    for s in structures:
        if isinstance(s, str):
            if s not in LABELS:
                raise InputError(f"structures: unknown structure name {s!r} (known: {list(LABELS)})")
            out[LABELS[s]] = s
        else:
            out[int(s)] = STRUCTURES.get(int(s), str(int(s)))
    return out
