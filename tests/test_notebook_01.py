"""Notebook 01 (synthetic hearts) and its solutions run top to bottom, and their numbers say what the text says.

Both run on a coarser grid, fewer phases and fewer population draws than their defaults (injected after the
cell tagged ``parameters``).
"""

from __future__ import annotations

import re

import pytest

from nbrun import run_checked

SMALL = {"SIZE": 40, "PHASES": 6, "N_POPULATION": 300}


@pytest.mark.notebook
def test_notebook_01_runs():
    _, outs, text = run_checked("01_synthetic_hearts.ipynb", SMALL)
    assert "size 40^3" in text  # the injected parameters were used
    m = re.search(r"LV EF measured = ([0-9.]+) \(drawn ([0-9.]+)\)", text)
    assert m and abs(float(m.group(1)) - float(m.group(2))) < 0.06  # the labels follow the drawn cycle
    m = re.search(r"LV end-diastolic (\d+)-(\d+) mL, end-systolic (\d+)-(\d+) mL over (\d+) subjects", text)
    assert m and int(m.group(5)) == 300
    assert int(m.group(1)) < 110 and int(m.group(2)) > 200 and int(m.group(3)) < 45  # a population, not one heart
    assert "axis codes" in text
    assert "same labels: True" in text
    pictures = sum("image/png" in o.get("data", {}) for o in outs)
    assert pictures >= 8  # slices, 3D view, CT/MR, cycle plot, crops, caps, population, scanner
    widgets = sum("application/vnd.jupyter.widget-view+json" in o.get("data", {}) for o in outs)
    assert widgets >= 1  # the seed and phase sliders


@pytest.mark.notebook
def test_notebook_01_solutions_run():
    _, outs, text = run_checked("solutions/01_synthetic_hearts_solutions.ipynb", SMALL)
    # exercise 1: V_ES = V_ED (1 - EF) holds on the label map
    m = re.search(r"relative error of the prediction from the measured ED volume: ([0-9.]+)%", text)
    assert m and float(m.group(1)) < 3.0
    # exercise 2: the measured volume wanders by little between grids
    m = re.search(r"spread over the grids: [0-9.]+ mL \(([0-9.]+)%\)", text)
    assert m and float(m.group(1)) < 5.0
    # exercise 3: the cycle law written by hand predicts the measured curve
    m = re.search(r"largest relative difference ([0-9.]+)% at phase", text)
    assert m and float(m.group(1)) < 5.0
    assert sum("image/png" in o.get("data", {}) for o in outs) >= 1
