"""``heartkit study --fast`` end to end through the CLI: every arm trained and tested, every table, resumable."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from heartkit.study.arms import ARMS

TABLES = ("(a) Comparison with other methods", "(b) Number of control handles", "(c) Loss terms", "(d) Mesh quality",
          "(e) Model size", "(f) Shape completion", "(g) The cardiac cycle", "Appendix: paired tests")


def _study(out: Path, *extra) -> subprocess.CompletedProcess:
    env = dict(os.environ, HEARTKIT_FAST="1", HEARTKIT_NO_PROGRESS="1")
    return subprocess.run([sys.executable, "-m", "heartkit.cli", "study", "--out", str(out), *extra],
                          capture_output=True, text=True, env=env, timeout=1500)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "run"
    r = _study(out)
    assert r.returncode == 0, r.stderr[-3000:]
    return out


def test_every_arm_and_every_table(study):
    m = json.loads((study / "metrics.json").read_text())
    assert set(m["arms"]) == {a.name for a in ARMS}
    assert m["n_test"] == {"ct": 2, "mr": 2}
    for name, a in m["arms"].items():
        for mod in ("ct", "mr"):
            wh = a[mod]["dice_s"]["WH"]
            assert wh is None or 0.0 <= wh <= 1.0, (name, mod, wh)
            assert set(a[mod]["dice_s"]) >= {"Myo", "LA", "LV", "RA", "RV", "Ao", "PA", "WH"}
    assert m["arms"]["ours"]["params"]["encoder"] == m["arms"]["unet_mc"]["params"]["encoder"]  # same encoder
    assert m["arms"]["ffd"]["controls"] == 64 and m["arms"]["ours"]["handles"] == [75, 75, 600]
    assert set(m["p_values"]) == {a.name for a in ARMS} - {"ours"}
    report = (study / "report.md").read_text()
    for t in TABLES:
        assert t in report, t
    assert m["arms"]["ours"]["completion"]["fractions"] == [0.0, 0.075, 0.15, 0.225, 0.3]
    assert m["arms"]["no_crop_aug"]["completion"] is not None
    for name in ("ours", "ffd", "vertex_gcn", "unet_mc"):
        assert m["arms"][name]["motion"] is not None, name
    for png in (study / "figures").glob("*.png"):
        assert png.stat().st_size > 2000


def test_a_finished_study_resumes_without_training_again(study):
    before = {a.name: (study / "arms" / a.name / "eval.json").stat().st_mtime_ns for a in ARMS}
    r = _study(study, "--resume")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "0 arm(s) to run" in r.stderr
    assert before == {a.name: (study / "arms" / a.name / "eval.json").stat().st_mtime_ns for a in ARMS}


def test_joint_head_against_its_own_stage_on_validation(study, tmp_path):
    # scripts/stage_on_val.py: the kit arm (head trained with the blocks) against unet_fit (the UNet alone),
    # both read on the study's validation cohorts
    env = dict(os.environ, HEARTKIT_FAST="1", HEARTKIT_NO_PROGRESS="1")
    out = tmp_path / "stage.json"
    r = subprocess.run([sys.executable, str(Path(__file__).resolve().parents[1] / "scripts" / "stage_on_val.py"),
                        "--study", str(study), "--out", str(out)], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(out.read_text())
    assert set(res) == {"kit", "unet_fit"} and res["unet_fit"]["trained_by"] == "unet_mc"
    for a in res.values():
        assert 0.0 <= a["dice_wh_ct"] <= 1.0 and 0.0 <= a["dice_wh_mr"] <= 1.0 and a["steps"] >= 1
        assert a["ef_abs_error_pts"] >= 0.0 and a["lv_volume_rel_error"] >= 0.0


def test_a_candidate_is_trained_and_scored_on_validation_only(study, tmp_path):
    # stage_on_val.py --variant: arm kit with a first segmentation stage, trained into val_arms/ (the study's
    # own arms and their test evaluations untouched), scored on the validation cohorts
    script = str(Path(__file__).resolve().parents[1] / "scripts" / "stage_on_val.py")
    env = dict(os.environ, HEARTKIT_FAST="1", HEARTKIT_NO_PROGRESS="1")
    before = {a.name: (study / "arms" / a.name / "eval.json").stat().st_mtime_ns for a in ARMS}
    out = tmp_path / "variant.json"
    r = subprocess.run([sys.executable, script, "--study", str(study), "--out", str(out), "--arms",
                        "--variant", "staged", "kit", "train.seg_stage=0.5"],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(out.read_text())
    assert set(res) == {"staged"} and res["staged"]["trained_by"] == "staged"
    assert ["train", "seg_stage", 0.5] in res["staged"]["overrides"]  # the value parsed as a number
    assert 0.0 <= res["staged"]["dice_wh_ct"] <= 1.0 and res["staged"]["steps"] >= 1
    cfg = (study / "val_arms" / "staged" / "train" / "config.yaml").read_text()
    assert "seg_stage: 0.5" in cfg
    assert before == {a.name: (study / "arms" / a.name / "eval.json").stat().st_mtime_ns for a in ARMS}
    # a bad change is refused before any variant trains, the good one before it included
    r = subprocess.run([sys.executable, script, "--study", str(study), "--out", str(out), "--arms",
                        "--variant", "first", "kit", "train.seg_stage=0.5", "--variant", "bad", "kit", "seg_stage=0.5"],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 2 and "--variant bad: expected SECTION.KEY=VALUE" in r.stderr
    assert not (study / "val_arms" / "first").exists()


def test_bad_arguments_fail_before_training(tmp_path):
    r = _study(tmp_path / "a", "--only", "ours", "bogus")
    assert r.returncode == 2 and "--only: unknown arm" in r.stderr and not (tmp_path / "a").exists()
    r = _study(tmp_path / "b", "--minutes-per-arm", "0")
    assert r.returncode == 2 and "--minutes-per-arm" in r.stderr and not (tmp_path / "b").exists()
