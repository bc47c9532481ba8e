"""Notebook 03 (exploring handle deformation) runs in fast mode and its numbers say what its text says."""

from __future__ import annotations

import json

import pytest

from nbrun import run_notebook


@pytest.mark.notebook
def test_notebook_03_runs():
    nb = run_notebook("03_exploring_handle_deformation.ipynb", timeout=600)
    outs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    text = "\n".join(o.get("text", "") for o in outs)
    pngs = [o for o in outs if "image/png" in o.get("data", {})]
    # static pictures: the explorer, two comparison figures, the LV swap (the original release's LV template is
    # interoperability, tested in tests/test_space_shared.py)
    assert len(pngs) >= 4
    line = next(ln for ln in text.splitlines() if ln.startswith("SUMMARY "))
    s = json.loads(line[len("SUMMARY "):])
    assert s["fast"] is True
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
    assert "original" not in s  # no part of the notebook reads ../shared
