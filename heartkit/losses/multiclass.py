"""Loss of the UNet baseline: cross-entropy + (1 - mean soft Dice of the structures), deep supervision.

Written with torch (MONAI is not a dependency of heartkit). Per level ``l`` with logits
``z_l [B, C, s_l, s_l, s_l]`` and labels ``y_l`` on that grid:

``L_l = CE(z_l, y_l) + 1 - mean_{c = 1..C-1} Dice_c``, ``Dice_c`` the soft Dice of
``softmax(z_l)[:, c]`` against ``[y_l == c]`` (:func:`heartkit.losses.segmentation.soft_dice`,
smoothing 1, per sample then averaged over the batch); background (class 0) is left out of the
Dice term, as the cross-entropy covers it. The loss is ``sum_l w_l L_l / sum_l w_l``.

Coarser levels' labels: the **mode** (majority label) of each ``f^3`` block (``f = N / s_l``;
ties go to the lower label value). The decoder adds a coarse logit to its ``f^3`` block by
nearest-neighbour upsampling, so a coarse voxel stands for its block; the block's majority is
that block's best single label, the hard analogue of the area average the occupancy head's
loss uses (:func:`~heartkit.losses.segmentation.segmentation_loss`). Strided picking (nearest)
would sample one corner voxel of each block and alias thin structures such as the myocardium.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from ..errors import InputError
from .segmentation import soft_dice

__all__ = ["multiclass_loss", "downsample_labels", "unet_loss_fn"]


def _check_labels(labels, n_classes: int) -> torch.Tensor:
    if not torch.is_tensor(labels) or labels.dim() != 4:
        raise InputError(f"labels: expected an integer tensor [B, N, N, N], got "
                         f"{tuple(labels.shape) if torch.is_tensor(labels) else type(labels).__name__}")
    if labels.dtype.is_floating_point or labels.dtype.is_complex or labels.dtype == torch.bool:
        raise InputError(f"labels: expected an integer dtype (uint8 / int64 ...), got {labels.dtype}")
    if labels.numel():
        lo, hi = int(labels.min()), int(labels.max())
        if lo < 0 or hi >= n_classes:
            raise InputError(f"labels: values must be in 0..{n_classes - 1} (n_classes={n_classes}), "
                             f"got values in {lo}..{hi}")
    return labels.long()


def _one_hot(labels: torch.Tensor, n_classes: int, dtype) -> torch.Tensor:
    """``[B, N, N, N]`` int64 -> ``[B, C, N, N, N]`` one-hot of ``dtype``."""
    return F.one_hot(labels, n_classes).permute(0, 4, 1, 2, 3).to(dtype)


def downsample_labels(labels: torch.Tensor, size, n_classes: int = 8) -> torch.Tensor:
    """Mode (majority label) of each block: ``[B, N, N, N]`` int -> ``[B, s, s, s]`` int64.

    Args:
        labels: integer labels ``0..n_classes-1`` on the cube grid.
        size: the coarse shape ``(s, s, s)``; each ``N / s`` must be a whole number.
        n_classes: number of classes.
    Returns:
        int64 labels; ties go to the lower label value (``argmax`` of the class fractions).
    """
    return _mode(_check_labels(labels, n_classes), size, n_classes)


def _mode(y: torch.Tensor, size, n_classes: int) -> torch.Tensor:
    """:func:`downsample_labels` of checked int64 labels."""
    size = tuple(int(s) for s in size)
    if size == tuple(y.shape[1:]):
        return y
    if len(size) != 3 or any(s < 1 or n % s for s, n in zip(size, y.shape[1:])):
        raise InputError(f"size: expected a coarse grid dividing the labels' {tuple(y.shape[1:])}, got {size}")
    f = [n // s for n, s in zip(y.shape[1:], size)]
    frac = F.avg_pool3d(_one_hot(y, n_classes, torch.float32), kernel_size=f, stride=f)
    return frac.argmax(1)


def multiclass_loss(logits_list, labels: torch.Tensor, level_weights=(1.0, 0.5, 0.25),
                    n_classes: int = 8) -> tuple[torch.Tensor, dict]:
    """Cross-entropy + (1 - mean foreground soft Dice), weighted over the deep-supervision levels.

    Args:
        logits_list: list of ``[B, n_classes, s_l, s_l, s_l]`` float logits, full resolution
            first (``ResidualUNet``'s ``out["seg"]``); levels beyond ``level_weights`` are ignored.
        labels: ``[B, N, N, N]`` integer labels ``0..n_classes-1`` (uint8 from the dataset), on the
            grid of the first level; coarser levels use their block mode (see the module docstring).
        level_weights: weight of each level.
        n_classes: classes, background (0) included.
    Returns:
        ``(loss scalar tensor, {"ce": float, "dice": float})``, the full-resolution level's
        cross-entropy (nats) and mean foreground soft Dice (in (0, 1], higher is better).
    Raises:
        InputError: empty list, shapes that do not fit, labels out of ``0..n_classes-1``.
    """
    if not isinstance(logits_list, (list, tuple)) or not logits_list:
        raise InputError("logits_list: expected a non-empty list of [B, C, s, s, s] logits")
    if not level_weights:
        raise InputError("level_weights: need at least one weight")
    y = _check_labels(labels, n_classes)
    onehot = None
    total, wsum, info = 0.0, 0.0, {}
    for l, z in enumerate(list(logits_list)[: len(level_weights)]):
        if not torch.is_tensor(z) or z.dim() != 5 or z.shape[1] != n_classes or z.shape[0] != y.shape[0]:
            raise InputError(f"logits_list[{l}]: expected [{y.shape[0]}, {n_classes}, s, s, s], got "
                             f"{tuple(z.shape) if torch.is_tensor(z) else type(z).__name__}")
        if l == 0 and tuple(z.shape[2:]) != tuple(y.shape[1:]):
            raise InputError(f"labels: shape {tuple(y.shape[1:])} differs from the full-resolution logits' "
                             f"{tuple(z.shape[2:])}")
        if tuple(z.shape[2:]) == tuple(y.shape[1:]):
            yl = y
            if onehot is None:
                onehot = _one_hot(y, n_classes, z.dtype)
            t = onehot
        else:
            yl = _mode(y, z.shape[2:], n_classes)
            t = _one_hot(yl, n_classes, z.dtype)
        ce = F.cross_entropy(z, yl)
        p = torch.softmax(z, 1)
        dice = torch.stack([soft_dice(p[:, c], t[:, c]) for c in range(1, n_classes)]).mean()
        total = total + float(level_weights[l]) * (ce + 1.0 - dice)
        wsum += float(level_weights[l])
        if l == 0:
            info = {"ce": float(ce.detach()), "dice": float(dice.detach())}
    return total / wsum, info


def unet_loss_fn(level_weights=(1.0, 0.5, 0.25), n_classes: int = 8):
    """A trainer ``loss_fn(out, batch) -> (loss, {"seg/ce", "seg/dice", "total"})`` of
    :func:`multiclass_loss` on ``out["seg"]`` and ``batch["labels"]`` (``[B, N, N, N]`` uint8)."""

    def loss_fn(out, batch):
        seg = out.get("seg") if isinstance(out, dict) else None
        if not seg:
            raise InputError("out: has no 'seg' logits (expected a ResidualUNet output)")
        if "labels" not in batch:
            raise InputError("batch: has no 'labels' (the dataset's [B, N, N, N] label maps)")
        loss, info = multiclass_loss(seg, batch["labels"], level_weights, n_classes)
        return loss, {"seg/ce": info["ce"], "seg/dice": info["dice"], "total": float(loss.detach())}

    return loss_fn
