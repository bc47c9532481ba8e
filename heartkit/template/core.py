"""The :class:`Template` container: a whole-heart surface mesh in the grid frame."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from ..errors import FileFormatError, InputError
from ..frames import Cube, grid_to_world
from ..geometry import int_cell_array, polydata_arrays, region_ids
from .._log import get_logger
from ..frames import world_to_grid
from ..io.mesh import read_mesh
from ..io.mesh import write_mesh


@dataclass
class Template:
    """A whole-heart template surface, one closed surface per structure, in one mesh.

    Attributes:
        vertices: ``(n, 3)`` float64, **grid frame** (``[-1, 1]^3`` of ``cube``).
        faces: ``(f, 3)`` int64 triangle vertex ids, outward-oriented per structure.
        region: ``(n,)`` int32 structure label (1..7) of each vertex.
        face_region: ``(f,)`` int32 structure label of each face.
        cap_id: ``(f,)`` int32, 0 = not a cap, k > 0 = face of cap k (``Face_ID``).
        wall_id: ``(f,)`` int32, 0 = none, k > 0 = wall ring next to cap k (``Side_ID``).
        cube: the :class:`~heartkit.frames.Cube` whose grid frame the vertices use
            (``None`` when unknown, e.g. the original's template).
        caps: per cap id (1-based, in order) a dict ``{"region", "name", "center", "normal"}``
            with ``center``/``normal`` in the grid frame.
        name: a short label for reports.
    """

    vertices: np.ndarray
    faces: np.ndarray
    region: np.ndarray
    face_region: np.ndarray
    cap_id: np.ndarray
    wall_id: np.ndarray
    cube: Cube | None = None
    caps: list = field(default_factory=list)
    name: str = "template"

    def __post_init__(self):
        self.vertices = np.ascontiguousarray(self.vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(self.faces, dtype=np.int64)
        n, f = len(self.vertices), len(self.faces)
        if self.vertices.ndim != 2 or self.vertices.shape[1] != 3:
            raise InputError(f"vertices: expected (n, 3), got {self.vertices.shape}")
        if self.faces.ndim != 2 or self.faces.shape[1] != 3:
            raise InputError(f"faces: expected (f, 3) triangles, got {self.faces.shape}")
        if f and (self.faces.min() < 0 or self.faces.max() >= n):
            raise InputError("faces: vertex ids out of range")
        if not np.all(np.isfinite(self.vertices)):
            raise InputError("vertices: contain NaN or infinite values")
        for nm, size in (("region", n), ("face_region", f), ("cap_id", f), ("wall_id", f)):
            a = np.ascontiguousarray(getattr(self, nm), dtype=np.int32)
            if a.shape != (size,):
                raise InputError(f"{nm}: expected shape ({size},), got {a.shape}")
            setattr(self, nm, a)

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def structures(self) -> list[int]:
        """Structure labels present, sorted."""
        return sorted(int(r) for r in np.unique(self.region))

    def hash(self) -> str:
        """SHA-256 of the geometry and ids (hex, 16 chars): identifies the template in spaces and checkpoints."""
        h = hashlib.sha256()
        for a in (self.vertices.astype(np.float64), self.faces, self.region, self.cap_id, self.wall_id):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()[:16]

    def world_vertices(self) -> np.ndarray:
        """``(n, 3)`` vertices in world mm (needs ``cube``)."""
        if self.cube is None:
            raise InputError("template: has no cube, so its world coordinates are unknown")
        return grid_to_world(self.vertices, self.cube)

    def moved(self, vertices, cube: Cube | None = None) -> "Template":
        """The same template (faces, structures, caps, ids) at other ``(n, 3)`` vertex positions, grid frame of
        ``cube`` (default: this template's cube): a prediction or a fit of it."""
        return Template(np.asarray(vertices, np.float64), self.faces, self.region, self.face_region, self.cap_id,
                        self.wall_id, self.cube if cube is None else cube, self.caps, self.name)

    def to_polydata(self, frame: str = "grid"):
        """A ``pyvista.PolyData`` with point ``RegionId`` and cell ``RegionId``, ``Face_ID``, ``Side_ID``."""
        import pyvista as pv

        pts = self.vertices if frame == "grid" else self.world_vertices()
        faces = np.hstack([np.full((len(self.faces), 1), 3), self.faces]).ravel()
        m = pv.PolyData(pts, faces)
        m.point_data["RegionId"] = self.region
        m.cell_data["RegionId"] = self.face_region
        m.cell_data["Face_ID"] = self.cap_id
        m.cell_data["Side_ID"] = self.wall_id
        m.field_data["heartkit_frame"] = np.array([frame])
        m.field_data["heartkit_name"] = np.array([self.name])
        m.field_data["heartkit_hash"] = np.array([self.hash()])
        if self.cube is not None:
            m.field_data["cube_center"] = np.asarray(self.cube.center)
            m.field_data["cube_extent"] = np.array([self.cube.extent])
            m.field_data["cube_size"] = np.array([self.cube.size])
        if self.caps:
            import json

            m.field_data["heartkit_caps"] = np.array([json.dumps(self.caps)])
        return m

    def submesh(self, structures) -> "Template":
        """The template restricted to some structures (vertex ids renumbered)."""
        keep = np.isin(self.region, list(structures))
        fkeep = keep[self.faces].all(1)
        new = -np.ones(self.n_vertices, np.int64)
        new[keep] = np.arange(keep.sum())
        return Template(
            self.vertices[keep], new[self.faces[fkeep]], self.region[keep], self.face_region[fkeep],
            self.cap_id[fkeep], self.wall_id[fkeep], self.cube, [], self.name + "-sub",
        )


def template_from_polydata(mesh, name: str = "template", source: str = "mesh") -> Template:
    """Build a :class:`Template` from a pyvista mesh written by heartkit or the original code.

    Frames: a heartkit file says its frame in ``field_data["heartkit_frame"]``
    (``"grid"`` is used as is; ``"world"`` needs ``cube_*`` fields). A file
    without it is taken as the original HeartDeformNets' ``[0, 1]`` frame
    (voxel index of a 128^3 resampling / 128) and mapped to the grid frame by
    ``g = 2 x - 1``.
    ``RegionId`` may be a point or a cell array, float or int; ``Face_ID`` /
    ``Side_ID`` are optional cell arrays.
    """
    import json

    if not mesh.is_all_triangles:
        mesh = mesh.triangulate()
    pts, faces = polydata_arrays(mesh)
    fd = mesh.field_data
    frame = str(fd["heartkit_frame"][0]) if "heartkit_frame" in fd else "original01"
    cube = None
    if "cube_center" in fd:
        cube = Cube(tuple(fd["cube_center"]), float(fd["cube_extent"][0]), int(fd["cube_size"][0]))
    if frame == "grid":
        verts = pts
    elif frame == "world":
        if cube is None:
            raise FileFormatError(f"{source}: world-frame template without cube_center/cube_extent fields")
        verts = world_to_grid(pts, cube)
    else:
        verts = 2.0 * pts - 1.0
    ids = region_ids(mesh, faces)
    if ids is None:
        raise FileFormatError(f"{source}: no RegionId array (point or cell)")
    region, face_region = ids
    cap, wall = int_cell_array(mesh, "Face_ID"), int_cell_array(mesh, "Side_ID")
    caps = json.loads(str(fd["heartkit_caps"][0])) if "heartkit_caps" in fd else []
    nm = str(fd["heartkit_name"][0]) if "heartkit_name" in fd else name
    t = Template(verts, faces, region, face_region, cap, wall, cube, caps, nm)
    if frame == "grid" and "heartkit_hash" in fd and str(fd["heartkit_hash"][0]) != t.hash():

        get_logger(__name__).warning("%s: template hash %s differs from the one recorded when it was written (%s); "
                                     "the file was edited after it was written", source, t.hash(), str(fd["heartkit_hash"][0]))
    return t


def read_template(path) -> Template:
    """Read a template ``.vtp`` (heartkit's or the original's ``wh_template.vtp``) into the grid frame."""
    from pathlib import Path

    return template_from_polydata(read_mesh(path), name=Path(path).stem, source=str(path))


def write_template(path, template: Template) -> None:
    """Write ``template`` to ``path`` (``.vtp``, grid frame) atomically."""

    write_mesh(path, template.to_polydata("grid"))


def read_any_template(path):
    """Read a template ``.vtp``, or any surface mesh in a template frame, as a Template.

    A mesh without ``RegionId`` (the original's ``lv_template.vtp``) gets region 0
    everywhere, and cap ids from SimVascular's ``ModelFaceID`` (1 = wall -> 0,
    k > 1 -> cap k - 1) where present. Frames as :func:`read_template`
    (no ``heartkit_frame`` field: the original's ``[0, 1]`` frame, mapped by ``2 x - 1``).
    """
    from pathlib import Path

    mesh = read_mesh(path)
    if "RegionId" not in mesh.point_data and "RegionId" not in mesh.cell_data:
        mesh = mesh.copy()
        mesh.point_data["RegionId"] = np.zeros(mesh.n_points, np.int32)
        if "Face_ID" not in mesh.cell_data and "ModelFaceID" in mesh.cell_data:
            mesh.cell_data["Face_ID"] = np.maximum(np.rint(np.asarray(mesh.cell_data["ModelFaceID"])).astype(np.int32) - 1, 0)
    return template_from_polydata(mesh, name=Path(path).stem, source=str(path))
