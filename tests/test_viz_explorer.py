"""The handle-deformation explorer, driven through its callbacks without a front end."""

from __future__ import annotations

import numpy as np
import pytest

from heartkit.geometry import deformation_spread, farthest_points
from heartkit.errors import InputError, MismatchError
from heartkit.frames import Cube
from heartkit.space import DeformationSpace
from heartkit.template import Template
from heartkit.viz.bases import ControlBasis, as_bases
from heartkit.viz.explorer import HandleExplorer


def _ellipsoid_template() -> Template:
    """A 642-vertex ellipsoid in the grid frame of a 200 mm cube (region 1 below z=0, 3 above)."""
    import pyvista as pv

    s = pv.Icosphere(radius=1.0, nsub=3)
    V = np.asarray(s.points, np.float64) * np.array([0.3, 0.4, 0.6])
    F = np.asarray(s.faces).reshape(-1, 4)[:, 1:]
    reg = np.where(V[:, 2] > 0, 3, 1).astype(np.int32)
    z = np.zeros(len(F), np.int32)
    return Template(V, F, reg, reg[F[:, 0]], z, z, Cube((0.0, 0.0, 0.0), 200.0, 64), [], "ellipsoid")


def _space(t: Template, counts=(12, 40), k=2) -> DeformationSpace:
    """Biharmonic W on a TetGen mesh of the ellipsoid (surface vertices kept first, handles = vertex ids)."""
    from heartkit import biharmonic_coordinates
    from heartkit.space.tets import tetrahedralize

    TV, TT = tetrahedralize(t.vertices, t.faces, max_volume=0.002, quality=1.4)
    assert np.allclose(TV[: t.n_vertices], t.vertices)
    H = {c: farthest_points(t.vertices, c) for c in counts}
    W = {c: biharmonic_coordinates(TV, TT, H[c], k=k)[: t.n_vertices] for c in counts}
    return DeformationSpace(t, H, W, k, TV, TT)


@pytest.fixture(scope="module")
def setup():
    from heartkit.space.ffd import FreeFormDeformation

    t = _ellipsoid_template()
    spaces = {"k=2": _space(t, k=2), "k=3": _space(t, counts=(12,), k=3),
              "FFD 3x3x3": FreeFormDeformation(t.vertices, lattice=(3, 3, 3))}
    return t, spaces


@pytest.fixture()
def ex(setup):
    t, spaces = setup
    e = HandleExplorer(spaces, live=False, window_size=(240, 180))
    yield e
    e.close()


def test_spaces_become_named_bases(ex, setup):
    t, spaces = setup
    assert list(ex.bases) == ["k=2 (12)", "k=2 (40)", "k=3", "FFD 3x3x3"]
    b = ex.bases["k=2 (40)"]
    assert b.kind == "biharmonic" and b.n_controls == 40
    np.testing.assert_array_equal(b.rest, t.vertices[spaces["k=2"].handles[40]])
    f = ex.bases["FFD 3x3x3"]
    assert f.kind == "ffd" and f.handle_ids is None and f.n_controls == 27
    # FFD reproduces the template from its rest lattice (Bernstein linear precision)
    assert np.abs(f.weights @ f.rest - t.vertices).max() < 1e-12
    assert ex.units == "mm" and ex.scale == 100.0


def test_move_gives_exactly_W_P(ex, setup):
    t, _ = setup
    ex.select(5)
    ex.move(10.0, -4.0, 2.5)  # mm
    ex.select(9)
    ex.move(0.0, 3.0, 0.0)
    P = ex.basis.rest.copy()
    P[5] += np.array([10.0, -4.0, 2.5]) / 100.0  # mm -> grid (200 mm cube: 100 mm per grid unit)
    P[9] += np.array([0.0, 3.0, 0.0]) / 100.0
    assert np.asarray(ex.mesh.points).dtype == np.float64
    np.testing.assert_array_equal(ex.P, P)
    np.testing.assert_array_equal(ex.mesh.points, ex.W @ P)  # exactly, float64
    # the handle vertex itself goes where its handle went (identity at handle rows)
    h = ex.basis.handle_ids[5]
    assert np.abs(ex.vertices[h] - P[5]).max() < 1e-9
    # other handles did not move: their vertices stay put
    still = ex.basis.handle_ids[[i for i in range(12) if i not in (5, 9)]]
    assert np.abs(ex.vertices[still] - t.vertices[still]).max() < 1e-9
    # the displacement colouring is |V - V0| in mm, peaking at the moved handle
    ex.set_color("displacement")
    d = np.asarray(ex.mesh.point_data["value"])
    np.testing.assert_allclose(d, np.linalg.norm(ex.W @ P - t.vertices, axis=1) * 100.0, atol=1e-9)
    assert np.argmax(d) == h


def test_weight_colouring_is_the_chosen_column(ex):
    ex.set_color("weight")
    ex.select(7)
    np.testing.assert_array_equal(ex.mesh.point_data["value"], ex.W[:, 7])
    lo, hi = ex._clim
    assert lo == -hi and hi == pytest.approx(np.abs(ex.W[:, 7]).max())  # symmetric: weights can be negative
    assert ex.W[:, 7].min() < 0


def test_reset_restores_the_template(ex, setup):
    t, _ = setup
    ex.select(2)
    ex.move(5.0, 5.0, 5.0)
    assert np.abs(ex.vertices - t.vertices).max() > 0.04
    ex.reset()
    assert not ex.offsets.any()
    np.testing.assert_array_equal(ex.mesh.points, ex.W @ ex.basis.rest)
    diag = np.linalg.norm(np.ptp(t.vertices, axis=0))
    assert np.abs(ex.vertices - t.vertices).max() < 1e-7 * diag  # linear precision


def test_switching_spaces_carries_offsets(ex):
    ex.select(4)
    ex.move(8.0, 0.0, -6.0)
    moved = ex.P.copy()
    ex.set_space("k=3")  # same 12 handles, other W: offsets carry over exactly
    assert ex.handle == 4
    np.testing.assert_array_equal(ex.P, moved)
    np.testing.assert_array_equal(ex.mesh.points, ex.W @ moved)
    assert np.abs(ex.bases["k=3"].weights - ex.bases["k=2 (12)"].weights).max() > 1e-3
    # to another handle set: the offset goes to the nearest control
    ex.set_space("k=2 (40)")
    j = ex.nearest_handle(ex.bases["k=3"].rest[4])
    assert ex.handle == j
    np.testing.assert_allclose(ex.offset(), [8.0, 0.0, -6.0])
    assert np.count_nonzero(np.any(ex.offsets, axis=1)) == 1
    np.testing.assert_array_equal(ex.mesh.points, ex.W @ ex.P)
    # to the FFD lattice, and back without keeping offsets
    ex.set_space("FFD 3x3x3")
    np.testing.assert_array_equal(ex.mesh.points, ex.W @ ex.P)
    ex.set_space("k=2 (12)", keep_offsets=False)
    assert not ex.offsets.any()


def test_static_image_off_screen(ex):
    png0 = ex.image()
    assert png0[:8] == b"\x89PNG\r\n\x1a\n"
    img0 = ex.screenshot()
    assert img0.shape == (180, 240, 3)
    assert img0.std() > 5  # a mesh was drawn, not a blank window
    ex.set_color("displacement")
    ex.select(0)
    ex.move(0.0, 0.0, 25.0)
    img1 = ex.screenshot()
    assert np.abs(img1.astype(int) - img0).mean() > 1  # the view follows the state
    from IPython.display import Image

    assert isinstance(ex.show(), Image)


def test_bad_input(ex, setup):
    t, spaces = setup
    with pytest.raises(InputError, match="handle"):
        ex.select(12)
    with pytest.raises(InputError, match="space"):
        ex.set_space("nope")
    with pytest.raises(InputError, match="color"):
        ex.set_color("rainbow")
    with pytest.raises(InputError, match="move"):
        ex.move(np.nan, 0, 0)
    other = t.submesh([1])
    with pytest.raises(MismatchError, match="built for template"):
        HandleExplorer(spaces["k=2"], other, live=False)
    with pytest.raises(MismatchError, match="rows"):
        HandleExplorer({"ffd": spaces["FFD 3x3x3"]}, other, live=False)
    with pytest.raises(InputError, match="not a deformation space"):
        as_bases({"x": object()})
    with pytest.raises(InputError, match="rest positions"):
        ControlBasis("b", np.eye(3), np.zeros((2, 3)))


def test_deformation_spread_measures_locality():
    """A translation moves everything; a bump moves only its neighbourhood."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (2000, 3))
    c = np.zeros(3)
    s = deformation_spread(X, X + [0.1, 0, 0], c)
    assert s["moved_fraction"] == 1.0 and s["peak"] == pytest.approx(0.1)
    bump = 0.1 * np.exp(-np.sum(X**2, 1) / (2 * 0.2**2))[:, None] * [1, 0, 0]
    b = deformation_spread(X, X + bump, c)
    assert b["moved_fraction"] < 0.2 and b["r_half"] < 0.3 and b["mean_distance"] < s["mean_distance"]


def test_widget_panel_drives_the_callbacks(ex):
    """The ipywidgets panel only calls the explorer's methods and follows its state back."""
    ipywidgets = pytest.importorskip("ipywidgets")
    from heartkit.viz.widgets import build_panel

    panel = build_panel(ex, ipywidgets.HTML("view"))
    space, handle, x, y, z, color, reset = panel.children[0].children[0].children[:7]
    handle.value = 3
    x.value, z.value = 4.0, -2.0
    assert ex.handle == 3
    np.testing.assert_allclose(ex.offset(), [4.0, 0.0, -2.0])
    np.testing.assert_array_equal(ex.mesh.points, ex.W @ ex.P)
    color.value = "displacement"
    assert ex.color_mode == "displacement"
    space.value = "k=3"  # same handles: the offset carries over, sliders follow
    assert ex.space_name == "k=3" and handle.max == 11 and x.value == pytest.approx(4.0)
    reset.click()
    assert not ex.offsets.any() and x.value == 0.0 and z.value == 0.0
    ex.select_nearest(ex.basis.rest[7] + 1e-4)  # what a pick on the 3D view does
    assert handle.value == 7 and "control 7/12" in panel.children[1].value


def test_panel_sliders_start_at_the_scripted_offset(ex):
    """A control moved by a script before the panel is built: the sliders show it, and one drag keeps the rest."""
    ipywidgets = pytest.importorskip("ipywidgets")
    from heartkit.viz.widgets import build_panel

    ex.move(1.5, -2.0, 3.0)
    panel = build_panel(ex, ipywidgets.HTML("view"))
    x, y, z = panel.children[0].children[0].children[2:5]
    assert (x.value, y.value, z.value) == pytest.approx((1.5, -2.0, 3.0))
    x.value = 0.5
    np.testing.assert_allclose(ex.offset(), [0.5, -2.0, 3.0])
