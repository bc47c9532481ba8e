"""Notebook 03 (biharmonic coordinates from scratch) and its solutions run top to bottom and check out.

Both run on a coarser egg with fewer handles than their defaults (injected after the cell tagged
``parameters``).
"""

from __future__ import annotations

import re

import pytest

from nbrun import run_checked

SMALL = {"SUBDIVISIONS": 2, "MAX_TET_VOLUME": 0.01, "N_HANDLES": 16}


def _run(name):
    nb, outs, text = run_checked(name, SMALL)
    return outs, text


def _num(label, text):
    m = re.search(re.escape(label) + r"\s*=?\s*([-+0-9.e]+)", text)
    assert m, f"notebook output lacks {label!r}"
    return float(m.group(1))


@pytest.mark.notebook
def test_notebook_03_runs_and_agrees_with_heartkit():
    outs, text = _run("03_biharmonic_from_scratch.ipynb")
    assert "16 handles" in text  # the injected parameters were used
    # the energy assembled in the notebook is heartkit's, term for term, for k = 2 and k = 3
    assert _num("max |A2_ours - A2_heartkit| =", text) < 1e-10
    assert _num("max |A3_ours - A3_heartkit| =", text) < 1e-10
    # the naive energy charges linear functions, the facet energy does not
    naive = re.search(r"naive Lv\^T Mv\^-1 Lv : \|A \[1 x y z\]\| / \|A\| = \[([^\]]+)\]", text)
    assert naive and max(float(x) for x in naive.group(1).split()) > 1e-3
    # the hand-built closed form matches the library, and the library matches libigl
    assert _num("max |W_ours - W_heartkit| =", text) < 1e-8
    assert _num("max |W_heartkit - W_libigl| =", text) < 1e-6
    assert _num("max |W[H] - I|           :", text) < 1e-12
    assert _num("max |W 1 - 1|            :", text) < 1e-9
    assert _num("linear precision / diag  :", text) < 1e-9
    # the pull is linear in the offset and the handle moves by exactly its offset
    assert _num("max |u(0.30) - 2 u(0.15)| =", text) < 1e-9
    assert abs(_num("largest displacement at amount 0.30:", text) - 0.3) < 1e-3
    assert _num("min weight", text) < 0  # weights go negative
    # the surface-only version loses linear precision, the volumetric one keeps it
    m = re.search(r"surface, open \(cut\)\s+([0-9.e+-]+)\s+([0-9.e+-]+)", text)
    assert m and float(m.group(1)) < 1e-9 and float(m.group(2)) > 1e-3
    assert _num("k=3: max |heartkit - libigl| =", text) < 1e-6
    assert _num("max |W3_ours - W3_heartkit| =", text) < 1e-8
    pictures = sum("image/png" in o.get("data", {}) for o in outs)
    assert pictures >= 4  # the slider strip, the negative weights, the open half's error, the k plot
    widgets = sum("application/vnd.jupyter.widget-view+json" in o.get("data", {}) for o in outs)
    assert widgets >= 1  # the handle-pull slider


@pytest.mark.notebook
def test_notebook_03_solutions_run():
    outs, text = _run("solutions/03_biharmonic_from_scratch_solutions.ipynb")
    # exercise 1: twice the handles, a smaller support and less far displacement
    rows = re.findall(r"handles: support of the tip weight ([0-9.]+)%, largest displacement more than 0.6 "
                      r"from the tip ([0-9.]+)", text)
    assert len(rows) == 2 and float(rows[1][0]) < float(rows[0][0]) and float(rows[1][1]) < float(rows[0][1])
    # exercise 2: k = 3 has the wider support and the deeper negative lobe
    k = {int(a): (float(b), float(c)) for a, b, c in
         re.findall(r"k=(\d): support of the tip weight ([0-9.]+)%, min of W\[:, j\] ([-+0-9.]+)", text)}
    assert k[3][0] > k[2][0] and k[3][1] < k[2][1] < 0
    # exercise 3: the naive energy keeps partition of unity, loses linear precision
    m = re.search(r"naive Lv\^T Mv\^-1 Lv : max \|W 1 - 1\| = ([0-9.e+-]+), linear precision / diag = ([0-9.e+-]+)", text)
    assert m and float(m.group(1)) < 1e-9 and float(m.group(2)) > 1e-3
    # exercise 4: keeping the boundary facets breaks linear precision
    m = re.search(r"linear precision / diag: with boundary facets ([0-9.e+-]+), without ([0-9.e+-]+)", text)
    assert m and float(m.group(1)) > 1e-3 and float(m.group(2)) < 1e-9
    assert sum("image/png" in o.get("data", {}) for o in outs) >= 1
