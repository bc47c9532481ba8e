"""Fine-tuning: start a run from another model's weights (``train.init`` / ``heartkit train --init CKPT``).

Only the model's parameters and buffers are taken from the checkpoint (a training
checkpoint ``best.pt`` / ``last.pt`` or a weights-only ``model.pt``); the optimiser,
the learning-rate schedule, the step count and the random generators start fresh.
The checkpoint must belong to the run: the same deformation space (``space_hash``)
and a model of the same parameter names and shapes.
"""

from __future__ import annotations

from pathlib import Path

import torch

from .._log import get_logger
from ..errors import FileFormatError, MismatchError
from ..io.jsonable import json_safe
from .checkpoint import read_checkpoint
from ..nn.config import ModelConfig

log = get_logger(__name__)

__all__ = ["config_diff", "load_init"]


def config_diff(theirs: dict | None, ours: dict | None) -> dict:
    """``{key: (theirs, ours)}`` for every model-config key whose values differ (lists == tuples).

    A key one side lacks (a checkpoint written before the field existed) counts as that field's
    :class:`~heartkit.nn.config.ModelConfig` default.
    """
    from dataclasses import fields

    if not isinstance(theirs, dict) or not isinstance(ours, dict):
        return {}
    defaults = json_safe({f.name: f.default for f in fields(ModelConfig)})
    a = {**{k: v for k, v in defaults.items() if k not in theirs}, **json_safe(theirs)}
    b = {**{k: v for k, v in defaults.items() if k not in ours}, **json_safe(ours)}
    return {k: (a.get(k), b.get(k)) for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)}


def _some(keys: list[str], n: int = 4) -> str:
    return ", ".join(keys[:n]) + (f" ... ({len(keys)} in all)" if len(keys) > n else "")


def load_init(model: torch.nn.Module, path, space_hash: str, model_config: dict | None = None) -> dict:
    """Load the weights of the checkpoint at ``path`` into ``model`` (in place), after checking they fit.

    Args:
        model: the run's freshly built (unwrapped) model.
        path: a heartkit model or training checkpoint (``.pt``).
        space_hash: the run's :meth:`~heartkit.space.DeformationSpace.hash`.
        model_config: the run's resolved ``model`` section, to name differing keys.
    Returns:
        ``{"path", "space_hash", "training_run"}`` (``training_run``: the file is a training checkpoint).
    Raises:
        MissingFileError / FileFormatError (no such file, not a checkpoint), MismatchError (another
        deformation space, or another architecture: the differing config keys and parameters named);
        every message starts with ``path``.
    """
    path = Path(path)
    try:
        payload = read_checkpoint(path)
    except FileFormatError as e:
        msg = str(e)
        if "\n" not in msg:
            raise
        head, _, rest = msg.partition(" (")  # torch's own multi-line explanation: keep its exception's name
        raise FileFormatError(f"{head} ({rest.split(':', 1)[0]}; torch.load(weights_only=True) refused it)") from None
    sd = payload["state_dict"]
    if not isinstance(sd, dict) or not all(torch.is_tensor(v) for v in sd.values()):
        raise FileFormatError(f"{path}: not a heartkit model checkpoint (its state_dict is not a mapping of tensors)")
    theirs = payload.get("space_hash")
    if theirs is None:
        raise FileFormatError(f"{path}: not a heartkit model checkpoint (no space_hash)")
    if theirs != space_hash:
        raise MismatchError(f"{path}: made for deformation space {theirs}, this run uses {space_hash} "
                            "(fine-tune in the checkpoint's space: set `space` to the space file of its run)")
    own = model.state_dict()
    missing = [k for k in own if k not in sd]
    unexpected = [k for k in sd if k not in own]
    shapes = [k for k in own if k in sd and tuple(sd[k].shape) != tuple(own[k].shape)]
    diff = config_diff(payload.get("config"), model_config)
    if missing or unexpected or shapes:
        parts = []
        if diff:
            parts.append("model config differs in " + ", ".join(f"{k} ({a} there, {b} here)" for k, (a, b) in diff.items()))
        if shapes:
            first = {}  # the first differing parameter of each module, so every part at fault is named
            for k in shapes:
                first.setdefault(".".join(k.split(".")[:2]), k)
            parts.append(f"{len(shapes)} parameter shapes differ, in {', '.join(first)}: " + _some(
                [f"{k} {list(sd[k].shape)} there, {list(own[k].shape)} here" for k in first.values()], 3))
        if missing:
            parts.append(f"{len(missing)} parameters missing there: {_some(missing)}")
        if unexpected:
            parts.append(f"{len(unexpected)} parameters unknown here: {_some(unexpected)}")
        raise MismatchError(f"{path}: another architecture than this run's model; " + "; ".join(parts))
    if diff:
        log.warning("%s: model config differs in %s; the parameter shapes fit and its weights (buffers included) are loaded as they are",
                    path, ", ".join(diff))
    model.load_state_dict(sd)
    tr = payload.get("training")
    log.info("initialised the model from %s (%s)", path, "a training checkpoint" if isinstance(tr, dict) else "a weights-only checkpoint")
    return {"path": str(path), "space_hash": theirs, "training_run": isinstance(tr, dict)}
