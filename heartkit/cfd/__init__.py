"""Simulation-ready output: simulation templates, volume meshes and wall motion for flow solvers.

``simulation_template("lv" | "lh")`` loads a committed template; ``cfd_mesh(series, checkpoint=...)``
predicts a 4D series onto it and returns a :class:`CfdResult` whose ``write(out)`` writes the
svMultiPhysics / SimVascular layout (``docs/cfd.md``).
"""

from .motion import Motion, fit_motion, frame_times
from .pipeline import CfdResult, boundary_flux, cfd_from_phases, cfd_mesh, check_template_frame
from .templates import FACE_NAMES, SIM_KINDS, build_simulation_template, simulation_template, write_simulation_template

__all__ = ["CfdResult", "Motion", "FACE_NAMES", "SIM_KINDS", "boundary_flux", "build_simulation_template",
           "cfd_from_phases", "cfd_mesh", "check_template_frame", "fit_motion", "frame_times",
           "simulation_template", "write_simulation_template"]
