"""A quick look at one subject: slices with labels and a 3D render of its ground truth, as PNGs."""

from __future__ import annotations

from pathlib import Path

from .._log import get_logger
from ..io.layout import IMAGE, LABEL, SUBJECT, TRUTH
from ..errors import MissingFileError
from ..io import read_mesh, read_nifti
from ..viz import save_render, save_slices
from .subject import Subject, generate_subject

log = get_logger(__name__)

__all__ = ["preview"]


def _load_folder(folder: Path):
    """(image, labels, affine, truth mesh, modality) of a subject folder."""
    import json

    if not (folder / IMAGE).exists():
        raise MissingFileError(f"{folder}: no {IMAGE} (not a subject folder)")
    img, aff = read_nifti(folder / IMAGE)
    lab, _ = read_nifti(folder / LABEL)
    truth = read_mesh(folder / TRUTH)
    meta = json.loads((folder / SUBJECT).read_text()) if (folder / SUBJECT).exists() else {}
    return img, lab, aff, truth, meta.get("modality", "ct")


def preview(out_dir, subject=None, seed: int = 0, size: int = 64, modality: str = "ct", variant: str = "wh",
            prefix: str = "phantom") -> dict:
    """Write ``<prefix>_slices.png`` (axial/coronal/sagittal with label overlay) and
    ``<prefix>_3d.png`` (ground-truth surfaces from four sides) into ``out_dir``.

    Args:
        out_dir: folder to write into (created).
        subject: a :class:`~heartkit.phantom.Subject`, a subject folder (``image.nii.gz`` ...),
            or ``None`` to generate one from ``seed``, ``size``, ``modality``, ``variant``.
        prefix: file name prefix.
    Returns:
        ``{"slices": Path, "render": Path}``.
    """

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if subject is None:
        subject = generate_subject(seed, size=size, modality=modality, variant=variant)
    if isinstance(subject, Subject):
        img, lab, aff, truth, mod = subject.image, subject.labels, subject.affine, subject.truth(), subject.modality
        name = f"seed {subject.seed}, {mod.upper()}, {subject.size}^3, phase {subject.phase:.2f}"
    else:
        img, lab, aff, truth, mod = _load_folder(Path(subject))
        name = str(subject)
    paths = {
        "slices": save_slices(out / f"{prefix}_slices.png", img, lab, aff, modality=mod, title=name),
        "render": save_render(out / f"{prefix}_3d.png", truth, views=("anterior", "left", "posterior", "superior"),
                              opacity={1: 0.55}),
    }
    log.info("preview written: %s", ", ".join(str(p) for p in paths.values()))
    return paths
