"""Shared pieces of the notebook generators (``make_01.py`` .. ``make_08.py``): cell helpers, citations, a setup cell.

Run a generator from the repository root, e.g. ``.venv/bin/python notebooks/_src/make_06.py``;
it (re)writes the ``.ipynb`` next to this folder with no outputs and ``execution_count`` null.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import nbformat

NOTEBOOKS = Path(__file__).resolve().parents[1]


def md(text: str):
    """A markdown cell (the text is dedented and stripped)."""
    return nbformat.v4.new_markdown_cell(textwrap.dedent(text).strip("\n"))


def code(text: str):
    """A code cell (dedented and stripped, no outputs)."""
    return nbformat.v4.new_code_cell(textwrap.dedent(text).strip("\n"))


def write(cells, name: str) -> Path:
    """Write ``cells`` to ``notebooks/<name>`` (outputs stripped) and return the path.

    ``name`` may sit in a subfolder (``"solutions/07_..._solutions.ipynb"``); cell ids stay stable
    (``nb02-00``, ``nb07s-00`` for a solutions notebook) so regenerating gives no spurious diff.
    """
    nb = nbformat.v4.new_notebook()
    nb.cells = cells
    nb.metadata = {
        "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
        "language_info": {"name": "python"},
    }
    stem = Path(name).name.split("_")[0] + ("s" if "/" in name else "")
    for i, c in enumerate(nb.cells):
        c.id = f"nb{stem}-{i:02d}"
        if c.cell_type == "code":
            c.outputs = []
            c.execution_count = None
    nbformat.validate(nb)
    path = NOTEBOOKS / name
    path.parent.mkdir(exist_ok=True)
    nbformat.write(nb, path)
    return path


#: run time of each course notebook with its defaults on 2 CPU cores, as `make course` measured it (its log:
#: "notebooks/NN_...: ok in N s", kernel start included, the deformation spaces already cached); notebook 03
#: states its own in its header
RUN_MINUTES: dict = {"01": "15 s", "02": "25 s", "04": "20 s", "05": "10 s", "06": "4.5 min", "07": "1 min",
                     "08": "40 s", "09": "1.5 min", "10": "45 s"}


def before_you_start(prerequisites: str, first_run: str, number: str | None = None):
    """The header block every course notebook has after its goals: what to read first, what its first run
    builds and caches, and how long it runs (``RUN_MINUTES[number]``, measured by ``make course``)."""
    minutes = RUN_MINUTES.get(number)
    if minutes is None:
        runtime = ("the last cell prints how long this notebook took with the parameters it ran with; the sizes and "
                   "iteration counts all sit in the cell tagged `parameters` below.")
    else:
        runtime = (f"about {minutes} on 2 CPU cores with the defaults, the deformation spaces already cached "
                   "(measured by `make course`); the last cell prints this run's time. The sizes and iteration "
                   "counts all sit in the cell tagged `parameters` below.")
    return md(f"""
    **Before you start.**

    * *Prerequisites:* {prerequisites}
    * *What the first run builds:* {first_run}
    * *Run time:* {runtime}
    """)


def when_done(number: str, kept_for_exercises: bool = True, settable: bool = True):
    """The course notebook's "When you are done" pair of cells: where its scratch folder ``WORK`` is and how to
    remove it (never removed for the student: the exercises use it)."""
    why = "; the exercises above use it, so it is kept" if kept_for_exercises else ""
    where = " unless you set `WORK` in the parameters" if settable else ""
    return [md(f"""
    ## When you are done

    Everything this notebook wrote sits in its own scratch folder, `WORK` (a temporary folder named
    `heartkit_nb{number}_...`{where}){why}. Remove it when you no longer need it:
    """), code("""
    print("scratch folder:", WORK)
    # shutil.rmtree(WORK)                            # uncomment to remove it
    """)]


def clock_start():
    """The cell right after the parameters that starts the notebook's clock (read by :func:`clock_end`)."""
    return code("""
    import time as _time
    _T0 = _time.perf_counter()                       # this notebook's clock (its last cell reads it)
    """)


def clock_end():
    """The notebook's last cell: how long the run took, with the parameters it ran with."""
    return code("""
    print(f"this notebook ran for {(_time.perf_counter() - _T0) / 60:.1f} min")
    """)


def parameters(text: str):
    """A code cell tagged ``parameters`` (papermill's convention): the notebook's knobs, which a runner may override."""
    c = code(text)
    c.metadata["tags"] = ["parameters"]
    return c


# --------------------------------------------------------------------------- shared cells

import re as _re

METHOD = NOTEBOOKS.parent / "docs" / "method.md"


def cite(name: str) -> str:
    """A citation of the section of ``docs/method.md`` whose heading contains ``name`` (case-insensitive).

    ``"docs/method.md §4"`` when the file has a numbered heading such as ``## 4. Losses`` / ``## 4 · Losses``
    containing ``name``, else ``"docs/method.md, *<name>*"`` (the file, or that section, is not there yet).
    """
    if METHOD.exists():
        for line in METHOD.read_text().splitlines():
            m = _re.match(r"^#{1,4}\s*(?:§\s*)?(\d+(?:\.\d+)*)\.?[)·:\s-]+(.*)$", line.strip())
            if m and name.lower() in m.group(2).lower():
                return f"docs/method.md §{m.group(1)}"
    return f"docs/method.md, *{name}*"


def apply_cites(cells, cites: dict):
    """Replace each placeholder of ``cites`` (``{"{M_LOSSES}": cite("losses"), ...}``) in the markdown cells; returns them."""
    for c in cells:
        if c.cell_type == "markdown":
            for k, v in cites.items():
                c.source = c.source.replace(k, v)
    return cells


#: imports and seeds of notebooks 05-07 (sizes come from the cell tagged ``parameters``)
SETUP_COURSE = '''
%matplotlib inline
import json
import tempfile
from pathlib import Path

import numpy as np
import torch
import matplotlib.pyplot as plt
from IPython.display import Markdown, display

import heartkit
from heartkit.viz import interactive_figure, show_figure  # every figure is shown one of these two ways

ROOT = Path(heartkit.__file__).resolve().parents[1]  # the repository (editable install)
DATA = ROOT / "data_synthetic"                       # the committed synthetic cohort
torch.set_num_threads(THREADS)                       # THREADS: the parameters cell
_ = torch.manual_seed(0)
'''

