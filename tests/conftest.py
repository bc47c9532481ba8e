"""Shared test fixtures."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("HEARTKIT_NO_PROGRESS", "1")
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data" / "heartdeformnets"


@pytest.fixture(scope="session")
def shared_templates() -> Path:
    """The original HeartDeformNets reference templates in ../shared (skip when absent)."""
    if not (SHARED / "wh_template.vtp").exists():
        pytest.skip(f"reference data not found at {SHARED} (it lives beside the checkout, in ../shared)")
    return SHARED


@pytest.fixture()
def one_thread():
    """Run the test on one core (also avoids oversubscribing a shared CI machine)."""
    import torch

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)
