"""Training data: cases on disk -> normalised samples on the model's cube, with augmentation.

``CaseDataset`` finds and reads cases (phantom layout or image/label pairs),
``preprocess`` resamples and normalises, ``augment`` moves image, labels and
ground-truth surfaces together, ``collate`` batches samples for the network.
"""

from .augment import AugmentConfig, Augmentation, augmentation_rng, sample_augmentation
from .dataset import CaseDataset, collate
from .preprocess import cube_for_box, cube_grid_points, normalize_intensity, points_to_grid, sample_volume

__all__ = [
    "AugmentConfig",
    "Augmentation",
    "augmentation_rng",
    "sample_augmentation",
    "CaseDataset",
    "collate",
    "cube_for_box",
    "cube_grid_points",
    "normalize_intensity",
    "points_to_grid",
    "sample_volume",
]
