"""Helpers for the prediction tests: one tiny trained model, built once per test session.

(No tests here.) Real pieces only: a phantom reference subject -> ``build_template`` (100 vertices
per structure, 7 structures) -> ``build_space`` (12 / 40 handles) -> ``heartkit.training.train``
for a few steps on a 2-subject 32^3 phantom cohort. The space is saved in the run folder, where
``Predictor.from_checkpoint`` finds it by the hash the checkpoint records.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

import _training_helpers as T

COUNTS = (12, 40)
HANDLES = [12, 12, 40]
SIZE = 32
STEPS = 3


@dataclass
class Fixture:
    root: Path
    run: Path  # training run folder (best.pt, last.pt, space.npz)
    ckpt: Path  # run / "best.pt"
    space_path: Path
    space: object  # DeformationSpace
    template: object  # Template (grid frame)
    case: Path  # a held-out phantom subject folder (image.nii.gz, truth.vtp, subject.json)
    series: Path  # a 3-phase phantom series folder (phase_00 .. phase_02)


_CACHE: dict = {}


def trained(tmp_path_factory) -> Fixture:
    """The session's tiny trained model (built on first call, about 5 s on one core)."""
    if "fx" in _CACHE:
        return _CACHE["fx"]
    from heartkit.phantom import generate_subject, reference_subject
    from heartkit.phantom.cohort import write_cohort, write_series
    from heartkit.space import build_space
    from heartkit.template import build_template
    from heartkit.training import train

    root = Path(tmp_path_factory.mktemp("prediction"))
    ref = reference_subject("wh", size=64)
    template = build_template(ref.labels, ref.affine, target_vertices=100, caps=ref.caps, name="tiny_wh")
    space = build_space(template, counts=COUNTS, tet_vertices=1000, resolution=32, union_vertices=800)
    run = root / "run"
    run.mkdir()
    space_path = run / "space.npz"
    space.save(space_path)
    train_dir = write_cohort(root / "train", n=2, size=SIZE, seed=0, show_progress=False)
    cfg = T.tiny_config(train_dir, None, space_path, epochs=2, max_steps=STEPS)
    cfg["augment"]["enabled"] = False
    cfg["model"]["handle_counts"] = list(HANDLES)
    train(cfg, run)
    case = generate_subject(77, size=SIZE, modality="ct").write(root / "test" / "case_077")
    series = root / "series"
    write_series(series, seed=78, phases=3, size=SIZE, modality="ct")
    fx = Fixture(root, run, run / "best.pt", space_path, space, template, case, series)
    _CACHE["fx"] = fx
    return fx


def cli(argv, capsys=None):
    """``heartkit ARGV`` as the console command runs it; returns ``(rc, stdout, stderr)``."""
    from heartkit.cli import main

    if capsys is not None:
        capsys.readouterr()
    rc = main([str(a) for a in argv])
    if capsys is None:
        return rc, "", ""
    out, err = capsys.readouterr()
    return rc, out, err


def mesh_arrays(path):
    """``(points (n, 3) float64, faces (f, 3) int64, mesh)`` of a written ``.vtp``."""
    from heartkit.io import read_mesh

    m = read_mesh(path)
    return np.asarray(m.points, np.float64), np.asarray(m.faces).reshape(-1, 4)[:, 1:].astype(np.int64), m


def bbox_iou(a, b) -> float:
    """Intersection over union of the axis-aligned boxes of two ``(n, 3)`` point sets."""
    lo, hi = np.maximum(a.min(0), b.min(0)), np.minimum(a.max(0), b.max(0))
    inter = np.prod(np.clip(hi - lo, 0, None))
    va, vb = np.prod(np.ptp(a, 0)), np.prod(np.ptp(b, 0))
    return float(inter / (va + vb - inter))


__all__ = ["Fixture", "trained", "cli", "mesh_arrays", "bbox_iou", "COUNTS", "HANDLES", "SIZE"]
