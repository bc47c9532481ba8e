"""Whole-heart templates: build from labels, caps, union surface, read and write."""

from .build import DEFAULT_SMOOTH_ITERATIONS, DEFAULT_TARGET_VERTICES, build_template, structure_summary
from .caps import apply_caps, cap_report, read_cap_centers
from .checks import check_surface, check_template, surface_report
from .core import Template, read_any_template, read_template, template_from_polydata, write_template
from .defaults import default_template, default_template_path

__all__ = [
    "Template",
    "read_template",
    "read_any_template",
    "template_from_polydata",
    "write_template",
    "build_template",
    "structure_summary",
    "DEFAULT_TARGET_VERTICES",
    "DEFAULT_SMOOTH_ITERATIONS",
    "apply_caps",
    "cap_report",
    "read_cap_centers",
    "check_surface",
    "check_template",
    "surface_report",
    "default_template",
    "default_template_path",
]
