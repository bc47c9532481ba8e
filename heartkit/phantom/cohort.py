"""Write a cohort of synthetic subjects: one folder per subject plus ``manifest.json``.

Layout::

    DIR/manifest.json               command, version, seeds, per-subject params and volumes (mL)
    DIR/case_000/image.nii.gz       CT int16 HU / MR float32
                 label.nii.gz       uint8 labels 0..7
                 truth.vtp          ground-truth surfaces, world mm (always the uncropped heart)
                 subject.json       seed, params, caps, volumes, crop
    DIR/case_001/phase_00/ ...      a 4D series (``phases=T``): one subject folder per phase t/T

Subject ``i`` has seed ``seed + i``. The whole folder is built under a
temporary name and renamed when complete (:func:`heartkit.io.atomic_dir`):
an interrupted run leaves nothing that looks like a cohort. A folder that
already holds files (another cohort, or anything else) is refused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._log import get_logger, progress
from ..errors import InputError, OutputExistsError, as_number
from ..io import atomic_dir, atomic_write_json
from ..io.layout import MANIFEST, SUBJECT, phase_name
from . import params as P
from .crop import check_crop
from .subject import generate_subject
from .. import __version__
from .motion import check_phase
from .subject import MAX_FOV_MM
from .subject import _check_spacing

log = get_logger(__name__)

__all__ = ["write_cohort", "write_series", "cohort_command"]


def _check_int(value, name: str, lo: int, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name}: expected an integer, got {value!r}")
    if value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"between {lo} and {hi}"
        raise InputError(f"{name}: must be {rng}, got {value}")
    return int(value)


def cohort_command(out, n, size, modality, seed, phases=None, crop=False, variant="wh", spacing=None,
                   phase=None, fov_mm=None) -> str:
    """The ``heartkit phantom`` command line that writes this cohort (recorded in the manifest)."""
    cmd = f"heartkit phantom --out {out} --n {n} --size {size} --modality {modality} --seed {seed}"
    if phases:
        cmd += f" --phases {phases}"
    if phase is not None:
        cmd += f" --phase {phase}"
    if crop:
        cmd += " --crop" if crop is True else f" --crop {crop}"
    if variant != "wh":
        cmd += f" --variant {variant}"
    if spacing is not None:
        cmd += f" --spacing {spacing}"
    if fov_mm is not None:
        cmd += f" --fov-mm {fov_mm:g}"
    return cmd


def write_series(folder, seed: int, phases: int, size: int = 64, modality: str = "ct", variant: str = "wh",
                 crop=False, **options) -> dict:
    """Write a 4D series of one subject: ``folder/phase_00 ... phase_{T-1}``, phase ``t / T`` each.

    Same anatomy, pose and warp in every phase (only the phase and the image noise change).
    Writes ``folder/subject.json`` with the per-phase volumes. Not atomic by itself
    (use it inside :func:`write_cohort`).

    Returns:
        the series summary (also in its ``subject.json``).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    vols, names, first = [], [], None
    for t in range(phases):
        s = generate_subject(seed, size=size, modality=modality, phase=t / phases, variant=variant, crop=crop, **options)
        nm = phase_name(t)
        s.write(folder / nm)
        vols.append(s.volumes_ml)
        names.append(nm)
        first = first or s
    lv = np.array([v["LV"] for v in vols])
    summary = {
        "seed": seed,
        "phases": phases,
        "phase_values": [t / phases for t in range(phases)],
        "folders": names,
        "volumes_ml_by_phase": vols,
        "lv_ef_measured": float(1.0 - lv.min() / lv.max()),
        "phase_es": first.params["motion"]["phase_es"],
        "params": first.params,
        "caps_phase_00": first.caps,
    }
    atomic_write_json(folder / SUBJECT, summary)
    return summary


def _write_one(job) -> dict:
    """Generate and write one subject (or 4D series) folder; returns its manifest entry."""
    folder, s_seed, name, phases, phase, size, modality, variant, crop, options = job
    if phases:
        summ = write_series(folder, s_seed, phases, size, modality, variant, crop, **options)
        return {"folder": name, "seed": s_seed, "phases": phases, "volumes_ml_by_phase": summ["volumes_ml_by_phase"],
                "lv_ef_measured": summ["lv_ef_measured"], "params": summ["params"]}
    ph = P.random_phase(s_seed) if phase == "random" else (phase or 0.0)
    s = generate_subject(s_seed, size=size, modality=modality, phase=ph, variant=variant, crop=crop, **options)
    s.write(folder)
    return {"folder": name, "seed": s_seed, "phase": ph, "volumes_ml": s.volumes_ml, "crop": s.crop,
            "caps": s.caps, "params": s.params}


def write_cohort(out, n: int, size: int = 64, modality: str = "ct", seed: int = 0, phases: int | None = None,
                 crop=False, variant: str = "wh", spacing: float | None = None, show_progress: bool = True,
                 phase=None, workers: int = 1, fov_mm: float | None = None, overwrite: bool = False) -> Path:
    """Generate and write a cohort folder (all or nothing).

    Args:
        out: the cohort folder; must not exist or be empty, unless ``overwrite``.
        n: number of subjects (seeds ``seed .. seed + n - 1``).
        size, modality, variant, crop, spacing: as :func:`~heartkit.phantom.generate_subject`.
        seed: first seed.
        phases: ``None`` (one phase per subject) or ``T >= 2``: a 4D series per subject.
        phase: with ``phases=None``, the phase of every subject: ``None`` or a number in ``[0, 1)``
            (0 = end-diastole), or ``"random"``: each subject at its own phase drawn from its seed
            (:func:`~heartkit.phantom.params.random_phase`), so the cohort covers the whole cycle.
        show_progress: a progress bar over subjects.
        workers: processes that generate subjects in parallel (the files are the same for any number).
        fov_mm: every subject's field of view (100-400 mm) instead of its own draw; wide fields are centred
            on the body, with the heart off-centre (:func:`~heartkit.phantom.subject.field_center`).
        overwrite: replace an existing ``out`` (folder) once the new cohort is complete.
    Returns:
        the folder.
    Raises:
        InputError: a bad argument (nothing is written).
        OutputExistsError: ``out`` holds another cohort or other files (and not ``overwrite``).
    """
    n = _check_int(n, "n", 1, 100000)
    size = P.check_size(size)
    modality = P.check_choice(modality, "modality", P.MODALITIES)
    variant = P.check_choice(variant, "variant", P.VARIANTS)
    seed = P.check_seed(seed)
    if phases is not None:
        phases = _check_int(phases, "phases", 2, 100)
    crop = check_crop(crop)
    if phase is not None and phases is not None:
        raise InputError("phase: give either phases (a 4D series) or phase (one phase per subject), not both")
    if phase is not None and phase != "random":

        phase = check_phase(phase)
    if spacing is not None:

        spacing = _check_spacing(spacing, size)
    out = Path(out)
    if out.exists():
        if not out.is_dir():
            raise OutputExistsError(f"{out}: exists and is not a folder")
        if (out / MANIFEST).exists() and not overwrite:
            raise OutputExistsError(f"{out}: holds another cohort ({MANIFEST}); pass --overwrite to replace it, "
                                    "or choose a new folder")
        if any(out.iterdir()) and not overwrite:
            raise OutputExistsError(f"{out}: exists and is not empty; pass --overwrite to replace it, or choose a new folder")
    options = {} if spacing is None else {"spacing": spacing}
    if fov_mm is not None:
        if spacing is not None:
            raise InputError("fov_mm: cannot be combined with spacing (the field of view sets the spacing)")

        fov_mm = as_number(fov_mm, "fov_mm", "a number of mm")
        if not 100.0 <= fov_mm <= MAX_FOV_MM:
            raise InputError(f"fov_mm: must be between 100 and {MAX_FOV_MM:g} mm, got {fov_mm:g}")
        options["fov_mm"] = fov_mm
    command = cohort_command(out, n, size, modality, seed, phases, crop, variant, spacing, phase, fov_mm)

    manifest = {
        "command": command,
        "heartkit_version": __version__,
        "n": n,
        "size": size,
        "modality": modality,
        "variant": variant,
        "phases": phases,
        "crop": crop,
        "phase": phase,
        "fov_mm": (fov_mm if fov_mm is not None else
                   "per subject (params.scanner.fov_mm)" if spacing is None else spacing * (size - 1)),
        "seeds": [seed + i for i in range(n)],
        "distributions": P.distributions(),
        "subjects": [],
    }
    with atomic_dir(out, overwrite=out.exists()) as tmp:
        bar = {} if show_progress else {"disable": True}
        args = [(tmp / f"case_{i:03d}", seed + i, f"case_{i:03d}", phases, phase, size, modality, variant, crop, options)
                for i in range(n)]
        workers = _check_int(workers, "workers", 1, 64)
        if workers == 1 or n == 1:
            entries = [_write_one(a) for a in progress(args, desc=f"phantom {modality}", unit="subject", **bar)]
        else:  # subjects are independent (one seed each), so a process pool gives the same files
            from concurrent.futures import ProcessPoolExecutor

            with ProcessPoolExecutor(max_workers=min(workers, n)) as pool:
                entries = list(progress(pool.map(_write_one, args), total=n, desc=f"phantom {modality}",
                                        unit="subject", **bar))
        manifest["subjects"] = entries
        atomic_write_json(tmp / MANIFEST, manifest)
    log.info("wrote %d subjects to %s", n, out)
    return out
