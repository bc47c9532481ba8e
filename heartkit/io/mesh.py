"""Mesh files (``.vtp``, ``.vtk``, ``.stl``, ``.ply``, ``.obj``) through pyvista, atomically written."""

from __future__ import annotations

from pathlib import Path

from .reading import read_with
from ..errors import FileFormatError, MissingFileError
from .atomic import atomic_path


def read_mesh(path):
    """Read a surface mesh as a triangulated ``pyvista.PolyData``.

    Coordinates are returned as stored; the frame is whatever the file uses
    (heartkit writes ``field_data["heartkit_frame"]`` = ``"world"`` or ``"grid"``).
    """
    import pyvista as pv

    path = Path(path)
    if not path.exists():
        raise MissingFileError(f"{path}: no such file")
    mesh = read_with(path, lambda p: pv.read(str(p)), "mesh")
    if not isinstance(mesh, pv.PolyData):
        try:
            mesh = mesh.extract_surface()
        except Exception:
            raise FileFormatError(f"{path}: holds a {type(mesh).__name__}, not a surface mesh") from None
    if mesh.n_points == 0 or mesh.n_cells == 0:
        raise FileFormatError(f"{path}: the mesh is empty")
    if not mesh.is_all_triangles:
        mesh = mesh.triangulate()
    return mesh


def write_mesh(path, mesh) -> Path:
    """Write a pyvista mesh to ``path`` atomically (format from the extension)."""
    with atomic_path(path) as tmp:
        mesh.save(str(tmp))
    return Path(path)
