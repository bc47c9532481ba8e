"""Notebook 07 (evaluating meshes) and its solutions run top to bottom, and their numbers hang together.

The notebook runs on the first cases of each split, scores S only and meshes a 64^3 wide-field phantom
(injected after the cell tagged ``parameters``); the 4D series keeps all its phases.
"""

from __future__ import annotations

import base64
import re

import pytest

from conftest import ROOT
from nbrun import run_checked

SMALL = {"CASES_PER_SPLIT": {"ct": 2, "mr": 1, "ct_cropped": 1}, "KINDS": ("S",), "WIDE_SIZE": 64, "THREADS": 1}


@pytest.mark.notebook
def test_notebook_07_runs_and_its_metrics_are_consistent():
    nb, outs, text = run_checked("07_evaluating_meshes.ipynb", SMALL)
    # the injected case counts were used
    assert "4 images meshed" in text
    # the paper-style tables: a WH column and a whole-heart Dice for CT, MR and cropped CT
    for split in ("CT", "MR", "CT, cropped"):
        assert re.search(rf"### {split}: ", text), split
    header = re.search(r"^\| metric \|.*\| WH \|$", text, flags=re.M)
    assert header, text
    dice_rows = re.findall(r"^\| Dice \(%\) \|(.*)\|$", text, flags=re.M)
    assert len(dice_rows) >= 3
    wh = [float(r.split("|")[-1].split("±")[0]) for r in dice_rows]
    assert all(0.0 < v <= 100.0 for v in wh), wh
    # the same Dice as pretrained/metrics.json recorded, case by case
    same = re.findall(r"whole-heart Dice of S ([\d.]+) here, ([\d.]+) recorded", text)
    assert same and all(abs(float(a) - float(b)) < 2e-3 for a, b in same), same
    # the per-vertex distance map's maximum is the table's Hausdorff distance
    m = re.search(r"LV: max over both directions ([\d.]+) mm = Hausdorff in the table ([\d.]+) mm", text)
    assert m and float(m.group(1)) == pytest.approx(float(m.group(2)), abs=0.011), text
    # caps: the prediction's caps are flatter than the template's domes; both orthogonality forms are reported
    mean = re.search(r"^\| \*\*mean\*\* \| (.*) \|$", text, flags=re.M)
    vals = [float(v.strip().strip("*")) for v in mean.group(1).split("|")]
    assert len(vals) == 9 and vals[1] < vals[0]          # coplanarity: S < template
    m = re.search(r"mean CWO of S: normal form ([\d.]+), centroid form ([\d.]+)", text)
    assert m and float(m.group(2)) < float(m.group(1)) and float(m.group(2)) < 0.1
    # the self-intersection detector sees the deliberate fold
    m = re.search(r"LV: ([\d.]+) % self-intersecting faces as predicted, ([\d.]+) % after folding", text)
    assert m and float(m.group(2)) > float(m.group(1)) + 1.0, m and m.group(0)
    # the 4D sequence: one prediction and one volume row per phase folder
    m = re.search(r"(\d+) phase folders, (\d+) phases predicted, (\d+) volume rows, (\d+) vertices per phase", text)
    assert m and m.group(1) == m.group(2) == m.group(3), m and m.group(0)
    series = ROOT / "data_synthetic" / "ct4d" / "case_000"
    if series.is_dir():
        assert int(m.group(1)) == len(list(series.glob("phase_*/image.nii.gz")))
    ef = re.search(r"LV: EDV ([\d.]+) mL .*?ESV ([\d.]+) mL .*?EF ([\d.]+) %", text)
    assert ef and float(ef.group(2)) <= float(ef.group(1)) and 0.0 < float(ef.group(3)) < 100.0
    # the phase slider: a slider over every phase, its picture drawn (a PNG)
    state = nb.metadata["widgets"]["application/vnd.jupyter.widget-state+json"]["state"]
    sliders = [s["state"] for s in state.values() if s["model_name"] == "IntSliderModel"]
    assert len(sliders) == 1 and sliders[0]["max"] == int(m.group(1)) - 1
    images = [s for s in state.values() if s["model_name"] == "ImageModel"]
    assert len(images) == 1
    png = [b for b in images[0].get("buffers", []) if b["path"] == ["value"]]
    assert png and base64.b64decode(png[0]["data"]).startswith(b"\x89PNG")
    # the wide field: meshing the heart region beats meshing the whole field
    m = re.search(r"whole-heart Dice: whole field ([\d.]+), heart region ([\d.]+)", text)
    assert m and float(m.group(2)) > float(m.group(1))
    # the localiser, step by step: a 48^3 input, a 24^3 probability that finds the heart
    m = re.search(r"localiser: input \((\d+), \d+, \d+\) .*output \((\d+), \d+, \d+\); peak heart probability ([\d.]+), "
                  r"(\d+) output voxels above 0.5", text)
    assert m and int(m.group(2)) * 2 == int(m.group(1)) and float(m.group(3)) > 0.5 and int(m.group(4)) > 0, m
    assert sum("image/png" in o.get("data", {}) for o in outs) >= 8


@pytest.mark.notebook
def test_notebook_07_solutions_run():
    _, outs, text = run_checked("solutions/07_evaluating_meshes_solutions.ipynb", {"THREADS": 1})
    # exercise 1: the normal form of a cone is sin a, its centroid form 0; an oblique axis gives 1 - cos b
    rows = re.findall(r"^\| (\d+)° \| (\d+)° \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|$", text, flags=re.M)
    assert len(rows) == 5
    for a, b, nf, sin_a, cf, one_minus_cos, mine in rows:
        if b == "0":
            assert float(nf) == pytest.approx(float(sin_a), abs=0.01) and float(cf) < 1e-3
        else:
            assert float(cf) == pytest.approx(float(one_minus_cos), abs=0.005) and float(nf) > 0.1
        assert float(mine) == pytest.approx(float(cf), abs=1e-6)
    # exercise 2: the volume by hand is heartkit's, within a few per cent of the label volume
    m = re.search(r"mine ([\d.]+) mL, structure_volumes_ml ([\d.]+) mL, label map ([\d.]+) mL", text)
    assert m and float(m.group(1)) == pytest.approx(float(m.group(2)), abs=0.01)
    assert float(m.group(1)) == pytest.approx(float(m.group(3)), rel=0.05)
    # exercise 3: a spike moves the Hausdorff distance, not ASSD or Dice
    m = re.search(r"Hausdorff ([\d.]+) mm, ASSD ([\d.]+) mm, Dice ([\d.]+)", text)
    assert m and float(m.group(1)) > 9.0 and float(m.group(2)) < 0.1 and float(m.group(3)) > 0.99
    # exercise 4: a subset of the phases never gives a larger EF
    efs = [float(x) for x in re.findall(r"EF from .*: ([\d.]+) %", text)]
    assert len(efs) == 3 and efs[1] <= efs[0] and efs[2] < efs[0] - 3.0
    assert sum("image/png" in o.get("data", {}) for o in outs) >= 1
