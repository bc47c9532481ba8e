"""scripts/learning_curves.py, series_priors.py, fit_on_val.py and head_volumes.py, run as docs/method.md shows
them (on the demo's tiny plan): validation cohorts only, the numbers each promises, and the figure."""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import ROOT


def _run(script, *args):
    return subprocess.run([sys.executable, str(ROOT / "scripts" / script), "--fast", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=900)


def test_learning_curve_scores_both_paths_at_each_kept_step(tmp_path):
    data, out, fig = tmp_path / "data", tmp_path / "curves", tmp_path / "curves.png"
    r = _run("learning_curves.py", "--data", data, "--out", out, "--seeds", 0, "--steps", 1, 2, "--figure", fig)
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads((out / "seed_0" / "selection.json").read_text())
    assert res["steps"] == 2 and sorted(res["curve"]) == ["1", "2"]
    assert sorted((out / "seed_0").glob("step_*.pt")) and not list(data.glob("test*"))
    for step in ("1", "2"):
        for path in ("none", "probabilities"):
            r_ = res["curve"][step][path]
            assert 0.0 <= r_["val_dice_wh_label_map"] <= 1.0 and 0.0 <= r_["ef_abs_error_pts"] <= 100.0
    # the table: one row per step and path; the figure is a PNG
    assert len([ln for ln in r.stdout.splitlines() if ln.startswith("| 1 |") or ln.startswith("| 2 |")]) == 4
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_series_priors_reports_each_setting(tmp_path):
    out = tmp_path / "priors.json"
    r = _run("series_priors.py", "--data", tmp_path / "data", "--walls", 20, "--temporals", 2, "--out", out)
    assert r.returncode == 0, r.stderr[-3000:]
    rows = json.loads(out.read_text())
    assert [(v["wall"], v["temporal"]) for v in rows.values()] == [(0.0, 0.0), (20.0, 0.0), (0.0, 2.0), (20.0, 2.0)]
    for v in rows.values():
        assert v["myo_volume_spread"] >= 0.0 and v["lv_volume_rel_error"] >= 0.0


def test_fit_on_val_scores_each_fit_setting_on_new_validation_seeds(tmp_path):
    """scripts/fit_on_val.py on the tiny plan: one subject per validation split, drawn past the demo's own
    validation seeds; each MU:LA:NU setting gets a row with its Dice, folds and EF numbers."""
    from heartkit.demo.plan import SPLITS, DemoPlan
    from heartkit.phantom.cohort import MANIFEST

    data, out = tmp_path / "data", tmp_path / "fit.json"
    r = _run("fit_on_val.py", "--checkpoint", ROOT / "pretrained" / "model.pt", "--data", data,
             "--space-run", tmp_path, "--settings", "0.2:100:0", "1:20:1", "--finer-handles", 1200, "--out", out)
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(out.read_text())
    # each setting twice: with the space's own handle sets, then with a finer set fitted last
    assert list(res["settings"]) == ["0.2:100:0", "0.2:100:0@1200", "1:20:1", "1:20:1@1200"]
    assert res["settings"]["1:20:1"]["handles"] == [75, 600]
    assert res["settings"]["1:20:1@1200"]["handles"] == [75, 600, 1200]
    assert res["n_static"] == {"val_ct": 1, "val_mr": 1} and res["n_series"] == 1
    assert sorted(p.name for p in data.iterdir()) == ["val_4d", "val_ct", "val_mr"]
    plan = DemoPlan.fast()
    for name in ("val_ct", "val_4d"):  # the first seed follows the demo's own subjects of that split
        manifest = json.loads((data / name / MANIFEST).read_text())
        first = min(s["seed"] for s in manifest["subjects"])
        assert first == plan.seed + SPLITS[name][1] + getattr(plan, name), (name, first)
    for v in res["settings"].values():
        assert 0.0 <= v["dice_wh_ct"] <= 1.0 and 0.0 <= v["ef_abs_error_pts"] <= 100.0
        assert v["self_intersect_pct"] >= 0.0
    bad = _run("fit_on_val.py", "--checkpoint", ROOT / "pretrained" / "model.pt", "--settings", "1:20")
    assert bad.returncode == 2 and "--settings: expected MU:LA:NU or MU:LA:NU:RA" in bad.stderr
    bad = _run("fit_on_val.py", "--checkpoint", ROOT / "pretrained" / "model.pt", "--space-run", tmp_path,
               "--data", tmp_path / "unused", "--finer-handles", 300)
    assert bad.returncode == 2 and "--finer-handles: expected more handles than the space's 600" in bad.stderr
    assert not (tmp_path / "unused").exists()  # refused before any cohort is made


def test_head_volumes_reports_each_phase_and_refuses_a_test_split(tmp_path):
    """scripts/head_volumes.py on one tiny generated series: per phase the phantom's LV volume and the head's soft
    and hard ones, and the smaller / larger half of the cycle summarised; a test folder is refused."""
    import numpy as np

    from heartkit.io import read_nifti
    from heartkit.labels import LABELS

    out = tmp_path / "hv.json"
    r = _run("head_volumes.py", "--checkpoints", ROOT / "pretrained" / "model.pt", "--out", out)
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(out.read_text())[str(ROOT / "pretrained" / "model.pt")]
    rows = res["rows"]
    assert len(rows) == 2 and {row["phase"] for row in rows} == {"phase_00", "phase_01"}
    for row in rows:
        lab, aff = read_nifti(tmp_path / "val_4d" / row["series"] / row["phase"] / "label.nii.gz")
        truth = np.count_nonzero(np.asarray(lab) == LABELS["LV"]) * abs(np.linalg.det(aff[:3, :3])) / 1000.0
        assert abs(row["truth_ml"] - truth) <= 1e-9 * truth  # the same count and voxel volume, two roundings
        # the soft and the hard volume read one segmentation: they differ by its boundary voxels' share
        # (a few percent at 32^3), not by a factor
        assert row["soft_ml"] > 0 and row["hard_ml"] > 0 and abs(row["soft_ml"] / row["hard_ml"] - 1) < 0.25
    small, large = res["summary"]["small"], res["summary"]["large"]
    assert small["truth_ml"] < large["truth_ml"]
    # one phase per half: the summary is that phase's own error, up to one rounding of the subtraction
    smallest = rows[int(np.argmin([x["truth_ml"] for x in rows]))]
    assert abs(small["soft"] - (smallest["soft_ml"] - smallest["truth_ml"])) <= 1e-9 * smallest["truth_ml"]
    assert "| " in r.stdout and r.stdout.count("\n") == 3  # the table: header, rule, one checkpoint
    test_dir = tmp_path / "test_4d"
    test_dir.mkdir()
    bad = _run("head_volumes.py", "--checkpoints", ROOT / "pretrained" / "model.pt", "--series", test_dir)
    assert bad.returncode == 2 and "a test split" in bad.stderr
