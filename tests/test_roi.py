"""The coarse pass (heartkit.roi): the heart's region from probabilities, the cube the model reads, --roi."""

import numpy as np
import pytest
import torch

from heartkit.errors import InputError
from heartkit.frames import Cube, voxel_to_world
from heartkit.roi import heart_region, parse_roi, roi_cube
from heartkit.roi.locate import MIN_HEART_ML, check_box
from heartkit.roi.net import Localiser


def _blob(cube, centre_ijk, radius):
    idx = np.indices((cube.size,) * 3).reshape(3, -1).T
    d = np.linalg.norm(idx - np.asarray(centre_ijk), axis=1).reshape((cube.size,) * 3)
    return np.clip(radius + 0.5 - d, 0.0, 1.0)  # 1 inside, a one-voxel soft edge


def test_heart_region_centre_and_box_of_a_sphere():
    cube = Cube((10.0, -20.0, 30.0), 390.0, 24)  # 16.96 mm voxels, as the localiser's output over 400 mm
    p = _blob(cube, (9.3, 12.0, 14.6), 4.0)
    r = heart_region(p, cube)
    np.testing.assert_allclose(r.center, voxel_to_world([9.3, 12.0, 14.6], cube.affine)[0], atol=0.1 * cube.spacing)
    lo, hi = r.box
    assert np.all(lo < r.center) and np.all(hi > r.center)
    assert np.allclose(hi - lo, np.round(hi - lo, 6)) and (hi - lo).max() <= 10 * cube.spacing
    assert r.volume_ml == pytest.approx(4 / 3 * np.pi * 4.0**3 * cube.spacing**3 / 1000, rel=0.3)
    d = r.to_dict()
    assert len(d["box_mm"]) == 6 and d["peak_probability"] == pytest.approx(1.0)


def test_no_heart_is_a_clear_error():
    cube = Cube((0.0, 0.0, 0.0), 390.0, 24)
    for p in (np.zeros((24,) * 3), np.full((24,) * 3, 0.3), _blob(cube, (12, 12, 12), 0.6)):
        with pytest.raises(InputError, match=r"scan\.nii\.gz: no heart found .*--roi full"):
            heart_region(p, cube, name="scan.nii.gz")
    assert MIN_HEART_ML >= 50


def test_parse_roi_and_boxes():
    assert parse_roi("auto") == "auto" and parse_roi(" FULL ") == "full"
    box = parse_roi("10,20,30,-10,-20,-30")
    np.testing.assert_array_equal(box, [[-10, -20, -30], [10, 20, 30]])
    for bad, match in (("1,2,3", "six numbers"), ("a,b,c,d,e,f", "six numbers"), ("0,0,0,0,10,10", "zero size"),
                       ("nan,0,0,1,1,1", "six numbers")):
        with pytest.raises(InputError, match=f"--roi: .*{match}"):
            parse_roi(bad)
    A = np.diag([2.0, 2.0, 2.0, 1.0])
    check_box(np.array([[-5.0, -5, -5], [5, 5, 5]]), (20, 20, 20), A)  # overlaps the image: fine
    with pytest.raises(InputError, match="--roi: the box .* lies outside img"):
        check_box(np.array([[100.0, 0, 0], [120, 10, 10]]), (20, 20, 20), A, "img")
    c = roi_cube([1.0, 2.0, 3.0], 64)
    assert c.center == (1.0, 2.0, 3.0) and c.extent == 220.0 and c.size == 64


def test_output_cube_matches_two_by_two_pooling():
    """Each output voxel is the mean of 2^3 input voxels: its centre is their centre."""
    cube = Cube((5.0, 0.0, -3.0), 400.0, 48)
    out = Localiser.output_cube(cube)
    assert out.size == 24 and out.center == cube.center
    for k in (0, 7, 23):
        np.testing.assert_allclose(voxel_to_world([[k, k, k]], out.affine)[0],
                                   voxel_to_world([[2 * k + 0.5] * 3], cube.affine)[0], atol=1e-9)


def test_localiser_shapes_and_single_forward():
    from heartkit.nn.single import single_forward

    torch.manual_seed(0)
    m = Localiser().eval()
    x = torch.randn(1, 1, 48, 48, 48)
    with torch.no_grad():
        y = m(x)
        assert y.shape == (1, 1, 24, 24, 24)
        torch.testing.assert_close(single_forward(m, x), y, atol=1e-5, rtol=1e-5)


def test_wide_field_phantom(tmp_path):
    """--fov-mm: the field of view is the one asked for, centred on the body, the heart off-centre."""
    from heartkit.phantom import generate_subject

    wide = generate_subject(3, size=48, fov_mm=380, scanner=False)
    plain = generate_subject(3, size=48, scanner=False)
    ext = (np.array(wide.labels.shape) - 1) * np.linalg.norm(wide.affine[:3, :3], axis=0)
    np.testing.assert_allclose(ext, 380.0)
    centre = voxel_to_world([(np.array(wide.labels.shape) - 1) / 2.0], wide.affine)[0]
    heart = voxel_to_world(np.argwhere(wide.labels > 0).mean(0, keepdims=True), wide.affine)[0]
    off = heart - centre
    assert off[0] < -4 and off[1] > 0  # the heart sits left of (-x) and in front of (+y) the field's centre
    np.testing.assert_allclose(wide.params["scanner"]["field_center_mm"], centre, atol=1e-6)
    assert wide.caps == plain.caps  # the anatomy and its placement do not change
    again = generate_subject(3, size=48, fov_mm=380, scanner=False)
    np.testing.assert_array_equal(again.image, wide.image)
    small = generate_subject(3, size=48, fov_mm=240, scanner=False)
    assert small.params["scanner"]["field_center_mm"] == [0.0, 0.0, 0.0]
    for bad in (450, 50, "x"):
        with pytest.raises(InputError, match="fov_mm"):
            generate_subject(3, size=48, fov_mm=bad)


def test_coarse_volume_block_means_keep_positions():
    """Block means then trilinear: a linear ramp along any axis comes back exactly (no half-voxel shift)."""
    from heartkit.frames import world_to_voxel
    from heartkit.roi import coarse_cube, coarse_volume

    shape = (100, 90, 40)
    A = np.array([[0.0, -0.9, 0.0, 40.0], [0.8, 0.0, 0.0, -30.0], [0.0, 0.0, 2.5, 10.0], [0.0, 0.0, 0.0, 1.0]])
    cube = coarse_cube(shape, A, 16)  # 5.6 mm voxels: blocks of 7 x 6 x 2 voxels
    for ax in range(3):
        ramp = np.indices(shape)[ax].astype(np.float32)
        v = coarse_volume(ramp, A, cube, cval=np.nan)
        idx = np.argwhere(np.isfinite(v))
        assert len(idx) > 100
        expect = world_to_voxel(voxel_to_world(idx, cube.affine), A)[:, ax]
        np.testing.assert_allclose(v[tuple(idx.T)], expect, atol=1e-3)
    # block means: unit white noise shrinks to about 1 / sqrt(voxels per block) (trilinear sampling smooths a bit more)
    noise = np.random.default_rng(0).normal(size=shape).astype(np.float32)
    v = coarse_volume(noise, A, cube, cval=np.nan)
    block = np.prod(np.maximum(1, np.floor(cube.spacing / np.linalg.norm(A[:3, :3], axis=0))))
    assert block >= 50 and 0.3 / np.sqrt(block) < np.nanstd(v) < 1.1 / np.sqrt(block)


def test_localiser_cli_trains_and_writes_a_loadable_file(tmp_path, capsys):
    """``heartkit localiser`` end to end on a few phantoms (the shipped file used 240 and 1,500 steps)."""
    from heartkit.cli import main
    from heartkit.roi import load_localiser

    out = tmp_path / "loc.pt"
    assert main(["localiser", "--out", str(out), "--n", "10", "--max-steps", "3", "--seed", "910000"]) == 0
    text = capsys.readouterr().out
    assert "localiser: 3 steps" in text and "held out (1 phantoms)" in text
    m, meta = load_localiser(out)
    assert meta["trained"]["steps"] == 3 and meta["trained"]["n"] == 10 and meta["config"] == m.config()
    assert main(["localiser", "--out", str(out), "--n", "10", "--max-steps", "1"]) == 2  # exists: refused
    assert main(["localiser", "--out", str(tmp_path / "few.pt"), "--n", "3"]) == 2  # too few subjects
    assert not (tmp_path / "few.pt").exists()


def test_fused_localiser_gives_the_same_output():
    """load_localiser folds the BatchNorms into the convolutions: same logits to float rounding, fewer passes."""
    import torch

    from heartkit.roi.net import Localiser

    torch.manual_seed(0)
    m = Localiser(widths=(4, 4, 8, 8), size=16)
    for mod in m.modules():  # non-trivial running statistics, as after training
        if isinstance(mod, torch.nn.BatchNorm3d):
            mod.running_mean.uniform_(-0.5, 0.5)
            mod.running_var.uniform_(0.5, 2.0)
            mod.weight.data.uniform_(0.5, 1.5)
            mod.bias.data.uniform_(-0.2, 0.2)
    m.eval()
    x = torch.randn(2, 1, 16, 16, 16)
    with torch.no_grad():
        ref = m(x)
        fused = m.fuse()
        out = fused(x)
    assert not any(isinstance(mod, torch.nn.BatchNorm3d) for mod in fused.modules())
    assert float((out - ref).abs().max()) <= 1e-5 * float(ref.abs().max()) + 1e-6
    with pytest.raises(RuntimeError, match="eval"):
        Localiser(widths=(4, 4, 8, 8), size=16).fuse()
