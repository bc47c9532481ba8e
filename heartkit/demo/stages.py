"""The demo's stages: cohorts, space, training, prediction, evaluation (static, 4D, wide field)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from .._log import get_logger, progress
from ..io.layout import IMAGE, MANIFEST, TRUTH, case_folders, phase_name, series_folders
from ..metrics import evaluate_case, evaluate_dirs, summary_dict, write_results
from .plan import ROI_SEED_OFFSET, SPLITS, STATIC_TEST, VAL_SPLITS, DemoPlan
from ..frames import Cube
from ..frames import voxel_to_world
from ..metrics import evaluate_series_dirs, summarize_series, write_motion
from ..metrics.caps import cap_coplanarity, cap_wall_orthogonality
from ..metrics.ceiling import space_ceiling
from ..phantom import generate_subject
from ..phantom.cohort import write_cohort
from ..phantom.params import random_phase
from ..prediction import Predictor
from ..space import DeformationSpace
from ..space.defaults import default_space
from ..template.defaults import default_template
from ..training import train
from ..viz.slices import save_slices

log = get_logger(__name__)


def make_cohorts(plan: DemoPlan, data: Path) -> dict[str, Path]:
    """Write (or reuse) the demo's cohorts. Seeds never overlap between splits.

    Every static cohort draws each subject's cardiac phase from its seed (``phase="random"``),
    so training, validation and test cover the whole cycle; the 4D splits are 10-phase
    (test) and 4-phase (validation) series.
    """

    out = {}
    for name, (modality, offset, crop, is4d) in SPLITS.items():
        n = getattr(plan, name)
        folder = data / name
        if n <= 0:
            continue
        kw = dict(n=n, modality=modality, seed=plan.seed + offset, crop=crop, size=plan.size, variant="wh")
        kw.update(phases=getattr(plan, f"{name}_phases")) if is4d else kw.update(phase="random")
        if not (folder / MANIFEST).exists():
            if folder.exists():
                shutil.rmtree(folder)
            log.info("demo: generating %s (%d subjects at %d^3)", name, n, plan.size)
            write_cohort(folder, workers=2, **kw)
        out[name] = folder
    return out


def demo_space(out: Path):
    """The default whole-heart template's deformation space, saved with the run (``out/space.npz``)."""

    path = out / "space.npz"
    tmpl = default_template("wh")
    if path.exists():
        try:
            return DeformationSpace.load(path, template=tmpl), path
        except Exception as e:  # stale file from another template: rebuild
            log.warning("demo: %s unusable (%s); rebuilding", path, e)
    sp = default_space("wh")
    sp.save(path)
    return sp, path


def training_config(plan: DemoPlan, cohorts: dict, space_path: Path, minutes: float) -> dict:
    """The demo's training overrides (onto ``heartkit/training/default.yaml``): its cohorts, budget and schedule.

    Three settings differ from the defaults because they were chosen on the demo's validation split
    (``scripts/select_on_val.py``, pretrained/README.md "Data and model selection"):
    ``loss.bbox_mask: false`` (the phantoms' ground-truth surfaces are never clipped, so the mask only
    hides predicted faces that stray out of the heart's box), ``loss.consistency: 5`` (S held closer
    to the smooth V: fewer self-intersecting faces of S) and ``train.val_every: 3`` (whole-heart
    Dice of the validation cases costs about a quarter of an epoch; the cosine schedule's last epoch,
    always validated, is the best one in practice).

    The study (:mod:`heartkit.study`) starts every arm from this same dict, with the paper's
    bounding-box mask and consistency weight put back (:func:`heartkit.study.train.arm_config`),
    its own budget, and selection on the validation loss.
    """
    return {
        "data": {
            "train": [str(cohorts[k]) for k in ("train_ct", "train_mr", "train_crop") if k in cohorts],
            "val": [str(cohorts[k]) for k in VAL_SPLITS if k in cohorts] or None,
            "size": plan.size,
            "max_points": 3000,
        },
        "space": str(space_path),
        "train": {"epochs": plan.max_epochs, "max_minutes": minutes, "early_stopping": None, "monitor": "val_dice",
                  "seed": 0, "deterministic": False, "batch_size": plan.batch_size, "val_every": 3,
                  "mesh_every": plan.mesh_every},
        "model": {"dropout": plan.dropout, "seg_classes": plan.seg_classes},
        "augment": {"elastic_prob": plan.elastic_prob, "crop_prob": plan.crop_prob},
        "loss": {"cap_weight": 2.0, "bbox_mask": False, "consistency": 5.0, "seg_weight": plan.seg_weight},
        "optim": {"lr": plan.lr},
        "scheduler": {"kind": "cosine", "warmup_steps": plan.warmup_steps},
    }


def train_model(plan: DemoPlan, cohorts: dict, space_path: Path, run_dir: Path, minutes: float) -> dict:

    cfg = training_config(plan, cohorts, space_path, minutes)
    resume = (run_dir / "last.pt").exists()
    return train(cfg, run_dir, resume=resume)


def predict_tests(plan: DemoPlan, cohorts: dict, run_dir: Path, space, pred_dir: Path) -> dict:
    """Predict every test case; returns ``{split: [seconds per volume]}``."""

    pred = Predictor.from_checkpoint(run_dir / "best.pt", space=space, fit=plan.fit)
    times = {}
    for split in STATIC_TEST:
        if split not in cohorts:
            continue
        times[split] = []
        cases = case_folders(cohorts[split])
        for c in progress(cases, desc=f"predict {split}"):
            p = pred.predict_file(c / IMAGE)
            p.write(pred_dir / split / c.name)
            times[split].append(p.seconds)
    if "test_4d" in cohorts:  # whole series, every phase with the same template (vertex ids follow the cycle)
        times["test_4d"] = []
        for series in series_folders(cohorts["test_4d"]):
            for t, p in enumerate(pred.predict_series(series)):
                p.write(pred_dir / "test_4d" / series.name / phase_name(t))
                times["test_4d"].append(p.seconds)
    return times




def evaluate_roi(plan: DemoPlan, checkpoint: Path, space, fig_dir: Path) -> dict | None:
    """``metrics["roi"]``: the same held-out subjects at 180 mm and at ``plan.roi_fov_mm`` (heart off-centre).

    Each subject is rendered twice with its anatomy, pose and phase unchanged: on the 180 mm RAS grid
    (``scanner=False``) at ``plan.size`` voxels, and over the wide field centred on the body at the same
    voxel size. Both go through ``--roi auto`` (the committed localiser). Reported: whole-heart Dice of
    the last block's S for each, the drop in points, and the localiser's centre error against the
    labelled heart's centroid (mm) and its time.
    """

    if plan.test_roi <= 0:
        return None
    pred = Predictor.from_checkpoint(checkpoint, space=space)
    if pred.localiser is None:
        log.warning("demo: no localiser (pretrained/localiser.pt); the wide-field test is skipped")
        return None
    wide_size = min(256, int(round(plan.size * plan.roi_fov_mm / 180.0)))
    cases = []
    for i in progress(range(plan.test_roi), desc="predict test_roi"):
        seed = plan.seed + ROI_SEED_OFFSET + i
        row = {"seed": seed}
        for key, kw in (("180", dict(size=plan.size, scanner=False)),
                        ("wide", dict(size=wide_size, scanner=False, fov_mm=plan.roi_fov_mm))):
            s = generate_subject(seed, modality="ct", phase=random_phase(seed), **kw)
            p = pred.predict_array(s.image, s.affine, "ct", name=f"seed {seed} ({key})")
            r = evaluate_case(p.mesh(-1, "S"), s.labels, s.affine, metrics=["dice"], keep_labels=True)
            pl = r.pred_labels
            heart = voxel_to_world(np.argwhere(s.labels > 0).mean(0, keepdims=True), s.affine)[0]
            info = p.extra["roi"]
            row[f"dice_{key}"] = float(r.dice["WH"])
            row[f"center_error_mm_{key}"] = float(np.linalg.norm(np.asarray(info["heart"]["center_mm"]) - heart))
            row[f"localise_seconds_{key}"] = float(info["heart"]["seconds"])
            row[f"read_{key}"] = info["read"]
            if i == 0 and key == "wide":

                c = Cube.from_dict(info["cube"])
                half = c.extent / 2.0 + c.spacing / 2.0
                b = np.asarray(info["heart"]["box_mm"]).reshape(2, 3)
                idx = np.round(np.argwhere(s.labels > 0).mean(0))
                save_slices(fig_dir / "roi_wide.png", s.image, pl, s.affine, index=idx, modality="ct",
                            boxes=[(np.asarray(c.center) - half, np.asarray(c.center) + half, "tab:orange", "read"),
                                   (b[0], b[1], "tab:cyan", "heart")],
                            title=f"{plan.roi_fov_mm:.0f} mm field: the coarse pass's box and the cube read")
        cases.append(row)
    d180, dw = np.mean([r["dice_180"] for r in cases]), np.mean([r["dice_wide"] for r in cases])
    return {"n": len(cases), "fov_mm": plan.roi_fov_mm, "dice_180": float(d180), "dice_wide": float(dw),
            "dice_drop_pts": float(100 * (d180 - dw)),
            "center_error_mm": float(np.mean([r["center_error_mm_wide"] for r in cases])),
            "center_error_mm_max": float(np.max([r["center_error_mm_wide"] for r in cases])),
            "localise_seconds": float(np.mean([r[f"localise_seconds_{k}"] for r in cases for k in ("180", "wide")])),
            "cases": cases}


def evaluate_static(cohorts: dict, pred_dir: Path, eval_dir: Path, plan: DemoPlan | None = None) -> dict:
    """Every metric of every static test case: S of each block (the fitted one too), V of the last two."""
    plan = plan or DemoPlan()
    last = plan.last_block
    out = {}
    for split in STATIC_TEST:
        if split not in cohorts:
            continue
        rows = (evaluate_dirs(pred_dir / split, cohorts[split], blocks=tuple(range(1, last + 1)), kinds=("S",))
                + evaluate_dirs(pred_dir / split, cohorts[split], blocks=tuple(sorted({plan.network_blocks, last})),
                                kinds=("V",)))
        write_results(rows, eval_dir / split, overwrite=True)
        out[split] = {"rows": rows, "summary": summary_dict(rows)}
    return out


def evaluate_motion(cohorts: dict, pred_dir: Path, eval_dir: Path, block: int = -1) -> dict | None:
    """Volumes over the cycle on the held-out 4D series (``block``'s S): per-phase chamber volumes, EF error,
    figures (under ``eval_dir/test_4d``, or ``test_4d_block{block}`` for another block than the last)."""

    if "test_4d" not in cohorts:
        return None
    res = evaluate_series_dirs(pred_dir / "test_4d", cohorts["test_4d"], blocks=(block,), kinds=("S",))
    paths = write_motion(res, eval_dir / ("test_4d" if block == -1 else f"test_4d_block{block}"))
    return {"results": res, "summary": summarize_series(res), "figures": [p for p in paths if p.suffix == ".png"]}


def evaluate_ceiling(cohorts: dict, space) -> dict | None:
    """The space's ceiling on the validation split: handles fitted to the truth, scored like predictions
    (:func:`heartkit.metrics.ceiling.space_ceiling`; each schedule of the space's handle sets, coarse first)."""

    cases = [c for split in ("val_ct", "val_mr") if split in cohorts
             for c in case_folders(cohorts[split], TRUTH)]
    series = series_folders(cohorts["val_4d"]) if "val_4d" in cohorts else []
    if not cases and not series:
        return None
    counts = sorted(space.counts)
    schedules = [tuple(counts[:1])] + ([tuple(counts)] if len(counts) > 1 else [])
    return {"split": "validation", "truth": TRUTH, "schedules": space_ceiling(space, cases, series, schedules)}


def template_reference(space) -> dict:
    """The template's own cap coplanarity / cap-wall orthogonality (world mm), for comparison."""

    t = space.template
    V = t.world_vertices()
    cop = cap_coplanarity(V, t.faces, t.cap_id, t.face_region)
    cwo = cap_wall_orthogonality(V, t.faces, t.cap_id, t.wall_id, t.face_region)
    return {"cap_coplanarity_mm": float(np.mean(list(cop.values()))) if cop else None,
            "cap_wall_orthogonality": float(np.mean(list(cwo.values()))) if cwo else None}
