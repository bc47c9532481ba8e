"""The on-disk layout, written once: file names, case and series discovery, phase folders.

A **case folder** (what ``heartkit phantom`` writes per subject)::

    case_000/image.nii.gz     the image (CT int16 HU / MR float32), voxel -> world mm (RAS) affine
             label.nii.gz     uint8 labels 0..7 (or MMWHS raw values), same grid
             truth.vtp        ground-truth surfaces, world mm (point + cell RegionId); optional
             subject.json     seed, params, caps, volumes; optional

A **flat** folder of real scans holds ``<id>_image.nii.gz`` / ``<id>_label.nii.gz`` pairs
(:func:`flat_name`). A **4D series** is a folder of phase folders ``phase_00/``, ``phase_01/`` ...
(:data:`PHASE_RE`, :func:`phase_name`), each a case folder, plus the series' ``subject.json``.
A **cohort** is a folder of case or series folders with ``manifest.json`` at the top.

Two discoveries, for two jobs:

* :func:`find_case_files`: the *inputs* of a dataset (every image, with its label, truth and
  subject files; flat layouts and ``*`` patterns), as :class:`CaseFiles`;
* :func:`find_truth_cases`: the *truth cases* of an evaluation (case ids: every folder holding a
  label map, relative to the truth folder, so a series' ``phase_XX`` folders are cases).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError, MissingFileError
from .reading import existing

__all__ = ["IMAGE", "LABEL", "TRUTH", "SUBJECT", "MANIFEST", "PHASE_RE", "flat_name", "phase_name",
           "is_phase_folder", "phase_folders", "is_series", "find_series", "series_pred_dir", "case_folders",
           "series_folders", "find_truth_cases", "CaseFiles", "find_case_files"]

#: the image of a case folder (NIfTI, voxel -> world mm RAS affine)
IMAGE = "image.nii.gz"
#: the label map of a case folder (NIfTI uint8, 0..7 or MMWHS raw values)
LABEL = "label.nii.gz"
#: the ground-truth surfaces of a case folder (VTK PolyData, world mm, ``RegionId``)
TRUTH = "truth.vtp"
#: a phantom subject's (or series') description (JSON)
SUBJECT = "subject.json"
#: a cohort's description at its top (JSON)
MANIFEST = "manifest.json"
#: the name of a phase folder of a 4D series: ``phase_<digits>``
PHASE_RE = re.compile(r"^phase_\d+$")


def flat_name(name: str, case_id: str = "*") -> str:
    """The flat-layout name of a case file: ``flat_name("image.nii.gz", "p1") == "p1_image.nii.gz"``
    (``case_id="*"``: the glob pattern ``*_image.nii.gz``)."""
    return f"{case_id}_{name}"


def phase_name(t: int) -> str:
    """The folder name of phase ``t`` (0-based) of a series: ``phase_00``, ``phase_01`` ..."""
    return f"phase_{int(t):02d}"


def is_phase_folder(path) -> bool:
    """True when ``path`` is a folder named ``phase_<digits>``."""
    p = Path(path)
    return bool(PHASE_RE.match(p.name)) and p.is_dir()


def phase_folders(folder, holding: str | None = None) -> list[Path]:
    """The phase folders of a series, sorted by name.

    Args:
        folder: a series folder.
        holding: keep only phase folders that hold this file (e.g. :data:`LABEL`); ``None`` = all.
    Returns:
        the ``phase_<digits>`` sub-folders (empty when ``folder`` is not a folder or not a series).
    """
    root = Path(folder)
    if not root.is_dir():
        return []
    return sorted(p for p in root.iterdir() if is_phase_folder(p) and (holding is None or (p / holding).exists()))


def is_series(folder, holding: str = LABEL) -> bool:
    """True when ``folder`` holds at least one ``phase_XX/`` folder holding ``holding``."""
    return bool(phase_folders(folder, holding))


def find_series(root, holding: str = LABEL) -> list[str]:
    """Series ids under ``root``: folder paths relative to it (POSIX), ``"."`` when it is one series itself.

    Args:
        root: a folder of series (searched recursively), or one series.
        holding: the file a phase folder must hold to count (default the label map).
    Raises:
        MissingFileError: ``root`` is not a folder.
    """
    root = existing(root, "truth folder", folder=True)
    if is_series(root, holding):
        return ["."]
    parents = {p.parent.parent for p in root.rglob(holding) if PHASE_RE.match(p.parent.name)}
    return sorted(p.relative_to(root).as_posix() for p in parents if p != root)


def series_pred_dir(pred_dir, truth_dir, series_id: str) -> Path:
    """The prediction folder of a truth series.

    ``pred_dir/<series_id>``; for ``series_id == "."`` (the truth folder is the series),
    ``pred_dir`` itself when it holds ``phase_XX/`` folders, else
    ``pred_dir/<truth folder name>`` (what ``heartkit predict SERIES --out PRED`` writes).
    """
    pred = Path(pred_dir)
    if series_id != ".":
        return pred / series_id
    if phase_folders(pred):
        return pred
    return pred / Path(truth_dir).resolve().name


def case_folders(folder, holding: str = IMAGE) -> list[Path]:
    """The case folders directly under ``folder`` (those holding ``holding``), sorted by name."""
    return sorted(p for p in Path(folder).iterdir() if (p / holding).exists())


def series_folders(folder) -> list[Path]:
    """The 4D series directly under ``folder`` (folders holding ``phase_XX/`` folders), sorted by name."""
    return sorted(p for p in Path(folder).iterdir() if p.is_dir() and phase_folders(p))


def find_truth_cases(truth_dir, holding: str = LABEL) -> list[str]:
    """Case ids of an evaluation: every folder under ``truth_dir`` holding ``holding`` (recursively),
    as paths relative to ``truth_dir`` (POSIX; ``"."`` when ``truth_dir`` is itself one case), sorted.

    Raises:
        MissingFileError: ``truth_dir`` is not a folder.
    """
    root = existing(truth_dir, "truth folder", folder=True)
    return sorted(p.parent.relative_to(root).as_posix() for p in root.rglob(holding))


# ----------------------------------------------------------------------------- dataset inputs
@dataclass(frozen=True)
class CaseFiles:
    """The files of one case (``label``/``truth``/``subject`` may be ``None``)."""

    name: str
    image: Path
    label: Path | None
    truth: Path | None
    subject: Path | None


def find_case_files(root_or_paths, image_name: str = IMAGE, label_name: str = LABEL, truth_name: str = TRUTH,
                    subject_name: str = SUBJECT) -> list[CaseFiles]:
    """Every case (image and its files) under ``root_or_paths``, sorted by name.

    Args:
        root_or_paths: a folder (searched recursively), a case folder, an image file,
            or a list of those.
        image_name: the image file of a case folder, or a pattern with one ``*``
            (``"*_image.nii.gz"``) whose ``*`` is the case id. A plain name that matches
            nothing under a folder falls back to the flat layout ``*_`` + each name
            (``<id>_image.nii.gz``, ``<id>_label.nii.gz``, ``<id>_truth.vtp`` ...).
        label_name, truth_name, subject_name: the matching files; with a pattern
            image name they may use the same ``*``.
    Returns:
        list of :class:`CaseFiles` (names: path relative to the root, ``/``-separated).
    Raises:
        MissingFileError when a path does not exist or holds no case.
    """
    roots = [root_or_paths] if isinstance(root_or_paths, (str, Path)) else list(root_or_paths)
    if not roots:
        raise InputError("root_or_paths: no folders or files given")
    plain = "*" not in image_name
    if not plain and image_name.count("*") != 1:
        raise InputError(f"image_name: a pattern needs exactly one '*', got {image_name!r}")
    names = (image_name, label_name, truth_name, subject_name)
    flat = tuple(n if "*" in n else flat_name(n) for n in names)
    out: dict[Path, CaseFiles] = {}
    for r in roots:
        r = existing(r)
        if plain and r.is_file() and r.name != image_name and r.name.endswith(f"_{image_name}"):
            found = _cases_in(r, *flat)  # one flat-layout image file
        else:
            found = _cases_in(r, *names)
        if not found and r.is_dir() and plain:
            found = _cases_in(r, *flat)  # the flat layout <id>_image.nii.gz, <id>_label.nii.gz
        out.update(found)
    if not out:
        tried = f"{image_name!r} or {flat[0]!r}" if plain else repr(image_name)
        raise MissingFileError(f"{', '.join(map(str, roots))}: no case found (no file matching {tried})")
    return sorted(out.values(), key=lambda c: c.name)


def _cases_in(r: Path, image_name: str, label_name: str, truth_name: str, subject_name: str) -> dict[Path, CaseFiles]:
    """The cases of one root of :func:`find_case_files`, keyed by resolved image path."""
    star = "*" in image_name
    out: dict[Path, CaseFiles] = {}
    if r.is_file():
        images, base = [r], r.parent
    elif not star and (r / image_name).is_file():
        images, base = [r / image_name], r.parent  # r is itself a case folder
    else:
        images, base = sorted(r.rglob(image_name)), r
    for img in images:
        if img.name.startswith("."):
            continue  # temporary files of atomic writes
        if star:
            pre, post = image_name.split("*")
            ok = img.name.startswith(pre) and img.name.endswith(post) and len(img.name) >= len(pre) + len(post)
            cid = img.name[len(pre): len(img.name) - len(post)] if ok else img.name
            sub = lambda pat, d=img.parent, cid=cid: d / pat.replace("*", cid)  # noqa: E731
            rel = img.parent.relative_to(base) / cid
        else:
            sub = lambda pat, d=img.parent: d / pat  # noqa: E731
            rel = img.parent.relative_to(base)
            if rel == Path("."):
                rel = Path(img.parent.name)
        lab, tru, subj = sub(label_name), sub(truth_name), sub(subject_name)
        out[img.resolve()] = CaseFiles(
            rel.as_posix(), img, lab if lab.is_file() else None, tru if tru.is_file() else None, subj if subj.is_file() else None
        )
    return out
