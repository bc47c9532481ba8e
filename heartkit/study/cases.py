"""The paper's qualitative figure: each method on the test subjects where ours did best, typically and worst."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._log import get_logger
from ..io.layout import IMAGE, LABEL
from ..metrics import mesh_labels
from ..viz.report import save_figure
from ..frames import reorient
from ..frames import voxel_to_world
from ..io.nifti import read_nifti
from ..viz.slices import default_window, label_cmap

log = get_logger(__name__)

__all__ = ["pick_cases", "case_figure"]


def pick_cases(ev: dict, modality: str) -> list[tuple[str, str]]:
    """``[("best", case), ("median", case), ("worst", case)]`` by the arm's whole-heart Dice of S.

    Args:
        ev: an arm's eval dict (:mod:`heartkit.study.evaluate`), normally ``ours``'.
        modality: ``"ct"`` or ``"mr"``.
    """
    rows = [r for r in ev["cases"].get(modality, []) if r["dice"].get("WH") is not None]
    if not rows:
        return []
    rows = sorted(rows, key=lambda r: r["dice"]["WH"])
    picks = [("best", rows[-1]), ("median", rows[len(rows) // 2]), ("worst", rows[0])]
    return [(k, r["case"]) for k, r in picks]


def _axial(vol, affine, k_world=None):
    """The axial RAS slice of ``vol`` (``[I, J, K]`` voxel frame) nearest world z = ``k_world`` (mm)."""

    (v,), A = reorient([np.asarray(vol)], affine, "RAS")
    z0, dz = A[2, 3], A[2, 2]
    k = int(np.clip(round((k_world - z0) / dz), 0, v.shape[2] - 1)) if k_world is not None else v.shape[2] // 2
    sx, sy = abs(A[0, 0]), abs(A[1, 1])
    ext = (A[0, 3] - sx / 2, A[0, 3] + sx * (v.shape[0] - 0.5), A[1, 3] - sy / 2, A[1, 3] + sy * (v.shape[1] - 0.5))
    return v[:, :, k].T, ext


def case_figure(models: dict, evals: dict, folder: Path, modality: str, path: Path) -> Path | None:
    """A grid of axial slices: rows best / median / worst subject (by ours), columns truth then each method.

    Args:
        models: ``{arm: ArmModel}`` (:class:`heartkit.study.evaluate.ArmModel`), in column order.
        evals: ``{arm: eval dict}``; ``evals["ours"]`` picks the subjects, each panel gives its arm's WH Dice.
        folder: the test split's folder (``case_XXX/image.nii.gz``, ``label.nii.gz``).
        modality: ``"ct"`` or ``"mr"``.
        path: the PNG to write (atomically).
    Returns:
        ``path``, or None when ``ours`` has no case of this modality.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    picks = pick_cases(evals["ours"], modality)
    if not picks:
        return None
    arms = list(models)
    fig, axes = plt.subplots(len(picks), len(arms) + 1, figsize=(2.6 * (len(arms) + 1), 2.7 * len(picks)),
                             squeeze=False)
    cmap = label_cmap()
    for r, (kind, case) in enumerate(picks):
        c = Path(folder) / case
        img, aff = read_nifti(c / IMAGE, ndim=3, dtype=np.float32)
        lab, laff = read_nifti(c / LABEL)
        zc = voxel_to_world(np.argwhere(lab > 0).mean(0, keepdims=True), laff)[0, 2]
        im, ext = _axial(img, aff, zc)
        lo, hi = default_window(img, modality)
        panels = [("truth", lab, None)]
        for a in arms:
            mesh, _ = models[a].mesh(img, aff, modality, name=str(c))
            pl = np.zeros(lab.shape, np.uint8) if mesh is None else mesh_labels(mesh, lab.shape, laff)
            d = next((x["dice"]["WH"] for x in evals[a]["cases"][modality] if x["case"] == case), None)
            panels.append((evals[a].get("label", a), pl, d))
        for j, (title, labels, d) in enumerate(panels):
            ax = axes[r, j]
            ax.imshow(im, cmap="gray", vmin=lo, vmax=hi, origin="lower", extent=ext)
            lv, lext = _axial(labels, laff, zc)
            ax.imshow(np.ma.masked_equal(lv, 0), cmap=cmap, vmin=0, vmax=cmap.N - 1, alpha=0.45, origin="lower",
                      extent=lext, interpolation="nearest")
            ax.invert_xaxis()  # radiological: the patient's right on the viewer's left
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(title if d is None else f"{title}\nWH Dice {100 * d:.1f}", fontsize=8)
            if j == 0:
                ax.set_ylabel(f"{kind}: {case}", fontsize=8)
    fig.suptitle(f"{modality.upper()} test subjects where ours did best, typically and worst (axial, through the heart)",
                 fontsize=9)
    fig.tight_layout()
    return save_figure(fig, Path(path))
