"""Same seed, same subject bit for bit; the committed cohort regenerates from its README command."""

from __future__ import annotations

import json
from pathlib import Path

import nibabel as nib
import numpy as np
import pytest

from heartkit.io import read_mesh
from heartkit.phantom import generate_subject, reference_subject

DATA = Path(__file__).resolve().parents[1] / "data_synthetic"


def test_same_seed_bit_identical():
    a = generate_subject(21, size=40, modality="mr", phase=0.3, crop=True)
    b = generate_subject(21, size=40, modality="mr", phase=0.3, crop=True)
    assert a.image.tobytes() == b.image.tobytes() and a.labels.tobytes() == b.labels.tobytes()
    assert np.array_equal(a.truth().points, b.truth().points)
    assert a.caps == b.caps and a.crop == b.crop and json.dumps(a.params) == json.dumps(b.params)
    c = generate_subject(22, size=40, modality="mr", phase=0.3, crop=True)
    assert c.labels.tobytes() != a.labels.tobytes()


def test_anatomy_independent_of_size_and_modality():
    ct = generate_subject(6, size=40, modality="ct", scanner=False)
    mr = generate_subject(6, size=56, modality="mr", scanner=False)
    assert ct.labels.shape == (40, 40, 40) and mr.labels.shape == (56, 56, 56)
    assert ct.caps == mr.caps and ct.params["anatomy"] == mr.params["anatomy"]
    for k in ct.volumes_ml:
        assert abs(ct.volumes_ml[k] - mr.volumes_ml[k]) / mr.volumes_ml[k] < 0.08, k


def test_reference_subject_is_canonical():
    r = reference_subject(size=40)
    assert r.seed is None and r.params["pose"]["rot_x"] == 0.0 and r.params["warp"]["amplitude"] == 0.0
    r2 = reference_subject(size=40)
    assert r.labels.tobytes() == r2.labels.tobytes()


def _committed_cases():
    if not (DATA / "ct" / "manifest.json").exists():
        return []
    man = json.loads((DATA / "ct" / "manifest.json").read_text())
    return [(DATA / "ct", man, man["subjects"][3])]


@pytest.mark.parametrize("cohort, man, entry", _committed_cases() or [pytest.param(None, None, None, marks=pytest.mark.skip("data_synthetic/ct not generated"))])
def test_regenerate_committed_subject(cohort, man, entry):
    """Labels must match exactly. The CT image must match exactly here; a different CPU may round a
    handful of voxels differently (float transcendental functions), so up to 0.05% of voxels may
    differ by 1 HU and nothing more."""
    s = generate_subject(entry["seed"], size=man["size"], modality=man["modality"], variant=man["variant"],
                         crop=man["crop"])
    folder = cohort / entry["folder"]
    lab = nib.load(folder / "label.nii.gz")
    img = nib.load(folder / "image.nii.gz")
    np.testing.assert_array_equal(np.asanyarray(lab.dataobj), s.labels)
    np.testing.assert_allclose(img.affine, s.affine)
    diff = np.abs(np.asanyarray(img.dataobj).astype(np.int32) - s.image.astype(np.int32))
    assert diff.max() <= 1 and np.mean(diff > 0) <= 5e-4
    truth = read_mesh(folder / "truth.vtp")
    np.testing.assert_allclose(np.asarray(truth.points), np.asarray(s.truth().points), atol=1e-2)
    meta = json.loads((folder / "subject.json").read_text())
    assert meta["caps"] == json.loads(json.dumps(s.caps))
