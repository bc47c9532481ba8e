"""What every graph mesh network of heartkit shares: the CNN trunk, the deformation blocks, the image check.

:class:`~heartkit.nn.model.HeartDeformNet`, :class:`~heartkit.nn.vertexnet.VertexGCN` and
:class:`~heartkit.nn.ffdnet.FFDNet` are built from the same pieces of one
:class:`~heartkit.nn.config.ModelConfig`; they differ in the graph the blocks run on
(template vertices or control lattice) and in how a block's output becomes the mesh.
"""

from __future__ import annotations

import torch
from torch import nn

from ..errors import InputError
from .block import DeformationBlock
from .config import ModelConfig
from .decoder import SegmentationDecoder
from .encoder import Encoder
from .fourier import FourierFeatures
from .graph import csr

__all__ = ["n_params", "part_counts", "graph_operator", "build_trunk", "check_image", "encode"]


def n_params(m: nn.Module | None) -> int:
    """Number of parameters of ``m`` (0 for None)."""
    return 0 if m is None else sum(p.numel() for p in m.parameters())


def part_counts(model) -> dict:
    """Parameter counts of a trunk-built network: ``{"total", "encoder", "decoder", "gcn"}``."""
    return {"total": n_params(model), "encoder": n_params(model.encoder), "decoder": n_params(model.decoder),
            "gcn": n_params(model.blocks)}


def graph_operator(model, n: int) -> torch.Tensor:
    """The network's Chebyshev operator ``L~`` (sparse CSR ``[n, n]`` float32) from its ``Lt_crow/col/val`` buffers."""

    return csr(model.Lt_crow, model.Lt_col, model.Lt_val, (n, n))


def build_trunk(c: ModelConfig):
    """``(encoder, decoder or None, fourier, blocks)`` of config ``c``, created in that order.

    The order fixes which draws of torch's global generator initialise which weights, so a
    model built under the same seed gets the same numbers whichever network class builds it.

    Returns:
        an :class:`~heartkit.nn.encoder.Encoder`; a
        :class:`~heartkit.nn.decoder.SegmentationDecoder` of ``c.seg_classes`` logits when ``c.seg_head``
        (else None); the
        :class:`~heartkit.nn.fourier.FourierFeatures` of the vertex (or control) rest positions;
        an ``nn.ModuleList`` of ``c.n_blocks`` :class:`~heartkit.nn.block.DeformationBlock`.
    """
    encoder = Encoder(c.in_channels, c.encoder_widths, c.dropout)
    decoder = (SegmentationDecoder(c.encoder_widths, c.decoder_widths, c.deep_supervision, out_channels=c.seg_classes)
               if c.seg_head else None)
    fourier = FourierFeatures(c.fourier_features, c.fourier_sigma, c.fourier_seed)
    blocks = []
    vc = fourier.out_features
    for b in range(c.n_blocks):
        ic = sum(c.encoder_widths[l] for l in c.block_levels[b])
        bridge = c.gcn_bridge[b - 1] if b > 0 else None
        blocks.append(DeformationBlock(c.block_levels[b], ic, vc, c.gcn_hidden[b], bridge,
                                       c.cheb_order, c.gcn_res_blocks, c.displacement_scale))
        vc = c.gcn_hidden[b]
    return encoder, decoder, fourier, nn.ModuleList(blocks)


def check_image(image, in_channels: int, device: torch.device) -> None:
    """Raise :class:`~heartkit.errors.InputError` unless ``image`` is ``[B, in_channels, N, N, N]`` on ``device``, N % 16 == 0."""
    if not torch.is_tensor(image) or image.dim() != 5:
        raise InputError(f"image: expected a tensor [B, {in_channels}, N, N, N], got "
                         f"{tuple(image.shape) if torch.is_tensor(image) else type(image).__name__}")
    B, C, I, J, K = image.shape
    if C != in_channels or not (I == J == K) or I % 16:
        raise InputError(f"image: expected [B, {in_channels}, N, N, N] with N a multiple of 16, "
                         f"got {tuple(image.shape)}")
    if image.device != device:
        raise InputError(f"image: on {image.device}, the model is on {device} (use model.device)")


def encode(model, image, with_seg, timer):
    """The shared first half of a forward pass: ``(encoder feature volumes, segmentation logits or None)``.

    Args:
        model: a network built by :func:`build_trunk` (``encoder``, ``decoder``, ``config``, ``device``).
        image: ``[B, C, N, N, N]`` float32 (checked by :func:`check_image`).
        with_seg: run the segmentation head; None = in training mode when the model has one.
        timer: a :class:`~heartkit.nn.timing.SectionTimer` (sections "encoder", "decoder").
    """
    check_image(image, model.config.in_channels, model.device)
    if with_seg is None:
        with_seg = model.training and model.decoder is not None
    if with_seg and model.decoder is None:
        raise InputError("with_seg: this model was built without a segmentation head (config.seg_head=False)")
    with timer("encoder"):
        feats = model.encoder(image)
    seg = None
    if with_seg:
        with timer("decoder"):
            seg = model.decoder(feats)
    return feats, seg
