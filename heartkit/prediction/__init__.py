"""Prediction: images -> whole-heart meshes in world mm (single volumes, 4D series, template swaps)."""

from .image import PreparedImage, prepare_array
from .predictor import Prediction, Predictor, volume_table

__all__ = ["PreparedImage", "prepare_array", "Prediction", "Predictor", "volume_table"]
