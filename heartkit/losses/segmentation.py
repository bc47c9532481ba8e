"""Segmentation loss of the auxiliary head: BCE + (1 - soft Dice) on heart occupancy, deep supervision.

The method: docs/method.md §5.8.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from ..errors import InputError

__all__ = ["soft_dice", "segmentation_loss"]


def soft_dice(prob: torch.Tensor, target: torch.Tensor, smooth: float = 1.0) -> torch.Tensor:
    """Soft Dice per sample, averaged: ``(2 sum p t + s) / (sum p + sum t + s)``; ``[B, ...]`` -> scalar in (0, 1]."""
    p = prob.reshape(prob.shape[0], -1)
    t = target.reshape(target.shape[0], -1)
    return ((2.0 * (p * t).sum(1) + smooth) / (p.sum(1) + t.sum(1) + smooth)).mean()


def segmentation_loss(logits, occupancy: torch.Tensor, level_weights=(1.0, 0.5, 0.25)) -> tuple[torch.Tensor, dict]:
    """``sum_l w_l [BCE(z_l, o_l) + 1 - Dice(sigmoid(z_l), o_l)] / sum_l w_l``.

    Args:
        logits: list of ``[B, 1, s_l, s_l, s_l]`` logits, full resolution first
            (the model's ``out["seg"]``).
        occupancy: ``[B, 1, N, N, N]`` float 0/1 heart mask; area-averaged to each ``s_l``.
        level_weights: weight per level (extra levels beyond the list are ignored).
    Returns:
        ``(loss, {"bce": float, "dice": float})`` (the full-resolution level's values).
    """
    if not logits:
        raise InputError("logits: empty list (the model ran without its segmentation head)")
    if occupancy.dim() != 5 or occupancy.shape[1] != 1:
        raise InputError(f"occupancy: expected [B, 1, N, N, N], got {tuple(occupancy.shape)}")
    total, wsum, info = 0.0, 0.0, {}
    for l, z in enumerate(logits[: len(level_weights)]):
        t = occupancy if z.shape[2:] == occupancy.shape[2:] else F.interpolate(occupancy, size=z.shape[2:], mode="area")
        bce = F.binary_cross_entropy_with_logits(z, t)
        dice = soft_dice(torch.sigmoid(z), t)
        total = total + level_weights[l] * (bce + 1.0 - dice)
        wsum += level_weights[l]
        if l == 0:
            info = {"bce": float(bce.detach()), "dice": float(dice.detach())}
    return total / wsum, info
