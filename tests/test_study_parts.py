"""The study's parts that need no training: arms, plan, run-folder checks, the completion crop."""

from __future__ import annotations

import json

import numpy as np
import pytest

from heartkit.errors import InputError
from heartkit.frames import voxel_to_world
from heartkit.study.arms import ARM_BY_NAME, ARMS, GROUPS, METHODS, select_arms
from heartkit.study.completion import crop_top, superior_axis, vertex_shift_mm
from heartkit.study.plan import StudyPlan


def test_arms_cover_the_issue_and_select_checks_names():
    names = [a.name for a in ARMS]
    for n in ("ours", "ffd", "vertex_gcn", "unet_mc", "handles_75_75_75", "handles_75_75_150", "handles_75_75_300",
              "handles_600_600_600", "no_cap_losses", "no_consistency", "no_seg_head", "no_bbox_mask", "k3",
              "no_crop_aug"):
        assert n in names
    assert len(set(names)) == len(names)
    assert {a.method for a in ARMS} == set(METHODS)
    assert all(set(a.groups) <= set(GROUPS) for a in ARMS)
    assert [a.name for a in select_arms(["k3"])] == ["ours", "k3"]  # ours always: every comparison is against it
    with pytest.raises(InputError, match="--only: unknown arm.*'nope'.*known: ours"):
        select_arms(["nope"])


def test_fit_arms_reuse_a_network_trained_before_them():
    names = [a.name for a in ARMS]
    for a in ARMS:
        if a.source:  # the source trains its own network and comes first in the run order
            assert names.index(a.source) < names.index(a.name) and ARM_BY_NAME[a.source].source is None
            assert a.trained_by == a.source
    assert ARM_BY_NAME["kit"].fit == "probabilities" and ARM_BY_NAME["kit"].correspondence
    assert ARM_BY_NAME["unet_fit"].correspondence and not ARM_BY_NAME["unet_mc"].correspondence
    # the kit arm trains make demo's recipe: its 8-class head (what the fit reads)
    assert ("model", "seg_classes", 8) in ARM_BY_NAME["kit"].overrides
    # ... and make demo's loss: every loss value the demo sets, the kit arm sets alike
    from pathlib import Path

    from heartkit.demo.plan import DemoPlan
    from heartkit.demo.stages import training_config

    demo_loss = training_config(DemoPlan.default(), {}, Path("space.npz"), 15.0)["loss"]
    kit_loss = {k: v for sec, k, v in ARM_BY_NAME["kit"].overrides if sec == "loss"}
    assert {k: demo_loss[k] for k in kit_loss} == kit_loss and "seg_weight" in kit_loss
    # the paper's arms keep the paper's head weight (the loss's own default), not the demo's
    from heartkit.losses.total import LossConfig
    from heartkit.study.plan import StudyPlan

    assert StudyPlan.default().seg_weight == LossConfig().seg_weight != kit_loss["seg_weight"]
    # ... and make demo's head-only steps between mesh steps, which the paper's arms do not take
    demo_train = training_config(DemoPlan.default(), {}, Path("space.npz"), 15.0)["train"]
    assert ("train", "mesh_every", demo_train["mesh_every"]) in ARM_BY_NAME["kit"].overrides
    assert StudyPlan.default().mesh_every == 1
    assert [a.name for a in select_arms(["unet_fit"])] == ["ours", "unet_mc", "unet_fit"]


def test_every_arm_space_holds_its_handles():
    for a in ARMS:
        if a.handles:
            assert set(a.handles) <= set(a.space_counts)


def test_plan_budget_and_fingerprint():
    with pytest.raises(InputError, match="--minutes-per-arm"):
        StudyPlan(minutes_per_arm=0)
    p, q = StudyPlan.default(), StudyPlan.default(minutes_per_arm=3.0)
    assert p.fingerprint() != q.fingerprint() and q.differences(p.to_dict()) == ["minutes_per_arm"]
    assert p.test_ct >= 16 and p.test_mr >= 16
    # fresh seeds: the study's splits overlap no split of the demo
    from heartkit.demo.plan import DemoPlan, SPLITS

    def seeds(plan):
        return {plan.seed + off + i for name, (_, off, _, _) in SPLITS.items() for i in range(getattr(plan, name))}

    assert not seeds(p) & seeds(DemoPlan.default())


def test_a_folder_of_another_plan_is_refused_before_training(tmp_path):
    from heartkit.study.run import run_study

    out = tmp_path / "study"
    out.mkdir()
    (out / "study.json").write_text(json.dumps({"format": "heartkit.study", "fingerprint": "x",
                                                "plan": StudyPlan.fast(minutes_per_arm=5).to_dict()}))
    with pytest.raises(InputError, match="another study configuration .*minutes_per_arm"):
        run_study(out, StudyPlan.fast())
    assert sorted(p.name for p in out.iterdir()) == ["study.json"]
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "x.txt").write_text("x")
    from heartkit.errors import OutputExistsError

    with pytest.raises(OutputExistsError, match="not a study run folder"):
        run_study(tmp_path / "other", StudyPlan.fast())


@pytest.mark.parametrize("flip", [False, True])
def test_crop_top_removes_the_superior_share_and_keeps_world_positions(flip):
    img = np.arange(10 * 12 * 20, dtype=np.float32).reshape(10, 12, 20)
    A = np.diag([2.0, 2.0, 1.5, 1.0])
    A[:3, 3] = (-10, -12, -15)
    if flip:  # the third axis runs inferior (an LPI-like file): its first slices are the top
        A[2, 2] = -1.5
        A[2, 3] = 15
    assert superior_axis(A) == (2, not flip)
    c, B = crop_top(img, A, 0.3)
    assert c.shape == (10, 12, 14)
    z_top = voxel_to_world(np.argwhere(np.ones(c.shape)), B)[:, 2].max()
    assert z_top < voxel_to_world(np.argwhere(np.ones(img.shape)), A)[:, 2].max() - 8.0
    # a kept voxel's world position and value are unchanged
    w = voxel_to_world(np.array([[3, 4, 5]]), B)[0]
    src = np.linalg.solve(A, np.r_[w, 1.0])[:3].round().astype(int)
    assert c[3, 4, 5] == img[tuple(src)]
    same, A2 = crop_top(img, A, 0.0)
    assert same.shape == img.shape and np.allclose(A2, A)
    with pytest.raises(InputError, match="fraction"):
        crop_top(img, A, 1.0)


def test_vertex_shift_of_a_translation():
    V = np.random.default_rng(0).normal(size=(50, 3))
    region = np.repeat([1, 3], 25)
    d = vertex_shift_mm(V + [3.0, 4.0, 0.0], V, region)
    assert d["Myo"] == pytest.approx(5.0) and d["LV"] == pytest.approx(5.0) and d["WH"] == pytest.approx(5.0)
    assert "LA" not in d


def test_study_ours_is_the_paper_recipe_where_the_demo_differs(tmp_path):
    """The demo trains without the bounding-box mask; the study's ``ours`` keeps it (its ``no_bbox_mask`` arm drops it)."""
    from heartkit.demo.plan import DemoPlan
    from heartkit.demo.stages import training_config
    from heartkit.study.train import arm_config

    cohorts = {"train_ct": tmp_path / "train_ct", "val_ct": tmp_path / "val_ct"}
    demo = training_config(DemoPlan.default(), cohorts, tmp_path / "space.npz", 15.0)
    assert demo["loss"]["bbox_mask"] is False and demo["loss"]["consistency"] == 5.0 and demo["train"]["val_every"] == 3
    arms = {a.name: a for a in ARMS}
    ours = arm_config(arms["ours"], StudyPlan.default(), cohorts, tmp_path / "space.npz")
    nob = arm_config(arms["no_bbox_mask"], StudyPlan.default(), cohorts, tmp_path / "space.npz")
    assert ours["loss"]["bbox_mask"] is True and nob["loss"]["bbox_mask"] is False
    assert ours["loss"]["consistency"] == 0.5 and ours["train"]["val_every"] == 1 and ours["model"]["seg_classes"] == 1
    # the kit arm is the demo's recipe wherever the study's ours is the paper's
    kit = arm_config(arms["kit"], StudyPlan.default(), cohorts, tmp_path / "space.npz")
    for section, key in (("loss", "bbox_mask"), ("loss", "consistency"), ("model", "seg_classes")):
        assert kit[section][key] == demo[section][key], (section, key)
