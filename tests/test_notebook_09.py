"""Notebook 09 (bringing your own labelled scans) and its solutions run top to bottom; what they show holds.

The notebook runs with its phantom scans at their defaults (the template step needs one label map that gives
seven genus-0 surfaces, which the default seeds and render size guarantee) and a fine-tuning run of two epochs
(injected after the cell tagged ``parameters``). Its values are read from the executed notebook (a capture cell).
"""

from __future__ import annotations

import re

import pytest

from nbrun import captured, number as _number, run_checked

SMALL = {"EPOCHS": 2, "MINUTES": None}

#: how much the held-out whole-heart Dice may fall after fine-tuning. Two epochs (six steps, batch 1, augmented)
#: at a small learning rate move the pretrained weights only a little: the held-out Dice moves by about a point
#: either way from run to run. A larger drop means the run damaged the model (another space, modality or a far
#: too large learning rate), which is what this guards against.
DICE_TOLERANCE = 0.02

CAPTURE = {
    "found": "[c.name for c in FOUND]",
    "truths": "[c.truth for c in FOUND]",
    "case_ids": "CASE_IDS",
    "held_out": "HELD_OUT.name",
    "structures": "list(my_template.structures)",
    "caps": "len(my_template.caps)",
    "rest": "REST",
    "ceiling": "CEILING",
    "loss_before": "LOSS_BEFORE",
    "loss_after": "LOSS_AFTER",
    "train_first": "rows[0]['train_loss']",
    "train_last": "rows[-1]['train_loss']",
    "epochs": "len(rows)",
    "dice_before": "DICE_BEFORE",
    "dice_after": "DICE_AFTER",
    "init": "summary['init']",
}


@pytest.mark.notebook
def test_notebook_09_runs_and_fine_tunes():
    nb, outs, text = run_checked("09_your_own_scans.ipynb", SMALL, capture=CAPTURE)
    v = captured(nb)
    # section 1: the flat layout written by the notebook is what the kit's discovery finds, without truth meshes
    assert v["found"] == v["case_ids"] and len(v["found"]) == 4, v["found"]
    assert v["truths"] == [None] * 4
    assert v["held_out"] == v["found"][-1]
    assert "axes LPS" in text and "p03 label values now: [0, 205, 420, 500, 550, 600, 820, 850]" in text
    # section 2: the template built from the notebook's labels has the seven structures, and caps
    assert v["structures"] == [1, 2, 3, 4, 5, 6, 7]
    assert v["caps"] >= 1
    # section 3: the fitted handles are far better than the template at rest, on every case
    for case in v["found"]:
        assert v["ceiling"][case] > v["rest"][case] + 0.15, (case, v["rest"][case], v["ceiling"][case])
        assert v["ceiling"][case] > 0.85
    # section 4: a fine-tuning run from the pretrained weights, two epochs; the loss fell or the Dice held
    assert v["init"].endswith("pretrained/model.pt") and v["epochs"] == 2
    assert 0.5 < v["dice_before"] <= 1.0 and 0.5 < v["dice_after"] <= 1.0
    fell = v["loss_after"] < v["loss_before"] or v["train_last"] < v["train_first"]
    assert fell or v["dice_after"] >= v["dice_before"] - DICE_TOLERANCE, v
    assert v["dice_after"] >= v["dice_before"] - 2 * DICE_TOLERANCE, v   # and never much worse, whatever the loss
    # the numbers the prose points at are printed by the cells
    assert _number(r"pretrained ([\d.]+) -> fine-tuned", text) == pytest.approx(v["dice_before"], abs=1e-3)
    assert re.search(r"held-out loss, before -> after fine-tuning: [\d.e+-]+ -> [\d.e+-]+", text)
    pictures = sum("image/png" in o.get("data", {}) for o in outs)
    assert pictures >= 5  # planes, template 3D, fitted contours, loss curve, fine-tuned contours


@pytest.mark.notebook
def test_notebook_09_solutions_run():
    nb, outs, text = run_checked("solutions/09_your_own_scans_solutions.ipynb")
    # exercise 1: both layouts give the same cases and files
    assert "same cases, same files: True" in text
    # exercise 2: the 600 set adds to the coarse fit
    assert _number(r"whole-heart gain from the 600 set: ([+-][\d.]+)", text) > 0.0
    # exercise 3: the unknown value is refused by name, and the cleaned labels fit
    assert re.search(r"InputError: labels: unknown label values \[[\d, ]*\b9\]", text), text
    assert _number(r"after mapping 9 -> 0: .*whole-heart Dice ([\d.]+)", text) > 0.8
