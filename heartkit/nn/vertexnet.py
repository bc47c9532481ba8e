"""`VertexGCN`: the MeshDeformNet baseline (Kong et al. 2021): graph blocks displace every template vertex, no W.

:class:`~heartkit.nn.model.HeartDeformNet` without the handle space: the same encoder,
segmentation head, Fourier embedding and graph deformation blocks on the template's own
mesh graph, and each block's per-vertex mesh ``S`` is its output (``V = S``; the product
``W S[handles]`` is not computed). The regularisers that keep such a free mesh smooth
are in :func:`heartkit.losses.regularize.vertex_gcn_loss`.

All positions are in the **grid frame** of :mod:`heartkit.frames` (``[-1, 1]^3``).
"""

from __future__ import annotations

import torch

from .config import ModelConfig
from .model import HeartDeformNet

__all__ = ["VertexGCN", "vertex_model_fn", "VERTEX_CHECKPOINT_KIND"]

VERTEX_CHECKPOINT_KIND = "heartkit.VertexGCN"


class VertexGCN(HeartDeformNet):
    """Image -> whole-heart meshes by per-vertex displacements: ``V = S``.

    Arguments, attributes and buffers as :class:`~heartkit.nn.model.HeartDeformNet` (the
    space must hold ``config.handle_counts``, whose W are kept but unused by :meth:`forward`).
    Forward returns the same dict, with ``out["blocks"][b]["V"] is out["blocks"][b]["S"]``.
    Its checkpoints carry the kind ``"heartkit.VertexGCN"``, so
    :meth:`HeartDeformNet.from_checkpoint` (and the Predictor) refuse them rather than read them through W.
    The inherited :meth:`predict_onto` still reads ``S[handles]`` through another template's W
    (an approximation of what this network predicts, not its output).
    """

    checkpoint_kind = VERTEX_CHECKPOINT_KIND

    def _handle_mesh(self, b: int, S: torch.Tensor) -> torch.Tensor:
        """``V = S``: block ``b``'s per-vertex mesh ``[B, n, 3]`` (grid frame) is its output."""
        return S


def vertex_model_fn():
    """A ``model_fn(model_cfg: dict, space, device) -> VertexGCN`` for :func:`heartkit.training.train`."""

    def model_fn(model_cfg: dict, space, device) -> VertexGCN:
        return VertexGCN(ModelConfig.from_dict(model_cfg), space, device=device)

    return model_fn
