"""Fine-tuning (``--init`` / ``train.init``): weights from a checkpoint, fresh optimiser; flat-layout real-like data; clear errors."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import torch
import yaml

import _training_helpers as T
from heartkit.errors import FileFormatError, InputError, MismatchError, MissingFileError
from heartkit.training import train


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    """A finished tiny run (2 steps on the ellipsoid cohort) to fine-tune from, and its setup."""
    root = tmp_path_factory.mktemp("init")
    tr, va, sp = T.tiny_setup(root, n_train=2, n_val=1)
    cfg = T.tiny_config(tr, va, sp, epochs=1)
    s = train(cfg, root / "src")
    return {"root": root, "tr": tr, "va": va, "sp": sp, "cfg": cfg, "summary": s}


@pytest.fixture(scope="module")
def flat(tmp_path_factory):
    """Two phantom cases in the flat layout ``<id>_image.nii.gz`` / ``<id>_label.nii.gz`` (p1 with raw MMWHS labels)."""
    from heartkit.io import write_nifti
    from heartkit.labels import MMWHS_RAW
    from heartkit.phantom import generate_subject

    d = tmp_path_factory.mktemp("flat")
    raw = {v: k for k, v in sorted(MMWHS_RAW.items(), reverse=True)}  # heartkit label -> a raw value
    for i, seed in enumerate((3, 4)):
        s = generate_subject(seed, size=32, modality="ct")
        write_nifti(d / f"p{i}_image.nii.gz", s.image, s.affine, dtype=np.int16)
        lab = s.labels if i == 0 else np.vectorize(lambda v: raw.get(int(v), 0))(s.labels).astype(np.int16)
        write_nifti(d / f"p{i}_label.nii.gz", lab, s.affine, dtype=np.uint8 if i == 0 else np.int16)
    return d


def test_flat_layout_cases_and_truth_from_labels(flat, tmp_path):
    from heartkit.data import CaseDataset
    from heartkit.io.layout import find_case_files
    from heartkit.data.surfaces import truth_from_labels
    from heartkit.phantom import generate_subject

    cases = find_case_files(flat)
    assert [c.name for c in cases] == ["p0", "p1"]
    assert all(c.label is not None and c.truth is None and c.subject is None for c in cases)
    assert cases[1].label.name == "p1_label.nii.gz"
    assert [c.name for c in find_case_files(flat / "p1_image.nii.gz")] == ["p1"]  # one flat image file works too
    ds = CaseDataset(flat, size=32, modality="ct", max_points=None)
    for i, seed in enumerate((3, 4)):
        rec = ds.record(i)
        want = generate_subject(seed, size=32, modality="ct").labels
        np.testing.assert_array_equal(rec["labels"], want)  # MMWHS raw values of p1 mapped back
        pts, nrm, reg = truth_from_labels(want, rec["affine"])
        np.testing.assert_allclose(rec["points"], pts)  # no truth.vtp: the surfaces come from the label map
        np.testing.assert_array_equal(rec["region"], reg)
        assert set(np.unique(reg)) == set(np.unique(want)) - {0}
    # a flat case without its label map is named by the file it lacks
    (tmp_path / "q_image.nii.gz").write_bytes((flat / "p0_image.nii.gz").read_bytes())
    with pytest.raises(MissingFileError, match=r"q_label\.nii\.gz: no label map"):
        CaseDataset(tmp_path, size=32)


def _capturing_model(store: dict):
    """A model_fn that records the weights the first forward pass sees (before any optimiser step)."""
    from heartkit.training.build import _default_model

    def fn(model_cfg, space, device):
        m = _default_model(model_cfg, space, device)

        def hook(mod, args):
            if "first" not in store:
                store["first"] = {k: v.detach().clone() for k, v in mod.state_dict().items()}

        m.register_forward_pre_hook(hook)
        return m

    return fn


@pytest.mark.parametrize("kind", ["best.pt", "model.pt"])
def test_init_loads_weights_fresh_optimizer(source, tmp_path, kind):
    from heartkit.nn import load_checkpoint, save_checkpoint
    from heartkit.space import DeformationSpace
    from heartkit.training.ddp import param_fingerprint

    src = source["root"] / "src"
    ckpt = src / "best.pt"
    if kind == "model.pt":  # the weights-only file of pretrained/
        ckpt = save_checkpoint(tmp_path / "model.pt", load_checkpoint(src / "best.pt", DeformationSpace.load(source["sp"]), device="cpu"))
    want = torch.load(ckpt, weights_only=True)["state_dict"]
    cfg = T.tiny_config(source["tr"], source["va"], source["sp"], epochs=1, max_steps=1)
    cfg["optim"]["lr"] = 2e-3
    store: dict = {}
    out = tmp_path / "ft"
    s = train(cfg, out, init=ckpt, model_fn=_capturing_model(store))
    # the first step starts from the checkpoint's weights, which are not what a fresh run would start from
    assert set(store["first"]) == set(want)
    assert all(torch.equal(store["first"][k], want[k]) for k in want)
    assert T.initial_fingerprint(cfg, source["sp"]) != param_fingerprint(load_checkpoint(ckpt, DeformationSpace.load(source["sp"]), device="cpu"))
    # the initial validation equals the source model's (its best.pt = its only epoch)
    src_final = source["summary"]["final"]
    assert s["init_val"]["val_loss"] == pytest.approx(src_final["val_loss"], rel=1e-6)
    assert s["init_val"]["val_dice_wh"] == pytest.approx(src_final["val_dice_wh"], rel=1e-6)
    # fresh optimiser, schedule and step count
    assert s["steps"] == 1 and s["epochs"] == 1
    rows = list(csv.DictReader(open(out / "log.csv")))
    assert [int(r["epoch"]) for r in rows] == [1] and float(rows[0]["lr"]) == pytest.approx(2e-3)
    opt = torch.load(out / "last.pt", weights_only=True)["training"]["optimizer"]
    assert {int(v["step"]) for v in opt["state"].values()} == {1}
    saved = yaml.safe_load((out / "config.yaml").read_text())
    assert saved["train"]["init"] == str(ckpt.resolve()) == s["init"]
    # resuming the fine-tune continues from its own last.pt, and the config keeps recording where it started
    s2 = train(dict(cfg, train=dict(cfg["train"], max_steps=2, epochs=2)), out, resume=True)
    assert s2["steps"] == 2
    assert yaml.safe_load((out / "config.yaml").read_text())["train"]["init"] == str(ckpt.resolve())


def _cli(argv):
    from test_training_run import _cli as run_cli

    return run_cli(argv)


def test_cli_finetune_on_flat_layout(source, flat, tmp_path, capsys):
    cfg = T.tiny_config(flat, None, source["sp"], epochs=4, monitor="train_loss")
    cfg["data"]["modality"] = "ct"
    cfg["augment"]["enabled"] = False
    cfg["model"]["dropout"] = 0.0
    cfg["optim"]["lr"] = 3e-3
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    ckpt = source["root"] / "src" / "last.pt"
    out = tmp_path / "ft"
    assert _cli(["--config", str(tmp_path / "c.yaml"), "--out", str(out), "--init", str(ckpt)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["steps"] == 8 and printed["init"] == str(ckpt.resolve())
    losses = [float(r["train_loss"]) for r in csv.DictReader(open(out / "log.csv"))]
    assert len(losses) == 4 and losses[-1] < losses[0], losses
    assert yaml.safe_load((out / "config.yaml").read_text())["train"]["init"] == str(ckpt.resolve())


def test_bad_init_is_refused_before_any_write(source, tmp_path, capsys):
    from heartkit.nn import HeartDeformNet, ModelConfig, save_checkpoint
    from heartkit.space import DeformationSpace
    from heartkit.training import resolve_config

    cfg = T.tiny_config(source["tr"], None, source["sp"], epochs=1, max_steps=1)
    out = tmp_path / "r"

    def refused(exc, pattern, ckpt):
        with pytest.raises(exc, match=pattern) as e:
            train(cfg, out, init=ckpt)
        assert "\n" not in str(e.value)
        assert not out.exists()
        return str(e.value)

    refused(MissingFileError, r"nope\.pt: no such checkpoint", tmp_path / "nope.pt")
    (tmp_path / "garbage.pt").write_bytes(b"\x00garbage" * 100)
    refused(FileFormatError, r"garbage\.pt: not a readable checkpoint", tmp_path / "garbage.pt")
    torch.save({"weights": torch.zeros(2)}, tmp_path / "other.pt")
    refused(FileFormatError, r"other\.pt: not a heartkit checkpoint", tmp_path / "other.pt")
    # a model of another deformation space
    other = tmp_path / "other_space.npz"
    T.tiny_space(other, counts=(10, 10, 20))
    mcfg = dict(resolve_config(cfg)["model"], handle_counts=[10, 10, 20])
    save_checkpoint(tmp_path / "space.pt", HeartDeformNet(ModelConfig.from_dict(mcfg), DeformationSpace.load(other), device="cpu"))
    refused(MismatchError, r"space\.pt: made for deformation space \w+, this run uses", tmp_path / "space.pt")
    # a model of another architecture in the run's space
    mcfg = dict(resolve_config(cfg)["model"], encoder_widths=[4, 8, 8, 16, 32])
    save_checkpoint(tmp_path / "arch.pt", HeartDeformNet(ModelConfig.from_dict(mcfg), DeformationSpace.load(source["sp"]), device="cpu"))
    msg = refused(MismatchError, r"arch\.pt: another architecture", tmp_path / "arch.pt")
    assert "encoder_widths ([4, 8, 8, 16, 32] there, [4, 8, 8, 16, 16] here)" in msg
    assert "encoder.levels.4." in msg and "parameter shapes differ" in msg
    # --init with --resume
    with pytest.raises(InputError, match="cannot be combined with resume"):
        train(cfg, out, resume=True, init=source["root"] / "src" / "last.pt")
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    rc = _cli(["--config", str(tmp_path / "c.yaml"), "--out", str(out), "--resume", "--init", str(source["root"] / "src" / "last.pt")])
    err = capsys.readouterr().err
    assert rc == 2 and "--init" in err and "cannot be combined with --resume" in err
    assert not out.exists()
    # the config key alone is checked the same way
    cfg2 = dict(cfg, train=dict(cfg["train"], init=str(tmp_path / "arch.pt")))
    with pytest.raises(MismatchError, match=r"arch\.pt: another architecture"):
        train(cfg2, out)
    assert not out.exists()
