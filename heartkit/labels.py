"""Structure labels (MMWHS convention, as the original HeartDeformNets)."""

from __future__ import annotations

import numpy as np

from .errors import InputError

#: label value -> short structure name
STRUCTURES: dict[int, str] = {1: "Myo", 2: "LA", 3: "LV", 4: "RA", 5: "RV", 6: "Ao", 7: "PA"}
#: short name -> label value
LABELS: dict[str, int] = {v: k for k, v in STRUCTURES.items()}
#: long names, for reports and notebooks
LONG_NAMES: dict[int, str] = {
    1: "LV myocardium",
    2: "left atrium",
    3: "LV blood pool",
    4: "right atrium",
    5: "right ventricle",
    6: "aorta",
    7: "pulmonary artery",
}
#: the two anatomy variants: "wh" (LA with pulmonary-vein stubs, RA with venae cavae) and "mmwhs" (the seven
#: MMWHS structures without them); the phantom draws them, the default templates and spaces exist for both
VARIANTS = ("wh", "mmwhs")

#: raw MMWHS label values -> heartkit labels (421 also occurs and means LA)
MMWHS_RAW: dict[int, int] = {205: 1, 420: 2, 421: 2, 500: 3, 550: 4, 600: 5, 820: 6, 850: 7}


def normalize_labels(labels, name: str = "labels") -> np.ndarray:
    """Map a label volume to heartkit labels 0..7 (uint8).

    Accepts volumes already in 0..7 or with raw MMWHS values (205, 420, 421,
    500, 550, 600, 820, 850). Any other value is an error naming it.

    Args:
        labels: integer array, any shape.
    Returns:
        uint8 array of the same shape, values in 0..7.
    """
    a = np.asarray(labels)
    if not np.issubdtype(a.dtype, np.integer):
        if not np.all(np.isfinite(a)) or not np.all(a == np.round(a)):
            raise InputError(f"{name}: label values must be integers")
        a = a.astype(np.int64)
    vals = np.unique(a)
    if np.all(np.isin(vals, list(range(8)))):
        return a.astype(np.uint8)
    raw = set(MMWHS_RAW) | {0}
    bad = [int(v) for v in vals if int(v) not in raw]
    if bad:
        raise InputError(f"{name}: unknown label values {bad[:10]} (expected 0..7 or MMWHS raw values {sorted(MMWHS_RAW)})")
    out = np.zeros(a.shape, np.uint8)
    for r, l in MMWHS_RAW.items():
        out[a == r] = l
    return out
