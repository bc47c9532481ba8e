"""`ModelConfig`: every size and switch of :class:`~heartkit.nn.model.HeartDeformNet`, JSON-able.

Two presets:

* ``ModelConfig()`` (the default) is sized for a CPU: 64^3 input, encoder
  widths 8/16/32/64/128, decoder 32/16/8/4, GCN hidden widths 64/32/16 and
  bridge widths 48/24 (blocks 2 and 3).
* ``ModelConfig.original()`` is the paper's network unchanged: 128^3 input,
  encoder 16/32/64/128/256, decoder 64/32/16/4, GCN hidden 256/64/32, bridges
  96/48 (Kong & Shadden 2022; fkong7/HeartDeformNets ``src/model.py``).

Everything else (dropout 0.3, Fourier features 3 x 192 with a fixed seed,
Chebyshev order K = 1, 4 graph residual blocks, handles 75/75/600, feature
levels (3,4)/(2,3)/(0,1,2), displacement scale 0.1) is the same in both.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from ..errors import InputError
from ..io.jsonable import JsonConfig

__all__ = ["ModelConfig"]


def _tuple(v):
    if isinstance(v, (list, tuple)):
        return tuple(_tuple(x) for x in v)
    return v


@dataclass(frozen=True)
class ModelConfig(JsonConfig):
    """Sizes and switches of the network (see the module docstring for the two presets).

    Attributes:
        input_size: voxels per axis of the input cube ``N`` (image ``[B, 1, N, N, N]``);
            must be divisible by 16 (four stride-2 levels).
        in_channels: image channels (1).
        encoder_widths: channels of the 5 encoder levels (strides 1/2/2/2/2).
        dropout: channel (spatial) dropout inside every context module.
        seg_head: build the U-Net segmentation decoder (training only; skippable at inference).
        seg_classes: logit channels of that head: 1 = binary heart occupancy (the paper's head,
            BCE + soft Dice), 8 = background and the 7 structures (cross-entropy + mean soft Dice
            of the structures, :mod:`heartkit.losses.multiclass`; docs/method.md §5.8).
        decoder_widths: channels of the 4 decoder blocks (coarse to fine).
        deep_supervision: also return the 1/2 and 1/4 resolution logits.
        fourier_features: number of random frequencies ``m`` (embedding has ``2 m`` channels).
        fourier_sigma: standard deviation of the frequencies ``B ~ N(0, sigma^2)`` (grid units^-1).
        fourier_seed: seed of ``B`` (fixed: part of the model, saved in the state_dict).
        gcn_hidden: hidden width of each block's graph network.
        gcn_bridge: widths of the GC(prev hidden -> w) that blocks 2.. apply before
            concatenating new image features (one per block after the first).
        gcn_res_blocks: graph residual blocks per deformation block.
        cheb_order: Chebyshev order ``K`` of every graph convolution (K=1: ``x W0 + L~ x W1``).
        handle_counts: handle-set size of each block (each must exist in the space).
        block_levels: encoder levels each block samples (0 = full resolution).
        displacement_scale: the GCN output is multiplied by this (grid units).
    """

    _what = "config"

    input_size: int = 64
    in_channels: int = 1
    encoder_widths: tuple = (8, 16, 32, 64, 128)
    dropout: float = 0.3
    seg_head: bool = True
    seg_classes: int = 1
    decoder_widths: tuple = (32, 16, 8, 4)
    deep_supervision: bool = True
    fourier_features: int = 192
    fourier_sigma: float = 1.0
    fourier_seed: int = 0
    gcn_hidden: tuple = (64, 32, 16)
    gcn_bridge: tuple = (48, 24)
    gcn_res_blocks: int = 4
    cheb_order: int = 1
    handle_counts: tuple = (75, 75, 600)
    block_levels: tuple = ((3, 4), (2, 3), (0, 1, 2))
    displacement_scale: float = 0.1

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, _tuple(getattr(self, f.name)))
        nb = len(self.handle_counts)
        if self.input_size < 16 or self.input_size % 16:
            raise InputError(f"input_size: must be a multiple of 16 (4 stride-2 levels), got {self.input_size}")
        if len(self.encoder_widths) != 5 or min(self.encoder_widths) < 1:
            raise InputError(f"encoder_widths: expected 5 positive widths, got {self.encoder_widths}")
        if len(self.decoder_widths) != 4 or min(self.decoder_widths) < 1:
            raise InputError(f"decoder_widths: expected 4 positive widths, got {self.decoder_widths}")
        if self.seg_classes not in (1, 8):
            raise InputError(f"seg_classes: expected 1 (heart occupancy) or 8 (the structures), got {self.seg_classes}")
        if not 0.0 <= self.dropout < 1.0:
            raise InputError(f"dropout: must be in [0, 1), got {self.dropout}")
        if nb < 1:
            raise InputError("handle_counts: need at least one block")
        if len(self.block_levels) != nb or len(self.gcn_hidden) != nb or len(self.gcn_bridge) != nb - 1:
            raise InputError(
                f"block_levels / gcn_hidden / gcn_bridge: need {nb} / {nb} / {nb - 1} entries for "
                f"{nb} blocks, got {len(self.block_levels)} / {len(self.gcn_hidden)} / {len(self.gcn_bridge)}"
            )
        for lv in self.block_levels:
            if not lv or any(not (0 <= int(l) < 5) for l in lv):
                raise InputError(f"block_levels: every block needs encoder levels in 0..4, got {self.block_levels}")
        if self.cheb_order < 0:
            raise InputError(f"cheb_order: must be >= 0, got {self.cheb_order}")
        if self.fourier_features < 1:
            raise InputError(f"fourier_features: must be >= 1, got {self.fourier_features}")
        if min(self.handle_counts) < 1:
            raise InputError(f"handle_counts: must be positive, got {self.handle_counts}")

    @property
    def n_blocks(self) -> int:
        return len(self.handle_counts)

    @classmethod
    def original(cls, **overrides) -> "ModelConfig":
        """The paper's sizes (128^3 input, encoder 16..256, GCN hidden 256/64/32, bridges 96/48)."""
        base = dict(
            input_size=128,
            encoder_widths=(16, 32, 64, 128, 256),
            decoder_widths=(64, 32, 16, 4),
            gcn_hidden=(256, 64, 32),
            gcn_bridge=(96, 48),
        )
        base.update(overrides)
        return cls(**base)

    def replace(self, **changes) -> "ModelConfig":
        """A copy with some fields changed (validated again)."""
        d = self.to_dict()
        d.update(changes)
        return ModelConfig.from_dict(d)

