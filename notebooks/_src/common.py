"""Shared pieces of the notebook generators (``make_05.py``, ``make_06.py``): cell helpers and common cells.

Run a generator from the repository root, e.g. ``.venv/bin/python notebooks/_src/make_05.py``;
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
    (``nb07-00``, ``nb07s-00`` for a solutions notebook) so regenerating gives no spurious diff.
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


def parameters(text: str):
    """A code cell tagged ``parameters`` (papermill's convention): the notebook's knobs, which a runner may override."""
    c = code(text)
    c.metadata["tags"] = ["parameters"]
    return c


# --------------------------------------------------------------------------- common cells

#: where the repository and its committed data are (the package is installed editable)
SETUP = '''
%matplotlib inline
import os
from pathlib import Path

import numpy as np
import torch
import matplotlib.pyplot as plt
from IPython.display import Markdown, display

import heartkit
from heartkit._log import fast_mode

FAST = fast_mode()                                  # HEARTKIT_FAST=1: tests and CI shrink everything
ROOT = Path(heartkit.__file__).resolve().parents[1]  # the repository (editable install)
torch.set_num_threads(1 if FAST else 2)
_ = torch.manual_seed(0)
'''

#: data_synthetic/ when it is there, else a tiny cohort written to a temporary folder
DATA = '''
import tempfile

WORK = Path(tempfile.mkdtemp(prefix="{prefix}"))    # everything this notebook writes goes here
DATA = ROOT / "data_synthetic"
if not (DATA / "ct" / "manifest.json").exists():     # no committed cohort yet: make a tiny one
    from heartkit.phantom.cohort import write_cohort
    DATA = WORK / "data"
    print("data_synthetic/ not found: writing a tiny synthetic cohort to", DATA)
    write_cohort(DATA / "ct", n=3, size=64, modality="ct", seed=0, show_progress=False)
    write_cohort(DATA / "mr", n=1, size=64, modality="mr", seed=100, show_progress=False)
    write_cohort(DATA / "ct4d", n=1, size=64, modality="ct", seed=200, phases=10 if not FAST else 6, show_progress=False)
    write_cohort(DATA / "ct_cropped", n=1, size=64, modality="ct", seed=300, crop=True, show_progress=False)
print("fast mode:", FAST, "| data:", DATA, "| scratch:", WORK)
'''

#: the model's deformation space and the pretrained checkpoint, if committed
MODEL = '''
from heartkit.template.defaults import default_space

space = default_space("wh")                          # built on first use, then cached (~5 s once)
SPACE_FILE = WORK / "space.npz"
space.save(SPACE_FILE, compress=False)               # the trainer reads the space from a file
# HEARTKIT_PRETRAINED=/path/to/model.pt points the notebook at another checkpoint of the same space
PRETRAINED = Path(os.environ.get("HEARTKIT_PRETRAINED", ROOT / "pretrained" / "model.pt"))
HAVE_PRETRAINED = PRETRAINED.is_file()
print(space.template.name, space.template.n_vertices, "vertices, handle sets", space.counts)
print("pretrained model:", PRETRAINED if HAVE_PRETRAINED else "not found (a tiny model is trained below instead)")
'''

#: a tiny, fast training config (the notebooks' fallback and notebook 05's short run)
TINY_CONFIG = '''
def tiny_config(train_cases, val_cases, size, epochs, augment=True):
    """A small model on a few cases: minutes on a laptop CPU, seconds in fast mode."""
    return {
        "data": {"train": [str(c) for c in train_cases], "val": [str(c) for c in val_cases] or None,
                 "size": size, "max_points": 1500},
        "space": str(SPACE_FILE),
        "model": {"encoder_widths": [4, 8, 16, 32, 32], "decoder_widths": [16, 8, 4, 4],
                  "gcn_hidden": [32, 16, 8], "gcn_bridge": [16, 8], "gcn_res_blocks": 1,
                  "fourier_features": 32, "dropout": 0.0},
        "augment": {"enabled": bool(augment), "crop_prob": 0.0, "elastic_prob": 0.0},
        "optim": {"lr": 3e-3},
        "train": {"epochs": epochs, "num_threads": 1 if FAST else 2, "monitor": "train_loss",
                  "early_stopping": None, "deterministic": False, "seed": 0},
    }
'''

#: the last cell: the scratch folder holds a copy of the deformation space (~90 MB)
CLEANUP = '''
import shutil

if FAST:                                              # tests and CI: leave nothing behind
    shutil.rmtree(WORK, ignore_errors=True)
else:
    print("scratch folder kept:", WORK, "(about 100 MB; delete it when done)")
'''
