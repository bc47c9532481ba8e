"""Volumes over the cardiac cycle (heartkit.metrics.motion) on the committed 4D phantom series.

Real properties: enclosed volume scales as s^3; a "prediction" that is the truth mesh scores zero EF and
volume error against the truth-mesh volumes and a small, known error against the phantom's voxel-count
volumes; a prediction scaled by s keeps its EF and is off by |s^3 - 1| in volume; ``heartkit evaluate``
adds the motion files for series truth and nothing for static cohorts.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from heartkit.cli import main
from heartkit.errors import InputError, MissingFileError
from heartkit.io import read_mesh, write_mesh
from heartkit.io.layout import find_series
from heartkit.metrics.motion import (CHAMBERS, ejection_fraction, evaluate_series, evaluate_series_dirs,
                                     mesh_volumes_ml, plot_volume_curves, summarize_series, truth_volumes_ml)

ROOT = Path(__file__).resolve().parents[1]
SERIES = ROOT / "data_synthetic" / "ct4d" / "case_000"
META = json.loads((SERIES / "subject.json").read_text())
PHASES = sorted(p.name for p in SERIES.iterdir() if p.name.startswith("phase_"))


def _scaled(mesh, s):
    """``mesh`` scaled by ``s`` about its centroid (a copy)."""
    m = mesh.copy()
    P = np.asarray(m.points, np.float64)
    c = P.mean(0)
    m.points = c + s * (P - c)
    return m


def _predict_as_truth(pred_series, phases=PHASES, scale=1.0, blocks=(3,), kinds=("S_", "")):
    """Write each phase's truth.vtp (scaled by ``scale``) as the prediction files of ``pred_series/phase_XX``."""
    for ph in phases:
        m = read_mesh(SERIES / ph / "truth.vtp")
        for b in blocks:
            for k in kinds:
                write_mesh(pred_series / ph / f"mesh_{k}block{b}.vtp", _scaled(m, scale) if scale != 1.0 else m)
    return pred_series


@pytest.fixture(scope="module")
def perfect(tmp_path_factory):
    """A prediction that is the truth: block 3 = truth.vtp; block 1 = truth.vtp x 0.5 (must not be picked by block=-1)."""
    d = tmp_path_factory.mktemp("motion") / "pred" / "case_000"
    _predict_as_truth(d, kinds=("S_",))
    _predict_as_truth(d, scale=0.5, blocks=(1,), kinds=("S_",))
    return d


def test_scaling_by_s_scales_every_volume_by_s_cubed():
    mesh = read_mesh(SERIES / "phase_03" / "truth.vtp")
    v0 = mesh_volumes_ml(mesh)
    assert list(v0) == list(CHAMBERS) and all(v > 0 for v in v0.values())
    for s in (0.7, 1.3):
        vs = mesh_volumes_ml(_scaled(mesh, s))
        for name in CHAMBERS:
            assert vs[name] == pytest.approx(s**3 * v0[name], rel=1e-6)
    moved = mesh.copy()
    moved.points = np.asarray(mesh.points) + np.array([40.0, -25.0, 10.0])  # volume does not depend on position
    for name, v in mesh_volumes_ml(moved).items():
        assert v == pytest.approx(v0[name], rel=1e-6)


def test_ejection_fraction():
    assert ejection_fraction([150.0, 60.0, 100.0]) == pytest.approx(0.6)
    assert np.isnan(ejection_fraction([100.0])) and np.isnan(ejection_fraction([100.0, np.nan]))


def test_truth_volumes_are_the_phantoms_voxel_counts(tmp_path):
    vols, source = truth_volumes_ml(SERIES)
    assert "volumes_ml_by_phase" in source
    for t in range(len(PHASES)):
        for name in CHAMBERS:
            assert vols[name][t] == META["volumes_ml_by_phase"][t][name]
    # without subject.json files: voxel counts of label.nii.gz x voxel volume, the same numbers
    bare = tmp_path / "bare"
    for ph in ("phase_00", "phase_03"):
        (bare / ph).mkdir(parents=True)
        shutil.copy(SERIES / ph / "label.nii.gz", bare / ph / "label.nii.gz")
    vols, source = truth_volumes_ml(bare)
    assert "label.nii.gz voxel counts" in source
    for t, ph in ((0, 0), (1, 3)):
        for name in CHAMBERS:
            assert vols[name][t] == pytest.approx(META["volumes_ml_by_phase"][ph][name], rel=1e-6)  # float32 affine
    with pytest.raises(InputError, match="^truth: "):
        truth_volumes_ml(SERIES, truth="voxels")


def test_prediction_that_is_the_truth(perfect):
    r = evaluate_series(perfect, SERIES, truth="mesh")  # block=-1 -> block 3, kind S
    assert r["block"] == 3 and r["mesh"] == "S" and r["phases"] == PHASES
    assert r["phase_values"] == pytest.approx(META["phase_values"])
    for s in ("LV", "RV"):
        assert r["ef"][s]["abs_error_pts"] < 1e-9
        assert r["ef"][s]["pred_es"] == r["ef"][s]["truth_es"] and r["ef"][s]["pred_ed"] == r["ef"][s]["truth_ed"]
    assert r["lv_volume_rel_error"] < 1e-9 and max(r["volume_rel_error"].values()) < 1e-9

    # against the phantom's voxel-count volumes: truth.vtp is marching cubes + smoothing of the labels,
    # a few % smaller, so a perfect mesh is off by that much and no more
    r = evaluate_series(perfect, SERIES)
    assert r["volumes_ml"]["truth"]["LV"] == [v["LV"] for v in META["volumes_ml_by_phase"]]
    assert r["ef"]["LV"]["truth"] == pytest.approx(META["lv_ef_measured"], abs=1e-12)
    assert 0.4 < r["ef"]["LV"]["truth"] < 0.8
    assert r["ef"]["LV"]["abs_error_pts"] < 1.5 and r["ef"]["RV"]["abs_error_pts"] < 2.5
    assert r["lv_volume_rel_error"] < 0.05
    assert max(r["volume_rel_error"].values()) < 0.1
    assert r["ef"]["LV"]["truth_es"] == r["ef"]["LV"]["pred_es"] == 3 and r["ef"]["LV"]["truth_ed"] == 0
    assert [p["phase"] for p in r["per_phase"]] == PHASES
    assert np.mean([p["lv_rel_error"] for p in r["per_phase"]]) == pytest.approx(r["lv_volume_rel_error"])

    r1 = evaluate_series(perfect, SERIES, block=1, truth="mesh")  # the half-size block: volume x 1/8, same EF
    assert r1["lv_volume_rel_error"] == pytest.approx(1 - 0.5**3, rel=1e-6)
    assert r1["ef"]["LV"]["abs_error_pts"] < 1e-6


def test_scaled_prediction_and_summary(perfect, tmp_path):
    s = 1.1
    scaled = _predict_as_truth(tmp_path / "pred" / "case_000", scale=s, kinds=("S_",))
    r = evaluate_series(scaled, SERIES, truth="mesh")
    for name in CHAMBERS:
        assert r["volume_rel_error"][name] == pytest.approx(s**3 - 1, rel=1e-6)
    assert r["ef"]["LV"]["abs_error_pts"] < 1e-6 and r["ef"]["RV"]["abs_error_pts"] < 1e-6  # EF is scale-free
    both = summarize_series([evaluate_series(perfect, SERIES, truth="mesh"), r])
    assert both["n_series"] == 2
    assert both["ef_abs_error_pts"] < 1e-6
    assert both["lv_volume_rel_error"] == pytest.approx((s**3 - 1) / 2, rel=1e-6)  # mean over phases and series

    fig = plot_volume_curves({**r, "series": "case_000"}, tmp_path / "figs" / "curves.png")
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in fig.parent.iterdir()] == ["curves.png"]  # written atomically: no temporary left


def test_missing_prediction_and_bad_block(perfect, tmp_path):
    part = _predict_as_truth(tmp_path / "part", phases=PHASES[:4], kinds=("S_",))
    with pytest.raises(MissingFileError, match=f"phase_04/mesh_S_block3.vtp: no such predicted mesh"):
        evaluate_series(part, SERIES)
    with pytest.raises(MissingFileError, match="holds no predicted V mesh"):
        evaluate_series(perfect, SERIES, kind="V")
    with pytest.raises(InputError, match="^block: "):
        evaluate_series(perfect, SERIES, block=0)
    with pytest.raises(MissingFileError, match="not a series"):
        evaluate_series(perfect, SERIES / "phase_00")


def test_static_cohort_has_no_series():
    assert find_series(ROOT / "data_synthetic" / "ct") == []
    assert evaluate_series_dirs(ROOT / "data_synthetic" / "ct", ROOT / "data_synthetic" / "ct", require=False) == []
    assert find_series(ROOT / "data_synthetic" / "ct4d") == ["case_000"]
    assert find_series(SERIES) == ["."]


def test_cli_writes_motion_results_for_series_truth(tmp_path, capsys):
    """Two phases (ED and ES) of the series, as a cohort; the prediction laid out as `heartkit predict` writes it."""
    truth = tmp_path / "truth" / "case_000"
    for ph in ("phase_00", "phase_03"):
        shutil.copytree(SERIES / ph, truth / ph)
    shutil.copy(SERIES / "subject.json", truth / "subject.json")
    pred = tmp_path / "pred"
    _predict_as_truth(pred / "case_000", phases=("phase_00", "phase_03"), kinds=("S_",))
    out = tmp_path / "results"
    assert main(["evaluate", "--pred", str(pred), "--truth", str(tmp_path / "truth"), "--out", str(out),
                 "--kinds", "S"]) == 0
    stdout = capsys.readouterr().out
    assert "case_000 (S mesh, block 3, 2 phases): LV EF" in stdout
    names = sorted(p.name for p in out.iterdir())
    assert names == ["motion_case_000_S_block3.png", "motion_summary.json", "motion_volumes.csv",
                     "per_case.csv", "summary.json", "summary.md"]
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".results")]
    rows = list(csv.DictReader(open(out / "per_case.csv")))
    assert [r["case"] for r in rows] == ["case_000/phase_00", "case_000/phase_03"]  # the phases are cases, as before
    vr = list(csv.DictReader(open(out / "motion_volumes.csv")))
    assert [r["phase"] for r in vr] == ["phase_00", "phase_03"] and vr[0]["series"] == "case_000"
    for r, t in zip(vr, (0, 3)):
        for name in CHAMBERS:
            assert float(r[f"{name}_truth_ml"]) == pytest.approx(META["volumes_ml_by_phase"][t][name], abs=1e-4)
            assert float(r[f"{name}_pred_ml"]) > 0
    js = json.loads((out / "motion_summary.json").read_text())
    ed, es = META["volumes_ml_by_phase"][0]["LV"], META["volumes_ml_by_phase"][3]["LV"]
    assert js["series"][0]["ef"]["LV"]["truth"] == pytest.approx(1 - es / ed)
    assert js["summary"]["n_series"] == 1
    assert js["summary"]["ef_abs_error_pts"] < 1.5 and js["summary"]["lv_volume_rel_error"] < 0.05

    # the series folder itself as --truth, the predict output folder as --pred: same motion numbers
    out2 = tmp_path / "results2"
    assert main(["evaluate", "--pred", str(pred), "--truth", str(truth), "--out", str(out2), "--kinds", "S",
                 "--motion-truth", "mesh"]) == 0
    js2 = json.loads((out2 / "motion_summary.json").read_text())
    assert js2["series"][0]["series"] == "case_000"
    assert js2["summary"]["ef_abs_error_pts"] < 1e-9 and js2["summary"]["lv_volume_rel_error"] < 1e-9
