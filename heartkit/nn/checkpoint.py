"""Save and load a model checkpoint file (``torch.save`` of the payload, written atomically)."""

from __future__ import annotations

from pathlib import Path

import torch

from ..errors import FileFormatError
from ..io.reading import read_with
from ..io.atomic import atomic_path
from .model import HeartDeformNet

__all__ = ["save_checkpoint", "load_checkpoint", "read_checkpoint", "read_torch_file"]


def save_checkpoint(path, model: HeartDeformNet, extra: dict | None = None) -> Path:
    """Write ``model.checkpoint_payload()`` (plus ``extra``, e.g. optimiser state or epoch) to ``path``."""
    payload = model.checkpoint_payload()
    if extra:
        payload["extra"] = extra
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    return Path(path)


def read_torch_file(path, what: str = "checkpoint"):
    """``torch.load`` of a weights-only file on the CPU, with errors that name the file and what it should be.

    Raises:
        MissingFileError (no such file), FileFormatError (not readable by ``torch.load``).
    """
    return read_with(path, lambda p: torch.load(p, map_location="cpu", weights_only=True), what)


def read_checkpoint(path) -> dict:
    """A heartkit checkpoint's payload (model or training checkpoint), read onto the CPU with clear errors.

    Raises:
        MissingFileError: no such file. FileFormatError: truncated, corrupt or not a checkpoint.
    """
    # truncated zip, garbage, pickled objects refused by weights_only: all "not readable"
    payload = read_with(path, lambda p: torch.load(p, map_location="cpu", weights_only=True), "checkpoint",
                        ", it may be truncated or corrupt")
    if not isinstance(payload, dict) or "state_dict" not in payload:
        raise FileFormatError(f"{path}: not a heartkit checkpoint (no state_dict)")
    return payload


def load_checkpoint(path, space, device=None) -> HeartDeformNet:
    """Rebuild the model saved at ``path`` for ``space`` (:class:`~heartkit.errors.MismatchError` if not its space)."""
    return HeartDeformNet.from_checkpoint(read_torch_file(path), space, device=device)
