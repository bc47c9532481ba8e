"""Reading and writing files: NIfTI volumes, meshes, JSON; every write is atomic."""

from .atomic import atomic_path, atomic_write_bytes, atomic_write_json, atomic_dir, json_safe
from .nifti import read_nifti, write_nifti
from .mesh import read_mesh, write_mesh

__all__ = [
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_dir",
    "json_safe",
    "read_nifti",
    "write_nifti",
    "read_mesh",
    "write_mesh",
]
