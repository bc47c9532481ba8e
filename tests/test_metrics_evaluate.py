"""evaluate_case / evaluate_dirs / summary tables / `heartkit evaluate` on small synthetic cases."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import pyvista as pv

from heartkit.cli import main
from heartkit.errors import FileFormatError, InputError, MeshError, MismatchError, MissingFileError
from heartkit.frames import voxel_to_world
from heartkit.io import write_mesh, write_nifti
from heartkit.metrics import evaluate_case, evaluate_dirs, summary_dict, summary_table

SHAPE = (30, 26, 22)
AFFINE = np.array([[0.9, 0, 0, -12.0], [0, 1.0, 0, 4.0], [0, 0, 1.2, -3.0], [0, 0, 0, 1]])
CENTERS = {2: voxel_to_world([[7.5, 13.0, 11.0]], AFFINE)[0], 3: voxel_to_world([[22.5, 13.0, 11.0]], AFFINE)[0]}
RADII = {2: 6.0, 3: 5.0}


def truth_labels():
    ijk = np.stack(np.meshgrid(*[np.arange(s) for s in SHAPE], indexing="ij"), -1).reshape(-1, 3)
    w = voxel_to_world(ijk, AFFINE)
    lab = np.zeros(len(w), np.uint8)
    for s, c in CENTERS.items():
        lab[np.linalg.norm(w - c, axis=1) < RADII[s]] = s
    return lab.reshape(SHAPE)


def heart_mesh(shift=(0.0, 0.0, 0.0), cap=False):
    """LA and LV spheres (world mm) with point+cell RegionId; ``cap`` flattens the LA top into cap 1."""
    parts = []
    for s, c in CENTERS.items():
        m = pv.Icosphere(radius=RADII[s], center=c + np.asarray(shift), nsub=3)
        faces = m.faces.reshape(-1, 4)[:, 1:]
        fid = np.zeros(len(faces), np.int32)
        if cap and s == 2:
            pts = np.asarray(m.points).copy()
            plane = c[2] + shift[2] + 0.8 * RADII[s]
            pts[pts[:, 2] > plane, 2] = plane
            m.points = pts
            fid[np.all(np.abs(pts[faces, 2] - plane) < 1e-9, axis=1)] = 1
        m.point_data["RegionId"] = np.full(m.n_points, s, np.int32)
        m.cell_data["RegionId"] = np.full(m.n_cells, s, np.int32)
        m.cell_data["Face_ID"] = fid
        m.cell_data["Side_ID"] = np.zeros(m.n_cells, np.int32)
        parts.append(m)
    out = pv.merge(parts, merge_points=False)
    out.field_data["heartkit_frame"] = np.array(["world"])
    return out


def test_perfect_prediction_scores_perfectly():
    lab = truth_labels()
    res = evaluate_case(heart_mesh(), lab, AFFINE, heart_mesh())
    assert res["dice"]["LA"] > 0.95 and res["dice"]["LV"] > 0.95 and res["dice"]["WH"] > 0.95
    assert np.isnan(res["dice"]["Myo"])
    assert res["hd"]["LA"] < 1e-9 and res["assd"]["WH"] < 1e-9
    assert res["self_intersection_pct"]["WH"] == 0.0 and res["intersect_other_pct"]["WH"] == 0.0
    assert res["cap_coplanarity"] == {} and res["cap_wall_orthogonality"] == {}
    assert np.isnan(res["hd"]["Myo"]) and set(res["self_intersection_pct"]) == {"LA", "LV", "WH"}


def test_shifted_prediction_and_label_derived_truth():
    lab = truth_labels()
    pred = heart_mesh(shift=(1.0, 0.0, 0.0), cap=True)
    res = evaluate_case(pred, lab, AFFINE, heart_mesh())
    assert res["hd"]["LV"] == pytest.approx(1.0, abs=0.05)
    assert 0.8 < res["dice"]["LV"] < 0.95
    assert res["cap_coplanarity"]["LA-1"] < 1e-9           # the flattened top is a flat cap
    assert 0.0 <= res["cap_wall_orthogonality"]["LA-1"] < 1.0
    mc = evaluate_case(pred, lab, AFFINE, None, metrics=["assd"])  # truth from marching cubes
    assert list(mc) == ["assd"]
    assert mc["assd"]["LV"] == pytest.approx(res["assd"]["LV"], abs=0.5)


def _write_case(root, case, pred_shift, kinds=("", "S_")):
    t = root / "truth" / case
    write_nifti(t / "label.nii.gz", truth_labels(), AFFINE, dtype=np.uint8)
    write_mesh(t / "truth.vtp", heart_mesh())
    for k in kinds:
        write_mesh(root / "pred" / case / f"mesh_{k}block3.vtp", heart_mesh(shift=pred_shift, cap=True))


def test_cli_end_to_end_writes_csv_markdown_and_json(tmp_path, capsys):
    _write_case(tmp_path, "ct_000", (0.5, 0.0, 0.0))
    _write_case(tmp_path, "sub_001/phase_00", (0.0, 1.0, 0.0))   # 4D phases are cases too
    out = tmp_path / "results"
    args = ["evaluate", "--pred", str(tmp_path / "pred"), "--truth", str(tmp_path / "truth"), "--out", str(out)]
    assert main(args) == 0
    assert "| metric | LA | LV | WH |" in capsys.readouterr().out
    rows = list(csv.DictReader(open(out / "per_case.csv")))
    assert [(r["case"], r["mesh"]) for r in rows] == [("ct_000", "S"), ("ct_000", "V"), ("sub_001/phase_00", "S"), ("sub_001/phase_00", "V")]
    assert float(rows[0]["hd.LV"]) == pytest.approx(0.5, abs=0.05)
    md = (out / "summary.md").read_text()
    assert "## S mesh, block 3 (2 cases)" in md and "| cap metric | LA-1 |" in md
    js = json.loads((out / "summary.json").read_text())
    assert js["S_block3"]["n_cases"] == 2 and js["S_block3"]["dice"]["WH"]["n"] == 2
    assert js["S_block3"]["dice"]["Myo"]["n"] == 0 and js["S_block3"]["dice"]["Myo"]["mean"] is None
    # refuses to overwrite unless asked; nothing else changes
    assert main(args) == 2
    assert "already exists" in capsys.readouterr().err
    assert main(args + ["--overwrite", "--kinds", "V"]) == 0
    assert len(list(csv.DictReader(open(out / "per_case.csv")))) == 2


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_missing_and_bad_files(tmp_path, capsys):
    _write_case(tmp_path, "a", (0.0, 0.0, 0.0), kinds=("",))
    pred, truth = tmp_path / "pred", tmp_path / "truth"
    with pytest.raises(MissingFileError, match="mesh_S_block3.vtp"):
        evaluate_dirs(pred, truth)
    assert len(evaluate_dirs(pred, truth, kinds=["V"], metrics=["dice"])) == 1
    with pytest.raises(MissingFileError, match="no prediction folder"):
        evaluate_dirs(tmp_path, truth)
    with pytest.raises(MissingFileError, match="nowhere"):
        evaluate_dirs(pred, tmp_path / "nowhere")
    out = tmp_path / "r"
    assert main(["evaluate", "--pred", str(pred), "--truth", str(truth), "--out", str(out)]) == 2
    # the CLI's default block is the last one written (-1): the folder holds no S mesh at all
    assert "holds no predicted S mesh (mesh_S_block<b>.vtp)" in capsys.readouterr().err and not out.exists()
    (pred / "a" / "mesh_block3.vtp").write_bytes(b"not a mesh")
    with pytest.raises(FileFormatError, match="mesh_block3.vtp"):
        evaluate_dirs(pred, truth, kinds=["V"])
    g = heart_mesh()
    g.field_data["heartkit_frame"] = np.array(["grid"])
    with pytest.raises(MismatchError, match="grid"):
        evaluate_case(g, truth_labels(), AFFINE)
    n = heart_mesh()
    pts = np.asarray(n.points).copy()
    pts[5] = np.nan
    n.points = pts
    write_mesh(pred / "a" / "mesh_block3.vtp", n)
    with pytest.raises(MeshError, match=r"mesh_block3.vtp: vertices: 1 vertices have NaN"):
        evaluate_dirs(pred, truth, kinds=["V"])
    n = heart_mesh()
    del n.cell_data["RegionId"], n.point_data["RegionId"]
    with pytest.raises(FileFormatError, match="RegionId"):
        evaluate_case(n, truth_labels(), AFFINE)
    with pytest.raises(InputError, match="truth_labels"):
        evaluate_case(heart_mesh(), truth_labels() * 9, AFFINE)


def test_summary_table_layout():
    rows = [
        {"case": "a", "mesh": "S", "block": 3, "dice.LV": 0.8, "dice.WH": 0.9, "hd.LV": 2.0, "cap_coplanarity.LA-1": 0.2},
        {"case": "b", "mesh": "S", "block": 3, "dice.LV": 0.9, "dice.WH": float("nan"), "hd.LV": 4.0, "cap_coplanarity.LA-1": 0.4},
    ]
    md = summary_table(rows)
    assert "| metric | LV | WH |" in md
    assert "| Dice (%) | 85.00 ± 5.00 | 90.00 ± 0.00 (n=1) |" in md
    assert "| Hausdorff distance (mm) | 3.00 ± 1.00 | – |" in md
    assert "| Cap coplanarity (mm) | 0.300 ± 0.100 |" in md
    s = summary_dict(rows)["S_block3"]
    assert s["dice"]["LV"] == pytest.approx({"mean": 0.85, "std": 0.05, "n": 2})


def test_a_single_case_folder(tmp_path):
    _write_case(tmp_path, "one", (0.0, 0.0, 0.5), kinds=("",))
    rows = evaluate_dirs(tmp_path / "pred" / "one", tmp_path / "truth" / "one", kinds=["V"], metrics=["hd"])
    assert [r["case"] for r in rows] == ["one"]
    assert rows[0]["hd.LV"] == pytest.approx(0.5, abs=0.05)


def test_case_metrics_is_one_result_type():
    from heartkit.metrics import CaseMetrics, mesh_labels
    from heartkit.metrics.voxelize import mesh_to_labels

    lab = truth_labels()
    res = evaluate_case(heart_mesh(), lab, AFFINE, heart_mesh(), metrics=["dice", "hd", "volume_ml"], keep_labels=True)
    assert isinstance(res, CaseMetrics) and list(res) == ["dice", "hd", "volume_ml"] and "assd" not in res
    assert res.dice is res["dice"] and res.assd is None and res.get("assd", {}) == {}
    d = res.to_dict()
    assert list(d) == ["dice", "hd", "volume_ml"] and all(type(v) is dict for v in d.values())
    json.dumps(d)  # plain JSON-able containers (nan allowed as in json.dumps)
    assert res.volume_ml["LV"] == pytest.approx(4 / 3 * np.pi * RADII[3] ** 3 / 1000, rel=0.02)
    assert np.isnan(res.volume_ml["Myo"])
    # the helper under the Dice: the same label map as rasterising by hand
    m = heart_mesh()
    faces = np.asarray(m.faces).reshape(-1, 4)[:, 1:]
    by_hand = mesh_to_labels(np.asarray(m.points), faces, np.asarray(m.point_data["RegionId"]), lab.shape, AFFINE)
    assert np.array_equal(res.pred_labels, by_hand) and np.array_equal(mesh_labels(m, lab.shape, AFFINE), by_hand)
    # the default set is the paper's metrics (what per_case.csv / summary.json hold): no volumes
    assert "volume_ml" not in evaluate_case(heart_mesh(), lab, AFFINE, heart_mesh())
    with pytest.raises(InputError, match="keep_labels"):
        evaluate_case(heart_mesh(), lab, AFFINE, metrics=["hd"], keep_labels=True)


def test_evaluate_and_motion_do_not_import_each_other():
    import ast
    from pathlib import Path

    import heartkit.metrics as hm

    root = Path(hm.__file__).parent
    for a, b in (("motion", "evaluate"), ("motion", "case")):
        tree = ast.parse((root / f"{a}.py").read_text())
        mods = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level == 1}
        assert b not in mods, f"metrics/{a}.py imports .{b}"
