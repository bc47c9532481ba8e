"""Notebook 02 (building a template) and its solutions run top to bottom, and their numbers say what the text says.

Both run with fewer vertices and smoothing iterations than their defaults (injected after the cell tagged
``parameters``); the label map keeps its 128^3, 1.4 mm voxels, at which ``caps="auto"`` finds all nine caps.
"""

from __future__ import annotations

import re

import pytest

from nbrun import number as _number, run_checked

SMALL = {"SIZE": 128, "TARGET_VERTICES": 400, "SMOOTH_ITERATIONS": 20}


@pytest.mark.notebook
def test_notebook_02_runs_and_its_checks_hold():
    _, outs, text = run_checked("02_building_a_template.ipynb", SMALL)
    # the injected parameters were used
    assert "decimated: 400 vertices (target 400)" in text
    # one structure by hand = the library's structure_surface, a closed genus-0 surface
    assert "same surface as structure_surface: True" in text
    assert re.search(r"closed True, manifold True, oriented True, outward True, components 1, genus 0", text)
    assert "check_template: every structure closed, manifold, outward, genus 0: True" in text
    # the grid frame formula reproduces the template's vertices
    assert _number(r"max \|\(x - c\) / \(e/2\) - template\.vertices\| = ([0-9.e+-]+)", text) < 1e-6
    # caps: world file and original01 file grow the same caps; 2u - 1 puts them far off
    assert "same caps: True" in text
    assert _number(r"g = 2u - 1: centres ([0-9.]+) to", text) > 10.0
    assert _number(r"with the axes flipped back still [0-9.]+ to ([0-9.]+) mm", text) < 3.0
    # auto caps: all nine, each within 2 mm of the phantom's true centre; the CLI writes the same template
    assert "auto caps: 9 found, 9 of the phantom's 9 true caps; missed: none" in text
    assert _number(r"auto caps within ([0-9.]+) mm of the true centres", text) < 2.0
    m = re.search(r"LA: (\d+) flat patches facing background, (\d+) accepted as caps", text)
    assert m and int(m.group(1)) > 4 and int(m.group(2)) == 4
    assert "caps (from auto: flat vessel ends of the labels)" in text
    assert "the file holds the template built here, with the auto caps: True" in text
    pictures = sum("image/png" in o.get("data", {}) for o in outs)
    assert pictures >= 10  # slices, blur, 4 steps, template, caps x3, 2u-1 plot, candidates, wall rings


@pytest.mark.notebook
def test_notebook_02_solutions_run():
    _, outs, text = run_checked("solutions/02_building_a_template_solutions.ipynb", SMALL)
    # exercise 1: a wider blur shrinks the aorta by a few per cent, as the curvature estimate predicts
    m = re.search(r"Ao: sigma 0.75 -> 1.5 predicted ([+-][0-9.]+) mL .*measured ([+-][0-9.]+) mL", text)
    assert m and float(m.group(2)) < 0 and abs(float(m.group(1)) - float(m.group(2))) < 0.5 * abs(float(m.group(2)))
    # exercise 2: a smaller max_angle grows fewer cap faces
    faces = [int(x) for x in re.findall(r"max_angle \d+: +(\d+) cap faces", text)]
    assert len(faces) == 3 and faces[0] > faces[1] > faces[2] > 0
    # exercise 3: the hand-picked centre grows (nearly) the same cap as the caps file's
    assert _number(r"\(Jaccard\) ([0-9.]+)", text) > 0.7
    # exercise 4: the flatness implemented by hand is heartkit's, and every candidate sits on a flat seed
    assert _number(r"max difference to heartkit's mean normals: ([0-9.e+-]+)", text) < 1e-9
    m = re.search(r"within R of the centre: (\d+) of (\d+)", text)
    assert m and m.group(1) == m.group(2)
    assert sum("image/png" in o.get("data", {}) for o in outs) >= 3
