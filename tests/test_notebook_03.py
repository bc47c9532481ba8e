"""Notebook 03 (biharmonic coordinates from scratch) and its solutions run top to bottom and check out.

Both run on a shorter line, a coarser square and egg, and fewer handles than their defaults (injected after
the cell tagged ``parameters``).
"""

from __future__ import annotations

import re

import pytest

from nbrun import run_checked

SMALL = {"LINE_NODES": 161, "GRID": 21, "SUBDIVISIONS": 2, "MAX_TET_VOLUME": 0.01, "N_HANDLES": 16}



FLOAT = r"([-+0-9.e]+)"


def _rows(pattern, text, count=3):
    """{k: the other groups as floats} for every line matching ``pattern`` (its first group is k)."""
    rows = {int(m[0]): [float(x) for x in m[1:]] for m in re.findall(pattern, text)}
    assert len(rows) == count, f"expected {count} lines matching {pattern!r}, got {rows}"
    return rows


def _intuition(text):
    """Section 0's claims, from its printed numbers: the line and the square at k = 1, 2, 3."""
    unity = _rows(r"k=(\d): partition of unity, max \|sum_j w_j - 1\|: line " + FLOAT + ", square " + FLOAT, text)
    assert all(max(v) < 1e-6 for v in unity.values())  # all handles' weights sum to one, every k
    line = _rows(r"line,\s+k=(\d): slope jump at the handle " + FLOAT + r" \(\d+ nodes: " + FLOAT
                 + r"\), min weight " + FLOAT + r", largest \|w\| beyond the next handle " + FLOAT, text)
    (j1, f1, m1, b1), (j2, f2, m2, b2), (j3, f3, m3, b3) = line[1], line[2], line[3]
    # k = 1: the hat function, a kink of 1/0.3 + 1/0.25 that refining does not shrink; never below 0, nothing beyond
    assert abs(j1 - (1 / 0.3 + 1 / 0.25)) < 0.05 and abs(f1 - j1) < 0.05 and m1 > -1e-9 and b1 < 1e-9
    # k = 2, 3: the jump is small and halves with the spacing (no kink)
    assert j2 < 0.2 * j1 and j3 < 0.2 * j1 and f2 < 0.6 * j2 and f3 < 0.6 * j3
    # on the line k = 3 overshoots more and spreads further than k = 2
    assert m3 < m2 < 0 and b3 > b2 > 0
    square = _rows(r"square, k=(\d): weight one cell from the handle " + FLOAT + ", half-weight radius " + FLOAT
                   + r" \(\d+x\d+ grid: " + FLOAT + r"\), min weight " + FLOAT
                   + r", mean \|w\| nearer other handles " + FLOAT + r", nodes per row of L\^k (\d+)", text)
    (o1, r1, g1, n1, s1, z1), (o2, r2, g2, _, s2, z2), (o3, r3, g3, _, s3, z3) = square[1], square[2], square[3]
    # k = 1 is a spike: lower one cell away, a half-weight radius that shrinks with the grid, the widest spread
    assert o1 < o2 and o1 < o3 and o2 > 0.95 and g1 < 0.95 * r1 and n1 > -1e-9
    assert abs(g2 - r2) < 0.05 * r2 and abs(g3 - r3) < 0.05 * r3  # k = 2, 3: set by the handles, not the grid
    assert s1 > s2 and s1 > s3
    assert z1 < z2 < z3  # L^3 couples more nodes per row than L^2


def _num(label, text):
    m = re.search(re.escape(label) + r"\s*=?\s*([-+0-9.e]+)", text)
    assert m, f"notebook output lacks {label!r}"
    return float(m.group(1))


@pytest.mark.notebook
def test_notebook_03_runs_and_agrees_with_heartkit():
    _, outs, text = run_checked("03_biharmonic_from_scratch.ipynb", SMALL)
    assert "16 handles" in text and "161 nodes" in text and "21x21 nodes" in text  # the injected parameters
    _intuition(text)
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
    assert float(re.search(r"min weight ([-0-9.]+), largest weight off the handles", text).group(1)) < 0
    # the surface-only version loses linear precision, the volumetric one keeps it
    m = re.search(r"surface, open \(cut\)\s+([0-9.e+-]+)\s+([0-9.e+-]+)", text)
    assert m and float(m.group(1)) < 1e-9 and float(m.group(2)) > 1e-3
    assert _num("k=3: max |heartkit - libigl| =", text) < 1e-6
    assert _num("max |W3_ours - W3_heartkit| =", text) < 1e-8
    pictures = sum("image/png" in o.get("data", {}) for o in outs)
    assert pictures >= 5  # section 0's weights, the slider strip, the negative weights, the open half, the k plot
    widgets = sum("application/vnd.jupyter.widget-view+json" in o.get("data", {}) for o in outs)
    assert widgets >= 2  # the weights' handle slider and the handle-pull slider


@pytest.mark.notebook
def test_notebook_03_solutions_run():
    _, outs, text = run_checked("solutions/03_biharmonic_from_scratch_solutions.ipynb", SMALL)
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
    # exercise 5: closer handles, the biharmonic weight swings further both ways; the harmonic one stays in [0, 1]
    rows = [(float(g), int(k), float(lo), float(hi)) for g, k, lo, hi in
            re.findall(r"gap ([0-9.]+), k=(\d): weight of handle 1 between ([-+0-9.]+) \(at x = [0-9.]+\) and "
                       r"([0-9.]+)", text)]
    bi = sorted((g, lo, hi) for g, k, lo, hi in rows if k == 2)
    assert len(bi) == 4
    for (g_small, lo_small, hi_small), (g_big, lo_big, hi_big) in zip(bi, bi[1:]):
        assert lo_small < lo_big < 0 and hi_small > hi_big  # a smaller gap: a deeper dip and a higher peak
    assert bi[0][2] > 1
    assert all(lo > -1e-9 and hi < 1 + 1e-9 for g, k, lo, hi in rows if k == 1)
    assert sum("image/png" in o.get("data", {}) for o in outs) >= 2
