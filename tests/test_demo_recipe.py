"""The demo's training recipe: the plan's values reach the training config, and the CLI refuses bad ones."""

from __future__ import annotations

from pathlib import Path

import pytest

import _prediction_helpers as H


def test_the_plan_s_segmentation_weight_reaches_the_loss():
    from heartkit.demo.plan import DemoPlan
    from heartkit.demo.stages import training_config

    plan = DemoPlan.default()
    assert plan.seg_weight == 1000.0  # chosen on validation (docs/method.md §8.4); pretrained/ used 100
    cfg = training_config(plan, {"train_ct": Path("a")}, Path("space.npz"), 15.0)
    assert cfg["loss"]["seg_weight"] == 1000.0
    plan.seg_weight = 100.0
    assert training_config(plan, {"train_ct": Path("a")}, Path("space.npz"), 15.0)["loss"]["seg_weight"] == 100.0


def test_the_plan_s_mesh_steps_reach_the_trainer():
    from heartkit.demo.plan import DemoPlan
    from heartkit.demo.stages import training_config
    from heartkit.training import resolve_config

    plan = DemoPlan.default()
    assert plan.mesh_every == 2  # chosen on validation (docs/method.md §8.4); pretrained/ used 1
    cfg = training_config(plan, {"train_ct": Path("a")}, Path("space.npz"), 15.0)
    assert resolve_config(cfg)["train"]["mesh_every"] == 2  # the demo's 8-class head allows it
    plan.mesh_every = 1
    assert training_config(plan, {"train_ct": Path("a")}, Path("space.npz"), 15.0)["train"]["mesh_every"] == 1


@pytest.mark.parametrize("flag, value", [("--seg-weight", "0"), ("--seg-weight", "-5"), ("--train-minutes", "0"),
                                         ("--mesh-every", "0")])
def test_demo_refuses_a_non_positive_recipe_value(tmp_path, capsys, flag, value):
    out = tmp_path / "demo"
    rc, stdout, err = H.cli(["demo", "--fast", "--out", out, flag, value], capsys)
    assert rc != 0 and f"{flag}: must be positive" in err, (rc, err)
    assert not (out / "metrics.json").exists()


def test_the_model_card_s_command_gives_the_recipe_the_committed_weights_were_trained_with():
    """pretrained/README.md's training command (45 minutes: parsed here, not run) sets the head weight and mesh
    steps that pretrained/config.yaml records, so it still reproduces them after the demo's defaults moved on."""
    import re
    import shlex

    import yaml

    from heartkit.cli import build_parser
    from heartkit.demo.plan import DemoPlan

    root = Path(__file__).resolve().parents[1]
    card = (root / "pretrained" / "README.md").read_text()
    line = next(m.group(0) for m in re.finditer(r"^heartkit demo .*--overwrite.*$", card, re.M))
    args = build_parser().parse_args(shlex.split(line)[1:])
    cfg = yaml.safe_load((root / "pretrained" / "config.yaml").read_text())
    assert args.seg_weight == cfg["loss"]["seg_weight"]
    assert args.mesh_every == cfg["train"].get("mesh_every", 1) == 1 != DemoPlan.mesh_every
