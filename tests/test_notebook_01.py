"""Notebook 01 (synthetic hearts) runs top to bottom in fast mode and its numbers say what its text says."""

from __future__ import annotations

import re

import pytest

from nbrun import run_notebook


@pytest.mark.notebook
def test_notebook_01_runs():
    nb = run_notebook("01_synthetic_hearts.ipynb", timeout=600)
    outs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outs if o.get("output_type") == "error"]
    text = "\n".join(o.get("text", "") for o in outs)
    m = re.search(r"LV EF measured = ([0-9.]+) \(drawn ([0-9.]+)\)", text)
    assert abs(float(m.group(1)) - float(m.group(2))) < 0.06  # the labels follow the drawn cycle
    m = re.search(r"LV end-diastolic (\d+)-(\d+) mL, end-systolic (\d+)-(\d+) mL", text)
    assert int(m.group(1)) < 110 and int(m.group(2)) > 200 and int(m.group(3)) < 45  # a population, not one heart
    assert "axis codes" in text
    assert "same labels: True" in text
    pictures = sum("image/png" in o.get("data", {}) for o in outs)
    assert pictures >= 9  # slices, 3D view, sliders' first view, CT/MR, cycle plot, crops, caps, population, scanner
