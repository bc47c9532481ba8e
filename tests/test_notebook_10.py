"""Notebook 10 (the paper's study) and its solutions run top to bottom, and their numbers hang together.

The miniature study runs one injected arm beside ours for about a second of training each (injected after the
cell tagged ``parameters``); the committed ``results/study/`` is read when the checkout has it.
"""

from __future__ import annotations

import json
import re

import pytest

from conftest import ROOT
from nbrun import run_checked

SMALL = {"THREADS": 1, "MINI_ARMS": ("ffd",), "MINI_MINUTES": 0.02}
STUDY = ROOT / "results" / "study" / "metrics.json"


@pytest.mark.notebook
def test_notebook_10_runs_its_mini_study_and_reads_the_committed_one():
    _, outs, text = run_checked("10_the_study.ipynb", SMALL)
    # the miniature study trained ours and the injected arm, scored both and wrote its report
    mini = re.findall(r"^(ours|ffd)\s*: WH Dice CT ([\d.]+), MR ([\d.]+); (\d+) steps", text, flags=re.M)
    assert sorted(a for a, *_ in mini) == ["ffd", "ours"] and all(int(st) >= 1 for *_, st in mini), mini
    assert all(0.0 <= float(ct) <= 1.0 and 0.0 <= float(mr) <= 1.0 for _, ct, mr, _ in mini)
    assert re.search(r"report: .*mini_study/report.md", text)
    assert re.search(r"this notebook ran for [\d.]+ min", text)
    if STUDY.exists():  # the committed study is read, its findings shown, its figures drawn
        assert "made by: heartkit study" in text and "Paper:" in text and "Here:" in text
        arms = json.loads(STUDY.read_text())["arms"]
        assert all(f"| {name} |" in text for name in arms), sorted(arms)
        assert sum("image/png" in o.get("data", {}) for o in outs) >= 1


@pytest.mark.notebook
def test_notebook_10_solutions_run():
    _, outs, text = run_checked("solutions/10_the_study_solutions.ipynb", {"THREADS": 1})
    if not STUDY.exists():
        return
    sm = json.loads(STUDY.read_text())
    # exercise 1: scipy's paired tests on the committed evaluations give the p values metrics.json recorded
    m = re.search(r"(\d+) subjects: t-test p ([\d.e+-]+) \(metrics.json ([\d.e+-]+)\), "
                  r"Wilcoxon p ([\d.e+-]+) \(metrics.json ([\d.e+-]+)\)", text)
    assert m, text[-2000:]
    assert int(m.group(1)) == sm["n_test"]["ct"]
    # both sides print 4 significant digits of the same computation
    assert float(m.group(2)) == pytest.approx(float(m.group(3)), rel=1e-3)
    assert float(m.group(4)) == pytest.approx(float(m.group(5)), rel=1e-3)
    # exercise 2: one row per arm, ours at 1.00x its own steps
    rows = re.findall(r"^(\S+)\s+(\d+) steps, ([\d.]+) s per step, ([\d.]+)x ours' steps", text, flags=re.M)
    assert {r[0] for r in rows} == set(sm["arms"])
    assert dict((r[0], float(r[3])) for r in rows)["ours"] == pytest.approx(1.0)
