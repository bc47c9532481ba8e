"""Residual 3D CNN encoder (Isensee et al. 2017 context modules), 5 levels, strides 1/2/2/2/2.

The method: docs/method.md §4.1.
"""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["ConvNormAct", "ContextModule", "Encoder"]


class ConvNormAct(nn.Module):
    """conv 3x3x3 (or 1x1x1) -> InstanceNorm3d (affine) -> LeakyReLU(0.01).

    ``[B, c_in, I, J, K]`` -> ``[B, c_out, I/s, J/s, K/s]`` (``s`` the stride, padding keeps size at s=1).
    """

    def __init__(self, c_in: int, c_out: int, stride: int = 1, kernel: int = 3):
        super().__init__()
        self.conv = nn.Conv3d(c_in, c_out, kernel, stride=stride, padding=kernel // 2)
        self.norm = nn.InstanceNorm3d(c_out, affine=True)
        self.act = nn.LeakyReLU(0.01, inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.norm(self.conv(x)))


class ContextModule(nn.Module):
    """Isensee context module: ``c0 = conv(stride)(x)``, ``c2 = conv(dropout(conv(c0)))``, out ``c0 + c2``.

    Dropout is channel-wise (``Dropout3d``, the original's SpatialDropout3D).
    ``[B, c_in, I, J, K]`` -> ``[B, c_out, I/s, J/s, K/s]``.
    """

    def __init__(self, c_in: int, c_out: int, stride: int, dropout: float):
        super().__init__()
        self.conv0 = ConvNormAct(c_in, c_out, stride)
        self.conv1 = ConvNormAct(c_out, c_out)
        self.drop = nn.Dropout3d(dropout)
        self.conv2 = ConvNormAct(c_out, c_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        c0 = self.conv0(x)
        return c0 + self.conv2(self.drop(self.conv1(c0)))


class Encoder(nn.Module):
    """Five context modules; level ``l`` has ``widths[l]`` channels at ``S / 2^l`` voxels per axis.

    Args:
        in_channels: image channels.
        widths: 5 channel counts (CPU default 8/16/32/64/128, original 16/32/64/128/256).
        dropout: channel dropout rate (0.3).

    Forward: image ``[B, C, N, N, N]`` float32 -> list of 5 feature volumes
    ``[B, widths[l], S/2^l, S/2^l, S/2^l]`` (voxel ``m`` of level ``l`` sits at input voxel ``2^l m``).
    """

    def __init__(self, in_channels: int, widths, dropout: float = 0.3):
        super().__init__()
        widths = list(widths)
        ins = [in_channels] + widths[:-1]
        strides = [1, 2, 2, 2, 2]
        self.levels = nn.ModuleList(ContextModule(a, b, s, dropout) for a, b, s in zip(ins, widths, strides))
        self.widths = widths

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        out = []
        for m in self.levels:
            x = m(x)
            out.append(x)
        return out
