"""Notebook 04 (exploring handle deformation) and its solutions run, and their numbers say what the text says.

Both run on a coarser tet mesh, k = 3 with 75 handles only and no extra fine lattice (injected after the
cell tagged ``parameters``). The test reads the tables from the executed notebook's own variables
(``nbrun.captured``), not from a file the notebook writes for it.
"""

from __future__ import annotations

import re

import pytest

from nbrun import captured, run_checked

SMALL = {"TET_VERTICES": 5000, "UNION_RESOLUTION": 64, "UNION_VERTICES": 3000, "K3_COUNTS": (75,), "FIT_LATTICE": 0}


#: the notebook's tables, read from its kernel after the last cell
TABLES = {"parameters": '{"tet_vertices": TET_VERTICES, "k3_counts": list(K3_COUNTS), "fit_lattice": FIT_LATTICE}',
          "locality": "locality", "fit": "fit", "weights": "weights_stats",
          "lv_swap": '{"linear_precision": lv_space.meta["linear_precision"], "same_P_diff_mm": swap_diff}'}


@pytest.mark.notebook
def test_notebook_04_runs():
    nb, outs, text = run_checked("04_exploring_handle_deformation.ipynb", SMALL, capture=TABLES)
    pngs = [o for o in outs if "image/png" in o.get("data", {})]
    # pictures: the explorer, two comparison figures, the LV swap (the original release's LV template is
    # interoperability, tested in tests/test_space_shared.py)
    assert len(pngs) >= 4
    assert "SUMMARY" not in text
    s = captured(nb)
    assert s["parameters"]["tet_vertices"] == 5000 and s["parameters"]["k3_counts"] == [75]
    loc = s["locality"]
    b75, f64 = loc["biharmonic k=2, 75"], loc["FFD 4x4x4 (64)"]
    b600, f512 = loc["biharmonic k=2, 600"], loc["FFD 8x8x8 (512)"]
    # a handle is a template vertex near the apex and owns most of it; an FFD control floats off the surface
    assert b75["w_apex"] > 0.5 > f64["w_apex"]
    assert b75["control_to_apex_mm"] < f64["control_to_apex_mm"]
    # locality: pulling one handle moves fewer vertices and leaks less into far chambers than one FFD control
    assert b75["moved_pct"] < f64["moved_pct"] and b600["moved_pct"] < f512["moved_pct"]
    assert b75["far_mm"] < f64["far_mm"]
    assert b600["moved_pct"] < b75["moved_pct"]
    # 600 handles: each weight function has a smaller support than with 75
    w = s["weights"]
    assert w["biharmonic k=2, 600"]["support_pct"] < w["biharmonic k=2, 75"]["support_pct"]
    assert min(v["min"] for v in w.values()) < 0  # biharmonic weights go negative
    # more controls fit every target at least as well
    for t in ("apex bump", "LV dilation"):
        assert s["fit"]["biharmonic k=2, 600"][t]["rms"] <= s["fit"]["biharmonic k=2, 75"][t]["rms"] + 1e-9
        assert s["fit"]["FFD 8x8x8 (512)"][t]["rms"] <= s["fit"]["FFD 4x4x4 (64)"][t]["rms"] + 1e-9
    # the template swap keeps linear precision and deforms the LV exactly like the whole heart's LV rows
    assert max(s["lv_swap"]["linear_precision"].values()) < 1e-9
    assert s["lv_swap"]["same_P_diff_mm"] < 1e-9


@pytest.mark.notebook
def test_notebook_04_solutions_run():
    nb, outs, text = run_checked("solutions/04_exploring_handle_deformation_solutions.ipynb", SMALL)
    # exercise 1: k = 3 spreads further than k = 2; the apex handle is the apex vertex
    r = {int(k): (float(a), float(b), float(w)) for k, a, b, w in
         re.findall(r"k=(\d), 75 handles: moved ([0-9.]+) %, far ([0-9.]+) mm, grad [0-9.]+, W\[apex, handle\] ([0-9.]+)", text)}
    assert r[3][0] > r[2][0] and r[3][1] > r[2][1] and r[2][2] > 0.99
    # exercise 2: a rigid motion of the controls is the same rigid motion of the mesh, in every space
    errs = [float(x) for x in re.findall(r"max \|W R\(P0\) - R\(V0\)\| = ([0-9.e+-]+) mm", text)]
    assert len(errs) == 3 and max(errs) < 1e-6
    # exercise 3: Bernstein weights by hand are heartkit's, with partition of unity and linear precision
    m = re.search(r"max \|W_mine - W_heartkit\| = ([0-9.e+-]+)", text)
    assert m and float(m.group(1)) < 1e-12
    m = re.search(r"max \|W 1 - 1\| = ([0-9.e+-]+) \| linear precision \(mm\): ([0-9.e+-]+)", text)
    assert m and float(m.group(1)) < 1e-12 and float(m.group(2)) < 1e-9
    # exercise 4: the handles fitted to a phantom's truth: far above the template at rest, 600 above 75
    wh = {k.strip(): float(v) for k, v in re.findall(r"^(.+?)\s+WH Dice ([0-9.]+) \|", text, flags=re.M)}
    assert wh["75+600 handles"] > wh["75 handles"] > wh["template at rest"] + 0.2, wh
    assert wh["75+600 handles"] > 0.9, wh
