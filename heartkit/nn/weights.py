"""Loading a state dict into a module with heartkit's error: weights that do not fit the module's config name
where they came from, instead of torch's long ``RuntimeError``."""

from __future__ import annotations

import torch

from ..errors import FileFormatError

__all__ = ["load_weights"]


def load_weights(module: torch.nn.Module, state_dict: dict, where: str, what: str = "the config"):
    """``module.load_state_dict(state_dict)`` (strict), returning ``module``.

    Raises:
        FileFormatError: ``"<where>: state_dict does not fit <what> (<torch's message>)"``.
    """
    try:
        module.load_state_dict(state_dict)
    except RuntimeError as e:
        raise FileFormatError(f"{where}: state_dict does not fit {what} ({e})") from None
    return module
