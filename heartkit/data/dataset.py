"""A dataset of cases (image + label map + ground-truth surfaces) resampled to the model's cube.

A *case* is a folder holding an image file (``image.nii.gz`` in the phantom
layout), usually a label map (``label.nii.gz``), optionally ``truth.vtp`` (world
mm surfaces with point ``RegionId`` and ``Normals``) and ``subject.json``. Flat
layouts of ``<id>_image.nii.gz`` / ``<id>_label.nii.gz`` pairs in one folder (as
labelled real scans come) are found by themselves when a folder holds no
``image.nii.gz`` (or by passing patterns with one ``*``); such a case has no
``truth.vtp``, so its ground truth comes from the label map (MMWHS raw label
values are mapped). 4D series (``phase_00/``, ``phase_01/`` ...) are found as one
case per phase.

Each case is read once (clear errors naming the file), normalised (CT window /
MR percentiles), its ground truth taken from ``truth.vtp`` or, when absent, from
the label map; the result is cached in memory and, with ``cache_dir``, on disk.
``__getitem__`` resamples it to the cube (through a random augmentation when
one is configured) and returns the sample dict of ``docs/DESIGN.md``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import torch

from .._log import get_logger
from ..errors import FileFormatError, InputError, MismatchError, MissingFileError
from ..frames import Cube
from ..io.layout import IMAGE, LABEL, TRUTH, CaseFiles, find_case_files
from .augment import AugmentConfig, augmentation_rng, sample_augmentation
from .preprocess import (BACKGROUND, check_modality, cube_grid_points, grid_to_voxel_coords, guess_modality,
                         normalize_intensity, points_to_grid, sample_at)
from .surfaces import label_volumes, read_truth, subsample, truth_from_labels, truth_volumes
from ..io.atomic import atomic_path
from ..io.mesh import read_mesh
from ..io.nifti import read_nifti
from ..labels import normalize_labels

log = get_logger(__name__)

__all__ = ["CaseDataset", "collate", "CACHE_VERSION"]

#: bump when the cached record's content changes
CACHE_VERSION = 2


def _sibling(image: Path, image_name: str, name: str) -> Path:
    """The file ``name`` (plain or ``*`` pattern) of the case whose image is ``image``, e.g. for messages."""
    if "*" in image_name:
        pre, post = image_name.split("*")
        return image.parent / name.replace("*", image.name[len(pre): len(image.name) - len(post)])
    if image.name.endswith(image_name):
        return image.parent / (image.name[: len(image.name) - len(image_name)] + name.replace("*", ""))
    return image.parent / name


def _file_key(p: Path | None):
    if p is None:
        return None
    st = p.stat()
    return [str(p.resolve()), st.st_size, st.st_mtime_ns]


def _subject_modality(path: Path | None) -> str | None:
    if path is None:
        return None
    try:
        d = json.loads(path.read_text())
    except Exception as e:
        raise FileFormatError(f"{path}: not readable JSON ({type(e).__name__}: {e})") from None
    for src in (d, d.get("params", {}) if isinstance(d.get("params"), dict) else {}):
        if isinstance(src, dict) and "modality" in src:
            return check_modality(src["modality"], name=f"{path}: modality")
    return None


class CaseDataset(torch.utils.data.Dataset):
    """Cases resampled to a ``size^3`` cube, as training samples.

    Args:
        root_or_paths: folder(s) or file(s), see :func:`heartkit.io.layout.find_case_files`.
        size: voxels per axis of the model's cube.
        modality: ``"ct"`` / ``"mr"`` for every case, or ``None`` to read each case's
            ``subject.json`` (``modality`` at the top or in ``params``), guessing from
            the intensities (with a warning) when it says nothing.
        augment: an :class:`~heartkit.data.augment.AugmentConfig` (or its dict) for random
            augmentation, ``None`` for none.
        seed: augmentation seed; sample ``i`` at epoch ``e`` always draws the same augmentation.
        cache_dir: folder for the on-disk cache of read cases (``None``: memory only).
        image_name, label_name, truth_name: file names (or ``*`` patterns) of a case.
        max_points: keep at most this many ground-truth points per case (a fixed,
            reproducible subset; ``None`` keeps all).
        fit: ``"max"`` or ``"mean"``, see :meth:`heartkit.frames.Cube.for_image`.
        require_labels: refuse cases without a label map (training needs them).
    """

    def __init__(self, root_or_paths, size: int = 64, modality: str | None = None, augment=None, seed: int = 0,
                 cache_dir=None, image_name: str = IMAGE, label_name: str = LABEL,
                 truth_name: str = TRUTH, max_points: int | None = None, fit: str = "max",
                 require_labels: bool = True):
        if int(size) < 8:
            raise InputError(f"size: the cube needs at least 8 voxels per axis, got {size}")
        self.size = int(size)
        self.modality = None if modality in (None, "", "auto") else check_modality(modality)
        if isinstance(augment, dict):
            augment = None if augment.get("enabled", True) is False else AugmentConfig.from_dict(augment)
        self.augment: AugmentConfig | None = augment
        self.seed = int(seed)
        self.epoch = 0
        self.cache_dir = Path(cache_dir) if cache_dir else None
        self.max_points = int(max_points) if max_points else None
        self.fit = fit
        self.cases = find_case_files(root_or_paths, image_name, label_name, truth_name)
        if require_labels:
            missing = [c for c in self.cases if c.label is None]
            if missing:
                raise MissingFileError(f"{_sibling(missing[0].image, image_name, label_name)}: no label map for case {missing[0].name!r} ({len(missing)} cases lack one)")
        self._records: dict[int, dict] = {}
        self._plain: dict[int, dict] = {}
        self._grid = None

    # ------------------------------------------------------------------ basics
    def __len__(self) -> int:
        return len(self.cases)

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.cases]

    def set_epoch(self, epoch: int) -> None:
        """Choose the epoch whose augmentations ``__getitem__`` draws."""
        self.epoch = int(epoch)

    # ------------------------------------------------------------------ reading
    def _key(self, c: CaseFiles) -> str:
        k = {"v": CACHE_VERSION, "files": [_file_key(p) for p in (c.image, c.label, c.truth, c.subject)],
             "modality": self.modality, "max_points": self.max_points}
        return hashlib.sha256(json.dumps(k, sort_keys=True).encode()).hexdigest()[:24]

    def record(self, i: int) -> dict:
        """The case as read and normalised, before resampling (cached).

        Returns a dict: ``image`` ``[I, J, K]`` float32 normalised to [-1, 1] (voxel frame),
        ``labels`` ``[I, J, K]`` uint8 (or ``None``), ``affine`` ``(4, 4)`` voxel -> world mm,
        ``points``/``normals`` ``(m, 3)`` float64 world mm, ``region`` ``(m,)`` int64,
        ``volumes`` ``(8,)`` float64 mm^3 per label (:func:`~heartkit.data.surfaces.truth_volumes`
        of ``truth.vtp``, else :func:`~heartkit.data.surfaces.label_volumes`; ``nan`` = unknown),
        ``modality``, ``case``.
        """
        if i in self._records:
            return self._records[i]
        c = self.cases[i]
        rec = None
        path = None
        if self.cache_dir is not None:
            path = self.cache_dir / f"{self._key(c)}.npz"
            if path.exists():
                try:
                    rec = self._read_cache(path)
                except Exception as e:  # a stale or broken cache entry is rebuilt, never trusted
                    log.warning("%s: ignoring unreadable cache entry (%s)", path, e)
                    rec = None
        if rec is None:
            rec = self._read_case(c)
            if path is not None:
                self._write_cache(path, rec)
        self._records[i] = rec
        return rec

    def _read_case(self, c: CaseFiles) -> dict:

        image, affine = read_nifti(c.image, ndim=3)
        modality = self.modality or _subject_modality(c.subject)
        if modality is None:
            modality = guess_modality(image)
            log.warning("%s: no modality given or in subject.json; guessed %r from its intensities", c.image, modality)
        norm = normalize_intensity(image, modality, name=str(c.image))
        labels = None
        if c.label is not None:
            lab, laff = read_nifti(c.label, ndim=3)
            if lab.shape != image.shape:
                raise MismatchError(f"{c.label}: label map has shape {lab.shape}, its image {c.image.name} has {image.shape}")
            if not np.allclose(laff, affine, atol=1e-3):
                raise MismatchError(f"{c.label}: label map affine differs from that of {c.image.name}")
            try:
                labels = normalize_labels(lab, name=str(c.label))
            except InputError as e:
                raise FileFormatError(str(e)) from None
        volumes = np.full(8, np.nan)
        if c.truth is not None:

            truth = read_mesh(c.truth)  # read once for the points and the volumes
            pts, nrm, reg = read_truth(c.truth, mesh=truth)
            volumes = truth_volumes(c.truth, mesh=truth)
        elif labels is not None:
            pts, nrm, reg = truth_from_labels(labels, affine, name=str(c.label))
            volumes = label_volumes(labels, affine)
        else:
            pts, nrm, reg = np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int64)
        keep = subsample(len(pts), self.max_points, c.name)
        if keep is not None:
            pts, nrm, reg = pts[keep], nrm[keep], reg[keep]
        return {"image": norm, "labels": labels, "affine": affine, "points": pts, "normals": nrm,
                "region": reg, "volumes": volumes, "modality": modality, "case": c.name}

    @staticmethod
    def _write_cache(path: Path, rec: dict) -> None:

        arrays = {k: rec[k] for k in ("image", "affine", "points", "normals", "region", "volumes")}
        if rec["labels"] is not None:
            arrays["labels"] = rec["labels"]
        arrays["meta"] = np.array(json.dumps({"modality": rec["modality"], "case": rec["case"]}))
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez(tmp, **arrays)

    @staticmethod
    def _read_cache(path: Path) -> dict:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            return {"image": z["image"], "labels": z["labels"] if "labels" in z.files else None, "affine": z["affine"],
                    "points": z["points"], "normals": z["normals"], "region": z["region"], "volumes": z["volumes"],
                    **meta}

    # ------------------------------------------------------------------ samples
    def cube(self, i: int) -> Cube:
        """The model's input cube of case ``i`` (centred on its image)."""
        rec = self.record(i)
        return Cube.for_image(rec["image"].shape, rec["affine"], self.size, fit=self.fit)

    def __getitem__(self, i: int) -> dict:
        """Sample ``i`` (augmented when configured, with the generator of ``(seed, epoch, i)``).

        Returns the sample dict (grid frame of ``cube``):
        ``image`` ``[1, N, N, N]`` float32, ``occupancy`` ``[1, N, N, N]`` float32 (0/1 heart),
        ``labels`` ``[N, N, N]`` uint8, ``gt_points`` ``[m, 3]`` float32 grid, ``gt_normals``
        ``[m, 3]`` float32 unit, ``gt_region`` ``[m]`` int64, ``gt_volume`` ``[8]`` float32 volume of
        each label's truth in grid units^3 (the augmentation's affine volume change applied; ``nan`` =
        unknown, and after an elastic warp), ``cube`` (``Cube.to_dict()``, the
        map back to world mm; after a spatial augmentation it is the un-augmented cube),
        ``case`` str, ``modality`` str, ``augmented`` bool.
        """
        i = int(i)
        if not 0 <= i < len(self):
            raise IndexError(f"index {i} out of range for {len(self)} cases")
        if self.augment is None and i in self._plain:
            return dict(self._plain[i])
        rec = self.record(i)
        cube = self.cube(i)
        N = self.size
        if self._grid is None:
            self._grid = cube_grid_points(N)
        aug = sample_augmentation(self.augment, augmentation_rng(self.seed, self.epoch, i)) if self.augment else None
        src = aug.backward_grid(N) if aug is not None and aug.spatial else self._grid
        vox = grid_to_voxel_coords(src, cube, rec["affine"])
        image = sample_at(rec["image"], vox, order=1, cval=BACKGROUND).reshape(N, N, N)
        if rec["labels"] is not None:
            labels = sample_at(rec["labels"], vox, order=0, cval=0, dtype=np.uint8).reshape(N, N, N)
        else:
            labels = np.zeros((N, N, N), np.uint8)
        pts = points_to_grid(rec["points"], cube) if len(rec["points"]) else np.zeros((0, 3), np.float32)
        nrm = np.asarray(rec["normals"], np.float32)
        gt_volume = np.asarray(rec["volumes"], np.float64) * (2.0 / cube.extent) ** 3  # mm^3 -> grid units^3
        if aug is not None:
            gt_volume = gt_volume * aug.volume_ratio()  # nan after an elastic warp: volume unknown
            inside = aug.box_mask(self._grid)
            if inside is not None:
                inside = inside.reshape(N, N, N)
                image[~inside] = BACKGROUND
                labels[~inside] = 0
            image = image * np.float32(aug.scale) + np.float32(aug.shift)
            if len(pts):
                pts, nrm = aug.transform_points(pts, nrm)
        sample = {
            "image": torch.from_numpy(np.ascontiguousarray(image, np.float32))[None],
            "occupancy": torch.from_numpy((labels > 0).astype(np.float32))[None],
            "labels": torch.from_numpy(np.ascontiguousarray(labels)),
            "gt_points": torch.from_numpy(np.ascontiguousarray(pts, np.float32)),
            "gt_normals": torch.from_numpy(np.ascontiguousarray(nrm, np.float32)),
            "gt_region": torch.from_numpy(np.asarray(rec["region"], np.int64)),
            "gt_volume": torch.from_numpy(gt_volume.astype(np.float32)),
            "cube": cube.to_dict(),
            "case": rec["case"],
            "modality": rec["modality"],
            "augmented": aug is not None,
        }
        if aug is None:
            self._plain[i] = sample
            return dict(sample)
        return sample


_STACK = ("image", "occupancy", "labels", "gt_volume")


def collate(samples: list[dict]) -> dict:
    """Batch samples: volumes stacked (``image``/``occupancy`` ``[B, 1, N, N, N]``, ``labels``
    ``[B, N, N, N]``, ``gt_volume`` ``[B, 8]``), per-case point sets, cubes, names and modalities as lists."""
    if not samples:
        raise InputError("samples: cannot collate an empty list")
    batch = {}
    for k in samples[0]:
        vals = [s[k] for s in samples]
        if k in _STACK:
            batch[k] = torch.stack(vals)
        else:
            batch[k] = vals
    return batch
