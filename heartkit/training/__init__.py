"""Training: config (``default.yaml``), the trainer loop, checkpoints, multi-process (DDP) runs.

``heartkit train --config CONFIG.yaml --out RUN [--resume] [--set key=value ...]``
or :func:`train` from Python. See ``default.yaml`` for every setting.
"""

from .config import default_config, load_config, resolve_config, save_config
from .checkpoint import load_training_checkpoint, read_checkpoint
from .trainer import train as _train


def train(config, out_dir, resume: bool = False, **kwargs) -> dict:
    """Train a model; see :func:`heartkit.training.trainer.train`."""

    return _train(config, out_dir, resume=resume, **kwargs)


__all__ = ["train", "default_config", "load_config", "resolve_config", "save_config", "read_checkpoint", "load_training_checkpoint"]
