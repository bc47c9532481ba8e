"""Normal loss: predicted face normals against the normals of the nearest ground-truth points, both ways.

The method: docs/method.md §5.2.
"""

from __future__ import annotations

import torch

from .point import Match, masked_mean

__all__ = ["normal_loss"]


def _unit(x: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    return x / torch.sqrt(x.pow(2).sum(-1, keepdim=True) + eps)


def normal_loss(pred_normals: torch.Tensor, gt_normals: torch.Tensor, match: Match,
                wall: torch.Tensor | None = None, wall_weight: float = 2.0) -> torch.Tensor:
    """``mean_gt ||n_gt - n_pred[g2p]||^2 + mean_kept ||n_pred - n_gt[p2g]||^2 (+ wall_weight x wall faces)``.

    Sign-aware: both normal fields point outward, so a flipped face costs 4.
    Correspondences are the point loss's (``match``), masking and wall weighting too
    (with no kept face the pred -> GT mean falls back to the unmasked mean).

    Args:
        pred_normals: ``[f, 3]`` unit normals of one structure's predicted faces.
        gt_normals: ``[m, 3]`` GT point normals (normalised here).
        match: from :func:`~heartkit.losses.point.match_faces`.
        wall, wall_weight: as :func:`~heartkit.losses.point.point_loss`.
    Returns:
        scalar tensor in ``[0, 4 (2 + wall_weight)]``.
    """
    ng = _unit(gt_normals)
    e_p2g = (pred_normals - ng[match.p2g]).pow(2).sum(-1)
    e_g2p = (ng - pred_normals[match.g2p]).pow(2).sum(-1)
    loss = e_g2p.mean() + masked_mean(e_p2g, match.keep, e_p2g.mean())
    if wall is not None and wall.numel() and wall_weight:
        loss = loss + wall_weight * masked_mean(e_p2g[wall], match.keep[wall], 0.0)
    return loss
