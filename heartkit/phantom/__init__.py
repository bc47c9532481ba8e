"""Synthetic whole-heart phantoms: images, labels, ground-truth meshes and vessel caps.

heartkit trains and teaches on hearts it makes itself. A subject is drawn from
a seed: chamber volumes, wall thickness, long-axis orientation and vessel
paths within the physiological ranges of docs/population.md
(:mod:`.params`), seven labelled structures composed from signed-distance
primitives (:mod:`.shapes`, :mod:`.anatomy` with the LV of :mod:`.lv` and the chamber-volume
solve of :mod:`.calibrate`, :mod:`.compose`), a cardiac phase
(:mod:`.motion`), a global pose and a smooth elastic warp (:mod:`.warp`), a CT-
or MR-like image (:mod:`.torso`, :mod:`.image`), optional crops (:mod:`.crop`)
and ground-truth surfaces (:func:`heartkit.geometry.voxels.label_surfaces`). :mod:`.cohort` writes folders of
them and :mod:`.cli` is ``heartkit phantom``.

Main entry points::

    s = generate_subject(seed=3, size=64, modality="ct", phase=0.0, variant="wh", crop=False)
    s.image, s.labels, s.affine, s.caps, s.volumes_ml, s.truth()
    ref = reference_subject("wh")          # mean anatomy, no pose/warp: the templates' source
    write_cohort("data/ct", n=8, size=64, modality="ct", seed=0)
"""

from .params import FOV_MM, MAX_SIZE, MIN_SIZE, MODALITIES, VARIANTS
from .subject import Subject, generate_labels, generate_subject, reference_subject
from . import cohort


def __getattr__(name):
    # heavier pieces load on first use
    if name in ("write_cohort", "write_series", "write_subject_folder"):

        return getattr(cohort, name)
    raise AttributeError(f"module 'heartkit.phantom' has no attribute {name!r}")


__all__ = [
    "FOV_MM",
    "MIN_SIZE",
    "MAX_SIZE",
    "MODALITIES",
    "VARIANTS",
    "Subject",
    "generate_subject",
    "generate_labels",
    "reference_subject",
    "write_cohort",
    "write_series",
]
