"""Chamber volume: the enclosed volume of each predicted structure against its truth.

The method: docs/method.md §5.10. Not a term of Kong & Shadden 2022 (``LossConfig.volume_weight``
is 0 by default); heartkit adds it because the point and normal terms of a briefly trained model
leave every chamber near the population's mean size, which is what an ejection fraction measures.
"""

from __future__ import annotations

import torch

from .mesh_ops import enclosed_volume

__all__ = ["volume_loss"]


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
