"""Fourier coordinate embedding ``[sin 2 pi x B, cos 2 pi x B]`` (Tancik et al. 2020).

The method: docs/method.md §4.2 (block 1's coordinate embedding).
"""

from __future__ import annotations

import math

import torch
from torch import nn

__all__ = ["FourierFeatures"]


class FourierFeatures(nn.Module):
    """Random Fourier features of 3D coordinates.

    ``B ~ N(0, sigma^2)`` of shape ``(3, m)`` drawn once from ``seed`` and kept as
    a (saved) buffer, so the embedding is part of the model.

    Args:
        m: number of frequencies (192 in the original); output has ``2 m`` channels.
        sigma: frequency standard deviation (per grid unit).
        seed: seed of the generator that draws ``B``.

    Forward: ``x [..., 3]`` (grid frame) -> ``[..., 2 m]`` = ``[sin(2 pi x B), cos(2 pi x B)]``.
    """

    def __init__(self, m: int = 192, sigma: float = 1.0, seed: int = 0):
        super().__init__()
        g = torch.Generator().manual_seed(int(seed))
        self.register_buffer("B", torch.randn(3, int(m), generator=g) * float(sigma))

    @property
    def out_features(self) -> int:
        return 2 * self.B.shape[1]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        proj = 2.0 * math.pi * (x.to(self.B.dtype) @ self.B)
        return torch.cat([torch.sin(proj), torch.cos(proj)], dim=-1)
