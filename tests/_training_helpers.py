"""Helpers for the training tests: a tiny cohort, a tiny deformation space, a tiny config.

(No tests here.) The real ``heartkit.space.build_space`` and ``heartkit.losses`` are used.
"""

from __future__ import annotations

from pathlib import Path


import _data_helpers as H

COUNTS = (12, 12, 24)


_SPACES: dict = {}


def tiny_space(path, counts=COUNTS, target_vertices=90):
    """A two-structure template (LA + LV of the synthetic case, ~180 vertices) and its space, saved to ``path``.

    Built once per (counts, size) in a test session (small tet mesh: about 0.7 s).
    """
    key = (tuple(counts), target_vertices)
    if key in _SPACES:
        _SPACES[key].save(path)
        return _SPACES[key]
    from heartkit.space import build_space
    from heartkit.template import build_template

    lab = H.case_labels()
    A = H.case_affine()
    tpl = build_template(lab, A, target_vertices=target_vertices, structures=[2, 3], smooth_iterations=10, name="tiny")
    space = build_space(tpl, list(counts), k=2, tet_vertices=800, resolution=32, union_vertices=500)
    space.save(path)
    _SPACES[key] = space
    return space


TINY_MODEL = {
    "encoder_widths": [4, 8, 8, 16, 16],
    "decoder_widths": [8, 4, 4, 4],
    "gcn_hidden": [16, 8, 8],
    "gcn_bridge": [8, 8],
    "gcn_res_blocks": 1,
    "fourier_features": 16,
    "handle_counts": list(COUNTS),
    "dropout": 0.3,
}


def tiny_setup(root: Path, n_train=3, n_val=1):
    """Cohorts and a space under ``root``; returns (train_dir, val_dir, space_path)."""
    root = Path(root)
    tr = H.write_cohort(root / "train", n=n_train, seed=0)
    va = H.write_cohort(root / "val", n=n_val, seed=100) if n_val else None
    sp = root / "space.npz"
    tiny_space(sp)
    return tr, va, sp


def tiny_config(train_dir, val_dir, space_path, **train_overrides) -> dict:
    t = {"epochs": 2, "batch_size": 1, "early_stopping": None, "num_threads": 1, "seed": 0,
         "device": "cpu", "checkpoint_every": 0, "val_dice": True}
    t.update(train_overrides)
    return {
        "data": {"train": str(train_dir), "val": str(val_dir) if val_dir else None, "size": 32, "max_points": 300},
        "augment": {"enabled": True, "crop_prob": 0.3, "elastic_prob": 0.5},
        "space": str(space_path),
        "model": dict(TINY_MODEL),
        "optim": {"lr": 1e-3},
        "train": t,
    }


def initial_fingerprint(cfg: dict, space_path) -> str:
    """Parameter fingerprint of the model the trainer builds before any step."""
    from heartkit.nn import HeartDeformNet, ModelConfig
    from heartkit.space import DeformationSpace
    from heartkit.training import resolve_config
    from heartkit.training.ddp import param_fingerprint
    from heartkit.training.build import seed_everything as _seed_everything

    r = resolve_config(cfg)
    _seed_everything(int(r["train"]["seed"]))
    m = HeartDeformNet(ModelConfig.from_dict(r["model"]), DeformationSpace.load(space_path), device="cpu")
    return param_fingerprint(m)
