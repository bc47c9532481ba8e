"""Axial, coronal and sagittal slices of a volume with an optional label overlay (matplotlib).

Slices are drawn in world millimetres (the extent comes from the affine) in
the radiological convention: the patient's right on the viewer's left in
axial and coronal views, anterior up in axial views, superior up in coronal
and sagittal views, anterior on the left in sagittal views. Works for any
axis-aligned affine, so cropped volumes show their true physical position.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError, check_choices
from .render import STRUCTURE_COLORS
from .report import DPI, save_figure
from ..frames import reorient, voxel_to_world, world_to_voxel

PLANES = ("axial", "coronal", "sagittal")

__all__ = ["PLANES", "slice_figure", "save_slices", "label_cmap", "default_window"]


def label_cmap(colors=None):
    """A ``ListedColormap`` for labels 0..7 (0 transparent) from :data:`~heartkit.viz.render.STRUCTURE_COLORS`."""
    from matplotlib.colors import ListedColormap, to_rgba

    colors = STRUCTURE_COLORS if colors is None else colors
    n = max(8, max(colors) + 1)
    rgba = [(0, 0, 0, 0)] + [to_rgba(colors.get(i, "lightgray")) for i in range(1, n)]
    return ListedColormap(rgba)


def default_window(image: np.ndarray, modality: str | None = None) -> tuple[float, float]:
    """Display window: CT soft tissue (-400, 600) HU, else the 1st-99.5th percentile."""
    if modality == "ct":
        return (-400.0, 600.0)
    lo, hi = np.percentile(np.asarray(image, np.float32), [1.0, 99.5])
    return float(lo), float(max(hi, lo + 1e-6))


def _axis_aligned(affine) -> np.ndarray:
    A = np.asarray(affine, np.float64)
    if A.shape != (4, 4):
        raise InputError(f"affine: expected 4x4, got {A.shape}")
    M = A[:3, :3]
    if np.abs(M - np.diag(np.diag(M))).max() > 1e-6 * np.abs(M).max():
        raise InputError("affine: slices need an axis-aligned affine (resample the volume first)")
    return A


def _is_ras(affine) -> bool:
    """True when ``affine`` is diagonal with positive spacings (voxel axes along +R, +A, +S)."""
    M = np.asarray(affine, np.float64)[:3, :3]
    return bool(np.abs(M - np.diag(np.diag(M))).max() <= 1e-6 * np.abs(M).max() and (np.diag(M) > 0).all())


def _plane(vol: np.ndarray, A: np.ndarray, plane: str, index: int):
    """(2D array to show with origin='lower', its extent [x0, x1, y0, y1] in mm, (flip x, flip y) for
    the radiological display, axis labels)."""
    sp = np.diag(A[:3, :3])
    o = A[:3, 3]
    n = vol.shape

    def ext(ax):
        a, b = o[ax], o[ax] + sp[ax] * (n[ax] - 1)
        return a - sp[ax] / 2, b + sp[ax] / 2

    if plane == "axial":
        img = vol[:, :, index].T  # rows j (y), columns i (x)
        (x0, x1), (y0, y1) = ext(0), ext(1)
        return img, [x0, x1, y0, y1], (True, False), ("R  <-  x (mm)  ->  L", "y (mm, anterior up)")
    if plane == "coronal":
        img = vol[:, index, :].T  # rows k (z), columns i (x)
        (x0, x1), (z0, z1) = ext(0), ext(2)
        return img, [x0, x1, z0, z1], (True, False), ("R  <-  x (mm)  ->  L", "z (mm, superior up)")
    img = vol[index, :, :].T  # rows k (z), columns j (y)
    (y0, y1), (z0, z1) = ext(1), ext(2)
    return img, [y0, y1, z0, z1], (True, False), ("A  <-  y (mm)  ->  P", "z (mm, superior up)")


def slice_figure(image, labels=None, affine=None, index=None, planes=PLANES, window=None, modality=None,
                 alpha: float = 0.4, title: str | None = None, panel_size: float = 3.6, show_labels_only: bool = False,
                 boxes=None):
    """A matplotlib figure with one panel per plane (and, with labels, a second row with the overlay).

    Args:
        image: ``(I, J, K)`` volume (voxel frame), e.g. CT HU or MR a.u.; may be ``None`` with labels.
        labels: ``(I, J, K)`` integer labels 0..7 of the same shape (optional).
        affine: ``(4, 4)`` axis-aligned voxel -> world mm, any axis codes (shown reoriented to RAS;
            default: identity, 1 mm voxels).
        index: ``(i, j, k)`` voxel (of the arrays as given) where the three planes cross (default: the labels' centroid, or the centre).
        planes: a subset of ``("axial", "coronal", "sagittal")``.
        window: ``(low, high)`` display range (default :func:`default_window`).
        modality: ``"ct"`` picks the soft-tissue CT window.
        alpha: label overlay opacity.
        title: figure title.
        show_labels_only: one row with the overlay only (no plain image row).
        boxes: boxes to draw on every panel: ``[(lo (3,), hi (3,), colour, label), ...]``, world mm (RAS),
            e.g. the heart's box and the cube the model read (``heartkit predict``'s ``roi.png``).
    Returns:
        ``matplotlib.figure.Figure`` (not shown; use :func:`save_slices` to write a PNG).
    """
    import matplotlib.pyplot as plt

    vol = None if image is None else np.asarray(image)
    lab = None if labels is None else np.asarray(labels)
    ref = vol if vol is not None else lab
    if ref is None:
        raise InputError("image: give an image, labels or both")
    if ref.ndim != 3:
        raise InputError(f"image: expected a 3D volume, got shape {ref.shape}")
    if vol is not None and lab is not None and vol.shape != lab.shape:
        raise InputError(f"labels: shape {lab.shape} differs from the image's {vol.shape}")
    planes = check_choices(planes, PLANES, "planes", "plane")
    if affine is not None and not _is_ras(affine):  # any axis codes are shown in the radiological RAS layout

        old = np.asarray(affine, np.float64)
        arrs, affine = reorient([a for a in (vol, lab) if a is not None], old, "RAS")
        vol, lab = (arrs.pop(0) if vol is not None else None), (arrs.pop(0) if lab is not None else None)
        ref = vol if vol is not None else lab
        if index is not None:  # the same voxel, in the new order
            index = np.round(world_to_voxel(voxel_to_world(np.asarray(index, float)[None], old), affine)[0])
    A = _axis_aligned(np.eye(4) if affine is None else affine)
    if index is None:
        if lab is not None and (lab > 0).any():
            index = np.round(np.argwhere(lab > 0).mean(0)).astype(int)
        else:
            index = np.array(ref.shape) // 2
    index = np.clip(np.asarray(index, int), 0, np.array(ref.shape) - 1)
    if vol is not None and window is None:
        window = default_window(vol, modality)
    rows = []
    if vol is not None and not show_labels_only:
        rows.append("image")
    if lab is not None:
        rows.append("overlay")
    fig, axs = plt.subplots(len(rows), len(planes), figsize=(panel_size * len(planes), panel_size * len(rows)),
                            squeeze=False)
    cmap = label_cmap()
    which = {"axial": 2, "coronal": 1, "sagittal": 0}
    for c, p in enumerate(planes):
        k = int(index[which[p]])
        for r, kind in enumerate(rows):
            ax = axs[r, c]
            if vol is not None:
                img, extent, flip, (xl, yl) = _plane(vol, A, p, k)
                ax.imshow(img, origin="lower", cmap="gray", vmin=window[0], vmax=window[1], extent=extent,
                          interpolation="nearest")
            if kind == "overlay":
                li, extent, flip, (xl, yl) = _plane(lab, A, p, k)
                ax.imshow(np.ma.masked_equal(li, 0), origin="lower", cmap=cmap, vmin=0, vmax=cmap.N - 1,
                          alpha=alpha if vol is not None else 1.0, extent=extent, interpolation="nearest")
            for lo, hi, colour, text in boxes or ():
                from matplotlib.patches import Rectangle

                a0, a1 = {"axial": (0, 1), "coronal": (0, 2), "sagittal": (1, 2)}[p]
                ax.add_patch(Rectangle((lo[a0], lo[a1]), hi[a0] - lo[a0], hi[a1] - lo[a1], fill=False, lw=1.2,
                                       ec=colour, label=text))
                if c == 0 and r == 0 and text:
                    ax.legend(fontsize=6, loc="upper right", framealpha=0.6)
            if flip[0]:  # radiological: the patient's right (and, sagittally, anterior) on the viewer's left
                ax.set_xlim(max(extent[:2]), min(extent[:2]))
            ax.set_title(f"{p} ({'ijk'[which[p]]} = {k})", fontsize=9)
            ax.set_xlabel(xl, fontsize=7)
            ax.set_ylabel(yl, fontsize=7)
            ax.tick_params(labelsize=6)
            ax.set_aspect("equal")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def save_slices(path, image, labels=None, affine=None, dpi: int = DPI, **kwargs) -> Path:
    """:func:`slice_figure` written to a PNG atomically (:func:`heartkit.viz.report.save_figure`); returns the path
    (the figure is closed)."""
    return save_figure(slice_figure(image, labels, affine, **kwargs), path, dpi=dpi)
