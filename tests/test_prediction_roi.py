"""--roi in prediction: the whole image, a box, or a located heart; one region per series; roi.json and roi.png.

The localiser here is a stub that marks a sphere at a known world position, so the tests check the
plumbing exactly (which cube is read, where the meshes land) whatever a trained localiser would say;
the trained one is measured by ``make demo`` (``metrics["roi"]``) and ``tests/test_pretrained.py``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

import _prediction_helpers as H
from heartkit.errors import InputError
from heartkit.frames import Cube, world_to_voxel
from heartkit.roi.net import Localiser


class StubLocaliser(torch.nn.Module):
    """Marks a 40 mm-radius sphere around ``centre`` (world mm) on the localiser's output cube."""

    size = 48
    output_cube = staticmethod(Localiser.output_cube)

    def __init__(self, centre):
        super().__init__()
        self.centre = np.asarray(centre, float)
        self.cube = None

    def forward(self, x):
        out = self.output_cube(self.cube)
        idx = np.indices((out.size,) * 3).reshape(3, -1).T
        c = world_to_voxel(self.centre, out.affine)[0]
        inside = np.linalg.norm((idx - c) * out.spacing, axis=1) < 40.0
        return torch.from_numpy(np.where(inside, 10.0, -10.0).reshape((1, 1) + (out.size,) * 3).astype(np.float32))


def _predictor(fx, centre=None):
    from heartkit.prediction import Predictor

    p = Predictor.from_checkpoint(fx.ckpt, localiser=None)
    if centre is not None:
        p.localiser = StubLocaliser(centre)
    return p


def _wide(fx, shift=(5, -4, 3)):
    """The test case's image pasted off-centre (``shift`` voxels) into a 400 mm field (background -1000 HU)."""
    from heartkit.io.nifti import read_nifti

    img, A = read_nifti(fx.case / "image.nii.gz", ndim=3, dtype=np.float32)
    sp = np.linalg.norm(A[:3, :3], axis=0)
    n = np.ceil(400.0 / sp).astype(int)
    big = np.full(tuple(n), -1000.0, np.float32)
    off = (n - np.array(img.shape)) // 2 + np.asarray(shift)
    big[tuple(slice(o, o + s) for o, s in zip(off, img.shape))] = img
    B = A.copy()
    B[:3, 3] = A[:3, 3] - A[:3, :3] @ off
    return big, B, img, A


def test_full_and_box(fx):
    from heartkit.io.nifti import read_nifti

    p = _predictor(fx)
    img, A = read_nifti(fx.case / "image.nii.gz", ndim=3, dtype=np.float32)
    full = p.predict_array(img, A, "ct", roi="full")
    assert full.cube == Cube.for_image(img.shape, A, H.SIZE) and full.extra["roi"]["mode"] == "full"
    box = np.array([[-60.0, -50.0, -40.0], [40.0, 50.0, 80.0]])
    b = p.predict_array(img, A, "ct", roi=box)
    assert b.cube.center == (-10.0, 0.0, 20.0) and b.cube.extent == 120.0
    assert b.extra["roi"]["mode"] == "box" and b.extra["roi"]["box_mm"] == box.ravel().tolist()
    with pytest.raises(InputError, match="--roi: the box .* lies outside"):
        p.predict_array(img, A, "ct", roi=box + 1000.0)


def test_auto_without_a_localiser_reads_the_whole_image(fx, caplog):
    from heartkit.io.nifti import read_nifti

    p = _predictor(fx)
    img, A = read_nifti(fx.case / "image.nii.gz", ndim=3, dtype=np.float32)
    with caplog.at_level("WARNING", logger="heartkit"):
        r = p.predict_array(img, A, "ct")
    assert "no localiser" in caplog.text and r.extra["roi"]["mode"] == "full"


def test_auto_reads_a_cube_around_the_heart_of_a_wide_image(fx):
    """A 400 mm field: the model reads 220 mm around the located heart, and the meshes land on the heart."""
    big, B, img, A = _wide(fx)
    heart_world = np.asarray(Cube.for_image(img.shape, A, H.SIZE).center)  # the pasted image keeps its world mm
    p = _predictor(fx, heart_world)
    p.localiser.cube = Cube.for_image(big.shape, B, 48)
    r = p.predict_array(big, B, "ct")
    info = r.extra["roi"]
    assert info["mode"] == "auto" and "around the heart" in info["read"]
    np.testing.assert_allclose(info["heart"]["center_mm"], heart_world, atol=3.0)
    assert r.cube.extent == 220.0 and np.allclose(r.cube.center, info["heart"]["center_mm"])
    # the same meshes as reading the original image's own cube, up to the cube's scale and position
    ref = p.predict_array(img, A, "ct", roi="full")
    assert H.bbox_iou(r.mesh(-1, "S").points, ref.mesh(-1, "S").points) > 0.5


def test_auto_reads_a_cube_around_the_heart_of_a_narrow_image(fx):
    """A field narrower than any training field (< 190 mm) is not read whole either: 220 mm around the heart,
    background outside the image, so the heart keeps the scale the model was trained on."""
    from heartkit.io.nifti import read_nifti
    from heartkit.roi.locate import FULL_MIN_MM, ROI_EXTENT_MM

    img, A = read_nifti(fx.case / "image.nii.gz", ndim=3, dtype=np.float32)
    lo = np.array(img.shape) // 5
    narrow = img[tuple(slice(a, s - a) for a, s in zip(lo, img.shape))]
    B = A.copy()
    B[:3, 3] = A[:3, 3] + A[:3, :3] @ lo
    full = Cube.for_image(narrow.shape, B, H.SIZE)
    assert full.extent < FULL_MIN_MM
    heart_world = np.asarray(Cube.for_image(img.shape, A, H.SIZE).center)
    p = _predictor(fx, heart_world)
    p.localiser.cube = Cube.for_image(narrow.shape, B, 48)
    r = p.predict_array(narrow, B, "ct")
    info = r.extra["roi"]
    assert "around the heart" in info["read"] and "outside" in info["read"]
    assert r.cube.extent == ROI_EXTENT_MM and np.allclose(r.cube.center, info["heart"]["center_mm"])
    # an image inside the training range is still read whole
    whole = p.predict_array(img, A, "ct")
    assert whole.extra["roi"]["read"].startswith("whole image") and whole.cube == Cube.for_image(img.shape, A, H.SIZE)


def test_series_uses_one_region(fx):
    p = _predictor(fx)
    preds = p.predict_series(fx.series, roi=np.array([[-70.0, -70, -70], [70, 70, 70]]))
    assert len({pr.cube for pr in preds}) == 1
    assert all(pr.extra["roi"]["series"].startswith("one region") for pr in preds)


def test_cli_writes_roi_json_and_png(fx, tmp_path, capsys):
    out = tmp_path / "pred"
    rc, _, err = H.cli(["predict", fx.case / "image.nii.gz", "--checkpoint", fx.ckpt, "--out", out,
                        "--roi=-60,-50,-40,40,50,80"], capsys)  # '=': the box starts with a minus sign
    assert rc == 0, err
    info = json.loads((out / "roi.json").read_text())
    assert info["mode"] == "box" and (out / "roi.png").stat().st_size > 1000
    rc, _, err = H.cli(["predict", fx.case / "image.nii.gz", "--checkpoint", fx.ckpt, "--out", tmp_path / "p2",
                        "--roi", "0,0,0,0,1,1"], capsys)
    assert rc == 2 and "--roi" in err and "zero size" in err and not (tmp_path / "p2").exists()


def test_no_heart_in_a_uniform_image_is_an_error(fx, tmp_path, capsys):
    """A uniform volume: the (real, untrained-looking) localiser finds nothing, and nothing is written."""
    from heartkit.io import write_nifti
    from heartkit.roi.net import LOCALISER_FORMAT

    loc = Localiser()
    with torch.no_grad():
        loc.head.bias.fill_(-20.0)  # a localiser that sees no heart anywhere
    f = tmp_path / "loc.pt"
    torch.save({"format": LOCALISER_FORMAT, "config": loc.config(), "state_dict": loc.state_dict()}, f)
    img = tmp_path / "flat.nii.gz"
    write_nifti(img, np.zeros((40, 40, 40), np.float32), np.diag([4.0, 4.0, 4.0, 1.0]))
    rc, _, err = H.cli(["predict", img, "--checkpoint", fx.ckpt, "--out", tmp_path / "p", "--modality", "ct",
                        "--localiser", f], capsys)
    assert rc == 2 and "no heart found" in err and not (tmp_path / "p").exists()
