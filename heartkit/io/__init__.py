"""Reading and writing files: NIfTI volumes, meshes, JSON; every write is atomic. The on-disk layout
(file names, case and series discovery, phase folders) is :mod:`heartkit.io.layout`."""

from .atomic import atomic_path, atomic_write_bytes, atomic_write_json, atomic_dir
from .jsonable import config_from_dict, json_default, json_safe
from .nifti import NiftiHeader, read_nifti, read_nifti_header, write_nifti
from .mesh import read_mesh, write_mesh

__all__ = [
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_dir",
    "json_safe",
    "json_default",
    "config_from_dict",
    "NiftiHeader",
    "read_nifti",
    "read_nifti_header",
    "write_nifti",
    "read_mesh",
    "write_mesh",
]
