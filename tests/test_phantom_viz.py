"""heartkit.viz slices and renders: they draw what they are given."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from heartkit.errors import InputError
from heartkit.phantom import generate_subject
from heartkit.viz import STRUCTURE_COLORS, render_meshes, save_slices, slice_figure


@pytest.fixture(scope="module")
def subj():
    return generate_subject(2, size=40)


def test_slices_png_and_overlay(subj, tmp_path):
    p = save_slices(tmp_path / "s.png", subj.image, subj.labels, subj.affine, modality="ct", dpi=60)
    im = np.asarray(Image.open(p).convert("RGB")).astype(int)
    assert im.shape[0] > 100 and im.shape[1] > 200
    # the overlay row shows structure colours; an image-only figure has none of the LV colour
    lv = np.array([int(STRUCTURE_COLORS[3][i : i + 2], 16) for i in (1, 3, 5)])
    q = save_slices(tmp_path / "q.png", subj.image, None, subj.affine, modality="ct", dpi=60)
    im2 = np.asarray(Image.open(q).convert("RGB")).astype(int)

    def orange(x):  # a blend of the LV colour with grey: red >> blue
        return np.mean((x[..., 0] - x[..., 2] > 60) & (x[..., 1] > 60))

    assert orange(im) > 0.005 and orange(im2) < 1e-4, (orange(im), orange(im2), lv)


def test_slices_of_a_cropped_volume_and_errors():
    s = generate_subject(2, size=36, crop="top", scanner=False)
    fig = slice_figure(s.image, s.labels, s.affine, planes=("coronal",))
    ax = fig.axes[0]
    lo, hi = sorted(ax.get_ylim())
    z_top = s.affine[2, 3] + s.affine[2, 2] * (s.image.shape[2] - 0.5)
    assert abs(hi - z_top) < 1e-6  # true world position of the cut
    with pytest.raises(InputError, match="^planes:"):
        slice_figure(s.image, planes=("oblique",))
    with pytest.raises(InputError, match="^labels:"):
        slice_figure(s.image, s.labels[:, :, :-1])


def test_render_colours_by_structure_and_by_array(subj, tmp_path):
    m = subj.truth()
    img = render_meshes(m, path=tmp_path / "r.png", views=("anterior", "posterior"), window_size=(200, 200))
    assert img.shape == (200, 400, 3) and (tmp_path / "r.png").exists()
    rv = np.array([int(STRUCTURE_COLORS[5][i : i + 2], 16) for i in (1, 3, 5)])
    close = np.linalg.norm(img.astype(int) - rv, axis=2) < 60
    assert close.mean() > 0.01  # the RV's colour is on screen, seen from the front
    m.point_data["z"] = np.asarray(m.points)[:, 2]
    img2 = render_meshes(m, scalars="z", views=("anterior",), window_size=(160, 160))
    assert img2.shape == (160, 160, 3) and not np.array_equal(img2, img[:160, :160])
    with pytest.raises(InputError, match="^scalars:"):
        render_meshes(m, scalars="nope", views=("anterior",))
    with pytest.raises(InputError, match="^views:"):
        render_meshes(m, views=("behind",))
