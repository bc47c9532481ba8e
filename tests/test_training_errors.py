"""Bad checkpoints and configs: clear errors naming the file, nothing half-written."""

from __future__ import annotations

import pytest
import torch

import _training_helpers as T
from heartkit.errors import FileFormatError, InputError, MismatchError, MissingFileError
from heartkit.training import load_config, read_checkpoint, resolve_config, train
from heartkit.training.checkpoint import load_training_checkpoint


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    root = tmp_path_factory.mktemp("err")
    tr, va, sp = T.tiny_setup(root, n_train=1, n_val=0)
    cfg = T.tiny_config(tr, None, sp, epochs=1, max_steps=1)
    train(cfg, root / "run")
    return cfg, root


def test_corrupt_and_truncated_checkpoints(finished, tmp_path):
    cfg, root = finished
    raw = (root / "run" / "last.pt").read_bytes()
    run = tmp_path / "run"
    run.mkdir()
    for f in ("config.yaml",):
        (run / f).write_bytes((root / "run" / f).read_bytes())
    (run / "last.pt").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(FileFormatError, match=r"run/last\.pt.*truncated or corrupt"):
        train(cfg, run, resume=True)
    (run / "last.pt").write_bytes(b"\x00garbage" * 100)
    with pytest.raises(FileFormatError, match=r"last\.pt"):
        read_checkpoint(run / "last.pt")
    # a pickle with arbitrary objects is refused by weights_only loading
    torch.save({"state_dict": {}, "evil": object()}, run / "obj.pt")
    with pytest.raises(FileFormatError, match=r"obj\.pt"):
        read_checkpoint(run / "obj.pt")
    # a model-only checkpoint cannot be resumed from
    torch.save({"state_dict": {"w": torch.zeros(1)}, "space_hash": "x"}, run / "model.pt")
    with pytest.raises(FileFormatError, match=r"model\.pt.*without training state"):
        load_training_checkpoint(run / "model.pt")
    with pytest.raises(MissingFileError, match="nope.pt"):
        read_checkpoint(run / "nope.pt")


def test_checkpoint_for_another_space(finished, tmp_path):
    cfg, root = finished
    other = tmp_path / "other_space.npz"
    T.tiny_space(other, counts=(10, 10, 20))
    cfg2 = dict(cfg, space=str(other), model=dict(cfg["model"], handle_counts=[10, 10, 20]))
    with pytest.raises(MismatchError, match=r"run/last\.pt: made for deformation space"):
        train(cfg2, root / "run", resume=True)
    from heartkit.nn import load_checkpoint
    from heartkit.space import DeformationSpace

    with pytest.raises(MismatchError):
        load_checkpoint(root / "run" / "best.pt", DeformationSpace.load(other), device="cpu")


def test_bad_configs(finished, tmp_path):
    cfg, root = finished
    with pytest.raises(InputError, match="unknown config key 'optim.learning_rate'"):
        resolve_config(dict(cfg, optim={"learning_rate": 1e-3}))
    with pytest.raises(InputError, match="model.input_size"):
        resolve_config(dict(cfg, model=dict(cfg["model"], input_size=64)))
    with pytest.raises(InputError, match="train.monitor"):
        resolve_config(dict(cfg, train=dict(cfg["train"], monitor="dice")))
    (tmp_path / "bad.yaml").write_text("train: [1, 2\n")
    with pytest.raises(FileFormatError, match="bad.yaml"):
        load_config(tmp_path / "bad.yaml")
    with pytest.raises(MissingFileError, match="nowhere"):
        train(dict(cfg, data=dict(cfg["data"], train=str(tmp_path / "nowhere"))), tmp_path / "r")
    assert not (tmp_path / "r").exists()  # nothing written
