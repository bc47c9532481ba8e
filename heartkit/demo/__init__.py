"""The whole job on a CPU: synthetic cohorts -> template and space -> training -> prediction -> evaluation -> report.

``heartkit demo --out runs/demo`` (``make demo`` adds ``--resume``) writes under ``--out``:
``data/`` (train, validation and test cohorts, CT and MR, some cropped), ``train/``
(the training run: checkpoints, log.csv, loss_curve.png), ``predictions/``,
``evaluation/`` (per-case CSV, summary tables), ``figures/`` and the report
``report.md`` with ``metrics.json``. Every stage that already finished is reused
when the demo is run again with the same ``--out`` and ``--resume`` (``--overwrite`` starts over; without
either, an existing ``--out`` is refused).

Modules: :mod:`.plan` (sizes and splits), :mod:`.stages` (each stage), :mod:`.report`
(metrics, figures, report), :mod:`.run` (:func:`run_demo`, the export), :mod:`.cli`.
"""

from .plan import DemoPlan
from .run import DATA_SYNTHETIC, reference_dice, run_demo

__all__ = ["DemoPlan", "run_demo", "reference_dice", "DATA_SYNTHETIC"]
