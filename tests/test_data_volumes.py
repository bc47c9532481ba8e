"""Truth volumes per structure: from truth.vtp or the labels, carried into the grid frame and through augmentation."""

from __future__ import annotations

import numpy as np
import pytest

import _data_helpers as H
from heartkit.data import CaseDataset, collate
from heartkit.data.augment import AugmentConfig
from heartkit.data.surfaces import label_volumes, truth_volumes


def _quiet(**kw) -> AugmentConfig:
    """Only the named spatial component fires; no intensity change, crop or other map."""
    base = dict(enabled=True, intensity_scale=[1.0, 1.0], intensity_shift=[0.0, 0.0], affine_prob=0.0,
                elastic_prob=0.0, crop_prob=0.0)
    return AugmentConfig.from_dict({**base, **kw})


def test_label_and_truth_volumes_agree_and_clipped_structures_are_unknown(tmp_path):
    c = H.write_case(tmp_path / "a")
    lab, A = H.case_labels(), H.case_affine()
    lv = label_volumes(lab, A)
    vox = float(np.prod(H.SPACING))
    assert lv[3] == pytest.approx((lab == 3).sum() * vox) and lv[2] == pytest.approx((lab == 2).sum() * vox)
    assert np.isnan(lv[0]) and np.isnan(lv[1])  # background, absent structure
    tv = truth_volumes(c / "truth.vtp")
    assert tv[3] == pytest.approx(lv[3], rel=0.08) and tv[2] == pytest.approx(lv[2], rel=0.12)  # iso-surface vs voxels
    assert np.isnan(tv[5])
    cv = label_volumes(lab[:, :, lab.shape[2] // 2:], A)  # the field of view ends inside both structures
    assert np.isnan(cv[3]) and np.isnan(cv[2])


def test_sample_volume_is_the_truth_in_grid_units_and_follows_the_augmentation(tmp_path):
    H.write_cohort(tmp_path / "ct", n=1)
    N = 48
    plain = CaseDataset(tmp_path / "ct", size=N, augment=None)
    s = plain[0]
    vox_grid = (2.0 / (N - 1)) ** 3  # a cube voxel in grid units^3
    rec = plain.record(0)
    for r in (2, 3):
        assert float(s["gt_volume"][r]) == pytest.approx(rec["volumes"][r] * (2.0 / plain.cube(0).extent) ** 3, rel=1e-5)
        assert float(s["gt_volume"][r]) == pytest.approx(float((s["labels"] == r).sum()) * vox_grid, rel=0.12)
    assert collate([s, s])["gt_volume"].shape == (2, 8)
    # an affine augmentation (scale, rotation, shear) changes the volume by det A: the labels resampled
    # into the augmented cube hold the new volume, and gt_volume says the same
    aff = CaseDataset(tmp_path / "ct", size=N, augment=_quiet(affine_prob=1.0, scale=[0.8, 0.8], rotation_deg=10.0,
                                                               shear=0.05, translation=0.0))
    a = aff[0]
    for r in (2, 3):
        assert float(a["gt_volume"][r]) < 0.6 * float(s["gt_volume"][r])  # the anatomy shrinks: 0.8^3 = 0.51
        assert float(a["gt_volume"][r]) == pytest.approx(float((a["labels"] == r).sum()) * vox_grid, rel=0.12)
    # an elastic warp changes each structure's volume by its own amount: no volume target then
    el = CaseDataset(tmp_path / "ct", size=N, augment=_quiet(elastic_prob=1.0))
    assert bool(el[0]["gt_volume"].isnan().all())
