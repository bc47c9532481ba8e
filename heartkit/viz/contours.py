"""Predicted contours over an image: truth and prediction label boundaries on three planes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from .report import DPI, save_figure
from .render import STRUCTURE_COLORS
from .slices import default_window


def contour_figure(image, truth_labels, pred_labels, index=None, window=None, modality: str | None = None,
                   title: str | None = None, panel_size: float = 3.4):
    """Axial, coronal and sagittal planes with truth (dashed white) and predicted (coloured) label boundaries.

    Args:
        image: ``(I, J, K)`` float, voxel frame (CT HU / MR a.u.).
        truth_labels, pred_labels: ``(I, J, K)`` int labels 0..7 on the image grid
            (e.g. :func:`heartkit.metrics.mesh_to_labels` of a predicted mesh).
        index: ``(i, j, k)`` voxel where the planes cross (default: centroid of the truth heart).
        window: display range (default :func:`heartkit.viz.slices.default_window`).
        modality: ``"ct"`` / ``"mr"`` for the default window.
        title: figure title.
    Returns:
        a matplotlib Figure.
    """
    import matplotlib.pyplot as plt

    img = np.asarray(image, dtype=np.float32)
    t = np.asarray(truth_labels)
    p = np.asarray(pred_labels)
    if img.ndim != 3 or t.shape != img.shape or p.shape != img.shape:
        raise InputError(f"image/truth_labels/pred_labels: need three 3D arrays of one shape, got {img.shape}, {t.shape}, {p.shape}")
    if index is None:
        idx = np.argwhere(t > 0)
        index = tuple(int(v) for v in (idx.mean(0) if len(idx) else np.array(img.shape) // 2))
    lo, hi = window or default_window(img, modality)
    planes = {
        "axial": (lambda a: a[:, :, index[2]].T),
        "coronal": (lambda a: a[:, index[1], :].T),
        "sagittal": (lambda a: a[index[0], :, :].T),
    }
    fig, axes = plt.subplots(1, 3, figsize=(3 * panel_size, panel_size))
    for ax, (name, cut) in zip(axes, planes.items()):
        ax.imshow(cut(img), cmap="gray", vmin=lo, vmax=hi, origin="lower")
        tt, pp = cut(t), cut(p)
        for lab in range(1, 8):
            col = STRUCTURE_COLORS.get(lab, "yellow")
            if (tt == lab).any():
                ax.contour((tt == lab).astype(float), levels=[0.5], colors="white", linewidths=0.8, linestyles="dashed")
            if (pp == lab).any():
                ax.contour((pp == lab).astype(float), levels=[0.5], colors=[col], linewidths=1.2)
        ax.set_title(name)
        ax.set_axis_off()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def save_contours(path, image, truth_labels, pred_labels, dpi: int = DPI, **kwargs) -> Path:
    """:func:`contour_figure` written to a PNG atomically (:func:`heartkit.viz.report.save_figure`; closed)."""
    return save_figure(contour_figure(image, truth_labels, pred_labels, **kwargs), path, dpi=dpi)
