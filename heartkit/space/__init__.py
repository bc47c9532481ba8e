"""The deformation space V = W P: handles, biharmonic coordinates, template swaps, FFD.

Entry points: :func:`build_space` (template -> :class:`DeformationSpace`),
:func:`load_or_build_space` (cached by template hash), :func:`swap_template` /
:func:`space_onto` (W on another mesh in the same frame),
:func:`biharmonic_coordinates` (W on a tet mesh, heartkit's or libigl's solver),
:func:`surface_biharmonic_coordinates` (the surface-only teaching variant),
:class:`FreeFormDeformation` (Bernstein lattice, same interface),
:func:`find_space` (a checkpoint's space by hash: on disk, in the cache, else rebuilt from a default template).
"""

from .container import DeformationSpace


def __getattr__(name):
    # lazy: `import heartkit.space` stays light
    lazy = {
        "build_space": "build", "load_or_build_space": "build", "space_onto": "build", "swap_template": "build",
        "biharmonic_coordinates": "biharmonic", "laplacian_energy": "biharmonic",
        "surface_biharmonic_coordinates": "surface", "FreeFormDeformation": "ffd", "union_surface": "union",
        "tetrahedralize": "tets", "template_handles": "handles", "farthest_point_sampling": "handles",
        "barycentric_matrix": "interpolate", "default_space": "defaults", "space_recipe": "defaults",
        "find_space": "lookup", "locate_space": "lookup",
    }
    if name in lazy:
        import importlib

        return getattr(importlib.import_module(f".{lazy[name]}", __name__), name)
    raise AttributeError(f"module 'heartkit.space' has no attribute {name!r}")


__all__ = [
    "DeformationSpace", "default_space", "space_recipe", "build_space", "load_or_build_space", "space_onto", "swap_template",
    "biharmonic_coordinates", "laplacian_energy", "surface_biharmonic_coordinates", "FreeFormDeformation",
    "union_surface", "tetrahedralize", "template_handles", "farthest_point_sampling", "barycentric_matrix",
    "find_space", "locate_space",
]
