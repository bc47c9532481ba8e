"""A short training run: files in the run folder, a falling loss, LR schedule, early stopping, CLI."""

from __future__ import annotations

import csv
import json

import pytest
import torch
import yaml

import _training_helpers as T
from heartkit.errors import OutputExistsError
from heartkit.training import resolve_config, train


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    return T.tiny_setup(tmp_path_factory.mktemp("run"), n_train=2, n_val=1)


def test_run_folder_and_falling_loss(setup, tmp_path):
    tr, va, sp = setup
    cfg = T.tiny_config(tr, va, sp, epochs=4)
    cfg["augment"]["enabled"] = False
    cfg["model"]["dropout"] = 0.0
    cfg["optim"]["lr"] = 3e-3
    s = train(cfg, tmp_path / "r")
    run = tmp_path / "r"
    for f in ("config.yaml", "log.csv", "loss_curve.png", "last.pt", "best.pt", "summary.json"):
        assert (run / f).is_file(), f
    assert not [p for p in run.iterdir() if p.name.startswith(".")]  # no temporary files left
    assert (run / "loss_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.DictReader(open(run / "log.csv")))
    assert [int(r["epoch"]) for r in rows] == [1, 2, 3, 4]
    for col in ("lr", "train_loss", "val_loss", "val_dice_wh", "step_seconds"):
        assert col in rows[0], col
    losses = [float(r["train_loss"]) for r in rows]
    assert losses[-1] < losses[0], losses  # the same two cases, no augmentation: the loss falls
    assert float(rows[-1]["val_dice_wh"]) > 0.3, rows[-1]  # S starts as the template, on the heart
    # the saved config is complete and resolves to itself
    saved = yaml.safe_load((run / "config.yaml").read_text())
    assert saved == resolve_config(saved)
    assert saved["model"]["input_size"] == 32 and "fourier_sigma" in saved["model"]
    assert json.loads((run / "summary.json").read_text())["steps"] == s["steps"] == 8
    # the checkpoint is a model checkpoint for heartkit.nn too
    from heartkit.nn import load_checkpoint
    from heartkit.space import DeformationSpace

    m = load_checkpoint(run / "last.pt", DeformationSpace.load(sp), device="cpu")
    sd = torch.load(run / "last.pt", weights_only=True)["state_dict"]
    assert all(torch.equal(v, sd[k]) for k, v in m.state_dict().items())
    with pytest.raises(OutputExistsError, match="--resume"):
        train(cfg, run)


def test_lr_halves_on_plateau_and_early_stopping(setup, tmp_path):
    tr, va, sp = setup
    cfg = T.tiny_config(tr, None, sp, epochs=6, early_stopping=2, monitor="train_loss")
    cfg["scheduler"] = {"patience": 0, "threshold": 10.0, "factor": 0.5}  # no epoch ever counts as better
    s = train(cfg, tmp_path / "r")
    rows = list(csv.DictReader(open(tmp_path / "r" / "log.csv")))
    # torch counts even the first epoch as bad here (inf * (1 - 10) is -inf): halved after every epoch
    assert [float(r["lr"]) for r in rows] == pytest.approx([1e-3, 5e-4, 2.5e-4])
    assert s["stopped_early"] and s["epochs"] == 3 and s["best_epoch"] == 1


def _cli(argv):
    """``heartkit train ARGV`` through the train subcommand's own parser (as heartkit.cli.main runs it)."""
    import argparse

    from heartkit.errors import HeartkitError
    from heartkit.training import cli

    p = argparse.ArgumentParser(prog="heartkit train")
    cli.configure(p)
    try:
        return cli.run(p.parse_args(argv))
    except HeartkitError as e:
        print(f"heartkit train: error: {e}", file=__import__("sys").stderr)
        return 2


def test_cli_train(setup, tmp_path, capsys):
    tr, va, sp = setup
    cfg = T.tiny_config(tr, va, sp, epochs=1)
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    rc = _cli(["--config", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "r"), "--set", "train.max_steps=1",
               "--set", "data.max_points=200"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["steps"] == 1
    saved = yaml.safe_load((tmp_path / "r" / "config.yaml").read_text())
    assert saved["data"]["max_points"] == 200 and saved["train"]["max_steps"] == 1
    # resuming with more epochs and steps extends the finished run (epoch 1 was cut at step 1 of 2)
    assert _cli(["--config", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "r"), "--resume", "--set", "train.epochs=2",
                 "--set", "train.max_steps=2", "--set", "data.max_points=200"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["steps"] == 2 and out["epochs"] == 2
    rc = _cli(["--out", str(tmp_path / "r2"), "--set", "train.epoch=1"])
    assert rc == 2 and "unknown config key 'train.epoch'" in capsys.readouterr().err
    assert _cli(["--print-default"]) == 0
    printed = yaml.safe_load(capsys.readouterr().out)
    from heartkit.training import default_config

    assert printed == default_config() and printed["optim"]["lr"] == 1e-3


def test_best_checkpoint_follows_val_dice(setup, tmp_path):
    """monitor: val_dice keeps the epoch with the highest whole-heart validation Dice in best.pt."""
    tr, va, sp = setup
    cfg = T.tiny_config(tr, va, sp, epochs=3, monitor="val_dice")
    cfg["optim"]["lr"] = 3e-3
    s = train(cfg, tmp_path / "r")
    rows = list(csv.DictReader(open(tmp_path / "r" / "log.csv")))
    dice = [float(r["val_dice_wh"]) for r in rows]
    assert s["best_value"] == pytest.approx(max(dice))
    assert s["best_epoch"] == 1 + dice.index(max(dice))


def test_val_every_validates_every_nth_epoch_and_the_last(setup, tmp_path):
    """val_every 2 over 5 epochs validates after epochs 2, 4 and 5; best.pt is chosen among those only."""
    tr, va, sp = setup
    cfg = T.tiny_config(tr, va, sp, epochs=5, monitor="val_dice")
    cfg["train"]["val_every"] = 2
    s = train(cfg, tmp_path / "r")
    rows = list(csv.DictReader(open(tmp_path / "r" / "log.csv")))
    validated = [int(r["epoch"]) for r in rows if r["val_dice_wh"] != ""]
    assert validated == [2, 4, 5] and len(rows) == 5
    dice = {int(r["epoch"]): float(r["val_dice_wh"]) for r in rows if r["val_dice_wh"] != ""}
    assert s["best_epoch"] in dice and s["best_value"] == pytest.approx(max(dice.values()))
    with pytest.raises(Exception, match="val_every"):
        resolve_config({**cfg, "train": {**cfg["train"], "val_every": 0}})
