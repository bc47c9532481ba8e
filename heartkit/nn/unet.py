"""`ResidualUNet`: the segmentation baseline ``unet_mc`` of the paper's comparison study.

Kong & Shadden (2022) compare their mesh network against a residual 3D U-Net
(Isensee et al. 2017) trained on the 8-class label maps (background + the seven
structures of :data:`heartkit.labels.STRUCTURES`), whose predicted labels are then
meshed by marching cubes per structure (:mod:`heartkit.prediction.labels`).

The network is the kit's own parts: the residual :class:`~heartkit.nn.encoder.Encoder`
(widths ``ModelConfig.encoder_widths``, channel dropout ``ModelConfig.dropout``) and the Isensee
:class:`~heartkit.nn.decoder.SegmentationDecoder` (widths ``ModelConfig.decoder_widths``) with
``out_channels = n_classes`` and deep supervision. There is no graph network; the mesh fields of
the config (handles, GCN widths, Fourier features ...) are ignored.

It plugs into :func:`heartkit.training.train` through :func:`unet_model_fn` and
:func:`heartkit.losses.multiclass.unet_loss_fn` (set ``train.val_dice: false``: there are no
mesh blocks to rasterise).
"""

from __future__ import annotations

import numbers

import torch
from torch import nn

from .._log import get_logger
from ..errors import InputError
from ._trunk import n_params
from .config import ModelConfig
from .decoder import SegmentationDecoder
from .device import default_device
from .encoder import Encoder

__all__ = ["ResidualUNet", "unet_model_fn"]

log = get_logger(__name__)


class ResidualUNet(nn.Module):
    """Image -> per-voxel class logits (background + 7 structures), with deep supervision.

    Args:
        config: a :class:`~heartkit.nn.config.ModelConfig` (``in_channels``, ``encoder_widths``,
            ``dropout``, ``decoder_widths``, ``deep_supervision`` are used; the rest is ignored).
        space: unused (kept so the trainer's ``model_fn(model_cfg, space, device)`` signature
            fits); when given, its ``hash()`` is stored as ``space_hash``.
        device: where to put the model (default :func:`heartkit.nn.device.default_device`).
        n_classes: logit channels, background included (8: labels 0..7).

    The forward pass always runs the decoder (it is the model's output), so both of the trainer's
    validation calls, ``model(image)`` and ``model(image, with_seg=True)``, work.
    """

    def __init__(self, config: ModelConfig, space=None, device=None, n_classes: int = 8):
        super().__init__()
        if not isinstance(config, ModelConfig):
            raise InputError(f"config: expected a ModelConfig, got {type(config).__name__}")
        if not isinstance(n_classes, numbers.Integral) or isinstance(n_classes, bool) or n_classes < 2:
            raise InputError(f"n_classes: need at least 2 classes (background + one structure), got {n_classes!r}")
        self.config = config
        self.n_classes = int(n_classes)
        c = config
        self.encoder = Encoder(c.in_channels, c.encoder_widths, c.dropout)
        self.decoder = SegmentationDecoder(c.encoder_widths, c.decoder_widths, c.deep_supervision,
                                           out_channels=self.n_classes)
        self.space_hash = space.hash() if space is not None and hasattr(space, "hash") else None
        self.to(default_device() if device is None else torch.device(device))
        d = self.describe()
        log.info("ResidualUNet: %s parameters (encoder %s, decoder %s); %d classes, device %s",
                 f"{d['total']:,}", f"{d['encoder']:,}", f"{d['decoder']:,}", self.n_classes, self.device)

    @property
    def device(self) -> torch.device:
        return self.decoder.out0.weight.device

    def describe(self) -> dict:
        """Parameter counts ``{"encoder", "decoder", "gcn": 0, "total"}`` (``total = encoder + decoder``)."""
        return {"encoder": n_params(self.encoder), "decoder": n_params(self.decoder), "gcn": 0,
                "total": n_params(self)}

    def _check_image(self, image):
        c = self.config.in_channels
        if not torch.is_tensor(image) or image.dim() != 5:
            raise InputError(f"image: expected a tensor [B, {c}, N, N, N], got "
                             f"{tuple(image.shape) if torch.is_tensor(image) else type(image).__name__}")
        B, C, I, J, K = image.shape
        if C != c or not (I == J == K) or I % 16 or I == 0:
            raise InputError(f"image: expected [B, {c}, N, N, N] with N a multiple of 16, got {tuple(image.shape)}")
        if image.device != self.device:
            raise InputError(f"image: on {image.device}, the model is on {self.device} (use model.device)")

    def forward(self, image: torch.Tensor, with_seg: bool | None = None) -> dict:
        """Class logits of every voxel.

        Args:
            image: ``[B, 1, N, N, N]`` float32 (grid frame of its cube; ``N`` a multiple of 16).
            with_seg: ignored (the logits are the output; accepted for the trainer's validation call).
        Returns:
            ``{"blocks": [], "seg": [logits [B, C, N, N, N], [B, C, N/2, ...], [B, C, N/4, ...]]}``,
            float32, ``C = n_classes``, full resolution first (one entry without deep supervision).
        """
        self._check_image(image)
        return {"blocks": [], "seg": self.decoder(self.encoder(image))}


def unet_model_fn(n_classes: int = 8):
    """A trainer ``model_fn(model_cfg: dict, space, device) -> ResidualUNet`` (config through
    :meth:`ModelConfig.from_dict`), for ``heartkit.training.train(..., model_fn=unet_model_fn())``."""

    def model_fn(model_cfg: dict, space, device):
        return ResidualUNet(ModelConfig.from_dict(model_cfg), space, device=device, n_classes=n_classes)

    return model_fn
