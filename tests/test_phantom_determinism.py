"""Same seed, same subject bit for bit; the committed cohort regenerates from its README command."""

from __future__ import annotations

import json
import math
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


#: relative tolerance for floats regenerated from the same seed: the generator is float64 throughout, and
#: another CPU kernel (FMA or not, vector width, libm) moves a value by a few ulps (2.2e-16 each), amplified at
#: most by the solves inside the generator (volume-matching scale, marching cubes): 1e-9 leaves a million-fold
#: margin yet catches any real change to the anatomy, which moves values at 1e-3 or more.
FLOAT_RTOL = 1e-9


def assert_json_close(got, want, path="subject.json"):
    """``got`` equals ``want`` exactly in keys, types, strings, ints and bools; floats to ``FLOAT_RTOL``."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and sorted(got) == sorted(want), f"{path}: keys {sorted(got)} != {sorted(want)}"
        for k in want:
            assert_json_close(got[k], want[k], f"{path}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), f"{path}: length {len(got)} != {len(want)}"
        for i, (g, w) in enumerate(zip(got, want)):
            assert_json_close(g, w, f"{path}[{i}]")
    elif isinstance(want, float) or isinstance(got, float):
        # abs_tol 1e-12: a value that is 0 in one run may be a rounding residue (1e-17) in another
        assert isinstance(got, (int, float)) and not isinstance(got, bool), f"{path}: {got!r} is not a number"
        assert math.isclose(got, want, rel_tol=FLOAT_RTOL, abs_tol=1e-12), f"{path}: {got!r} != {want!r}"
    else:
        assert type(got) is type(want) and got == want, f"{path}: {got!r} != {want!r}"


def test_assert_json_close_tells_rounding_from_change():
    a = {"caps": [{"normal": [-0.5905606891862079, 0.0, 1]}], "name": "lv"}
    assert_json_close({"caps": [{"normal": [-0.590560689186208, 1e-17, 1]}], "name": "lv"}, a)  # last-bit rounding
    for bad in ({"caps": [{"normal": [-0.5906, 0.0, 1]}], "name": "lv"},      # a real change
                {"caps": [{"normal": [-0.5905606891862079, 0.0, 2]}], "name": "lv"},   # an integer
                {"caps": [{"normal": [-0.5905606891862079, 0.0]}], "name": "lv"},      # a length
                {"caps": [{"normal": [-0.5905606891862079, 0.0, 1]}], "name": "rv"}):  # a string
        with pytest.raises(AssertionError):
            assert_json_close(bad, a)


@pytest.mark.parametrize("cohort, man, entry", _committed_cases() or [pytest.param(None, None, None, marks=pytest.mark.skip("data_synthetic/ct not generated"))])
def test_regenerate_committed_subject(cohort, man, entry):
    """A committed subject regenerates from its seed.

    Labels are integers and must match exactly. The CT image is stored as int16 but computed in float64
    (noise, blur, bias field) and rounded: a value that lands within rounding of .5 HU can round the other
    way on another CPU, so up to 0.05% of voxels may differ by 1 HU and nothing more. Floats: ``subject.json``
    to a relative ``FLOAT_RTOL``; ``truth.vtp`` is written as float32, so to one float32 ulp of the
    largest coordinate (a float64 value next to a float32 rounding boundary may round to its neighbour).
    """
    s = generate_subject(entry["seed"], size=man["size"], modality=man["modality"], variant=man["variant"],
                         crop=man["crop"])
    folder = cohort / entry["folder"]
    lab = nib.load(folder / "label.nii.gz")
    img = nib.load(folder / "image.nii.gz")
    np.testing.assert_array_equal(np.asanyarray(lab.dataobj), s.labels)
    # the NIfTI header stores the affine as float32: one float32 ulp (relative 1.2e-7)
    np.testing.assert_allclose(img.affine, s.affine, rtol=float(np.finfo(np.float32).eps), atol=1e-12)
    diff = np.abs(np.asanyarray(img.dataobj).astype(np.int32) - s.image.astype(np.int32))
    assert diff.max() <= 1 and np.mean(diff > 0) <= 5e-4
    truth = read_mesh(folder / "truth.vtp")
    new = s.truth()
    np.testing.assert_array_equal(np.asarray(truth["RegionId"]), np.asarray(new["RegionId"]))
    np.testing.assert_array_equal(np.asarray(truth.faces), np.asarray(new.faces))
    pts, ref = np.asarray(truth.points), np.asarray(new.points, dtype=np.float64)
    ulp = float(np.spacing(np.float32(np.abs(ref).max())))
    np.testing.assert_allclose(pts, ref, rtol=0, atol=ulp)
    meta = json.loads((folder / "subject.json").read_text())
    assert_json_close(json.loads(json.dumps(s.meta())), meta)
