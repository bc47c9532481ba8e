"""Find the heart first: a coarse pass over the whole image gives the region the mesh model reads.

A researcher's scan covers 250-400 mm of chest; the mesh model was trained on fields of 190-250 mm
centred near the heart. :class:`Localiser` (a small 3D U-Net on a 48^3 resampling of the whole image)
marks the heart; :func:`heart_region` turns its probabilities into the heart's centre and box, and
:func:`roi_cube` into the cube the mesh model reads. Entry points: :func:`load_localiser`,
:func:`locate_heart`, :func:`heartkit.roi.train.train_localiser` (``heartkit localiser``).
"""

from .coarse import coarse_cube, coarse_volume
from .locate import HeartRegion, heart_region, locate_heart, parse_roi, roi_cube
from .net import Localiser, load_localiser

__all__ = ["coarse_cube", "coarse_volume", "HeartRegion", "heart_region", "locate_heart", "parse_roi", "roi_cube",
           "Localiser", "load_localiser"]
