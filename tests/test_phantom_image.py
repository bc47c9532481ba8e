"""Image synthesis: CT HU ranges per tissue, partial volume, noise, per-subject variation, bias field."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from heartkit.phantom import generate_subject


def _core(labels, l, r=2):
    """Voxels of ``l`` at least ``r`` voxels inside it (no partial volume there)."""
    return ndimage.binary_erosion(labels == l, iterations=r)


def test_ct_values_follow_method_section_8():
    s = generate_subject(1, size=64, modality="ct", scanner=False)
    img, lab, p = s.image, s.labels, s.params["ct"]
    lv = np.median(img[_core(lab, 3)])
    myo = np.median(img[_core(lab, 1, 1)])
    assert 250 <= lv <= 450 and abs(lv - p["blood_left"]) < 15
    assert 80 - 20 <= myo <= 140 + 20  # blur mixes the 3-voxel wall a little with blood and fat
    rv = np.median(img[_core(lab, 5, 1)])
    # contrast timing: the right heart is 0.35-1.25 times the left (at least 120 HU)
    want = max(120.0, p["blood_left"] * p["right_enhancement"])
    assert abs(rv - want) < 25, (rv, want)
    assert img.min() >= -1024 and np.all(img == np.round(img))
    lung = np.median(img[img < -600])
    assert -900 <= lung <= -780
    # noise: the spread inside the LV blood pool is the drawn noise level (within a factor)
    sd = img[_core(lab, 3)].std()
    assert 0.4 * p["noise"] < sd < 2.5 * p["noise"] + 5


def test_partial_volume_at_boundaries():
    s = generate_subject(1, size=64, modality="ct", noise=False)
    lab, img = s.labels, s.image
    edge = (lab == 3) & ~_core(lab, 3, 1)
    lo, hi = np.median(img[_core(lab, 1, 1)]), np.median(img[_core(lab, 3)])
    frac = np.mean((img[edge] > lo + 10) & (img[edge] < hi - 10))
    assert frac > 0.5  # boundary voxels are mixtures, not one tissue or the other


def test_intensity_varies_between_subjects():
    vals = [np.median(generate_subject(k, size=36).image[generate_subject(k, size=36).labels == 3]) for k in (0, 1, 2, 3)]
    assert np.ptp(vals) > 20


def test_mr_bias_field_and_contrast():
    s = generate_subject(4, size=48, modality="mr", noise=False)
    blood = s.image[_core(s.labels, 3, 1)]
    assert blood.std() / blood.mean() > 0.01  # the bias field makes a uniform tissue non-uniform
    assert np.median(blood) > 2.5 * np.median(s.image[_core(s.labels, 1, 1)])
