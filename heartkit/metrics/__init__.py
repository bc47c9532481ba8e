"""Metrics of the paper (Kong & Shadden 2022): world-mm meshes in, numbers out.

One metric per module: :mod:`.voxelize` (meshes -> label maps), :mod:`.dice`,
:mod:`.distance` (Hausdorff, ASSD), :mod:`.caps` (coplanarity, cap-wall
orthogonality), :mod:`.intersection` (self- and cross-structure
intersections); :mod:`.case` gives every number of one case (:func:`evaluate_case`, one
:class:`CaseMetrics`: the one evaluation path); :mod:`.evaluate` runs it over case folders
(file names: :mod:`.case_files`) and writes tables; :mod:`.motion`
(volumes over the cardiac cycle, ejection fraction) evaluates 4D series;
:mod:`.surface` is the shared mesh container.
"""

from .caps import cap_coplanarity, cap_wall_orthogonality, plane_distance
from .dice import dice
from .distance import assd, hausdorff, structure_distances, surface_distances
from .case import CaseMetrics, evaluate_case, mesh_labels
from .case_files import Layout
from .evaluate import evaluate_dirs, summary_dict, summary_table, write_results
from .intersection import intersect_other_pct, self_intersecting_faces, self_intersection_pct
from .motion import (ejection_fraction, evaluate_series, evaluate_series_dirs, mesh_volumes_ml, plot_volume_curves,
                     summarize_series, truth_volumes_ml, write_motion)
from .surface import Surface, as_surface, read_surface, surface_from_labels
from .voxelize import ORIGINAL_PRIORITY, mesh_to_labels

__all__ = [
    "mesh_to_labels", "ORIGINAL_PRIORITY", "dice", "hausdorff", "assd", "surface_distances",
    "structure_distances", "cap_coplanarity", "cap_wall_orthogonality", "plane_distance",
    "self_intersection_pct", "self_intersecting_faces", "intersect_other_pct",
    "evaluate_case", "CaseMetrics", "mesh_labels", "evaluate_dirs", "summary_table", "summary_dict", "write_results", "Layout",
    "Surface", "as_surface", "read_surface", "surface_from_labels",
    "evaluate_series", "evaluate_series_dirs", "summarize_series", "write_motion", "plot_volume_curves",
    "mesh_volumes_ml", "truth_volumes_ml", "ejection_fraction",
]
