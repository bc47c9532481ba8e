"""Augmentation moves image, labels and ground-truth surfaces together, reproducibly."""

from __future__ import annotations

import numpy as np
import pytest

import _data_helpers as H
from heartkit.data import AugmentConfig, CaseDataset, augmentation_rng, sample_augmentation
from heartkit.errors import InputError

S = 32
VOX = 2.0 / (S - 1)  # one cube voxel in grid units


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    root = tmp_path_factory.mktemp("aug")
    H.write_case(root / "c" / "a")
    return root / "c"


def _ds(case, **kw):
    return CaseDataset(case, size=S, augment=AugmentConfig(**kw), seed=7)


def test_surfaces_stay_on_label_boundaries(case):
    """Affine + elastic: the moved GT points lie on the moved label boundary (< 0.5 voxel on average)."""
    ds = _ds(case, crop_prob=0.0, elastic_prob=1.0, elastic_sigma=0.05, rotation_deg=5, shear=0.1, scale=[0.8, 1.05])
    plain = CaseDataset(case, size=S)[0]
    for epoch in range(3):
        ds.set_epoch(epoch)
        s = ds[0]
        d = H.boundary_distance_vox(s["gt_points"].numpy(), s["labels"].numpy())
        assert d.mean() < 0.5, (epoch, d.mean())
        # sensitivity: the un-moved points are far from the moved boundary
        d0 = H.boundary_distance_vox(plain["gt_points"].numpy(), s["labels"].numpy())
        assert d0.mean() > 2 * d.mean() and d0.mean() > 0.5, (epoch, d0.mean(), d.mean())
        # the image moved too: bright blood where the labels say heart
        img, lab = s["image"][0].numpy(), s["labels"].numpy()
        pimg, plab = plain["image"][0].numpy(), plain["labels"].numpy()
        contrast = img[lab > 0].mean() - img[lab == 0].mean()
        assert contrast > 0.9 * (pimg[plab > 0].mean() - pimg[plab == 0].mean()), contrast


def test_crop_keeps_uncropped_truth(case):
    ds = _ds(case, crop_prob=1.0, affine_prob=0.0, elastic_prob=0.0)
    for epoch in range(3):
        ds.set_epoch(epoch)
        s = ds[0]
        aug = sample_augmentation(ds.augment, augmentation_rng(7, epoch, 0))
        assert aug.box is not None
        p = s["gt_points"].numpy()
        inside = np.all((p > aug.box[0] + VOX) & (p < aug.box[1] - VOX), axis=1)
        assert inside.sum() > 50
        d = H.boundary_distance_vox(p[inside], s["labels"].numpy())
        assert d.mean() < 0.5, d.mean()
        # outside the field of view: background image, no labels
        g = np.linspace(-1, 1, S)
        gi = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
        out = ~aug.box_mask(gi).reshape(S, S, S)
        if out.any():
            assert (s["labels"].numpy()[out] == 0).all()
            assert np.allclose(s["image"][0].numpy()[out], -1.0 * aug.scale + aug.shift, atol=1e-6)
    # the crop zooms in: the cube covers a smaller box, so points spread out (some may leave it)
    assert np.abs(p).max() >= np.abs(CaseDataset(case, size=S)[0]["gt_points"].numpy()).max()


def test_normals_follow_the_inverse_transpose(case):
    """Transformed normals equal the normals of the transformed surface."""
    import pyvista as pv

    from heartkit.frames import Cube, world_to_grid
    from heartkit.io import read_mesh

    truth = read_mesh(case / "a" / "truth.vtp")
    rec = CaseDataset(case, size=S).record(0)
    cube = Cube.for_image(rec["image"].shape, rec["affine"], S)
    g = world_to_grid(np.asarray(truth.points), cube)
    n = np.asarray(truth.point_data["Normals"], np.float64)
    cfg = AugmentConfig(crop_prob=0.0, elastic_prob=1.0, elastic_sigma=0.05, shear=0.1, scale=[0.8, 0.8])
    aug = sample_augmentation(cfg, np.random.default_rng(3))
    y, ny = aug.transform_points(g, n)
    moved = pv.PolyData(y.astype(np.float64), truth.faces)
    ref = np.asarray(moved.compute_normals(point_normals=True, cell_normals=False, split_vertices=False,
                                           auto_orient_normals=False, consistent_normals=False).point_data["Normals"])
    dots = np.einsum("ij,ij->i", ref, ny)
    assert np.median(dots) > 0.995 and dots.mean() > 0.98, (np.median(dots), dots.mean())
    assert np.allclose(np.linalg.norm(ny, axis=1), 1, atol=1e-5)
    # forward and backward maps are inverse to each other
    x = np.random.default_rng(0).uniform(-0.8, 0.8, (200, 3))
    assert np.abs(aug.backward(aug.forward(x)) - x).max() < 1e-8


def test_reproducible_and_epoch_dependent(case):
    ds = _ds(case)
    ds.set_epoch(2)
    a, b = ds[0], ds[0]
    ds2 = _ds(case)
    ds2.set_epoch(2)
    c = ds2[0]
    for k in ("image", "labels", "gt_points", "gt_normals"):
        assert np.array_equal(a[k].numpy(), b[k].numpy()) and np.array_equal(a[k].numpy(), c[k].numpy())
    ds.set_epoch(3)
    assert not np.array_equal(a["image"].numpy(), ds[0]["image"].numpy())


def test_identity_and_intensity(case):
    none = AugmentConfig(intensity_scale=[1, 1], intensity_shift=[0, 0], affine_prob=0, elastic_prob=0, crop_prob=0)
    s = CaseDataset(case, size=S, augment=none)[0]
    p = CaseDataset(case, size=S)[0]
    for k in ("image", "labels", "gt_points", "gt_normals"):
        assert np.array_equal(s[k].numpy(), p[k].numpy())
    only = AugmentConfig(intensity_scale=[1.1, 1.1], intensity_shift=[-0.1, -0.1], affine_prob=0, elastic_prob=0, crop_prob=0)
    s = CaseDataset(case, size=S, augment=only)[0]
    assert np.allclose(s["image"].numpy(), 1.1 * p["image"].numpy() - 0.1, atol=1e-6)
    with pytest.raises(InputError, match="augment.scale"):
        AugmentConfig(scale=[1.2, 0.9])
    with pytest.raises(InputError, match="unknown keys"):
        AugmentConfig.from_dict({"rotaton_deg": 3})
