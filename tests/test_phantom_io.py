"""Phantom files: the written affine maps physical points to the right voxels (nibabel), layout, dtypes."""

from __future__ import annotations

import json

import nibabel as nib
import numpy as np
import pytest

from heartkit.phantom import FOV_MM, generate_subject
from heartkit.phantom.params import sample_params
from heartkit.phantom.anatomy import build_heart
from heartkit.phantom.warp import Pose


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    s = generate_subject(7, size=48, modality="ct")
    folder = s.save(tmp_path_factory.mktemp("subj") / "case")
    return s, folder


def test_folder_layout_and_dtypes(written):
    s, folder = written
    assert sorted(p.name for p in folder.iterdir()) == ["image.nii.gz", "label.nii.gz", "subject.json", "truth.vtp"]
    img = nib.load(folder / "image.nii.gz")
    lab = nib.load(folder / "label.nii.gz")
    assert img.get_data_dtype() == np.int16 and lab.get_data_dtype() == np.uint8
    # stored in the subject's own axis codes; the affine says so and keeps world mm
    assert "".join(nib.aff2axcodes(img.affine)) == s.params["scanner"]["axcodes"]
    np.testing.assert_allclose(img.affine, s.affine, atol=1e-5)
    np.testing.assert_array_equal(np.asanyarray(img.dataobj), s.image.astype(np.int16))
    np.testing.assert_array_equal(np.asanyarray(lab.dataobj), s.labels)
    sp = s.params["scanner"]["fov_mm"] / 47  # CT slices are finer than the 48-voxel render grid: isotropic
    np.testing.assert_allclose(np.sort(np.abs(img.affine[:3, :3]).sum(0)), [sp, sp, sp], rtol=1e-5)
    ras = generate_subject(7, size=48, modality="ct", scanner=False)
    assert nib.aff2axcodes(ras.affine) == ("R", "A", "S")
    np.testing.assert_allclose(np.diag(ras.affine)[:3], [FOV_MM / 47] * 3)
    meta = json.loads((folder / "subject.json").read_text())
    assert meta["seed"] == 7 and meta["modality"] == "ct" and len(meta["caps"]) == 9
    json.dumps(s.params)  # JSON-able


def test_affine_maps_anatomical_points_to_their_voxels(written):
    """A point defined in the anatomy (canonical frame), carried into the world by the pose and warp,
    lands through the file's affine (read back with nibabel) on a voxel of the right structure."""
    s, folder = written
    lab = np.asanyarray(nib.load(folder / "label.nii.gz").dataobj)
    aff = nib.load(folder / "label.nii.gz").affine
    p = sample_params(7)
    heart = build_heart(p, 0.0, "wh")
    pose = Pose(p["pose"], p["warp"], p["warp_modes"])
    g = heart.info["lv"]
    u = np.array(heart.info["long_axis"])
    from heartkit.phantom.lv import BASE_CENTER

    lv_mid = BASE_CENTER + 0.45 * g["L"] * u  # halfway down the LV cavity
    wall = BASE_CENTER + (0.45 * g["L"]) * u + (g["b"] + 0.5 * g["T"]) * np.array(heart.info["septal_axis"])
    for canon, want in ((lv_mid, 3), (wall, 1)):
        world = pose.canonical_to_world(canon)
        ijk = np.round(np.linalg.solve(aff[:3, :3], world - aff[:3, 3])).astype(int)
        assert lab[tuple(ijk)] == want, (canon, world, ijk)
    # and the other way: every cap centre, in world mm, falls next to a voxel of its structure
    for cp in s.caps:
        ijk = np.linalg.solve(aff[:3, :3], np.array(cp["center"]) - aff[:3, 3])
        near = np.argwhere(lab == cp["region"])
        assert np.min(np.linalg.norm(near - ijk, axis=1)) < 1.5, cp["name"]


def test_spacing_option_keeps_the_world(tmp_path):
    a = generate_subject(3, size=40)
    b = generate_subject(3, size=40, spacing=3.0)
    assert np.isclose(b.affine[0, 0], 3.0) and np.isclose(b.affine[0, 3], -3.0 * 39 / 2)
    # the same anatomy: the LV centroid in world mm agrees within a voxel
    ca = [a.affine[:3, :3] @ np.argwhere(a.labels == 3).mean(0) + a.affine[:3, 3]]
    cb = [b.affine[:3, :3] @ np.argwhere(b.labels == 3).mean(0) + b.affine[:3, 3]]
    assert np.linalg.norm(ca[0] - cb[0]) < 3.0


def test_mr_is_float_and_positive(tmp_path):
    s = generate_subject(2, size=36, modality="mr")
    assert s.image.dtype == np.float32 and s.image.min() >= 0
    folder = s.save(tmp_path / "mr")
    img = nib.load(folder / "image.nii.gz")
    assert img.get_data_dtype() == np.float32
    np.testing.assert_array_equal(np.asanyarray(img.dataobj), s.image)
    blood = np.median(s.image[s.labels == 3])
    myo = np.median(s.image[s.labels == 1])
    assert blood > 2.0 * myo  # bright blood, dark myocardium
