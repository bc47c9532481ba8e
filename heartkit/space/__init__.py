"""The deformation space V = W P: handles, biharmonic coordinates, template swaps, FFD.

Entry points: :func:`build_space` (template -> :class:`DeformationSpace`),
:func:`load_or_build_space` (cached by template hash), :func:`swap_template` /
:func:`space_onto` (W on another mesh in the same frame),
:func:`biharmonic_coordinates` (W on a tet mesh, heartkit's or libigl's solver),
:func:`surface_biharmonic_coordinates` (the surface-only teaching variant),
:class:`FreeFormDeformation` (Bernstein lattice, same interface),
:func:`find_space` (a checkpoint's space by hash: on disk, in the cache, else rebuilt from a default template),
:func:`fit_handles` (the handles fitted to a surface, a label map or class probabilities; the targets from
:func:`surface_targets`, :func:`label_targets`, :func:`probability_targets`).
"""

from .biharmonic import biharmonic_coordinates, laplacian_energy
from .build import build_space, load_or_build_space, space_onto, swap_template
from .container import DeformationSpace
from .defaults import default_space, space_recipe
from .ffd import FreeFormDeformation
from .fit import FitResult, fit_handles, fit_series
from .handles import farthest_point_sampling, template_handles
from .interpolate import barycentric_matrix
from .lookup import find_space, locate_space
from .surface import surface_biharmonic_coordinates
from .targets import label_targets, probability_targets, surface_targets
from .tets import tetrahedralize
from .union import union_surface

__all__ = [
    "DeformationSpace", "default_space", "space_recipe", "build_space", "load_or_build_space", "space_onto", "swap_template",
    "biharmonic_coordinates", "laplacian_energy", "surface_biharmonic_coordinates", "FreeFormDeformation",
    "union_surface", "tetrahedralize", "template_handles", "farthest_point_sampling", "barycentric_matrix",
    "find_space", "locate_space", "FitResult", "fit_handles", "fit_series", "surface_targets", "label_targets",
    "probability_targets",
]
