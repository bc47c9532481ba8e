"""U-Net segmentation head with deep supervision: heart-occupancy logits (training only), or class logits.

With ``out_channels=1`` (the default) it is HeartDeformNet's auxiliary head; with
``out_channels=8`` it is the decoder of the baseline :class:`heartkit.nn.unet.ResidualUNet`.

The method: docs/method.md §4.5.
"""

from __future__ import annotations

import numbers

import torch
import torch.nn.functional as F
from torch import nn

from ..errors import InputError
from .encoder import ConvNormAct

__all__ = ["DecoderBlock", "SegmentationDecoder"]


class DecoderBlock(nn.Module):
    """Upsample x2 (nearest) -> conv -> concat skip -> conv [-> 1x1 conv], as the original's decoder blocks.

    ``coarse [B, c_coarse, s, s, s]``, ``skip [B, c_skip, 2s, 2s, 2s]`` -> ``[B, c_out, 2s, 2s, 2s]``.
    """

    def __init__(self, c_coarse: int, c_skip: int, c_out: int, last: bool = False):
        super().__init__()
        self.up_conv = ConvNormAct(c_coarse, c_out)
        self.conv = ConvNormAct(c_out + c_skip, c_out)
        self.conv1 = None if last else ConvNormAct(c_out, c_out, kernel=1)

    def forward(self, coarse: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
        x = self.up_conv(F.interpolate(coarse, scale_factor=2, mode="nearest"))
        x = self.conv(torch.cat([x, skip], 1))
        return x if self.conv1 is None else self.conv1(x)


class SegmentationDecoder(nn.Module):
    """Isensee U-Net decoder over the encoder's 5 levels; logits of heart occupancy (or of ``out_channels`` classes).

    Deep supervision as the original: 1x1 logits at levels 2, 1, 0 are summed
    coarse-to-fine (``up(up(s2) + s1) + s0``) into the full-resolution output.

    Args:
        encoder_widths: the encoder's 5 widths.
        widths: 4 decoder-block widths, coarse to fine (CPU 32/16/8/4, original 64/32/16/4).
        deep_supervision: also return the level-1 and level-2 partial sums.
        out_channels: logit channels ``C`` (1: heart occupancy, HeartDeformNet's head; 8: the
            classes 0..7 of :data:`heartkit.labels.STRUCTURES` plus background, the UNet baseline).
            Parameter names do not depend on it.

    Forward: the encoder's 5 feature volumes -> list of float32 logits (grid frame of the input cube),
    ``[B, C, N, N, N]`` first, then (deep supervision) ``[B, C, N/2, ...]`` and ``[B, C, N/4, ...]``.
    """

    def __init__(self, encoder_widths, widths, deep_supervision: bool = True, out_channels: int = 1):
        super().__init__()
        if not isinstance(out_channels, numbers.Integral) or isinstance(out_channels, bool) or out_channels < 1:
            raise InputError(f"out_channels: must be a positive integer, got {out_channels!r}")
        out_channels = int(out_channels)
        e = list(encoder_widths)
        w = list(widths)
        self.blocks = nn.ModuleList([
            DecoderBlock(e[4], e[3], w[0]),
            DecoderBlock(w[0], e[2], w[1]),
            DecoderBlock(w[1], e[1], w[2]),
            DecoderBlock(w[2], e[0], w[3], last=True),
        ])
        self.out2 = nn.Conv3d(w[1], out_channels, 1)
        self.out1 = nn.Conv3d(w[2], out_channels, 1)
        self.out0 = nn.Conv3d(w[3], out_channels, 1)
        self.out_channels = out_channels
        self.deep_supervision = deep_supervision

    def forward(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        f0, f1, f2, f3, f4 = feats
        d0 = self.blocks[0](f4, f3)
        d1 = self.blocks[1](d0, f2)
        d2 = self.blocks[2](d1, f1)
        d3 = self.blocks[3](d2, f0)
        s2 = self.out2(d1)
        s1 = self.out1(d2) + F.interpolate(s2, scale_factor=2, mode="nearest")
        s0 = self.out0(d3) + F.interpolate(s1, scale_factor=2, mode="nearest")
        return [s0, s1, s2] if self.deep_supervision else [s0]
