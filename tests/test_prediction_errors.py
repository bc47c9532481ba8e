"""Bad input to prediction: a clear heartkit error naming the file, and no output left behind.

Each case is tried through the Python API (the exception type and its message) and through
``heartkit predict`` (exit code 2, a one-line ``heartkit predict: error: <file>: ...`` message, no
traceback, ``--out`` not created, no temporary folder left beside it).
"""

from __future__ import annotations

import nibabel as nib
import numpy as np
import pytest
import torch

import _prediction_helpers as H
from heartkit.errors import FileFormatError, InputError, MismatchError, MissingFileError


class NotATensor:
    """A pickled object: ``torch.load(weights_only=True)`` must refuse a checkpoint holding one."""


@pytest.fixture(scope="module")
def predictor(fx):
    from heartkit.prediction import Predictor

    return Predictor.from_checkpoint(fx.ckpt)


@pytest.fixture(scope="module")
def bad(fx, tmp_path_factory):
    """Bad files, by name: images (``*_img``) and checkpoints (``*_ckpt``), plus another space."""
    d = tmp_path_factory.mktemp("bad")
    rng = np.random.default_rng(0)
    f = {}
    f["flat_img"] = d / "flat.nii.gz"
    nib.save(nib.Nifti1Image(np.zeros((24, 24), np.float32), np.eye(4)), str(f["flat_img"]))
    a = np.full((24, 24, 24), -800.0, np.float32)
    a[3, 4, 5] = np.nan
    f["nan_img"] = d / "nan.nii.gz"
    nib.save(nib.Nifti1Image(a, np.eye(4)), str(f["nan_img"]))
    a[3, 4, 5] = np.inf
    f["inf_img"] = d / "inf.nii"
    nib.save(nib.Nifti1Image(a, np.eye(4)), str(f["inf_img"]))
    raw = (fx.case / "image.nii.gz").read_bytes()
    f["truncated_img"] = d / "truncated.nii.gz"
    f["truncated_img"].write_bytes(raw[: len(raw) // 2])
    f["garbage_img"] = d / "garbage.nii.gz"
    f["garbage_img"].write_bytes(rng.bytes(4000))
    f["missing_img"] = d / "missing.nii.gz"

    ck = fx.ckpt.read_bytes()
    f["truncated_ckpt"] = d / "truncated.pt"
    f["truncated_ckpt"].write_bytes(ck[: len(ck) // 2])
    f["garbage_ckpt"] = d / "garbage.pt"
    f["garbage_ckpt"].write_bytes(rng.bytes(4000))
    payload = torch.load(fx.ckpt, weights_only=True)
    f["pickle_ckpt"] = d / "pickle.pt"
    torch.save({**payload, "extra": NotATensor()}, f["pickle_ckpt"])
    f["notheartkit_ckpt"] = d / "notheartkit.pt"
    torch.save({"weights": torch.zeros(3)}, f["notheartkit_ckpt"])
    sd = dict(payload["state_dict"])
    sd.pop(sorted(sd)[0])
    (d / "misfit").mkdir()
    f["misfit_ckpt"] = d / "misfit" / "best.pt"  # its space is beside it: the state_dict is what is wrong
    (d / "misfit" / "space.npz").write_bytes(fx.space_path.read_bytes())
    torch.save({**payload, "state_dict": sd}, f["misfit_ckpt"])
    f["missing_ckpt"] = d / "missing.pt"
    lonely = d / "lonely"
    lonely.mkdir()
    f["nospace_ckpt"] = lonely / "best.pt"  # a good checkpoint whose space is nowhere to be found
    f["nospace_ckpt"].write_bytes(ck)

    from heartkit.space import build_space

    other = build_space(fx.template, counts=(12, 30), tet_vertices=1000, resolution=32, union_vertices=800)
    f["other_space"] = d / "other_space.npz"
    other.save(f["other_space"])
    return f


IMAGE_CASES = [  # (file key, exception, words the message must hold)
    ("flat_img", FileFormatError, "D image, got 2D with shape (24, 24)"),
    ("nan_img", FileFormatError, "NaN or infinite"),
    ("inf_img", FileFormatError, "NaN or infinite"),
    ("truncated_img", FileFormatError, "not a readable NIfTI"),
    ("garbage_img", FileFormatError, "not a readable NIfTI"),
    ("missing_img", MissingFileError, "no such file"),
]
CKPT_CASES = [
    ("truncated_ckpt", FileFormatError, "truncated or corrupt"),
    ("garbage_ckpt", FileFormatError, "weights_only=True refused it"),
    ("pickle_ckpt", FileFormatError, "NotATensor"),
    ("notheartkit_ckpt", FileFormatError, "not a heartkit checkpoint"),
    ("misfit_ckpt", FileFormatError, "state_dict does not fit"),
    ("missing_ckpt", MissingFileError, "no such checkpoint"),
    ("nospace_ckpt", MissingFileError, "pass --space"),
]


@pytest.mark.parametrize("key,exc,words", IMAGE_CASES)
def test_bad_image_api(predictor, bad, key, exc, words):
    for fn in (predictor.predict_file, predictor.predict_series):  # the 3D and the 4D entry points
        with pytest.raises(exc) as e:
            fn(bad[key])
        msg = str(e.value)
        assert msg.startswith(str(bad[key])) and words in msg and "\n" not in msg, msg


@pytest.mark.parametrize("key,exc,words", CKPT_CASES)
def test_bad_checkpoint_api(bad, key, exc, words):
    from heartkit.prediction import Predictor

    with pytest.raises(exc) as e:
        Predictor.from_checkpoint(bad[key])
    msg = str(e.value)
    assert msg.startswith(str(bad[key])) and words in msg and "\n" not in msg, msg


def test_checkpoint_for_another_space(fx, bad):
    from heartkit.prediction import Predictor
    from heartkit.space import DeformationSpace

    for space in (bad["other_space"], DeformationSpace.load(bad["other_space"])):
        with pytest.raises(MismatchError, match=f"^{fx.ckpt}: trained with deformation space {fx.space.hash()}"):
            Predictor.from_checkpoint(fx.ckpt, space=space)


def test_bad_arrays_api(predictor):
    with pytest.raises(InputError, match="^slice: expected a 3D image, got 2D"):
        predictor.predict_array(np.zeros((32, 32), np.float32), np.eye(4), name="slice")
    a = np.zeros((24, 24, 24), np.float32)
    a[0, 0, 0] = np.nan
    with pytest.raises(InputError, match="^vol: 1 voxels are NaN or infinite"):
        predictor.predict_array(a, np.eye(4), modality="ct", name="vol")


def _cli_fails(argv, out, capsys, names):
    rc, _, err = H.cli([*argv, "--out", out], capsys)
    assert rc == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert lines[-1].startswith("heartkit predict: error: ") and str(names) in lines[-1], err
    assert not any(ln.startswith(("ERROR", "CRITICAL")) for ln in lines[:-1]), err
    assert not out.exists()
    assert not [p for p in out.parent.iterdir() if p.name.startswith(f".{out.name}")], "temporary output left"
    return lines[-1]


@pytest.mark.parametrize("key", [k for k, _, _ in IMAGE_CASES])
def test_bad_image_cli(fx, bad, key, tmp_path, capsys):
    _cli_fails(["predict", bad[key], "--checkpoint", fx.ckpt], tmp_path / "out", capsys, bad[key])


def test_one_bad_input_among_good_ones_writes_nothing(fx, bad, tmp_path, capsys):
    """All inputs are predicted before anything is written: a bad second input leaves no partial --out."""
    _cli_fails(["predict", fx.case / "image.nii.gz", fx.series, bad["nan_img"], "--checkpoint", fx.ckpt],
               tmp_path / "out", capsys, bad["nan_img"])


@pytest.mark.parametrize("key", [k for k, _, _ in CKPT_CASES])
def test_bad_checkpoint_cli(fx, bad, key, tmp_path, capsys):
    _cli_fails(["predict", fx.case / "image.nii.gz", "--checkpoint", bad[key]], tmp_path / "out", capsys, bad[key])


def test_other_space_cli(fx, bad, tmp_path, capsys):
    line = _cli_fails(["predict", fx.case / "image.nii.gz", "--checkpoint", fx.ckpt, "--space", bad["other_space"]],
                      tmp_path / "out", capsys, fx.ckpt)
    assert "trained with deformation space" in line
    _cli_fails(["predict", fx.case / "image.nii.gz", "--checkpoint", fx.ckpt, "--space", tmp_path / "nope.npz"],
               tmp_path / "out", capsys, tmp_path / "nope.npz")

