"""Static and live 3D views of meshes (pyvista), coloured by structure or by any array.

* :func:`render_meshes` draws one or more pyvista meshes off-screen from one or
  several named views and returns the picture (``(h, w, 3)`` uint8) or saves it
  as a PNG (atomically). Colour by structure (``RegionId``, the default, with
  :data:`STRUCTURE_COLORS`), by any point/cell array (``scalars=...``, a
  colormap) or one flat colour per mesh.
* :func:`show` shows a mesh or a ready ``pyvista.Plotter``: an interactive
  trame view when a live JupyterLab front end exists, otherwise a static PNG
  (CI, ``HEARTKIT_FAST=1``, plain Python).

Off-screen rendering needs no display: set ``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow``
(the Makefile and tests do) on machines with EGL.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import InputError, check_choices
from .offline import live_frontend, offline_trame
from .report import image_bytes, save_screenshot

# Off-screen rendering through EGL needs no X server; this also silences VTK's X warning.
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

#: label -> RGB hex colour used for structures everywhere (slices and 3D)
STRUCTURE_COLORS: dict[int, str] = {
    1: "#c0392b",  # Myo: muscle red
    2: "#2e86c1",  # LA
    3: "#f39c12",  # LV blood
    4: "#27ae60",  # RA
    5: "#8e44ad",  # RV
    6: "#e84393",  # Ao
    7: "#17becf",  # PA
}

#: named camera directions (from the focal point towards the camera) and view-up, world RAS
VIEWS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "anterior": ((0, 1, 0), (0, 0, 1)),
    "posterior": ((0, -1, 0), (0, 0, 1)),
    "left": ((-1, 0, 0), (0, 0, 1)),
    "right": ((1, 0, 0), (0, 0, 1)),
    "superior": ((0, 0, 1), (0, 1, 0)),
    "inferior": ((0, 0, -1), (0, 1, 0)),
    "left-anterior": ((-0.7, 0.7, 0.25), (0, 0, 1)),
}

__all__ = ["STRUCTURE_COLORS", "VIEWS", "render_meshes", "save_render", "show", "structure_plotter"]


def _as_list(meshes):
    if meshes is None:
        raise InputError("meshes: nothing to render")
    if isinstance(meshes, (list, tuple)):
        out = list(meshes)
    else:
        out = [meshes]
    if not out:
        raise InputError("meshes: nothing to render")
    return out


def _add(plotter, mesh, scalars, colors, opacity, cmap, clim, show_edges, color):
    """Add one mesh to ``plotter`` with the requested colouring."""
    if color is not None:
        plotter.add_mesh(mesh, color=color, opacity=opacity, show_edges=show_edges, smooth_shading=True)
        return
    if scalars == "RegionId" and ("RegionId" in mesh.cell_data or "RegionId" in mesh.point_data):
        reg = np.asarray(mesh.cell_data["RegionId"] if "RegionId" in mesh.cell_data else mesh.point_data["RegionId"]).astype(int)
        on_cells = "RegionId" in mesh.cell_data
        for lab in np.unique(reg):
            ids = np.flatnonzero(reg == lab)
            sub = mesh.extract_cells(ids) if on_cells else mesh.extract_points(ids, adjacent_cells=False)
            op = opacity.get(int(lab), 1.0) if isinstance(opacity, dict) else opacity
            plotter.add_mesh(sub, color=colors.get(int(lab), "lightgray"), opacity=op, show_edges=show_edges,
                             smooth_shading=True)
        return
    if scalars is not None:
        if scalars not in mesh.point_data and scalars not in mesh.cell_data:
            raise InputError(f"scalars: the mesh has no point or cell array {scalars!r} "
                             f"(has {list(mesh.point_data.keys()) + list(mesh.cell_data.keys())})")
        op = opacity if not isinstance(opacity, dict) else 1.0
        plotter.add_mesh(mesh, scalars=scalars, cmap=cmap, clim=clim, opacity=op, show_edges=show_edges,
                         smooth_shading=True, show_scalar_bar=True)
        return
    plotter.add_mesh(mesh, color="lightgray", opacity=opacity if not isinstance(opacity, dict) else 1.0,
                     show_edges=show_edges, smooth_shading=True)


def structure_plotter(meshes, views=("anterior",), scalars: str | None = "RegionId", colors=None, opacity=1.0,
                      cmap: str = "viridis", clim=None, show_edges: bool = False, mesh_colors=None,
                      window_size=(420, 420), titles=None, off_screen: bool = True, background: str = "white"):
    """A ``pyvista.Plotter`` with one subplot per view, every mesh in each.

    Args:
        meshes: a pyvista mesh or a list of them (any frame; world mm for phantoms).
        views: names from :data:`VIEWS` (camera direction and view-up in RAS), one subplot each.
        scalars: ``"RegionId"`` (colour by structure with ``colors``), the name of any
            point/cell array (colormap ``cmap``, range ``clim``), or ``None`` (flat colours).
        colors: label -> colour for ``RegionId`` (default :data:`STRUCTURE_COLORS`).
        opacity: one value, or label -> opacity when colouring by structure.
        mesh_colors: one flat colour per mesh (overrides ``scalars``), e.g. ground truth vs prediction.
        window_size: pixels per subplot ``(w, h)``.
        titles: a text per subplot (default: the view names).
    Returns:
        ``pyvista.Plotter`` (not shown yet).
    """
    import pyvista as pv

    meshes = _as_list(meshes)
    views = check_choices(views, VIEWS, "views", "view")
    colors = STRUCTURE_COLORS if colors is None else colors
    if mesh_colors is not None and len(mesh_colors) != len(meshes):
        raise InputError(f"mesh_colors: expected {len(meshes)} colours, got {len(mesh_colors)}")
    pl = pv.Plotter(off_screen=off_screen, shape=(1, len(views)),
                    window_size=(int(window_size[0]) * len(views), int(window_size[1])), border=False)
    pl.set_background(background)
    bounds = np.array([m.bounds for m in meshes], float).reshape(len(meshes), 6)
    lo, hi = bounds[:, 0::2].min(0), bounds[:, 1::2].max(0)
    center = (lo + hi) / 2.0
    radius = float(np.linalg.norm(hi - lo)) / 2.0 + 1e-6
    for i, v in enumerate(views):
        pl.subplot(0, i)
        for j, m in enumerate(meshes):
            _add(pl, m, scalars, colors, opacity, cmap, clim, show_edges, None if mesh_colors is None else mesh_colors[j])
        d, vu = VIEWS[v]
        d = np.asarray(d, float) / np.linalg.norm(d)
        pl.camera_position = [tuple(center + 3.2 * radius * d), tuple(center), vu]
        pl.add_text(titles[i] if titles else v, font_size=9, color="black")
    return pl


def render_meshes(meshes, path=None, views=("anterior", "left", "posterior", "superior"), **kwargs):
    """Render meshes off-screen; return the picture, or save it as a PNG.

    Args:
        meshes: a pyvista mesh or a list of them.
        path: PNG file to write atomically (``None``: only return the array).
        views, kwargs: as :func:`structure_plotter`.
    Returns:
        ``(h, w, 3)`` uint8 RGB picture (and the file at ``path`` when given).
    """
    pl = structure_plotter(meshes, views=views, **kwargs)
    try:
        img = pl.screenshot(return_img=True)
    finally:
        pl.close()
    img = np.asarray(img)[..., :3].astype(np.uint8)
    if path is not None:
        save_screenshot(img, path)
    return img


def save_render(path, meshes, **kwargs) -> Path:
    """:func:`render_meshes` to a PNG file; returns the path."""
    render_meshes(meshes, path=path, **kwargs)
    return Path(path)


def show(mesh_or_plotter, views=("anterior",), **kwargs):
    """Show a mesh (or a ready ``pyvista.Plotter``) in a notebook.

    With a live JupyterLab front end (see :func:`heartkit.viz.offline.live_frontend`) the view is
    interactive (pyvista's trame backend). Otherwise (CI, ``HEARTKIT_FAST=1``, ``HEARTKIT_STATIC=1``,
    plain Python) it is a static picture: an ``IPython.display.Image`` inside IPython, else the
    ``(h, w, 3)`` uint8 array.

    Args:
        mesh_or_plotter: a pyvista mesh, a list of meshes, or a ``pyvista.Plotter``.
        views, kwargs: as :func:`structure_plotter` (ignored for a plotter).
    """
    import pyvista as pv

    live = live_frontend()
    if isinstance(mesh_or_plotter, pv.Plotter):
        pl = mesh_or_plotter
    else:
        pl = structure_plotter(mesh_or_plotter, views=views, off_screen=not live, **kwargs)
    if live:
        offline_trame()
        pv.set_jupyter_backend("trame")
        return pl.show(jupyter_backend="trame")
    img = np.asarray(pl.screenshot(return_img=True))[..., :3].astype(np.uint8)
    pl.close()
    try:
        from IPython import get_ipython

        if get_ipython() is not None:
            from IPython.display import Image

            return Image(data=image_bytes(img))
    except ImportError:
        pass
    return img
