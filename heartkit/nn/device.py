"""Where the network runs: chosen once, here, never hard-coded elsewhere."""

from __future__ import annotations

import os

import torch

from ..errors import InputError

__all__ = ["default_device"]


def default_device() -> torch.device:
    """CUDA when present, else CPU; ``HEARTKIT_DEVICE`` (``cpu``, ``cuda``, ``cuda:1`` ...) overrides.

    Returns:
        a :class:`torch.device`.
    """
    name = os.environ.get("HEARTKIT_DEVICE", "").strip()
    if name:
        return named_device(name, "HEARTKIT_DEVICE")
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def named_device(name: str, where: str) -> torch.device:
    """``torch.device(name)``, refusing a name torch does not know and CUDA asked for where there is none.

    Raises:
        InputError: starting with ``where`` (the setting that named it: ``"HEARTKIT_DEVICE"``, ``"train.device"``).
    """
    try:
        dev = torch.device(name)
    except RuntimeError as e:
        raise InputError(f"{where}: not a torch device name ({name!r}: {e})") from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise InputError(f"{where}: {name!r} asked for, but CUDA is not available")
    return dev
