"""One deformation block: image features at S -> GCN -> dx; S <- S + dx; V = W S[handles].

The method: docs/method.md §4.4.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .chebconv import ChebConv
from .gcn import GraphNet
from .sampling import sample_levels
from .timing import null_timer

__all__ = ["rms_concat", "DeformationBlock"]


def rms_concat(image_feats: torch.Tensor, vertex_feats: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    """``[f_img, f_vert * rms(f_img) / rms(f_vert)]``: both parts get the same RMS (the original's WeightedConcatenate).

    RMS is over vertices and channels, per batch item.

    Args:
        image_feats: ``[B, n, Ci]``.
        vertex_feats: ``[B, n, Cv]``.
    Returns:
        ``[B, n, Ci + Cv]``.
    """
    ri = image_feats.pow(2).mean(dim=(1, 2), keepdim=True)
    rv = vertex_feats.pow(2).mean(dim=(1, 2), keepdim=True)
    return torch.cat([image_feats, vertex_feats * torch.sqrt((ri + eps) / (rv + eps))], dim=-1)


class DeformationBlock(nn.Module):
    """A deformation block of :class:`~heartkit.nn.model.HeartDeformNet`.

    Args:
        levels: encoder levels to sample, e.g. ``(3, 4)``.
        image_channels: sum of those levels' widths.
        vertex_channels: width of the incoming vertex features (Fourier embedding
            for block 1, previous block's hidden features otherwise).
        hidden: GCN hidden width.
        bridge: if given, ``GC(vertex_channels -> bridge)`` + ReLU is applied to the
            vertex features first (blocks 2 and 3).
        K, n_res: Chebyshev order and residual-block count.
        scale: displacement scale (0.1).

    Forward:
        ``S [B, n, 3]`` grid frame, ``feats`` (encoder volumes), ``vertex_feats [B, n, vertex_channels]``,
        ``Lt`` sparse ``[n, n]`` -> ``(S_new [B, n, 3] grid frame, hidden [B, n, hidden])``.
    """

    def __init__(self, levels, image_channels: int, vertex_channels: int, hidden: int,
                 bridge: int | None = None, K: int = 1, n_res: int = 4, scale: float = 0.1):
        super().__init__()
        self.levels = tuple(int(l) for l in levels)
        self.bridge = ChebConv(vertex_channels, bridge, K) if bridge else None
        c_vert = bridge if bridge else vertex_channels
        self.gcn = GraphNet(image_channels + c_vert, hidden, n_res, K)
        self.scale = float(scale)

    def forward(self, S, feats, vertex_feats, Lt, timer=null_timer):
        with timer("gcn"):
            v = F.relu(self.bridge(vertex_feats, Lt)) if self.bridge is not None else vertex_feats
        with timer("sampling"):
            f = sample_levels(feats, self.levels, S)
            x = rms_concat(f, v)
        with timer("gcn"):
            dx, hidden = self.gcn(x, Lt)
        return S + self.scale * dx, hidden
