"""The first training stage (``train.seg_stage``): the encoder and 8-class head train alone on the UNet's loss,
the mesh blocks stay as initialised, and then everything trains jointly."""

from __future__ import annotations

import pytest
import torch

import _training_helpers as T
from heartkit.errors import InputError
from heartkit.nn import HeartDeformNet, ModelConfig
from heartkit.space import DeformationSpace
from heartkit.training import resolve_config, train
from heartkit.training.build import seed_everything


def _initial_state(cfg: dict, space_path) -> dict:
    """The weights the trainer starts from (same seed, same construction)."""
    r = resolve_config(cfg)
    seed_everything(int(r["train"]["seed"]))
    m = HeartDeformNet(ModelConfig.from_dict(r["model"]), DeformationSpace.load(space_path), device="cpu")
    return {k: v.detach().clone() for k, v in m.state_dict().items()}


def test_blocks_wait_for_the_second_stage(tmp_path):
    tr, va, sp = T.tiny_setup(tmp_path, n_train=3, n_val=1)
    cfg = T.tiny_config(tr, va, sp, epochs=2, max_steps=4, seg_stage=0.5, snapshot_steps=[2, 4])
    cfg["model"]["seg_classes"] = 8
    init = _initial_state(cfg, sp)
    train(cfg, tmp_path / "run")
    at2 = torch.load(tmp_path / "run" / "step_000002.pt", weights_only=True)["state_dict"]
    at4 = torch.load(tmp_path / "run" / "step_000004.pt", weights_only=True)["state_dict"]
    blocks = [k for k, v in init.items() if k.startswith("blocks.") and v.is_floating_point()]
    enc = [k for k, v in init.items() if k.startswith("encoder.") and v.is_floating_point() and v.dim() > 1]
    assert blocks and enc
    def moved(a, b) -> float:
        return float((a - b).abs().max())

    # the first 2 of 4 steps: no gradient reaches the blocks, so Adam skips them and they stay as initialised
    # (no arithmetic touches them: any change at all, even 1e-7, would mean a gradient got through)
    assert max(moved(at2[k], init[k]) for k in blocks) <= 1e-7
    # while the encoder takes real steps (Adam at lr 1e-3 moves a weight by about 1e-3 per step; 1e-5 is far
    # above float32 rounding of weights of order 0.1)
    assert max(moved(at2[k], init[k]) for k in enc) > 1e-5
    # the joint stage moves the blocks as well
    assert max(moved(at4[k], init[k]) for k in blocks) > 1e-5


@pytest.mark.parametrize("key, value", [("seg_stage", 0.5), ("mesh_every", 2)])
def test_head_only_steps_need_the_8_class_head(tmp_path, key, value):
    tr, va, sp = T.tiny_setup(tmp_path, n_train=1, n_val=0)
    cfg = T.tiny_config(tr, va, sp, max_steps=4, **{key: value})  # the tiny model's 1-class head
    with pytest.raises(InputError, match=rf"train.{key}: .*1-class .*seg_classes: 8"):
        resolve_config(cfg)


def test_seg_stage_refusals(tmp_path):
    tr, va, sp = T.tiny_setup(tmp_path, n_train=1, n_val=0)
    cfg = T.tiny_config(tr, va, sp, max_steps=4, seg_stage=1.0)
    cfg["model"]["seg_classes"] = 8
    with pytest.raises(InputError, match=r"train.seg_stage: expected a fraction .*\[0, 1\)"):
        resolve_config(cfg)
    cfg["train"].update(seg_stage=0.5, max_steps=None, max_minutes=None)
    with pytest.raises(InputError, match="needs a budget"):
        resolve_config(cfg)


def test_mesh_every_skips_the_blocks_between_mesh_steps(tmp_path):
    """``train.mesh_every: 2``: steps 1 and 3 run the blocks, steps 2 and 4 train the encoder and head alone."""
    tr, va, sp = T.tiny_setup(tmp_path, n_train=4, n_val=1)
    cfg = T.tiny_config(tr, va, sp, epochs=1, max_steps=4, mesh_every=2, snapshot_steps=[1, 2, 3, 4])
    cfg["model"]["seg_classes"] = 8
    init = _initial_state(cfg, sp)
    train(cfg, tmp_path / "run")
    snap = [init] + [torch.load(tmp_path / "run" / f"step_00000{i}.pt", weights_only=True)["state_dict"]
                     for i in (1, 2, 3, 4)]
    blocks = [k for k, v in init.items() if k.startswith("blocks.") and v.is_floating_point()]
    enc = [k for k, v in init.items() if k.startswith("encoder.") and v.is_floating_point() and v.dim() > 1]
    assert blocks and enc

    def moved(keys, i) -> float:
        return max(float((snap[i][k] - snap[i - 1][k]).abs().max()) for k in keys)

    # a head-only step gives the blocks no gradient, so Adam skips them: not even float rounding may change them
    # (1e-7); a mesh step moves them by about lr (1e-3 here), far above 1e-5
    assert moved(blocks, 1) > 1e-5 and moved(blocks, 3) > 1e-5
    assert moved(blocks, 2) <= 1e-7 and moved(blocks, 4) <= 1e-7
    # the encoder learns in every step
    assert min(moved(enc, i) for i in (1, 2, 3, 4)) > 1e-5


def test_mesh_every_refusals(tmp_path):
    tr, va, sp = T.tiny_setup(tmp_path, n_train=1, n_val=0)
    cfg = T.tiny_config(tr, va, sp, max_steps=4)
    cfg["model"]["seg_classes"] = 8
    for bad in (0, 1.5, True):
        cfg["train"]["mesh_every"] = bad
        with pytest.raises(InputError, match=r"train.mesh_every: expected a positive integer"):
            resolve_config(cfg)
