"""Notebook 05 (inside the network) and its solutions run top to bottom, and their numbers say what the text says.

Both run with a smaller input and fewer handles than their defaults (injected after the cell tagged ``parameters``).
"""

from __future__ import annotations

import base64
import re

import pytest

from nbrun import number as _number, run_checked

SMALL = {"SIZE": 32, "COUNTS": (25, 100), "SLIDER_STEPS": 4, "THREADS": 1}


def _slider_picture(nb, slider_model: str) -> bytes:
    """The PNG of the notebook's ``ipywidgets.Image`` (asserting a ``slider_model`` widget is there too)."""
    state = nb.metadata["widgets"]["application/vnd.jupyter.widget-state+json"]["state"]
    assert any(m["model_name"] == slider_model for m in state.values())
    images = [m for m in state.values() if m["model_name"] == "ImageModel"]
    assert len(images) == 1
    buf = [b for b in images[0].get("buffers", []) if b["path"] == ["value"]]
    assert buf, images[0]
    return base64.b64decode(buf[0]["data"])


def _table(text: str) -> dict:
    """The displacement table of section 5: ``{(kind, t): {term: value}}``."""
    head = re.search(r"^\| displacement \| t \| (.*) \|$", text, flags=re.M)
    assert head, "no displacement table"
    cols = [c.strip() for c in head.group(1).split("|")]
    rows = {}
    for m in re.finditer(r"^\| ([a-z0-9 ()]+) \| ([\d.]+) \| (.*) \|$", text, flags=re.M):
        vals = [float(v) for v in m.group(3).split("|")]
        rows[(m.group(1), float(m.group(2)))] = dict(zip(cols, vals))
    return rows


@pytest.mark.notebook
def test_notebook_05_runs_and_its_checks_hold():
    nb, outs, text = run_checked("05_inside_the_network.ipynb", SMALL)
    # the injected parameters were used: the smaller handle sets
    assert "handle sets [25, 100]" in text
    # the template as its own ground truth: the point and normal terms are 0
    assert "'b0/point_V': 0.0" in text
    # the frame check printed a zero-ish error at every level
    errs = [float(x) for x in re.findall(r"max \|sampled - vertex coordinate\| = ([0-9.e+-]+)", text)]
    assert len(errs) == 5 and max(errs) < 1e-5, errs
    # V = W S[handles], exactly, and W is the identity on handle rows
    assert _number(r"max \|V - W S\[handles\]\| += ([0-9.e+-]+)", text) < 1e-5
    assert _number(r"max \|V\[handles\] - S\[handles\]\| = ([0-9.e+-]+)", text) < 1e-5
    # Chebyshev: T_k reaches more vertices with k; the low-pass filter smooths
    reach = [int(x) for x in re.findall(r"T_\d delta reaches (\d+) vertices", text)]
    assert reach[0] == 1 and reach[0] < reach[1] < reach[2], reach
    m = re.search(r"roughness mean \|L x\|: noisy ([\d.]+) -> after \d+ filters ([\d.]+)", text)
    assert m and float(m.group(2)) < 0.2 * float(m.group(1))
    # the shift sweep: the point term grows, stays under its 2 delta^2 bound
    shifts = re.findall(r"delta ([\d.]+): point ([\d.]+)", text)
    assert len(shifts) == 6 and float(shifts[0][1]) == 0.0
    for d, p in shifts[1:]:
        assert 0.0 < float(p) <= 2 * float(d) ** 2 + 1e-6
    # caps: flattening zeroes coplanarity, a tilt keeps it zero and breaks orthogonality
    m = re.search(r"tilt : coplanarity ([\d.]+) -> ([\d.]+), orthogonality ([\d.]+) -> ([\d.]+)", text)
    # a 60-degree tilt leans the cap normal towards the wall by construction: the rise is tenths, against
    # rounding and BLAS differences of 1e-6, so 0.05 is a margin no machine can cross by accident
    assert m and float(m.group(2)) < 1e-3 and float(m.group(4)) > float(m.group(3)) + 0.05
    # consistency ~ 3 sigma^2
    cons = re.search(r"consistency: \[([^\]]+)\] \| 3 sigma\^2: \[([^\]]+)\]", text)
    a, b = ([float(v) for v in g.split()] for g in cons.groups())
    assert a[-1] == pytest.approx(b[-1], rel=0.15)
    # the displacement slider's table: 0 at t = 0, growing with t; smooth stays consistent, rough tilts normals
    rows = _table(text)
    assert len(rows) == 12
    for kind in ("block 1 (untrained)", "smooth (handles)", "rough (per vertex)"):
        p = [rows[(kind, t)]["point_S"] for t in (0.0, 0.5, 1.0, 2.0)]
        assert p[0] == 0.0 and p[0] < p[1] < p[2] < p[3], (kind, p)
        assert rows[(kind, 0.0)]["consistency"] < 1e-9
    assert max(rows[("smooth (handles)", t)]["consistency"] for t in (0.5, 1.0, 2.0)) < 1e-9
    assert rows[("rough (per vertex)", 1.0)]["consistency"] > 1e-5
    assert rows[("rough (per vertex)", 1.0)]["normal_S"] > 3 * rows[("smooth (handles)", 1.0)]["normal_S"]
    # the slider itself: a widget, with the bar chart drawn into its picture (a PNG)
    assert any("application/vnd.jupyter.widget-view+json" in o.get("data", {}) for o in outs)
    assert _slider_picture(nb, "FloatSliderModel").startswith(b"\x89PNG")
    assert sum("image/png" in o.get("data", {}) for o in outs) >= 9


@pytest.mark.notebook
def test_notebook_05_solutions_run():
    _, outs, text = run_checked("solutions/05_inside_the_network_solutions.ipynb", {"COUNTS": (25, 100), "SIZE": 32, "THREADS": 1})
    # exercise 1: only the middle axis survives the unflipped order
    err = {a: (float(s), float(n)) for a, s, n in
           re.findall(r"channel ([ijk]): sample_features error ([0-9.e+-]+), unflipped grid_sample error ([0-9.]+)", text)}
    assert set(err) == {"i", "j", "k"} and all(s < 1e-5 for s, _ in err.values())
    assert err["j"][1] < 1e-4 and err["i"][1] > 0.1 and err["k"][1] > 0.1
    # exercise 2: the reach grows ring by ring
    reach = [int(x) for x in re.findall(r"T_\d delta reaches +(\d+) vertices", text)]
    assert len(reach) == 5 and all(a < b for a, b in zip(reach, reach[1:]))
    # exercise 3: the hand-written coplanarity is heartkit's
    assert _number(r"largest difference to heartkit.losses.cap_coplanarity: ([0-9.e+-]+)", text) < 1e-5
    # exercise 4: the combination's factors and the t^2 slope
    m = re.search(r"P halved: x([\d.]+) \(2\^-0.3 = ([\d.]+)\); both halved: x([\d.]+) \(2\^-0.76 = ([\d.]+)\)", text)
    assert m and float(m.group(1)) == pytest.approx(float(m.group(2)), abs=2e-3)
    assert float(m.group(3)) == pytest.approx(float(m.group(4)), abs=2e-3)
    assert 1.5 < _number(r"slope of log point_S against log t: ([\d.]+)", text) < 2.2
    assert sum("image/png" in o.get("data", {}) for o in outs) >= 1
