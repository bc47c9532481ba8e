"""From the localiser's probabilities to the heart's centre and box, and to the cube the mesh model reads."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .._log import get_logger
from ..errors import InputError
from ..frames import Cube, voxel_to_world
from .coarse import coarse_cube, coarse_volume
from ..data.preprocess import normalize_intensity
from ..nn.single import single_forward

log = get_logger(__name__)

__all__ = ["HeartRegion", "heart_region", "locate_heart", "roi_cube", "parse_roi", "check_box", "ROI_EXTENT_MM",
           "FULL_MIN_MM", "FULL_MAX_MM", "MIN_HEART_ML"]

#: side of the cube the mesh model reads around a located heart (mm): the middle of its training fields
ROI_EXTENT_MM = 220.0
#: images whose longest extent lies in [FULL_MIN_MM, FULL_MAX_MM] (mm) are read whole, as in training (190-250 mm
#: fields); a narrower or wider one is read as a ROI_EXTENT_MM cube around the located heart (outside the image:
#: background), so the heart is always seen at a scale the model was trained on
FULL_MIN_MM = 190.0
FULL_MAX_MM = 260.0
#: a heart smaller than this (mL) is "no heart found"
MIN_HEART_ML = 100.0


@dataclass
class HeartRegion:
    """Where the localiser puts the heart (world mm, RAS).

    Attributes:
        center: ``(3,)`` probability-weighted centroid of the heart.
        box: ``(2, 3)`` lower and upper corner of the largest connected region above the threshold.
        peak: highest heart probability in the image.
        volume_ml: volume above the threshold (mL, coarse).
        seconds: time the coarse pass took (resampling and network).
        cube: the :class:`~heartkit.frames.Cube` of the localiser's output (half the coarse cube's voxels).
    """

    center: np.ndarray
    box: np.ndarray
    peak: float
    volume_ml: float
    seconds: float
    cube: Cube

    def to_dict(self) -> dict:
        return {"center_mm": [float(v) for v in self.center], "box_mm": [float(v) for v in self.box.ravel()],
                "peak_probability": float(self.peak), "volume_ml": float(self.volume_ml),
                "seconds": float(self.seconds), "coarse_cube": self.cube.to_dict()}


def heart_region(prob, cube: Cube, threshold: float = 0.5, name: str = "image") -> HeartRegion:
    """The heart's centre and box from heart probabilities on the coarse cube.

    Args:
        prob: ``[N, N, N]`` float in ``[0, 1]`` on ``cube``'s array.
        cube: the coarse cube.
        threshold: probability that counts as heart.
        name: the image, for errors.
    Returns:
        :class:`HeartRegion` (``seconds`` 0).
    Raises:
        InputError when no heart of at least :data:`MIN_HEART_ML` is found (an empty or uniform image).
    """
    from scipy import ndimage

    p = np.asarray(prob, np.float64)
    peak = float(p.max()) if p.size else 0.0
    mask = p > threshold
    lab, n = ndimage.label(mask)
    voxel_ml = cube.spacing**3 / 1000.0
    if n:
        sizes = np.bincount(lab.ravel())[1:]
        keep = lab == (int(sizes.argmax()) + 1)
        vol = float(keep.sum() * voxel_ml)
    else:
        keep, vol = mask, 0.0
    if vol < MIN_HEART_ML:
        raise InputError(
            f"{name}: no heart found (the localiser's highest heart probability is {peak:.2f}, {vol:.0f} mL above "
            f"{threshold}); is this a cardiac CT or MR? Give --roi full to mesh the whole image, or --roi "
            "x0,y0,z0,x1,y1,z1 (world mm)"
        )
    # centroid weighted by probability, over the kept component grown by one voxel (its soft edge)
    near = ndimage.binary_dilation(keep, iterations=1)
    w = np.where(near, p, 0.0)
    idx = np.indices(p.shape).reshape(3, -1).T
    center = voxel_to_world((w.ravel()[:, None] * idx).sum(0, keepdims=True) / w.sum(), cube.affine)[0]
    ijk = np.argwhere(keep)
    half = cube.spacing / 2.0
    box = np.stack([voxel_to_world(ijk.min(0, keepdims=True), cube.affine)[0] - half,
                    voxel_to_world(ijk.max(0, keepdims=True), cube.affine)[0] + half])
    return HeartRegion(center, box, peak, vol, 0.0, cube)


def locate_heart(localiser, image, affine, modality: str, name: str = "image") -> HeartRegion:
    """The coarse pass: normalise, resample the whole image onto the localiser's cube, run it, find the heart.

    Args:
        localiser: a :class:`~heartkit.roi.net.Localiser` (eval mode).
        image: ``[I, J, K]`` array, voxel frame (CT in HU, MR in a.u.). affine: ``(4, 4)`` voxel -> world mm.
        modality: ``"ct"`` or ``"mr"``. name: the image, for errors.
    Returns:
        :class:`HeartRegion` with ``seconds`` set.
    """
    import torch

    t0 = time.perf_counter()
    a = np.asarray(image)
    cube = coarse_cube(a.shape, affine, localiser.size)
    x = coarse_volume(normalize_intensity(a, modality, name=name), affine, cube)

    # one thread: in the middle of numpy work, waking a second thread for these small convolutions costs
    # more than it gains (0.13 against 0.19 s a volume end to end on 2 cores, benchmarks/inference.py)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with torch.no_grad():
            logits = single_forward(localiser, torch.from_numpy(np.ascontiguousarray(x))[None, None])
    finally:
        torch.set_num_threads(threads)
    prob = torch.sigmoid(logits)[0, 0].numpy()
    region = heart_region(prob, localiser.output_cube(cube), name=name)
    region.seconds = time.perf_counter() - t0
    log.info("%s: heart at %s mm (box %s .. %s mm, peak probability %.2f), located in %.3f s", name,
             np.round(region.center, 1).tolist(), np.round(region.box[0], 0).tolist(), np.round(region.box[1], 0).tolist(),
             region.peak, region.seconds)
    return region


def roi_cube(center, size: int, extent_mm: float = ROI_EXTENT_MM) -> Cube:
    """The cube the mesh model reads around a heart centre (world mm)."""
    return Cube(tuple(float(v) for v in np.asarray(center, np.float64)), float(extent_mm), int(size))


def parse_roi(text) -> str | np.ndarray:
    """``--roi``: ``"auto"``, ``"full"`` or ``"x0,y0,z0,x1,y1,z1"`` (world mm) -> the mode or a ``(2, 3)`` box.

    Raises:
        InputError naming ``--roi`` (not six numbers, not finite, zero or negative size).
    """
    if isinstance(text, str) and text.strip().lower() in ("auto", "full"):
        return text.strip().lower()
    try:
        v = np.asarray([float(x) for x in str(text).split(",")], np.float64)
    except ValueError:
        v = np.zeros(0)
    if v.shape != (6,) or not np.all(np.isfinite(v)):
        raise InputError(f"--roi: expected auto, full or six numbers x0,y0,z0,x1,y1,z1 (world mm), got {text!r}")
    box = np.stack([np.minimum(v[:3], v[3:]), np.maximum(v[:3], v[3:])])
    if np.any(box[1] - box[0] <= 0):
        raise InputError(f"--roi: the box {text!r} has zero size along an axis")
    return box


def check_box(box, shape, affine, name: str = "image") -> None:
    """A user's ``--roi`` box must overlap the image (world mm); else a clear error."""
    corners = np.array(np.meshgrid(*[[0, s - 1] for s in shape], indexing="ij")).reshape(3, -1).T
    w = voxel_to_world(corners, affine)
    lo, hi = w.min(0), w.max(0)
    if np.any(box[1] <= lo) or np.any(box[0] >= hi):
        raise InputError(
            f"--roi: the box {np.round(box[0], 1).tolist()} .. {np.round(box[1], 1).tolist()} mm lies outside {name} "
            f"({np.round(lo, 1).tolist()} .. {np.round(hi, 1).tolist()} mm)"
        )
