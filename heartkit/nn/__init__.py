"""The network (Kong & Shadden 2022): encoder, segmentation head, feature sampling, Chebyshev GCN blocks.

``HeartDeformNet(config, space)(image)`` -> per block ``S`` (every vertex) and
``V = W S[handles]``, all in the grid frame.
"""

from .checkpoint import load_checkpoint, save_checkpoint
from .config import ModelConfig
from .device import default_device
from .model import HeartDeformNet

__all__ = ["ModelConfig", "HeartDeformNet", "default_device", "save_checkpoint", "load_checkpoint"]
