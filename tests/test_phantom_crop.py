"""Crops remove image data (top or bottom slab along k) but never ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from heartkit.phantom import generate_subject
from heartkit.phantom.crop import FRACTION


@pytest.mark.parametrize("side", ["top", "bottom"])
def test_crop_removes_image_not_truth(side):
    full = generate_subject(12, size=48, scanner=False)  # the crop acts on the render grid (RAS, k superior)
    cut = generate_subject(12, size=48, crop=side, scanner=False)
    c = cut.crop
    assert c["side"] == side and c["axis"] == 2
    assert cut.image.shape[:2] == full.image.shape[:2] and cut.image.shape[2] < full.image.shape[2]
    assert cut.labels.shape == cut.image.shape
    k0, k1 = c["k_start"], c["k_stop"]
    np.testing.assert_array_equal(cut.labels, full.labels[:, :, k0:k1])
    np.testing.assert_array_equal(cut.image, full.image[:, :, k0:k1])
    # the affine keeps every kept voxel at its world position
    np.testing.assert_allclose(cut.affine @ [0, 0, 0, 1], full.affine @ [0, 0, k0, 1])
    # part of the heart is gone from the image ...
    lost = {k: 1 - c["visible_volumes_ml"][k] / v for k, v in full.volumes_ml.items()}
    assert sum(c["visible_volumes_ml"].values()) < 0.97 * sum(full.volumes_ml.values()) and max(lost.values()) > 0.1, lost
    ks = np.flatnonzero(cut.labels.any(axis=(0, 1)))
    assert (ks[-1] == cut.labels.shape[2] - 1) if side == "top" else (ks[0] == 0)  # the cut goes through the heart
    # ... but not from the ground truth, which is the whole heart
    t_full, t_cut = full.truth(), cut.truth()
    np.testing.assert_array_equal(t_full.points, t_cut.points)
    assert cut.volumes_ml == full.volumes_ml
    z_cut = cut.affine[2, 3] + (0 if side == "bottom" else cut.affine[2, 2] * (cut.labels.shape[2] - 1))
    z = np.asarray(t_cut.points)[:, 2]
    assert (z.max() > z_cut + 10) if side == "top" else (z.min() < z_cut - 10)


def test_random_crop_amount():
    for seed in range(6):
        s = generate_subject(seed, size=32, crop=True)
        assert s.crop["side"] in ("top", "bottom")
        assert FRACTION[0] <= s.crop["fraction"] <= FRACTION[1]
        assert s.crop["removed_slices"] >= 1
