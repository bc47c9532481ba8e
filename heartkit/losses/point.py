"""Point loss: squared distances between predicted face centroids and ground-truth points, both ways.

The method: docs/method.md §5.1 (point loss) and §5.7 (the bounding-box mask).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from .nearest import NearestIndex, squared_distance_to

__all__ = ["Match", "match_faces", "masked_mean", "point_loss"]


@dataclass
class Match:
    """Nearest-neighbour correspondences between one structure's predicted faces and its GT points.

    Attributes:
        p2g: ``[f]`` int64, nearest GT point of each predicted face centroid.
        g2p: ``[m]`` int64, nearest predicted face centroid of each GT point.
        keep: ``[f]`` bool, centroid strictly inside the GT points' axis-aligned box
            (faces outside get zero weight on the prediction -> GT side: GT meshes may be
            clipped at the image border).
    """

    p2g: torch.Tensor
    g2p: torch.Tensor
    keep: torch.Tensor


def match_faces(pred_centroids: torch.Tensor, gt_points: torch.Tensor, gt_index: NearestIndex | None = None,
                bbox_mask: bool = True) -> Match:
    """Find the correspondences (on detached coordinates).

    Args:
        pred_centroids: ``[f, 3]`` grid frame.
        gt_points: ``[m, 3]`` grid frame.
        gt_index: a :class:`NearestIndex` over ``gt_points`` to reuse (built if None).
        bbox_mask: compute ``keep`` from the GT box (else all True).
    """
    gi = gt_index if gt_index is not None else NearestIndex(gt_points)
    p2g = gi.query(pred_centroids)
    g2p = NearestIndex(pred_centroids).query(gt_points)
    if bbox_mask:
        lo, hi = gt_points.detach().min(0).values, gt_points.detach().max(0).values
        c = pred_centroids.detach()
        keep = ((c > lo) & (c < hi)).all(-1)
    else:
        keep = torch.ones(pred_centroids.shape[0], dtype=torch.bool, device=pred_centroids.device)
    return Match(p2g, g2p, keep)


def masked_mean(x: torch.Tensor, mask: torch.Tensor, fallback) -> torch.Tensor:
    """Mean of ``x[mask]``; ``fallback`` (a tensor or number) when nothing is kept."""
    k = mask.sum()
    if int(k) == 0:
        return fallback if torch.is_tensor(fallback) else x.new_tensor(float(fallback))
    return (x * mask).sum() / k


def point_loss(pred_centroids: torch.Tensor, gt_points: torch.Tensor, match: Match,
               wall: torch.Tensor | None = None, wall_weight: float = 2.0) -> torch.Tensor:
    """``mean_gt d^2(gt -> pred) + mean_kept d^2(pred -> gt) + wall_weight * mean_kept_wall d^2(pred -> gt)``.

    Distances are squared Euclidean in the grid frame (grid units^2), from face
    centroids to GT points. With no kept face the pred -> GT mean falls back to the
    GT -> pred mean (as the original); with no kept wall face the wall term is 0.

    Args:
        pred_centroids: ``[f, 3]`` one structure's predicted face centroids.
        gt_points: ``[m, 3]`` that structure's GT points.
        match: from :func:`match_faces`.
        wall: ``[w]`` int64 positions (within these ``f`` faces) of the wall faces next to caps.
        wall_weight: weight of the extra wall term (2 in Kong & Shadden 2022).
    Returns:
        scalar tensor, differentiable in ``pred_centroids``.
    """
    d_g2p = squared_distance_to(gt_points, pred_centroids, match.g2p)
    d_p2g = squared_distance_to(pred_centroids, gt_points, match.p2g)
    g2p = d_g2p.mean()
    loss = g2p + masked_mean(d_p2g, match.keep, g2p)
    if wall is not None and wall.numel() and wall_weight:
        loss = loss + wall_weight * masked_mean(d_p2g[wall], match.keep[wall], 0.0)
    return loss
