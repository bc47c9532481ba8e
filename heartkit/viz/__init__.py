"""Pictures: slices with label overlays (matplotlib) and 3D views of meshes (pyvista).

* :mod:`.slices`: :func:`slice_figure` / :func:`save_slices` -- axial, coronal and sagittal
  planes in world mm with a label overlay (works for cropped, axis-aligned volumes).
* :mod:`.render`: :func:`render_meshes` / :func:`save_render` -- off-screen renders coloured by
  structure (``RegionId``) or any array; :func:`show` -- interactive (trame) in a live JupyterLab,
  a static PNG otherwise.
* :mod:`.explorer`: the handle-deformation explorer (its bases in :mod:`.bases`, its panel in :mod:`.widgets`,
  :func:`live_frontend` in :mod:`.offline`).
* :mod:`.figures`: :func:`show_figure` -- show a matplotlib figure inline (a PNG) and close it.
* :mod:`.report`: the report toolkit of the demo and the study -- :func:`save_figure` (every PNG file
  heartkit writes, one :data:`DPI`), :func:`save_screenshot`, markdown tables and number formats.
"""

from ..geometry import deformation_spread
from .bases import ControlBasis
from .explorer import HandleExplorer, explore_handles
from .figures import figure_png, image_figure, interactive_figure, show_figure
from .offline import live_frontend
from .render import STRUCTURE_COLORS, VIEWS, render_meshes, save_render, show, structure_plotter
from .slices import PLANES, label_cmap, save_slices, slice_figure

__all__ = [
    "STRUCTURE_COLORS",
    "VIEWS",
    "PLANES",
    "render_meshes",
    "save_render",
    "show",
    "structure_plotter",
    "slice_figure",
    "save_slices",
    "label_cmap",
    "HandleExplorer",
    "explore_handles",
    "ControlBasis",
    "deformation_spread",
    "live_frontend",
    "show_figure",
    "interactive_figure",
    "figure_png",
    "image_figure",
]
