"""Training checkpoints: one ``torch.save`` file, written atomically, readable with ``weights_only=True``.

Layout (only tensors and plain containers, so ``torch.load(weights_only=True)`` reads it)::

    {  # the model payload of HeartDeformNet.checkpoint_payload(): heartkit.nn.load_checkpoint reads it
       "kind", "version", "config", "state_dict", "space_hash", "template_hash", "handle_counts",
       "space_recipe" (only for a default template's space: {"template": "wh", "template_hash", "counts", "k"}),
       "training": {
           "format": "heartkit.training", "version": 1,
           "optimizer": optimizer.state_dict(), "scheduler": scheduler.state_dict(),
           "rng": {"python": {...}, "numpy": {...}, "torch": ByteTensor, "cuda": [ByteTensor, ...]},
           "state_json": JSON of the loop position (epoch, batch, step, history, best ...),
           "config_json": JSON of the resolved training config,
       },
    }
"""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import torch

from ..errors import FileFormatError, MismatchError
from ..nn.checkpoint import read_checkpoint
from ..io.atomic import atomic_path

__all__ = ["FORMAT", "rng_state", "set_rng_state", "save_training_checkpoint", "read_checkpoint", "load_training_checkpoint"]

FORMAT = "heartkit.training"
VERSION = 1


def rng_state() -> dict:
    """The python, numpy and torch (CPU and CUDA) global generator states, as tensors and numbers."""
    pv, pstate, pgauss = random.getstate()
    name, keys, pos, has_gauss, cached = np.random.get_state()
    out = {
        "python": {"version": int(pv), "state": torch.tensor(pstate, dtype=torch.int64), "gauss": pgauss},
        "numpy": {"name": str(name), "keys": torch.from_numpy(np.asarray(keys, np.int64)), "pos": int(pos),
                  "has_gauss": int(has_gauss), "cached": float(cached)},
        "torch": torch.get_rng_state(),
    }
    if torch.cuda.is_available():
        out["cuda"] = torch.cuda.get_rng_state_all()
    return out


def set_rng_state(s: dict) -> None:
    """Restore what :func:`rng_state` returned."""
    p = s["python"]
    random.setstate((int(p["version"]), tuple(int(x) for x in p["state"].tolist()), p["gauss"]))
    n = s["numpy"]
    np.random.set_state((n["name"], n["keys"].numpy().astype(np.uint32), int(n["pos"]), int(n["has_gauss"]), float(n["cached"])))
    torch.set_rng_state(s["torch"])
    if "cuda" in s and torch.cuda.is_available() and len(s["cuda"]) == torch.cuda.device_count():
        torch.cuda.set_rng_state_all(s["cuda"])


def _model_payload(model, space_hash: str) -> dict:
    if hasattr(model, "checkpoint_payload"):
        return model.checkpoint_payload()
    return {"kind": "module", "state_dict": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
            "space_hash": space_hash}


def save_training_checkpoint(path, model, optimizer, scheduler, state: dict, config: dict, space_hash: str) -> Path:
    """Write a training checkpoint to ``path`` atomically (see the module docstring for the layout).

    Args:
        model: the (unwrapped) model; ``checkpoint_payload()`` is used when it has one.
        optimizer, scheduler: their ``state_dict()`` is stored.
        state: JSON-able loop position (epoch, batch, step, history ...).
        config: the resolved training config (JSON-able).
        space_hash: the deformation space's :meth:`~heartkit.space.DeformationSpace.hash`.
    """

    payload = _model_payload(model, space_hash)
    if payload.get("space_hash") != space_hash:
        raise MismatchError(f"model: built for space {payload.get('space_hash')}, the run uses {space_hash}")
    payload["training"] = {
        "format": FORMAT,
        "version": VERSION,
        "optimizer": optimizer.state_dict(),
        "scheduler": scheduler.state_dict(),
        "rng": rng_state(),
        "state_json": json.dumps(state),
        "config_json": json.dumps(config),
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    return Path(path)


def load_training_checkpoint(path, space_hash: str | None = None) -> dict:
    """Read a training checkpoint and check it belongs to the run.

    Args:
        path: the ``.pt`` file.
        space_hash: the run's deformation-space hash; a checkpoint of another space is refused.
    Returns:
        the payload, with ``training["state"]`` and ``training["config"]`` decoded from JSON.
    Raises:
        FileFormatError (unreadable, not a training checkpoint), MismatchError (another space).
    """
    path = Path(path)
    payload = read_checkpoint(path)
    tr = payload.get("training")
    if not isinstance(tr, dict) or tr.get("format") != FORMAT:
        raise FileFormatError(f"{path}: a model checkpoint without training state (cannot resume from it)")
    if int(tr.get("version", 0)) > VERSION:
        raise FileFormatError(f"{path}: training checkpoint version {tr.get('version')} is newer than this heartkit ({VERSION})")
    if space_hash is not None and payload.get("space_hash") != space_hash:
        raise MismatchError(
            f"{path}: made for deformation space {payload.get('space_hash')}, this run uses {space_hash} "
            "(another template or handle sets: start a new run folder)"
        )
    try:
        tr["state"] = json.loads(tr["state_json"])
        tr["config"] = json.loads(tr["config_json"])
    except (KeyError, ValueError) as e:
        raise FileFormatError(f"{path}: training state is unreadable ({e})") from None
    return payload
