"""The demo in order (:func:`run_demo`), and the export of its model to ``pretrained/``."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

from .._log import fast_mode, get_logger
from ..io.layout import IMAGE, LABEL, MANIFEST, case_folders
from ..io.nifti import read_nifti
from ..metrics import evaluate_case
from .plan import SPLITS, DemoPlan
from .report import ceiling_section, metrics_json, motion_json, motion_section, report_md, roi_section, figures
from .stages import (demo_space, evaluate_ceiling, evaluate_motion, evaluate_roi, evaluate_static, make_cohorts,
                     predict_tests, template_reference, train_model)

from ..io.atomic import atomic_write_bytes, atomic_write_json
from ..phantom.preview import preview
from ..prediction import Predictor
from ..training.export import export_run

log = get_logger(__name__)


def run_demo(out="runs/demo", plan: DemoPlan | None = None, fresh: bool = False, export=None) -> dict:
    """Run the whole demo; returns the metrics dict also written to ``out/metrics.json``."""

    t0 = time.perf_counter()
    plan = plan or (DemoPlan.fast() if fast_mode() else DemoPlan.default())
    out = Path(out)
    if fresh and out.exists():
        shutil.rmtree(out)
    for sub in ("data", "figures", "predictions"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    log.warning("demo: 1/5 cohorts")
    data_done = all((out / "data" / k / MANIFEST).exists() for k in SPLITS if getattr(plan, k) > 0)
    reused = (["data"] if data_done else []) + (["training"] if (out / "train" / "summary.json").exists() else [])
    cohorts = make_cohorts(plan, out / "data")

    first = case_folders(cohorts["test_ct"])[0] if "test_ct" in cohorts else None
    preview(out / "figures", subject=first, prefix="phantom")
    log.warning("demo: 2/5 template and deformation space")
    space, space_path = demo_space(out)
    log.warning("demo: 3/5 training (budget %.1f min)", plan.train_minutes)
    summary = train_model(plan, cohorts, space_path, out / "train", plan.train_minutes)
    log.warning("demo: 4/5 prediction and evaluation")
    pred_dir = out / "predictions"
    times = predict_tests(plan, cohorts, out / "train", space, pred_dir)
    ev = evaluate_static(cohorts, pred_dir, out / "evaluation", plan)
    motion = evaluate_motion(cohorts, pred_dir, out / "evaluation")
    figs = figures(cohorts, pred_dir, out / "figures", out / "train", space, plan.last_block)
    log.warning("demo: 5/5 report")
    m = metrics_json(ev, times, summary, time.perf_counter() - t0, template_reference(space), plan.last_block)
    m["path"] = {"seg_classes": plan.seg_classes, "fit": plan.fit, "block": plan.last_block}
    if motion is not None:
        m["motion"] = motion_json(motion)
    if plan.fit != "none":  # the paper's direct path (the network's last block), with the same keys
        direct = metrics_json(ev, times, summary, time.perf_counter() - t0, template_reference(space),
                              plan.network_blocks)
        m["direct"] = {k: direct[k] for k in ("ct", "mr", "self_intersection_pct") if k in direct}
        dmotion = evaluate_motion(cohorts, pred_dir, out / "evaluation", block=-2)
        if dmotion is not None:
            m["direct"]["motion"] = motion_json(dmotion)
    roi = evaluate_roi(plan, out / "train" / "best.pt", space, out / "figures")
    if roi is not None:
        m["roi"] = roi
    ceiling = evaluate_ceiling(cohorts, space)
    if ceiling is not None:
        m["ceiling"] = ceiling
    m["demo_seconds"] = time.perf_counter() - t0
    m["reused_stages"] = reused  # stages found done in --out (their time is not in demo_seconds)
    atomic_write_json(out / "metrics.json", m)
    atomic_write_bytes(out / "report.md", (report_md(out, m, ev, figs, plan, summary) + motion_section(out, motion)
                                                 + roi_section(m) + ceiling_section(m)).encode())
    if export:
        export_pretrained(out, Path(export), m)
    return m


#: the committed cohort the pretrained model's reference numbers are measured on
DATA_SYNTHETIC = Path(__file__).resolve().parents[2] / "data_synthetic"


def reference_dice(predictor, cases) -> dict[str, float]:
    """Whole-heart Dice of the last block's S for each case folder (``{relative name: dice}``).

    The numbers ``pretrained/metrics.json`` records under ``data_synthetic`` and that
    ``tests/test_pretrained.py`` reproduces.
    """
    out = {}
    for c in cases:
        c = Path(c)
        p = predictor.predict_file(c / IMAGE)
        lab, aff = read_nifti(c / LABEL)
        out[f"{c.parent.name}/{c.name}"] = float(evaluate_case(p.mesh(-1, "S"), lab, aff, metrics=["dice"]).dice["WH"])
    return out


def export_pretrained(out: Path, dest: Path, m: dict) -> Path:
    """The demo's model to ``dest`` (e.g. pretrained/), with its measured reference numbers.

    Measures the model on ``data_synthetic/ct`` and ``data_synthetic/mr`` (the per-case whole-heart
    Dice of S, ``metrics.json["data_synthetic"]``, which ``tests/test_pretrained.py`` reproduces),
    then writes the folder with :func:`heartkit.training.export.export_run` (report and figures
    included; ``README.md`` and ``localiser.pt`` already there are kept).
    """

    pred = Predictor.from_checkpoint(out / "train" / "best.pt", space=out / "space.npz")
    cases = [c for sub in ("ct", "mr") for c in sorted((DATA_SYNTHETIC / sub).glob("case_*"))]
    m = dict(m, data_synthetic=reference_dice(pred, cases))
    extras = [out / "report.md", out / "figures"] if (out / "report.md").exists() else []
    return export_run(out / "train", dest, m, extras=extras)
