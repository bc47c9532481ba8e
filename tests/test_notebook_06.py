"""Notebook 06 (training on a CPU) and its solutions run top to bottom; the short run learns, the checks hold.

The notebook runs with two training cases at 32^3 for 8 epochs (injected after the cell tagged ``parameters``).
"""

from __future__ import annotations

import re

import pytest

from nbrun import number as _number, run_checked

SMALL = {"TRAIN_CASES": 2, "VAL_CASES": 0, "SIZE": 32, "EPOCHS": 8, "MINUTES": None, "THREADS": 1}


@pytest.mark.notebook
def test_notebook_06_runs_and_the_loss_falls():
    _, outs, text = run_checked("06_training_on_a_cpu.ipynb", SMALL)
    # a sample: image and occupancy on the 64^3 view cube, points in the grid frame
    assert re.search(r"^image +\(1, 64, 64, 64\)", text, flags=re.M)
    lo, hi = (float(x) for x in re.search(r"^gt_points .*range \[([-\d.]+), ([-\d.]+)\]", text, flags=re.M).groups())
    assert -1.0 <= lo < hi <= 1.0
    # augmentation: the moved surfaces stay on the moved labels, the un-moved ones do not
    rows = re.findall(r"^\s+(\d)\s+\|\s+([\d.]+)\s+\|\s+([\d.]+)$", text, flags=re.M)
    assert len(rows) == 3, text
    for _, moved, still in rows:
        assert float(moved) < 0.75 and float(still) > 2 * float(moved), rows
    # the short training run, with the injected sizes: one log line per epoch, and the loss fell
    assert "training on 2 case(s), validating on 0, at 32^3 for up to 8 epochs" in text
    assert len(re.findall(r"^epoch \d+/8: ", text, flags=re.M)) == 8
    m = re.search(r"train loss, epoch 1 -> (\d+): ([\d.e+-]+) -> ([\d.e+-]+)", text)
    assert m and int(m.group(1)) == 8
    assert float(m.group(3)) < float(m.group(2)), m.group(0)
    assert "best.pt" in text and "log.csv" in text
    # the term table: the cap terms do the most work early on
    cop = re.search(r"^\| `b2/coplanar` \| ([\d.e+-]+) \| ([\d.e+-]+) \| ([\d.]+) \|$", text, flags=re.M)
    assert cop and float(cop.group(3)) < 1.0
    # the pretrained model: its recorded scores, and a held-out image meshed and scored
    assert _number(r"recorded whole-heart Dice of S on held-out CT: ([\d.]+)", text) > 0.5
    dice = _number(r"whole-heart Dice ([\d.]+)", text)
    assert 0.5 < dice <= 1.0, text
    pictures = sum("image/png" in o.get("data", {}) for o in outs)
    assert pictures >= 6  # augmentations, two loss-curve figures, contours, two 3D views


@pytest.mark.notebook
def test_notebook_06_solutions_run():
    _, outs, text = run_checked("solutions/06_training_on_a_cpu_solutions.ipynb")
    # exercise 1: without the cap terms the caps do not flatten
    m = re.search(r"coplanar last / first: ([\d.]+) with the cap terms, ([\d.]+) without", text)
    assert m and float(m.group(1)) < 0.9 and float(m.group(2)) > float(m.group(1)) + 0.2, m and m.group(0)
    # exercise 2: the naive normal is off, the inverse transpose is right
    assert _number(r"naive A n: mean ([\d.]+) deg", text) > 5.0
    assert _number(r"transform_points: max ([\d.]+) deg", text) < 0.1
    # exercise 3: the schedule by hand is BudgetCosine's, halfway at half the budget
    assert _number(r"max \|mine - BudgetCosine\| = ([0-9.e+-]+)", text) < 1e-12
    assert "halfway rate at step 100 of 200" in text
    # exercise 4: segmentation is the largest term at the start
    assert "largest at epoch 1: segmentation" in text
    assert sum("image/png" in o.get("data", {}) for o in outs) >= 1
