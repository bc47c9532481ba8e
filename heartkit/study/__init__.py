"""``heartkit study``: the paper's comparisons re-run on synthetic phantoms within a CPU budget.

Every arm of the study (our method, the FFD, vertex-GCN and UNet + marching-cubes baselines,
the handle-count and loss-term ablations, training without crop augmentation) is trained and
then evaluated on the same held-out test subjects; each arm's evaluation is one dict (the
runner writes it as ``arms/<ARM>/eval.json``). Modules: :mod:`.stats` (summaries and paired
tests against the reference arm) and :mod:`.report` (``metrics.json``, the figures and
``report.md``, laid out like the paper's tables: :mod:`.aggregate`, :mod:`.findings`, :mod:`.render`).
"""

from .arms import ARMS, Arm, select_arms
from .plan import StudyPlan
from .run import run_study

__all__ = ["ARMS", "Arm", "StudyPlan", "run_study", "select_arms"]
