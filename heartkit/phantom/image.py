"""Image synthesis: CT-like (HU) and MR-like (a.u.) volumes from the tissue classes.

CT (contrast-enhanced, docs/population.md): left-heart blood 300-450 HU, the
right heart a little less enhanced (floored at 250 HU), myocardium 80-140,
fat about -100, lung about -850, muscle 35-60, cortical bone 400-1000, air
-1000. MR (bSSFP-like cine): bright blood, dark myocardium, bright fat, dark
lung, under a smooth multiplicative bias field.

Both: every tissue value is drawn per subject (``params["ct"]`` /
``params["mr"]``); the class image is blurred with a Gaussian point-spread
whose width is at least about half a voxel, which is what makes boundary
voxels a mixture of the two tissues (partial volume); then noise (Gaussian,
slightly correlated, for CT; Rician for MR). CT is rounded to integer HU
(stored as int16), MR to integer a.u. (stored as float32), so the image in
memory is exactly what the file holds.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from . import torso as T

__all__ = ["synthesize_ct", "synthesize_mr", "synthesize"]


def _psf_sigma(blur_mm: float, spacing: float) -> float:
    """Gaussian sigma in voxels: the scanner blur plus half a voxel (partial volume)."""
    return float(np.sqrt((blur_mm / spacing) ** 2 + 0.45**2))


def _lut_image(cls: np.ndarray, values: dict[int, float]) -> np.ndarray:
    lut = np.zeros(len(T.CLASS_NAMES), np.float32)
    for c, v in values.items():
        lut[c] = v
    return lut[cls]


def synthesize_ct(cls: np.ndarray, ct: dict, spacing: float, rng: np.random.Generator, X: np.ndarray) -> np.ndarray:
    """CT-like image in HU.

    Args:
        cls: ``(I, J, K)`` uint8 tissue classes (:mod:`.torso`).
        ct: ``params["ct"]`` tissue values (HU), noise (HU) and blur (mm).
        spacing: mm per voxel.
        rng: noise generator.
        X: ``(3, N)`` float32 world mm of the voxels (for smooth texture).
    Returns:
        ``(I, J, K)`` float32 integer-valued HU in ``[-1024, 3071]``.
    """
    right = max(120.0, ct["blood_left"] * ct["right_enhancement"])
    vals = {T.AIR: -1000.0, T.FAT: ct["fat"], T.MUSCLE: ct["muscle"], T.BONE: ct["bone"], T.MARROW: 220.0,
            T.LUNG: ct["lung"], T.MYO: ct["myocardium"], T.BLOOD_L: ct["blood_left"], T.BLOOD_R: right,
            T.SOFT: 40.0}
    img = _lut_image(cls, vals)
    # lung texture: a little smooth heterogeneity
    lung = cls == T.LUNG
    if lung.any():
        tex = ndimage.gaussian_filter(rng.standard_normal(cls.shape).astype(np.float32), 1.5 / 1.0)
        img[lung] += 60.0 * tex[lung]
    img = ndimage.gaussian_filter(img, _psf_sigma(ct["blur"], spacing), mode="nearest")
    noise = ndimage.gaussian_filter(rng.standard_normal(cls.shape).astype(np.float32), 0.5)
    noise *= np.float32(ct["noise"] / max(float(noise.std()), 1e-6))
    img += noise
    return np.clip(np.round(img), -1024, 3071).astype(np.float32)


def _bias_field(X: np.ndarray, strength: float, rng: np.random.Generator) -> np.ndarray:
    """Smooth multiplicative field ``exp(strength * s(x))`` with ``s`` in about [-1, 1], ``(N,)`` float32."""
    X64 = np.asarray(X, np.float64)  # float64: the same values on any CPU
    s = np.zeros(X.shape[1], np.float64)
    for _ in range(3):
        k = rng.normal(size=3)
        k = k / np.linalg.norm(k) * 2 * np.pi / rng.uniform(250.0, 450.0)
        s += np.cos(k[0] * X64[0] + k[1] * X64[1] + k[2] * X64[2] + rng.uniform(0, 2 * np.pi))
    return np.exp(strength * s / 1.5).astype(np.float32)


def synthesize_mr(cls: np.ndarray, mr: dict, spacing: float, rng: np.random.Generator, X: np.ndarray) -> np.ndarray:
    """MR-like (bSSFP) image in arbitrary units.

    Args:
        cls: ``(I, J, K)`` uint8 tissue classes.
        mr: ``params["mr"]`` relative tissue values, bias strength, noise, gain, blur (mm).
        spacing: mm per voxel.
        rng: noise generator.
        X: ``(3, N)`` float32 world mm (bias field).
    Returns:
        ``(I, J, K)`` float32, integer-valued, >= 0.
    """
    vals = {T.AIR: 0.0, T.FAT: mr["fat"], T.MUSCLE: mr["muscle"], T.BONE: 0.08, T.MARROW: mr["bone"],
            T.LUNG: mr["lung"], T.MYO: mr["myocardium"], T.BLOOD_L: mr["blood"], T.BLOOD_R: mr["blood"] * 0.97,
            T.SOFT: mr["muscle"]}
    img = _lut_image(cls, vals)
    img = ndimage.gaussian_filter(img, _psf_sigma(mr["blur"], spacing), mode="nearest")
    img *= _bias_field(X, mr["bias"], rng).reshape(cls.shape)
    sig = np.float32(mr["noise"] * mr["blood"])
    n1 = rng.standard_normal(cls.shape).astype(np.float32) * sig
    n2 = rng.standard_normal(cls.shape).astype(np.float32) * sig
    img = np.sqrt((img + n1) ** 2 + n2**2) * np.float32(mr["gain"])
    return np.round(img).astype(np.float32)


def synthesize(modality: str, cls: np.ndarray, params: dict, spacing: float, rng: np.random.Generator,
               X: np.ndarray) -> np.ndarray:
    """Dispatch on ``modality`` (``"ct"`` or ``"mr"``); see :func:`synthesize_ct` / :func:`synthesize_mr`."""
    if modality == "ct":
        return synthesize_ct(cls, params["ct"], spacing, rng, X)
    return synthesize_mr(cls, params["mr"], spacing, rng, X)
