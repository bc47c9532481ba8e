"""The handle-deformation explorer: move one control of a linear deformation space and watch V = W P.

A deformation space is a fixed linear map ``W`` (``n x c``) from ``c`` control
positions ``P`` (``c x 3``, grid frame) to the ``n`` template vertices
``V = W P``: biharmonic coordinates on template handles
(:class:`~heartkit.space.DeformationSpace`) or a Bernstein free-form lattice
(:class:`~heartkit.space.ffd.FreeFormDeformation`). :class:`HandleExplorer`
holds one template, any number of such spaces (:mod:`heartkit.viz.bases`), and the current control
offsets; its callbacks (:meth:`~HandleExplorer.select`,
:meth:`~HandleExplorer.move`, :meth:`~HandleExplorer.set_space`,
:meth:`~HandleExplorer.set_color`, :meth:`~HandleExplorer.reset`) are plain
methods, so the JupyterLab panel (:mod:`heartkit.viz.widgets`) and tests
drive the same code. After every callback the displayed pyvista mesh's points
are, exactly, ``W @ P`` in float64.

Without a live front end (CI, ``HEARTKIT_FAST=1``, no Jupyter kernel) the
explorer shows a static PNG of its current state.
"""

from __future__ import annotations

import numpy as np

from .._log import get_logger
from ..errors import InputError, MismatchError
from .bases import ControlBasis, as_bases
from .offline import live_frontend, offline_trame
from .report import image_bytes
from .widgets import build_panel

log = get_logger(__name__)

COLOR_MODES = ("weight", "displacement", "region")

__all__ = ["COLOR_MODES", "HandleExplorer", "explore_handles"]


# --------------------------------------------------------------------------- explorer
class HandleExplorer:
    """Interactive ``V = W P`` explorer over one template and several deformation spaces.

    State: the current space (a :class:`ControlBasis`), the chosen control
    ``handle`` (an index ``0..c-1`` into the space's controls, not a vertex id),
    and ``offsets`` (``(c, 3)`` float64, grid frame) of every control from its
    rest position, so ``P = rest + offsets``. ``mesh`` (a ``pyvista.PolyData`` in
    the grid frame, float64 points) always holds ``W @ P``.

    Units: the slider / :meth:`move` offsets are in mm (world RAS axes x, y, z)
    when the template has a cube (``grid = mm * 2 / cube.extent``; grid and world
    axes are parallel), else in grid units. ``units`` says which.

    Switching spaces (:meth:`set_space`) keeps the deformation you set up by
    default: every moved control's offset goes to the new space's control whose
    rest position is nearest (exact for spaces sharing a handle set, such as
    biharmonic k=2 and k=3 on the same handles; a best match otherwise), and the
    chosen handle moves to the nearest control too. ``keep_offsets=False``
    resets instead.

    Args:
        spaces: a dict ``name -> space-like`` or one space-like (see :func:`as_bases`).
        template: the :class:`~heartkit.template.Template` (default: the first
            space's ``template``); needed for the faces.
        space: name of the space to start with (default: the first).
        color: ``"weight"`` (the chosen control's column of W, diverging map,
            symmetric limits since weights can be negative), ``"displacement"``
            (``|V - V0|`` in ``units``) or ``"region"`` (RegionId).
        live: force the trame front end (True) or the static image (False);
            default :func:`live_frontend`.
        window_size: ``(width, height)`` pixels of the view.
        max_offset: slider range (in ``units``); default 15 % of the template's
            bounding-box diagonal.
    """

    #: the colourings :meth:`set_color` takes (the panel's buttons)
    color_modes = COLOR_MODES

    def __init__(self, spaces, template=None, *, space: str | None = None, color: str = "weight",
                 live: bool | None = None, window_size=(760, 560), max_offset: float | None = None,
                 cmap: str = "RdBu_r"):
        import pyvista as pv

        if template is None:
            objs = spaces.values() if isinstance(spaces, dict) else [spaces]
            for o in objs:
                o = o[0] if isinstance(o, tuple) else o
                if getattr(o, "template", None) is not None:
                    template = o.template
                    break
        if template is None:
            raise InputError("template: not given and none of the spaces carries one (pass template=...)")
        self.template = template
        for nm, o in (spaces.items() if isinstance(spaces, dict) else [("space", spaces)]):
            t = getattr(o[0] if isinstance(o, tuple) else o, "template", None)
            if t is not None and t is not template and hasattr(t, "hash") and t.hash() != template.hash():
                raise MismatchError(f"spaces[{nm!r}]: built for template {t.name!r} ({t.hash()}), "
                                    f"not for the given {template.name!r} ({template.hash()})")
        self.bases = as_bases(spaces, template)
        n = template.n_vertices
        for b in self.bases.values():
            if b.weights.shape[0] != n:
                raise MismatchError(f"spaces[{b.name!r}]: W has {b.weights.shape[0]} rows but the template "
                                    f"has {n} vertices (a space of another template?)")
        cube = getattr(template, "cube", None)
        self.units = "mm" if cube is not None else "grid"
        self.scale = cube.extent / 2.0 if cube is not None else 1.0  # display units per grid unit
        self.rest_vertices = np.asarray(template.vertices, dtype=np.float64)
        diag = float(np.linalg.norm(np.ptp(self.rest_vertices, axis=0)))
        self.max_offset = float(max_offset) if max_offset is not None else 0.15 * diag * self.scale
        self.cmap = cmap
        self.window_size = tuple(int(v) for v in window_size)
        self.live = live_frontend() if live is None else bool(live)

        self.mesh = template.to_polydata("grid")
        self.mesh.points = self.rest_vertices.copy()
        self.mesh.point_data["value"] = np.zeros(n)
        self.space_name = space if space is not None else next(iter(self.bases))
        if self.space_name not in self.bases:
            raise InputError(f"space: {space!r} is not one of {list(self.bases)}")
        c = self.basis.n_controls
        self.offsets = np.zeros((c, 3))
        self.handle = 0
        self.controls = pv.PolyData(self.basis.rest.copy())
        self.chosen = pv.PolyData(self.basis.rest[:1].copy())
        self.color_mode = "weight"
        self._plotter = None
        self._viewer = None
        self._panel = None
        self._listeners = []
        self.set_color(color)
        self._update()

    # ------------------------------------------------------------------ state
    @property
    def basis(self) -> ControlBasis:
        """The current space."""
        return self.bases[self.space_name]

    @property
    def W(self) -> np.ndarray:
        """``(n, c)`` float64 weights of the current space."""
        return self.basis.weights

    @property
    def P(self) -> np.ndarray:
        """``(c, 3)`` float64 current control positions, grid frame: ``rest + offsets``."""
        return self.basis.rest + self.offsets

    @property
    def vertices(self) -> np.ndarray:
        """``(n, 3)`` float64 displayed vertex positions (grid frame), ``== W @ P``."""
        return np.asarray(self.mesh.points)

    def offset(self, handle: int | None = None) -> np.ndarray:
        """``(3,)`` offset of a control (default: the chosen one) in ``units``."""
        h = self.handle if handle is None else int(handle)
        return self.offsets[h] * self.scale

    def displacement(self) -> np.ndarray:
        """``(n,)`` float64 ``|V - V0|`` per vertex, in ``units``."""
        return np.linalg.norm(self.vertices - self.rest_vertices, axis=1) * self.scale

    def nearest_handle(self, point) -> int:
        """Index of the current space's control whose rest position is nearest ``point`` (``(3,)`` grid)."""
        p = np.asarray(point, dtype=np.float64).reshape(3)
        return int(np.argmin(np.linalg.norm(self.basis.rest - p, axis=1)))

    # ------------------------------------------------------------------ callbacks
    def select(self, handle: int) -> None:
        """Choose control ``handle`` (``0 <= handle < c``) for :meth:`move` and the weight colouring."""
        c = self.basis.n_controls
        h = int(handle)
        if not 0 <= h < c:
            raise InputError(f"handle: must be in [0, {c - 1}] for space {self.space_name!r}, got {handle}")
        self.handle = h
        self._update(geometry=False)

    def select_nearest(self, point) -> int:
        """Choose the control nearest ``point`` (``(3,)`` grid frame, e.g. a picked point); returns it."""
        h = self.nearest_handle(point)
        self.select(h)
        return h

    def move(self, dx: float, dy: float, dz: float) -> None:
        """Set the chosen control's offset from its rest position to ``(dx, dy, dz)`` in ``units``.

        Absolute, not incremental (the sliders show the offset). The mesh becomes ``W @ P``.
        """
        d = np.array([dx, dy, dz], dtype=np.float64)
        if d.shape != (3,) or not np.all(np.isfinite(d)):
            raise InputError(f"move: expected three finite offsets, got {(dx, dy, dz)}")
        self.offsets[self.handle] = d / self.scale
        self._update()

    def set_offsets(self, offsets) -> None:
        """Set every control's offset at once: ``(c, 3)`` float, **grid frame** (e.g. from a script)."""
        o = np.asarray(offsets, dtype=np.float64)
        if o.shape != self.offsets.shape or not np.all(np.isfinite(o)):
            raise InputError(f"offsets: expected finite {self.offsets.shape} grid-frame offsets, got {o.shape}")
        self.offsets = o.copy()
        self._update()

    def set_space(self, name: str, keep_offsets: bool = True) -> None:
        """Switch to space ``name``.

        With ``keep_offsets`` (default) each moved control's offset is given to the
        new space's control nearest its rest position (offsets landing on the same
        control are averaged) and the chosen handle maps the same way; exact when
        both spaces share their controls. Otherwise all offsets reset to zero.
        """
        if name not in self.bases:
            raise InputError(f"space: {name!r} is not one of {list(self.bases)}")
        old, new = self.basis, self.bases[name]
        offsets = np.zeros((new.n_controls, 3))
        handle = 0
        if keep_offsets:
            from scipy.spatial import cKDTree

            tree = cKDTree(new.rest)
            handle = int(tree.query(old.rest[self.handle])[1])
            moved = np.flatnonzero(np.any(self.offsets != 0, axis=1))
            if len(moved):
                dst = tree.query(old.rest[moved])[1]
                cnt = np.zeros(new.n_controls)
                np.add.at(offsets, dst, self.offsets[moved])
                np.add.at(cnt, dst, 1)
                offsets[cnt > 1] /= cnt[cnt > 1, None]
        self.space_name = name
        self.offsets = offsets
        self.handle = handle
        import pyvista as pv

        self.controls.copy_from(pv.PolyData(new.rest.copy()))
        self._update()

    def set_color(self, mode: str) -> None:
        """Colour by ``"weight"``, ``"displacement"`` or ``"region"`` (see the class doc)."""
        if mode not in COLOR_MODES:
            raise InputError(f"color: must be one of {COLOR_MODES}, got {mode!r}")
        self.color_mode = mode
        self._update(geometry=False)

    def reset(self) -> None:
        """All offsets back to zero: the mesh returns to ``W @ rest`` (the template, to solver precision)."""
        self.offsets[:] = 0.0
        self._update()

    def on_change(self, fn) -> None:
        """Call ``fn(explorer)`` after every state change (the widget panel syncs its sliders this way)."""
        self._listeners.append(fn)

    # ------------------------------------------------------------------ drawing
    def _scalars(self) -> tuple[np.ndarray, tuple[float, float], str, str]:
        if self.color_mode == "weight":
            w = self.W[:, self.handle]
            a = float(np.abs(w).max()) or 1.0
            return w, (-a, a), self.cmap, f"weight W[:, {self.handle}]"
        if self.color_mode == "displacement":
            d = self.displacement()
            return d, (0.0, max(float(d.max()), 1e-12)), "viridis", f"displacement ({self.units})"
        r = np.asarray(self.template.region, dtype=np.float64)
        return r, (0.5, 7.5), "tab10", "RegionId"

    def _update(self, geometry: bool = True) -> None:
        if geometry:
            self.mesh.points[:] = self.W @ self.P
            self.controls.points[:] = self.P
        self.chosen.points[:] = self.P[self.handle][None]
        vals, clim, cmap, title = self._scalars()
        self.mesh.point_data["value"][:] = vals
        self._clim, self._cmap, self._title = clim, cmap, title
        if self._plotter is not None:
            self._restyle()
            self._plotter.render()
            if self._viewer is not None:
                try:
                    self._viewer.viewer.update()
                except Exception as e:  # a closed front end must not break the callbacks
                    log.debug("trame view update failed: %s", e)
        for fn in self._listeners:
            fn(self)

    def _restyle(self) -> None:
        m = self._actor.mapper
        m.scalar_range = self._clim
        m.lookup_table.cmap = self._cmap
        m.lookup_table.scalar_range = self._clim
        self._caption.SetText(1, f"{self.space_name}\ncolour: {self._title}")  # lower-right corner (the web view puts its toolbar on top)

    def _ensure_plotter(self):
        if self._plotter is not None:
            return self._plotter
        import pyvista as pv

        p = pv.Plotter(off_screen=not self.live, notebook=self.live, window_size=self.window_size)
        self._actor = p.add_mesh(self.mesh, scalars="value", clim=self._clim, cmap=self._cmap,
                                 smooth_shading=True, scalar_bar_args={"title": " ", "vertical": False,
                                 "position_x": 0.16, "position_y": 0.02, "width": 0.46, "height": 0.07,
                                 "label_font_size": 11, "n_labels": 5, "fmt": "%.3g"})
        self._caption = p.add_text(" ", position="lower_right", font_size=9, color="black")
        p.add_mesh(self.controls, color="dimgray", point_size=7, render_points_as_spheres=True, pickable=False)
        p.add_mesh(self.chosen, color="gold", point_size=16, render_points_as_spheres=True, pickable=False)
        p.view_vector((0.3, 1.0, 0.15), viewup=(0, 0, 1))  # from the front (+y anterior), head up
        p.add_axes()
        self._plotter = p
        self._restyle()
        return p

    def screenshot(self, window_size=None) -> np.ndarray:
        """``(h, w, 3)`` uint8 off-screen render of the current state."""
        p = self._ensure_plotter()
        if window_size is not None:
            p.window_size = tuple(int(v) for v in window_size)
        p.render()
        return np.asarray(p.screenshot(return_img=True))

    def image(self, window_size=None) -> bytes:
        """PNG bytes of the current state (see :meth:`screenshot`)."""
        return image_bytes(self.screenshot(window_size))

    def status(self) -> str:
        """One line describing the current state (shown under the view)."""
        b, h = self.basis, self.handle
        vid = f", vertex {b.handle_ids[h]}" if b.handle_ids is not None else ""
        o = self.offset()
        d = self.displacement()
        return (f"{b.name}: control {h}/{b.n_controls}{vid}, offset ({o[0]:.2f}, {o[1]:.2f}, {o[2]:.2f}) {self.units}; "
                f"max |u| {d.max():.2f} {self.units}; W[:, {h}] in [{b.weights[:, h].min():.3f}, {b.weights[:, h].max():.3f}]")

    def show(self):
        """The JupyterLab panel (ipywidgets + trame view) when live, else an ``IPython.display.Image``."""
        if not self.live:
            from IPython.display import Image

            return Image(data=self.image())
        if self._panel is None:
            offline_trame()
            p = self._ensure_plotter()
            self._enable_picking(p)
            self._viewer = p.show(jupyter_backend="trame", return_viewer=True)
            w, h = (int(v) for v in p.window_size)
            if hasattr(self._viewer, "layout"):  # the view's iframe takes the plotter's size, not a default box
                self._viewer.layout.width, self._viewer.layout.height = f"{w + 8}px", f"{h + 8}px"
            self._panel = build_panel(self, self._viewer)
        return self._panel

    def _enable_picking(self, p) -> None:
        """Right-click (or 'P') on the surface chooses the nearest control, where the trame view forwards it."""
        def pick(point, *args):
            if point is not None:
                self.select_nearest(np.asarray(point, dtype=np.float64))

        try:
            p.enable_point_picking(callback=pick, show_message=False, use_picker=False, show_point=False)
        except Exception as e:
            log.debug("point picking unavailable: %s", e)

    def _ipython_display_(self):
        from IPython.display import display

        display(self.show())

    def close(self) -> None:
        """Release the render window."""
        if self._plotter is not None:
            self._plotter.close()
            self._plotter = None


def explore_handles(spaces, template=None, **kwargs) -> HandleExplorer:
    """Build a :class:`HandleExplorer` (shown when it is a cell's last value). Arguments as for the class."""
    return HandleExplorer(spaces, template, **kwargs)
