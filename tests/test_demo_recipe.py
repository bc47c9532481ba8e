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
    assert plan.mesh_every == 8  # chosen on validation (docs/method.md §8.4); pretrained/ used 1
    cfg = training_config(plan, {"train_ct": Path("a")}, Path("space.npz"), 15.0)
    assert resolve_config(cfg)["train"]["mesh_every"] == 8  # the demo's 8-class head allows it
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


def test_the_model_card_s_fresh_series_commands_parse_and_use_seeds_no_split_has():
    """pretrained/README.md's "Fresh series" check (3 x 10 phases, about 80 s: parsed here, not run): the three
    commands are valid CLI lines that chain into one another, and their seeds lie outside every seed block the
    demo's splits (training, validation, test, wide field) and the wider validation cohort draw from."""
    import re
    import shlex

    from heartkit.cli import build_parser
    from heartkit.demo.plan import ROI_SEED_OFFSET, SPLITS, DemoPlan

    root = Path(__file__).resolve().parents[1]
    card = (root / "pretrained" / "README.md").read_text()
    block = next(b for b in re.findall(r"```bash\n(.*?)```", card, flags=re.S) if "heartkit phantom" in b)
    phantom, predict, evaluate = (build_parser().parse_args(shlex.split(ln)[1:]) for ln in block.strip().splitlines())
    assert (phantom.command, predict.command, evaluate.command) == ("phantom", "predict", "evaluate")
    assert phantom.phases == 10 and predict.inputs == [phantom.out] and predict.checkpoint == "pretrained/model.pt"
    assert evaluate.pred == predict.out and evaluate.truth == phantom.out
    import importlib.util

    spec = importlib.util.spec_from_file_location("fit_on_val", root / "scripts" / "fit_on_val.py")
    fit_on_val = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fit_on_val)
    wider = max(fit_on_val.EXTRA.values())  # the wider validation cohort draws past each split's own subjects
    fresh = set(range(phantom.seed, phantom.seed + phantom.n))
    plan = DemoPlan.default()
    used = {plan.seed + off + i for name, (_, off, _, _) in SPLITS.items() for i in range(getattr(plan, name) + wider)}
    used |= {plan.seed + ROI_SEED_OFFSET + i for i in range(plan.test_roi)}
    assert not fresh & used, sorted(fresh & used)
