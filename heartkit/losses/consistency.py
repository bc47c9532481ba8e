"""S-V consistency: keep the per-vertex prediction S close to the handle-space mesh V = W S[handles].

The method: docs/method.md §5.6.
"""

from __future__ import annotations

import torch

__all__ = ["consistency_loss"]


def consistency_loss(S: torch.Tensor, V: torch.Tensor, vertex_ids: torch.Tensor | None = None) -> torch.Tensor:
    """``mean_i ||S_i - V_i||^2`` (grid units^2) over all vertices or ``vertex_ids``.

    On by default in heartkit (the original intended it; a flipped flag turned it off).

    Args:
        S, V: ``[n, 3]`` (or ``[B, n, 3]``) grid frame.
        vertex_ids: optional ``[k]`` int64 subset (one structure).
    Returns:
        scalar.
    """
    if vertex_ids is not None:
        S, V = S[..., vertex_ids, :], V[..., vertex_ids, :]
    return (S - V).pow(2).sum(-1).mean()
