"""The demo end to end in fast mode (``heartkit demo --fast``): cohorts -> space -> training -> prediction -> report.

One test (about a minute on one core): the metrics.json keys the issue names, Dice values in [0, 1],
times that add up (training and inference inside the whole demo), a report whose figures exist, and
predicted meshes in world mm beside the truth.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

import _prediction_helpers as H

NAMES = ["Myo", "LA", "LV", "RA", "RV", "Ao", "PA"]


@pytest.mark.slow
def test_demo_fast(tmp_path, capsys):
    from heartkit.demo import DemoPlan

    out = tmp_path / "demo"
    plan = DemoPlan.fast()
    export = tmp_path / "pretrained"
    export.mkdir()
    (export / "README.md").write_text("kept")
    (export / "stale.txt").write_text("dropped")
    rc, stdout, err = H.cli(["demo", "--fast", "--out", out, "--train-minutes", "0.05", "--export", export], capsys)
    assert rc == 0, err
    assert re.search(r"CT: whole-heart Dice of S \d\.\d{4}", stdout) and "report: " in stdout, stdout

    m = json.loads((out / "metrics.json").read_text())
    for key, n in (("ct", plan.test_ct), ("mr", plan.test_mr)):
        assert m[key]["n_cases"] == n
        for kind in ("dice_s", "dice_v"):
            d = m[key][kind]
            assert set(NAMES + ["WH"]) <= set(d), (key, kind, d)
            for name in NAMES + ["WH"]:
                assert d[name] is not None and math.isfinite(d[name]), (key, kind, name, d[name])
        # the template starts on the heart: even a barely trained model overlaps the whole heart
        assert m[key]["dice_s"]["WH"] > 0.3, m[key]["dice_s"]
    # the template starts free of self-intersections; a few steps cannot fold much of it
    assert m["self_intersection_pct"] < 5.0, m["self_intersection_pct"]
    assert m["train_steps"] >= 1
    assert 0 < m["train_seconds"] < m["demo_seconds"]
    assert 0 < m["inference_seconds_per_volume"] < m["demo_seconds"]

    # the cycle: held-out 4D series, per-phase volumes against the phantom's, EF error and volume error
    mo = m["motion"]
    assert mo["n_series"] == plan.test_4d and len(mo["series"]) == plan.test_4d
    assert mo["ef_abs_error_pts"] == pytest.approx(np.mean([r["lv_ef_abs_error_pts"] for r in mo["series"]]))
    for r in mo["series"]:
        assert len(r["volumes_ml"]["truth"]["LV"]) == plan.test_4d_phases == len(r["volumes_ml"]["pred"]["LV"])
        tv = np.array(r["volumes_ml"]["truth"]["LV"])
        assert r["lv_ef_truth"] == pytest.approx(1 - tv.min() / tv.max())
        pv = np.array(r["volumes_ml"]["pred"]["LV"])
        assert r["lv_volume_rel_error"] == pytest.approx(np.mean(np.abs(pv - tv) / tv))
    assert (out / "predictions" / "test_4d").is_dir()
    # validation: CT, MR and 4D splits, none of whose seeds any test split uses
    seeds = {k: set(json.loads((out / "data" / k / "manifest.json").read_text())["seeds"])
             for k in ("train_ct", "train_mr", "train_crop", "val_ct", "val_mr", "val_4d", "test_ct", "test_mr", "test_4d")}
    for t in ("test_ct", "test_mr", "test_4d"):
        for k in seeds:
            assert k == t or not (seeds[t] & seeds[k]), (t, k)

    # the space's ceiling on the validation split: handles fitted to the truth, coarse set then both sets;
    # fitted to the true surface the template overlaps the heart far better than a barely trained model
    ce = m["ceiling"]
    assert ce["split"] == "validation" and list(ce["schedules"]) == ["75", "75+600"]
    for r in ce["schedules"].values():
        assert r["n_cases"] == plan.val_ct + plan.val_mr and r["n_series"] == plan.val_4d
        assert r["dice_wh"] > max(0.75, m["ct"]["dice_s"]["WH"]) and math.isfinite(r["ef_abs_error_pts"])

    report = (out / "report.md").read_text()
    assert "EF error" in report and "ceiling" in report
    figs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)
    assert len(figs) >= 6, figs  # loss curve, contours and renders of a CT and an MR case, volume curves
    for f in figs:
        p = out / f
        assert p.is_file() and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f
    assert f"{100 * m['ct']['dice_s']['WH']:.1f}" in report  # the headline table shows metrics.json's numbers

    # the predicted meshes are world mm on the test image, with the template's ids
    case = sorted(p for p in (out / "predictions" / "test_ct").iterdir() if p.is_dir())[0]
    P, _, mesh = H.mesh_arrays(case / "mesh_S_block3.vtp")
    T, _, _ = H.mesh_arrays(out / "data" / "test_ct" / case.name / "truth.vtp")
    assert H.bbox_iou(P, T) > 0.5
    assert set(np.unique(mesh.point_data["RegionId"])) == set(range(1, 8))
    assert {"Face_ID", "Side_ID"} <= set(mesh.cell_data.keys())

    # --export: the folder is replaced (its README kept) by the model, config, log, report and metrics
    assert (export / "README.md").read_text() == "kept" and not (export / "stale.txt").exists()
    for f in ("model.pt", "config.yaml", "log.csv", "metrics.json", "report.md"):
        assert (export / f).is_file(), f
    em = json.loads((export / "metrics.json").read_text())
    assert em["ct"] == m["ct"] and len(em["data_synthetic"]) == 12
    assert all(v > 0.3 for v in em["data_synthetic"].values()), em["data_synthetic"]  # the template starts on the heart
