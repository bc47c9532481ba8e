"""The study's plan: the demo's data and training recipe, a per-arm budget, more test subjects, fresh seeds."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, fields

from ..demo.plan import DemoPlan
from ..errors import InputError
from ..io.jsonable import json_safe

__all__ = ["StudyPlan", "FRACTIONS"]

#: share of the image volume the shape-completion test removes above an axial plane (the paper's curve)
FRACTIONS = (0.0, 0.075, 0.15, 0.225, 0.3)


@dataclass
class StudyPlan(DemoPlan):
    """Sizes of ``heartkit study``: every arm trains on the same cohorts, with the same augmentation,
    seed and schedule as ``make demo`` (:func:`heartkit.demo.stages.training_config`), for
    ``minutes_per_arm`` minutes each, and is tested on the same held-out subjects.

    Seeds start at ``seed`` (40000): no split of the demo (1000-8007), the localiser (900000+)
    or ``data_synthetic/`` uses them, and no choice of the kit was made on them.

    Attributes (beyond :class:`~heartkit.demo.plan.DemoPlan`'s):
        minutes_per_arm: wall-clock training budget of every arm (the cosine schedule spans it).
        completion_cases: test CT subjects cropped for the shape-completion curve.
        fractions: shares of the image volume removed above an axial plane.
        lattice: the FFD arm's control lattice (16^3 = 4096 controls, as HeartFFDNet).
    """

    test_ct: int = 16
    test_mr: int = 16
    test_roi: int = 0
    minutes_per_arm: float = 6.0
    completion_cases: int = 8
    fractions: tuple = FRACTIONS
    lattice: tuple = (16, 16, 16)
    seed: int = 40000
    # the study measures the paper's method: its occupancy head (at the paper's weight) and its direct path; the
    # demo's segment-then-fit default is the ``kit`` arm (:data:`heartkit.study.arms.ARMS`)
    seg_classes: int = 1
    seg_weight: float = 100.0
    mesh_every: int = 1
    fit: str = "none"

    def __post_init__(self):
        self.fractions = tuple(float(f) for f in self.fractions)
        self.lattice = tuple(int(x) for x in self.lattice)
        if not self.minutes_per_arm or self.minutes_per_arm <= 0:
            raise InputError(f"--minutes-per-arm: the budget must be a positive number of minutes, got {self.minutes_per_arm}")
        if any(not 0.0 <= f < 1.0 for f in self.fractions):
            raise InputError(f"fractions: each must be in [0, 1), got {self.fractions}")

    @classmethod
    def default(cls, **changes) -> "StudyPlan":
        return cls(**changes)

    @classmethod
    def fast(cls, **changes) -> "StudyPlan":
        """CI's tiny study: every arm and every table, a few 32^3 subjects, seconds of training."""
        small = dict(size=32, train_ct=3, train_mr=2, train_crop=1, val_ct=1, val_mr=1, val_4d=1, val_4d_phases=2,
                     test_ct=2, test_mr=2, test_4d=1, test_4d_phases=3, max_epochs=1, minutes_per_arm=0.02,
                     completion_cases=1, lattice=(4, 4, 4))
        return cls(**{**small, **changes})

    def to_dict(self) -> dict:
        return json_safe(asdict(self), finite=False)

    def fingerprint(self) -> str:
        """Hash of every field: a run folder belongs to one plan."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]

    def differences(self, other: dict) -> list[str]:
        """Field names whose value differs from ``other`` (a :meth:`to_dict`)."""
        mine = self.to_dict()
        return sorted(f.name for f in fields(self) if mine.get(f.name) != other.get(f.name))
