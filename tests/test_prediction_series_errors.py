"""A bad 4D series is refused before anything is predicted or written, with a one-line error naming the file.

Phases on different voxel grids (shape or affine), a phase folder without its image, a one-phase
folder and a 4D NIfTI with one frame: through :func:`heartkit.prediction.series.check_series`, through
``Predictor.predict_series`` (no phase is predicted) and through ``heartkit predict`` (exit code 2,
``--out`` not created, no temporary folder beside it).
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import nibabel as nib
import numpy as np
import pytest

import _prediction_helpers as H
from heartkit.errors import FileFormatError, InputError, MismatchError, MissingFileError
from heartkit.prediction.predictor import Predictor
from heartkit.prediction.series import check_series

SERIES = Path(__file__).resolve().parents[1] / "data_synthetic" / "ct4d" / "case_000"


def _image(t):
    img = nib.load(str(SERIES / f"phase_{t:02d}" / "image.nii.gz"))
    return np.asarray(img.dataobj), np.asarray(img.affine, np.float64)


def _save(path, data, affine):
    path.parent.mkdir(parents=True, exist_ok=True)
    nib.save(nib.Nifti1Image(data, affine), str(path))
    return path


@pytest.fixture(scope="module")
def bad(tmp_path_factory):
    """Series by name -> (source, offending file, error class, words in the message)."""
    d = tmp_path_factory.mktemp("series_bad")
    a0, aff = _image(0)
    a1, _ = _image(1)
    good = d / "good"
    for t in (0, 1):
        shutil.copytree(SERIES / f"phase_{t:02d}", good / f"phase_{t:02d}")
    cases = {}
    s = d / "shape"
    _save(s / "phase_00" / "image.nii.gz", a0, aff)
    f = _save(s / "phase_01" / "image.nii.gz", a1[:, :, 2:-2].copy(), aff)
    cases["shape"] = (s, f, MismatchError, "shape (64, 64, 60) differs from")
    s = d / "affine"
    _save(s / "phase_00" / "image.nii.gz", a0, aff)
    moved = aff.copy()
    moved[:3, 3] += [1.5, 0.0, 0.0]
    _save(s / "phase_01" / "image.nii.gz", a1, aff)
    f = _save(s / "phase_02" / "image.nii.gz", a1, moved)
    cases["affine"] = (s, f, MismatchError, "affine differs from")
    s = d / "noimage"
    _save(s / "phase_00" / "image.nii.gz", a0, aff)
    (s / "phase_01").mkdir()
    cases["noimage"] = (s, s / "phase_01" / "image.nii.gz", MissingFileError, "no such file")
    s = d / "onephase"
    _save(s / "phase_00" / "image.nii.gz", a0, aff)
    cases["onephase"] = (s, s, InputError, "at least 2 phases")
    f = _save(d / "oneframe.nii.gz", a0[..., None], aff)
    cases["oneframe"] = (f, f, FileFormatError, "4D NIfTI with 1 frame")
    f = _save(d / "twoframes.nii.gz", np.stack([a0, a1], -1), aff)
    return {"good": good, "twoframes": f, **cases}


BAD = ["shape", "affine", "noimage", "onephase", "oneframe"]


class _NoNetwork:
    """Stands in for a Predictor: predict_series must fail before it predicts anything."""

    calls = 0

    def predict_file(self, *a, **k):
        type(self).calls += 1
        raise AssertionError("a phase was predicted")

    predict_array = predict_file


def test_good_series_pass(bad):
    info = check_series(bad["good"])
    assert info.kind == "folder" and info.n_phases == 2 and info.shape == (64, 64, 64)
    assert [f.parent.name for f in info.files] == ["phase_00", "phase_01"]
    info = check_series(bad["twoframes"])
    assert info.kind == "nifti4d" and info.n_phases == 2 and info.shape == (64, 64, 64)
    assert check_series(SERIES).n_phases == 10
    assert check_series(SERIES / "phase_00" / "image.nii.gz").kind == "nifti3d"  # a 3D file: one volume, as before


@pytest.mark.parametrize("key", BAD)
def test_bad_series_api(bad, key):
    source, culprit, exc, words = bad[key]
    with pytest.raises(exc, match=f"^{re.escape(str(culprit))}: .*{re.escape(words)}") as e:
        check_series(source)
    assert "\n" not in str(e.value)
    with pytest.raises(exc, match=f"^{re.escape(str(culprit))}: "):
        Predictor.predict_series(_NoNetwork(), source)
    assert _NoNetwork.calls == 0


@pytest.mark.parametrize("key", BAD)
def test_bad_series_cli_writes_nothing(fx, bad, key, tmp_path, capsys):
    source, culprit, _, words = bad[key]
    out = tmp_path / "out"
    rc, _, err = H.cli(["predict", source, "--checkpoint", fx.ckpt, "--out", out], capsys)
    assert rc == 2, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"heartkit predict: error: {culprit}: ") and words in last, err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")], "temporary output left"


def test_bad_series_among_good_inputs_writes_nothing(fx, bad, tmp_path, capsys):
    source, culprit, _, _ = bad["affine"]
    out = tmp_path / "out"
    rc, _, err = H.cli(["predict", fx.case / "image.nii.gz", bad["good"], source, "--checkpoint", fx.ckpt,
                        "--out", out], capsys)
    assert rc == 2 and str(culprit) in err.strip().splitlines()[-1], err
    assert not out.exists()
