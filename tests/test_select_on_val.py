"""scripts/select_on_val.py, run as pretrained/README.md shows it (on the demo's tiny plan): a candidate is
trained with its override, scored on the validation split only, and the test split is never made."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import yaml

from conftest import ROOT

SCRIPT = ROOT / "scripts" / "select_on_val.py"


def _run(*args):
    r = subprocess.run([sys.executable, str(SCRIPT), "--fast", *map(str, args)], cwd=ROOT, capture_output=True,
                       text=True, timeout=900)
    return r


def test_select_on_val_scores_one_candidate_on_validation_only(tmp_path):
    data, out = tmp_path / "data", tmp_path / "cand"
    r = _run("--data", data, "--out", out, "--minutes", 5, "--set", "train.max_steps=2", "--set", "loss.bbox_mask=false")
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads((out / "selection.json").read_text())
    assert res["steps"] == 2 and res["overrides"] == ["train.max_steps=2", "loss.bbox_mask=false"]
    assert 0.0 < res["val_dice_wh"] <= 1.0 and res["best_epoch"] >= 1
    assert res["lv_volume_rel_error"] >= 0.0 and 0.0 <= res["ef_abs_error_pts"] <= 100.0
    assert 0.0 <= res["self_intersect_pct"] <= 100.0
    assert yaml.safe_load((out / "config.yaml").read_text())["loss"]["bbox_mask"] is False
    made = sorted(p.name for p in data.iterdir())
    assert "val_ct" in made and "val_4d" in made and not [m for m in made if m.startswith("test")], made
    # --eval-only scores the same best.pt again: the same numbers, no training
    r2 = _run("--data", data, "--out", out, "--eval-only")
    assert r2.returncode == 0, r2.stderr[-3000:]
    again = json.loads((out / "selection.json").read_text())
    assert again["minutes"] is None and again["steps"] == 2
    for k in ("val_dice_wh", "lv_volume_rel_error", "ef_abs_error_pts", "self_intersect_pct"):
        assert again[k] == pytest.approx(res[k], abs=1e-9), k
    # bad arguments: a clear one-line refusal, nothing written
    bad = _run("--data", data, "--out", tmp_path / "none", "--eval-only")
    assert bad.returncode == 2 and "best.pt does not exist" in bad.stderr and not (tmp_path / "none").exists()
