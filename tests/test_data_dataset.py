"""CaseDataset: discovery, frames, ground truth, normalisation, caching, bad input."""

from __future__ import annotations

import gzip

import numpy as np
import pytest

import _data_helpers as H
from heartkit.data import CaseDataset, collate, normalize_intensity
from heartkit.io.layout import find_case_files
from heartkit.data.preprocess import CT_WINDOW
from heartkit.errors import FileFormatError, MismatchError, MissingFileError
from heartkit.frames import Cube, grid_to_world
from heartkit.io import read_mesh, write_nifti


@pytest.fixture(scope="module")
def cohort(tmp_path_factory):
    root = tmp_path_factory.mktemp("cohort")
    H.write_cohort(root / "ct", n=2, modality="ct")
    H.write_case(root / "mr" / "case_mr", modality="mr", truth=False)
    return root


def test_sample_shapes_frames_and_boundary(cohort):
    ds = CaseDataset(cohort / "ct", size=32)
    assert ds.names == ["case_000", "case_001"]
    s = ds[0]
    assert s["image"].shape == (1, 32, 32, 32) and s["image"].dtype.is_floating_point
    assert s["occupancy"].shape == (1, 32, 32, 32)
    assert s["labels"].shape == (32, 32, 32) and str(s["labels"].dtype) == "torch.uint8"
    m = len(s["gt_points"])
    assert s["gt_normals"].shape == (m, 3) and s["gt_region"].shape == (m,)
    assert set(s["gt_region"].tolist()) == {2, 3}
    assert s["modality"] == "ct" and s["case"] == "case_000"
    # occupancy is the labels' foreground, image in [-1, 1]
    assert np.array_equal(s["occupancy"][0].numpy() > 0, s["labels"].numpy() > 0)
    assert -1.0 <= float(s["image"].min()) and float(s["image"].max()) <= 1.0
    # the cube maps GT points back to world mm: exactly the truth.vtp points
    cube = Cube.from_dict(s["cube"])
    truth = read_mesh(cohort / "ct" / "case_000" / "truth.vtp")
    back = grid_to_world(s["gt_points"].numpy().astype(np.float64), cube)
    assert np.abs(back - np.asarray(truth.points)).max() < 1e-3  # float32 grid coordinates
    # ... and they lie on the resampled label boundary (cube voxels)
    d = H.boundary_distance_vox(s["gt_points"].numpy(), s["labels"].numpy())
    assert d.mean() < 0.5, d.mean()
    for lab in (2, 3):
        sel = s["gt_region"].numpy() == lab
        assert H.boundary_distance_vox(s["gt_points"].numpy()[sel], s["labels"].numpy(), lab).mean() < 0.5
    # normals point outward: a step along the normal leaves the structure
    g = s["gt_points"].numpy() + 1.5 * (2 / 31) * s["gt_normals"].numpy()
    ijk = np.clip(np.rint((g + 1) * 15.5).astype(int), 0, 31)
    assert (s["labels"].numpy()[ijk[:, 0], ijk[:, 1], ijk[:, 2]] == 0).mean() > 0.9


def test_truth_from_labels_mr_and_percentiles(cohort):
    ds = CaseDataset(cohort / "mr", size=32)
    s = ds[0]
    assert s["modality"] == "mr"  # from subject.json
    d = H.boundary_distance_vox(s["gt_points"].numpy(), s["labels"].numpy())
    assert d.mean() < 0.5, d.mean()  # surfaces made from the labels (marching cubes + smoothing)
    rec = ds.record(0)
    raw = np.asarray(__import__("nibabel").load(str(cohort / "mr" / "case_mr" / "image.nii.gz")).dataobj, np.float32)
    lo, hi = np.percentile(raw, [20, 99])
    n = rec["image"]
    assert np.allclose(n[raw <= lo], -1.0) and np.allclose(n[raw >= hi], 1.0)
    mid = (raw > lo) & (raw < hi)
    assert np.allclose(n[mid], 2 * (raw[mid] - lo) / (hi - lo) - 1, atol=1e-5)


def test_ct_window():
    hu = np.array([-2000, -750, -375, 0, 375, 750, 3000], np.float32).reshape(1, 1, 7)
    out = normalize_intensity(hu, "ct")
    assert np.allclose(out.ravel(), [-1, -1, -0.5, 0, 0.5, 1, 1])
    assert CT_WINDOW == (-750.0, 750.0)
    with pytest.raises(ValueError, match="modality"):
        normalize_intensity(hu, "pet")
    from heartkit.data import cube_for_box

    c = cube_for_box([0, 0, 0], [10, 20, 30], 16)
    assert c.center == (5.0, 10.0, 15.0) and c.extent == 30.0 and c.size == 16


def test_discovery_layouts(tmp_path):
    # a 4D series: one subject folder holding phase folders, each a case
    for p in range(2):
        H.write_case(tmp_path / "series" / "subj" / f"phase_{p:02d}", seed=p)
    names = [c.name for c in find_case_files(tmp_path / "series")]
    assert names == ["subj/phase_00", "subj/phase_01"]
    # a flat folder of <id>_image / <id>_label pairs (MMWHS-like)
    src = H.write_case(tmp_path / "tmp_case", truth=False)
    flat = tmp_path / "flat"
    flat.mkdir()
    for cid in ("ct_1001", "ct_1002"):
        (flat / f"{cid}_image.nii.gz").write_bytes((src / "image.nii.gz").read_bytes())
        (flat / f"{cid}_label.nii.gz").write_bytes((src / "label.nii.gz").read_bytes())
    ds = CaseDataset(flat, size=16, image_name="*_image.nii.gz", label_name="*_label.nii.gz", modality="ct")
    assert ds.names == ["ct_1001", "ct_1002"]
    assert ds.cases[1].label.name == "ct_1002_label.nii.gz"
    b = collate([ds[0], ds[1]])
    assert b["image"].shape == (2, 1, 16, 16, 16) and len(b["gt_points"]) == 2 and b["case"] == ["ct_1001", "ct_1002"]
    # a case folder itself, or a list of them
    assert len(CaseDataset([src, tmp_path / "series" / "subj" / "phase_00"], size=16)) == 2


def test_disk_cache(tmp_path, monkeypatch):
    H.write_case(tmp_path / "c" / "a")
    ds = CaseDataset(tmp_path / "c", size=16, cache_dir=tmp_path / "cache", max_points=200)
    s0 = ds[0]
    files = list((tmp_path / "cache").glob("*.npz"))
    assert len(files) == 1 and len(s0["gt_points"]) == 200
    monkeypatch.setattr(CaseDataset, "_read_case", lambda self, c: (_ for _ in ()).throw(AssertionError("not cached")))
    s1 = CaseDataset(tmp_path / "c", size=16, cache_dir=tmp_path / "cache", max_points=200)[0]
    assert np.array_equal(s0["image"].numpy(), s1["image"].numpy())
    assert np.array_equal(s0["gt_points"].numpy(), s1["gt_points"].numpy())


@pytest.mark.filterwarnings("ignore:The VTK reader")
def test_bad_input_names_the_file(tmp_path):
    A = H.case_affine()
    c = H.write_case(tmp_path / "bad4d" / "a", truth=False)
    write_nifti(c / "image.nii.gz", np.zeros((8, 8, 8, 3), np.int16), A)
    with pytest.raises(FileFormatError, match=r"bad4d/a/image\.nii\.gz.*4D"):
        CaseDataset(tmp_path / "bad4d", size=16).record(0)

    c = H.write_case(tmp_path / "nan" / "a", modality="mr", truth=False)
    img = np.ones(H.SHAPE, np.float32)
    img[3, 3, 3] = np.nan
    write_nifti(c / "image.nii.gz", img, A, dtype=np.float32)
    with pytest.raises(FileFormatError, match=r"nan/a/image\.nii\.gz.*NaN"):
        CaseDataset(tmp_path / "nan", size=16)[0]

    c = H.write_case(tmp_path / "trunc" / "a", truth=False)
    raw = (c / "image.nii.gz").read_bytes()
    (c / "image.nii.gz").write_bytes(raw[: len(raw) // 3])
    with pytest.raises(FileFormatError, match=r"trunc/a/image\.nii\.gz"):
        CaseDataset(tmp_path / "trunc", size=16)[0]

    c = H.write_case(tmp_path / "shape" / "a", truth=False)
    write_nifti(c / "label.nii.gz", np.zeros((5, 5, 5), np.uint8), A)
    with pytest.raises(MismatchError, match=r"shape/a/label\.nii\.gz"):
        CaseDataset(tmp_path / "shape", size=16)[0]

    c = H.write_case(tmp_path / "nolabel" / "a", truth=False)
    (c / "label.nii.gz").unlink()
    with pytest.raises(MissingFileError, match="label.nii.gz"):
        CaseDataset(tmp_path / "nolabel", size=16)

    (tmp_path / "empty").mkdir()
    with pytest.raises(MissingFileError, match="no case found"):
        CaseDataset(tmp_path / "empty", size=16)

    c = H.write_case(tmp_path / "badvtp" / "a")
    (c / "truth.vtp").write_bytes(gzip.compress(b"not a mesh"))
    with pytest.raises(FileFormatError, match=r"badvtp/a/truth\.vtp"):
        CaseDataset(tmp_path / "badvtp", size=16)[0]
