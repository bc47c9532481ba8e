"""Chamber volume: the enclosed volume of each predicted structure against its truth.

The method: docs/method.md §5.10. Not a term of Kong & Shadden 2022 (``LossConfig.volume_weight``
is 0 by default); heartkit adds it because the point and normal terms of a briefly trained model
leave every chamber near the population's mean size, which is what an ejection fraction measures.
"""

from __future__ import annotations

import torch

__all__ = ["enclosed_volume", "volume_loss"]


def enclosed_volume(X: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """Signed volume of a closed triangle surface (divergence theorem), differentiable in ``X``.

    ``vol = sum_f v0 . (v1 x v2) / 6``, positive for outward-oriented faces; the torch
    twin of :func:`heartkit.geometry.signed_volume` (``tests/test_losses_volume.py`` checks
    one against the other).

    Args:
        X: ``[n, 3]`` or ``[B, n, 3]`` float vertices, any frame (grid frame in training: the
            result is in grid units^3).
        faces: ``[f, 3]`` int64 vertex ids of one closed surface.
    Returns:
        ``[]`` or ``[B]`` volume.
    """
    a, b, c = X[..., faces[:, 0], :], X[..., faces[:, 1], :], X[..., faces[:, 2], :]
    return (a * torch.cross(b, c, dim=-1)).sum(dim=(-1, -2)) / 6.0


def volume_loss(X: torch.Tensor, faces: torch.Tensor, target: torch.Tensor | float) -> torch.Tensor:
    """Relative volume error ``|vol(X, faces) / target - 1|`` of one structure (L1: a large error
    pulls no harder than a small one, like the point term's exponent below 1).

    Args:
        X: ``[n, 3]`` vertices (grid frame). faces: ``[f, 3]`` the structure's faces.
        target: the truth's volume in the same frame's units^3 (> 0).
    Returns:
        scalar (0 when the volumes agree; 0.5 for a chamber 50% too large or too small).
    """
    return (enclosed_volume(X, faces) / target - 1.0).abs()
