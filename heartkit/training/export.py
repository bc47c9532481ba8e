"""A finished training run as a model folder (what ``pretrained/`` holds): weights-only ``model.pt`` and its records."""

from __future__ import annotations

import shutil
from pathlib import Path
from ..io.atomic import atomic_dir, atomic_path, atomic_write_json
from ..nn.checkpoint import read_checkpoint

__all__ = ["MODEL_KEYS", "export_run"]

#: what a weights-only model.pt keeps of a training checkpoint (no optimiser, schedule or RNG state)
MODEL_KEYS = ("kind", "version", "config", "state_dict", "space_hash", "template_hash", "handle_counts")


def export_run(run_dir, dest, metrics: dict, extras=(), keep=("README.md", "localiser.pt"),
               checkpoint: str = "best.pt") -> Path:
    """Write ``dest``: ``model.pt`` (the run's ``checkpoint``, weights only), its ``config.yaml``, ``log.csv``,
    ``loss_curve.png``, ``metrics.json`` (``metrics``), and ``extras`` (files or folders) copied in.

    ``dest`` is replaced as a whole, atomically; the files named in ``keep`` that are already in
    ``dest`` (its documentation, a localiser) survive.

    Args:
        run_dir: a training run folder (:func:`heartkit.training.train`'s ``out_dir``).
        dest: the model folder to write. metrics: JSON-able numbers for ``metrics.json``.
        extras: paths to copy into ``dest`` under their own names (a report, a figures folder).
        keep: names in ``dest`` to carry over. checkpoint: which checkpoint of the run.
    Returns:
        ``dest``.
    """
    import torch

    run_dir, dest = Path(run_dir), Path(dest)
    payload = read_checkpoint(run_dir / checkpoint)
    model = {k: payload[k] for k in MODEL_KEYS if k in payload}
    with atomic_dir(dest, overwrite=True) as tmp:
        with atomic_path(tmp / "model.pt") as p:
            torch.save(model, p)
        for f in ("config.yaml", "log.csv", "loss_curve.png"):
            if (run_dir / f).exists():
                shutil.copyfile(run_dir / f, tmp / f)
        if (tmp / "config.yaml").exists():  # paths of the machine it was trained on, relative to where it ran
            cfg = tmp / "config.yaml"
            cfg.write_text(cfg.read_text().replace(str(Path.cwd().resolve()) + "/", ""))
        for x in map(Path, extras):
            if x.is_dir():
                shutil.copytree(x, tmp / x.name)
            elif x.is_file():
                shutil.copyfile(x, tmp / x.name)
        atomic_write_json(tmp / "metrics.json", metrics)
        for name in keep:
            if (dest / name).is_file():
                shutil.copyfile(dest / name, tmp / name)
    return dest
