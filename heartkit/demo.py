"""The whole job on a CPU: synthetic cohorts -> template and space -> training -> prediction -> evaluation -> report.

``heartkit demo --out runs/demo`` (what ``make demo`` runs) writes under ``--out``:
``data/`` (train, validation and test cohorts, CT and MR, some cropped), ``train/``
(the training run: checkpoints, log.csv, loss_curve.png), ``predictions/``,
``evaluation/`` (per-case CSV, summary tables), ``figures/`` and the report
``report.md`` with ``metrics.json``. Every stage that already finished is reused
when the demo is run again with the same ``--out`` (``--fresh`` starts over).
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._log import fast_mode, get_logger, progress
from .errors import InputError
from .labels import STRUCTURES

log = get_logger(__name__)

NAMES = list(STRUCTURES.values())


@dataclass
class DemoPlan:
    """Sizes of the demo; :meth:`default` is the 2-core CPU plan, :meth:`fast` the CI smoke plan.

    The training values override ``heartkit/training/default.yaml`` for this time-bound run:
    batches of ``batch_size`` (2: oneDNN's batched 3D convolutions cost about as much per
    step as one sample's, so twice the samples per minute), a cosine decay of ``lr`` to
    ``min_lr`` over ``train_minutes`` after ``warmup_steps``, and lighter regularisation
    (``dropout``, ``elastic_prob``, ``crop_prob``) because a 15-minute run under-fits:
    its training loss stays above its validation loss. Measured effects are in
    pretrained/README.md.
    """

    size: int = 64
    train_ct: int = 40
    train_mr: int = 24
    train_crop: int = 10
    val_ct: int = 8
    val_mr: int = 4
    val_4d: int = 2
    val_4d_phases: int = 4
    test_ct: int = 8
    test_mr: int = 8
    test_4d: int = 3
    test_4d_phases: int = 10
    test_roi: int = 4
    roi_fov_mm: float = 350.0
    train_minutes: float = 15.0
    lr: float = 3e-3
    batch_size: int = 2
    warmup_steps: int = 20
    dropout: float = 0.0
    elastic_prob: float = 0.2
    crop_prob: float = 0.1
    max_epochs: int = 400
    seed: int = 1000

    @classmethod
    def default(cls) -> "DemoPlan":
        return cls()

    @classmethod
    def fast(cls) -> "DemoPlan":
        return cls(size=32, train_ct=3, train_mr=2, train_crop=1, val_ct=1, val_mr=1, val_4d=1, val_4d_phases=2,
                   test_ct=2, test_mr=1, test_4d=1, test_4d_phases=3, test_roi=1, train_minutes=0.3, max_epochs=2)


#: the demo's splits: name -> (modality, seed offset from ``DemoPlan.seed``, crop, 4D); seeds never overlap
SPLITS = {
    "train_ct": ("ct", 0, False, False),
    "train_mr": ("mr", 1000, False, False),
    "train_crop": ("ct", 2000, True, False),
    "val_ct": ("ct", 3000, False, False),
    "val_mr": ("mr", 3500, False, False),
    "val_4d": ("ct", 3800, False, True),
    "test_ct": ("ct", 4000, False, False),
    "test_mr": ("mr", 5000, False, False),
    "test_4d": ("ct", 6000, False, True),
}
#: the validation splits (model selection) and the held-out static test splits
VAL_SPLITS = ("val_ct", "val_mr", "val_4d")
STATIC_TEST = ("test_ct", "test_mr")


def _cohorts(plan: DemoPlan, data: Path) -> dict[str, Path]:
    """Write (or reuse) the demo's cohorts. Seeds never overlap between splits.

    Every static cohort draws each subject's cardiac phase from its seed (``phase="random"``),
    so training, validation and test cover the whole cycle; the 4D splits are 10-phase
    (test) and 4-phase (validation) series.
    """
    from .phantom.cohort import write_cohort

    out = {}
    for name, (modality, offset, crop, is4d) in SPLITS.items():
        n = getattr(plan, name)
        folder = data / name
        if n <= 0:
            continue
        kw = dict(n=n, modality=modality, seed=plan.seed + offset, crop=crop, size=plan.size, variant="wh")
        kw.update(phases=getattr(plan, f"{name}_phases")) if is4d else kw.update(phase="random")
        if not (folder / "manifest.json").exists():
            if folder.exists():
                shutil.rmtree(folder)
            log.info("demo: generating %s (%d subjects at %d^3)", name, n, plan.size)
            write_cohort(folder, workers=2, **kw)
        out[name] = folder
    return out


def _space(out: Path):
    """The default whole-heart template's deformation space, saved with the run (``out/space.npz``)."""
    from .space import DeformationSpace
    from .template.defaults import default_space, default_template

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


def _train(plan: DemoPlan, cohorts: dict, space_path: Path, run_dir: Path, minutes: float) -> dict:
    from .training import train

    cfg = {
        "data": {
            "train": [str(cohorts[k]) for k in ("train_ct", "train_mr", "train_crop") if k in cohorts],
            "val": [str(cohorts[k]) for k in VAL_SPLITS if k in cohorts] or None,
            "size": plan.size,
            "max_points": 3000,
        },
        "space": str(space_path),
        "train": {"epochs": plan.max_epochs, "max_minutes": minutes, "early_stopping": None, "monitor": "val_dice",
                  "seed": 0, "deterministic": False, "batch_size": plan.batch_size},
        "model": {"dropout": plan.dropout},
        "augment": {"elastic_prob": plan.elastic_prob, "crop_prob": plan.crop_prob},
        "loss": {"cap_weight": 2.0},
        "optim": {"lr": plan.lr},
        "scheduler": {"kind": "cosine", "warmup_steps": plan.warmup_steps},
    }
    resume = (run_dir / "last.pt").exists()
    return train(cfg, run_dir, resume=resume)


def _predict(plan: DemoPlan, cohorts: dict, run_dir: Path, space, pred_dir: Path) -> dict:
    """Predict every test case; returns ``{split: [seconds per volume]}``."""
    from .prediction import Predictor

    pred = Predictor.from_checkpoint(run_dir / "best.pt", space=space)
    times = {}
    for split in STATIC_TEST:
        if split not in cohorts:
            continue
        times[split] = []
        cases = sorted(p for p in cohorts[split].iterdir() if (p / "image.nii.gz").exists())
        for c in progress(cases, desc=f"predict {split}"):
            p = pred.predict_file(c / "image.nii.gz")
            p.write(pred_dir / split / c.name)
            times[split].append(p.seconds)
    if "test_4d" in cohorts:  # whole series, every phase with the same template (vertex ids follow the cycle)
        times["test_4d"] = []
        for series in sorted(p for p in cohorts["test_4d"].iterdir() if (p / "phase_00").is_dir()):
            for t, p in enumerate(pred.predict_series(series)):
                p.write(pred_dir / "test_4d" / series.name / f"phase_{t:02d}")
                times["test_4d"].append(p.seconds)
    return times


#: seed offset of the wide-field test subjects (from ``DemoPlan.seed``; no other split uses it)
ROI_SEED_OFFSET = 7000


def _evaluate_roi(plan: DemoPlan, checkpoint: Path, space, fig_dir: Path) -> dict | None:
    """``metrics["roi"]``: the same held-out subjects at 180 mm and at ``plan.roi_fov_mm`` (heart off-centre).

    Each subject is rendered twice with its anatomy, pose and phase unchanged: on the 180 mm RAS grid
    (``scanner=False``) at ``plan.size`` voxels, and over the wide field centred on the body at the same
    voxel size. Both go through ``--roi auto`` (the committed localiser). Reported: whole-heart Dice of
    the last block's S for each, the drop in points, and the localiser's centre error against the
    labelled heart's centroid (mm) and its time.
    """
    from .frames import voxel_to_world
    from .metrics.dice import dice
    from .metrics.voxelize import mesh_to_labels
    from .phantom import generate_subject
    from .phantom.params import random_phase
    from .prediction import Predictor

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
            m = p.mesh(-1, "S")
            F = np.asarray(m.faces).reshape(-1, 4)[:, 1:]
            pl = mesh_to_labels(np.asarray(m.points), F, np.asarray(m.point_data["RegionId"]), s.labels.shape, s.affine)
            heart = voxel_to_world(np.argwhere(s.labels > 0).mean(0, keepdims=True), s.affine)[0]
            info = p.extra["roi"]
            row[f"dice_{key}"] = float(dice(pl, s.labels)["WH"])
            row[f"center_error_mm_{key}"] = float(np.linalg.norm(np.asarray(info["heart"]["center_mm"]) - heart))
            row[f"localise_seconds_{key}"] = float(info["heart"]["seconds"])
            row[f"read_{key}"] = info["read"]
            if i == 0 and key == "wide":
                from .frames import Cube
                from .viz.slices import save_slices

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


def _roi_report(m: dict) -> str:
    r = m.get("roi")
    if not r:
        return ""
    L = [f"## Wide fields of view ({r['n']} held-out subjects at 180 mm and at {r['fov_mm']:.0f} mm, heart off-centre)", "",
         f"Whole-heart Dice (S) {100 * r['dice_180']:.1f} at 180 mm, {100 * r['dice_wide']:.1f} at {r['fov_mm']:.0f} mm: "
         f"a drop of **{r['dice_drop_pts']:.1f} points**. The coarse pass puts the heart's centre "
         f"**{r['center_error_mm']:.1f} mm** (max {r['center_error_mm_max']:.1f} mm) from the labelled heart's centroid, "
         f"in {r['localise_seconds']:.3f} s per volume.", "", "![the two passes](figures/roi_wide.png)", ""]
    return "\n".join(L) + "\n"


def _evaluate(cohorts: dict, pred_dir: Path, eval_dir: Path) -> dict:
    from .metrics.evaluate import evaluate_dirs, summary_dict, write_results

    out = {}
    for split in STATIC_TEST:
        if split not in cohorts:
            continue
        rows = (evaluate_dirs(pred_dir / split, cohorts[split], blocks=(1, 2, 3), kinds=("S",))
                + evaluate_dirs(pred_dir / split, cohorts[split], blocks=(3,), kinds=("V",)))
        write_results(rows, eval_dir / split, overwrite=True)
        out[split] = {"rows": rows, "summary": summary_dict(rows)}
    return out


def _evaluate_motion(cohorts: dict, pred_dir: Path, eval_dir: Path) -> dict | None:
    """Volumes over the cycle on the held-out 4D series: per-phase chamber volumes, EF error, figures."""
    from .metrics import evaluate_series_dirs, summarize_series, write_motion

    if "test_4d" not in cohorts:
        return None
    res = evaluate_series_dirs(pred_dir / "test_4d", cohorts["test_4d"], blocks=(-1,), kinds=("S",))
    paths = write_motion(res, eval_dir / "test_4d")
    return {"results": res, "summary": summarize_series(res), "figures": [p for p in paths if p.suffix == ".png"]}


def _template_reference(space) -> dict:
    """The template's own cap coplanarity / cap-wall orthogonality (world mm), for comparison."""
    from .metrics.caps import cap_coplanarity, cap_wall_orthogonality

    t = space.template
    V = t.world_vertices()
    cop = cap_coplanarity(V, t.faces, t.cap_id, t.face_region)
    cwo = cap_wall_orthogonality(V, t.faces, t.cap_id, t.wall_id, t.face_region)
    return {"cap_coplanarity_mm": float(np.mean(list(cop.values()))) if cop else None,
            "cap_wall_orthogonality": float(np.mean(list(cwo.values()))) if cwo else None}


def _mean(rows, key):
    vals = [r[key] for r in rows if key in r and r[key] is not None and np.isfinite(r[key])]
    return float(np.mean(vals)) if vals else None


def _metrics_json(ev: dict, times: dict, summary: dict, t_demo: float, ref: dict) -> dict:
    m: dict = {}
    allrows = []
    for split, key in (("test_ct", "ct"), ("test_mr", "mr")):
        if split not in ev:
            continue
        rows = ev[split]["rows"]
        entry = {"n_cases": len({r["case"] for r in rows})}
        for kind in ("S", "V"):
            rs = [r for r in rows if r["mesh"] == kind and int(r["block"]) == 3]
            allrows += [r for r in rs if kind == "S"]
            entry[f"dice_{kind.lower()}"] = {n: _mean(rs, f"dice.{n}") for n in NAMES + ["WH"]}
            entry[f"hd_{kind.lower()}"] = {n: _mean(rs, f"hd.{n}") for n in NAMES + ["WH"]}
            entry[f"assd_{kind.lower()}"] = {n: _mean(rs, f"assd.{n}") for n in NAMES + ["WH"]}
            entry[f"self_intersection_pct_{kind.lower()}"] = _mean(rs, "self_intersection_pct.WH")
            cop = [v for r in rs for k, v in r.items() if k.startswith("cap_coplanarity.") and v is not None]
            cwo = [v for r in rs for k, v in r.items() if k.startswith("cap_wall_orthogonality.") and v is not None]
            entry[f"cap_coplanarity_mm_{kind.lower()}"] = float(np.mean(cop)) if cop else None
            entry[f"cap_wall_orthogonality_{kind.lower()}"] = float(np.mean(cwo)) if cwo else None
        for b in (1, 2):
            rs = [r for r in rows if r["mesh"] == "S" and int(r["block"]) == b]
            entry[f"dice_s_block{b}_WH"] = _mean(rs, "dice.WH")
        m[key] = entry
    secs = [s for v in times.values() for s in v]
    m["self_intersection_pct"] = _mean(allrows, "self_intersection_pct.WH")
    m["train_seconds"] = float(summary.get("seconds") or 0.0)
    m["train_steps"] = int(summary.get("steps") or 0)
    m["train_epochs"] = int(summary.get("epochs") or 0)
    m["demo_seconds"] = float(t_demo)
    m["inference_seconds_per_volume"] = float(np.mean(secs)) if secs else None
    m["template"] = ref
    return m


def _motion_json(motion: dict) -> dict:
    """``metrics["motion"]``: the summary over the held-out series plus one row per series."""
    sm = motion["summary"]
    rows = []
    for r in motion["results"]:
        rows.append({"series": r["series"], "lv_ef_truth": r["ef"]["LV"]["truth"], "lv_ef_pred": r["ef"]["LV"]["pred"],
                     "lv_ef_abs_error_pts": r["ef"]["LV"]["abs_error_pts"],
                     "rv_ef_abs_error_pts": r["ef"]["RV"]["abs_error_pts"],
                     "lv_volume_rel_error": r["lv_volume_rel_error"],
                     "volumes_ml": r["volumes_ml"]})
    return {"ef_abs_error_pts": sm["ef_abs_error_pts"], "lv_volume_rel_error": sm["lv_volume_rel_error"],
            "n_series": sm["n_series"], "ef_abs_error_pts_by_chamber": sm["ef_abs_error_pts_by_chamber"],
            "volume_rel_error_by_chamber": sm["volume_rel_error_by_chamber"],
            "truth": "label volumes of the phantom (voxel count x voxel volume)", "series": rows}


def _motion_report(out: Path, motion: dict | None) -> str:
    if motion is None:
        return ""
    sm = motion["summary"]
    L = ["## The cardiac cycle (held-out 4D series, last block, S)", "",
         f"Mean |LV EF error| **{sm['ef_abs_error_pts']:.1f} points**, mean LV volume error over phases and series "
         f"**{100 * sm['lv_volume_rel_error']:.1f}%** ({sm['n_series']} series; truth: the phantom's label volumes).", "",
         "| series | LV EF truth | LV EF predicted | |error| (pts) | RV |error| (pts) | LV volume error |", "|---|---|---|---|---|---|"]
    for r in motion["results"]:
        L.append(f"| {r['series']} | {100 * r['ef']['LV']['truth']:.1f} | {100 * r['ef']['LV']['pred']:.1f} | "
                 f"{r['ef']['LV']['abs_error_pts']:.1f} | {r['ef']['RV']['abs_error_pts']:.1f} | "
                 f"{100 * r['lv_volume_rel_error']:.1f}% |")
    L.append("")
    for f in motion["figures"]:
        L += [f"![volume curves]({Path(f).relative_to(out).as_posix()})", ""]
    return "\n".join(L) + "\n"


def _figures(cohorts: dict, pred_dir: Path, fig_dir: Path, run_dir: Path, space) -> dict:
    """Slice overlays of predicted contours and 3D renders (prediction beside truth) for one CT and one MR case."""
    from .frames import reorient
    from .io.mesh import read_mesh
    from .io.nifti import read_nifti
    from .metrics.voxelize import mesh_to_labels
    from .viz.contours import save_contours
    from .viz.render import save_render

    figs = {}
    if (run_dir / "loss_curve.png").exists():
        shutil.copyfile(run_dir / "loss_curve.png", fig_dir / "loss_curve.png")
        figs["loss"] = "figures/loss_curve.png"
    for split in STATIC_TEST:
        if split not in cohorts:
            continue
        case = sorted(p for p in cohorts[split].iterdir() if (p / "image.nii.gz").exists())[0]
        img, aff0 = read_nifti(case / "image.nii.gz", dtype=np.float32)
        lab, _ = read_nifti(case / "label.nii.gz")
        (img, lab), aff = reorient([img, lab], aff0, "RAS")  # the figure's axial slices are RAS k-slices
        mesh = read_mesh(pred_dir / split / case.name / "mesh_S_block3.vtp")
        F = np.asarray(mesh.faces).reshape(-1, 4)[:, 1:]
        pl = mesh_to_labels(np.asarray(mesh.points), F, np.asarray(mesh.point_data["RegionId"]), lab.shape, aff)
        name = f"contours_{split}.png"
        save_contours(fig_dir / name, img, lab, pl, modality="ct" if "ct" in split else "mr",
                      title=f"{case.name}: truth (dashed) vs predicted S (colour)")
        figs[f"contours_{split}"] = f"figures/{name}"
        truth = read_mesh(case / "truth.vtp")
        name = f"render_{split}.png"
        save_render(fig_dir / name, [mesh, truth.translate((-160.0, 0, 0), inplace=False)], views=("anterior", "posterior"),
                    titles=None)
        figs[f"render_{split}"] = f"figures/{name}"
    return figs


def _report(out: Path, m: dict, ev: dict, figs: dict, plan: DemoPlan, summary: dict) -> str:
    from .metrics.evaluate import summary_table

    L = ["# heartkit demo report", "",
         f"Synthetic whole-heart phantoms at {plan.size}^3; trained {m['train_steps']} steps / {m['train_epochs']} epochs "
         f"in {m['train_seconds'] / 60:.1f} min on {summary.get('device', 'cpu')}; whole demo {m['demo_seconds'] / 60:.1f} min; "
         f"inference {m['inference_seconds_per_volume']:.3f} s per volume."
         + (f" This invocation reused stages done earlier in the same folder ({', '.join(m['reused_stages'])}); "
            "their time is not in the whole-demo time." if m.get("reused_stages") else ""), "",
         "## Headline (held-out test subjects, last block)", "",
         "| | " + " | ".join(NAMES + ["WH"]) + " |", "|---|" + "---|" * (len(NAMES) + 1)]
    for key in ("ct", "mr"):
        if key not in m:
            continue
        for kind in ("s", "v"):
            d = m[key][f"dice_{kind}"]
            L.append(f"| {key.upper()} Dice {kind.upper()} (%) | " + " | ".join(
                "-" if d[n] is None else f"{100 * d[n]:.1f}" for n in NAMES + ["WH"]) + " |")
    L += ["", "![a test subject: slices with labels](figures/phantom_slices.png)", "",
          "![its ground-truth surfaces](figures/phantom_3d.png)", ""]
    L += ["", f"Self-intersecting faces (S, all test cases): {m['self_intersection_pct']:.3f}%. "
          f"Template's own cap coplanarity {m['template']['cap_coplanarity_mm']:.3f} mm and cap-wall orthogonality "
          f"{m['template']['cap_wall_orthogonality']:.3f} (predicted values are in the tables below).", ""]
    if "loss" in figs:
        L += ["## Training", "", f"![loss curves]({figs['loss']})", ""]
    for split in ("test_ct", "test_mr"):
        if f"contours_{split}" in figs:
            L += [f"## {split}", "", f"![contours]({figs[f'contours_{split}']})", "",
                  f"![prediction (left) and truth (right)]({figs[f'render_{split}']})", ""]
    for split, e in ev.items():
        L += [f"## Metric tables: {split}", "", summary_table(e["rows"]).replace("# Evaluation summary", "").strip(), ""]
    return "\n".join(L) + "\n"


def run_demo(out="runs/demo", plan: DemoPlan | None = None, fresh: bool = False, export=None) -> dict:
    """Run the whole demo; returns the metrics dict also written to ``out/metrics.json``."""
    from .io.atomic import atomic_write_bytes, atomic_write_json

    t0 = time.perf_counter()
    plan = plan or (DemoPlan.fast() if fast_mode() else DemoPlan.default())
    out = Path(out)
    if fresh and out.exists():
        shutil.rmtree(out)
    for sub in ("data", "figures", "predictions"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    log.warning("demo: 1/5 cohorts")
    data_done = all((out / "data" / k / "manifest.json").exists() for k in SPLITS if getattr(plan, k) > 0)
    reused = (["data"] if data_done else []) + (["training"] if (out / "train" / "summary.json").exists() else [])
    cohorts = _cohorts(plan, out / "data")
    from .phantom.preview import preview

    first = sorted(p for p in cohorts["test_ct"].iterdir() if (p / "image.nii.gz").exists())[0] if "test_ct" in cohorts else None
    preview(out / "figures", subject=first, prefix="phantom")
    log.warning("demo: 2/5 template and deformation space")
    space, space_path = _space(out)
    log.warning("demo: 3/5 training (budget %.1f min)", plan.train_minutes)
    summary = _train(plan, cohorts, space_path, out / "train", plan.train_minutes)
    log.warning("demo: 4/5 prediction and evaluation")
    pred_dir = out / "predictions"
    times = _predict(plan, cohorts, out / "train", space, pred_dir)
    ev = _evaluate(cohorts, pred_dir, out / "evaluation")
    motion = _evaluate_motion(cohorts, pred_dir, out / "evaluation")
    figs = _figures(cohorts, pred_dir, out / "figures", out / "train", space)
    log.warning("demo: 5/5 report")
    m = _metrics_json(ev, times, summary, time.perf_counter() - t0, _template_reference(space))
    if motion is not None:
        m["motion"] = _motion_json(motion)
    roi = _evaluate_roi(plan, out / "train" / "best.pt", space, out / "figures")
    if roi is not None:
        m["roi"] = roi
    m["demo_seconds"] = time.perf_counter() - t0
    m["reused_stages"] = reused  # stages found done in --out (their time is not in demo_seconds)
    atomic_write_json(out / "metrics.json", m)
    atomic_write_bytes(out / "report.md", (_report(out, m, ev, figs, plan, summary) + _motion_report(out, motion)
                                                 + _roi_report(m)).encode())
    if export:
        _export(out, Path(export), m)
    return m


#: the committed cohort the pretrained model's reference numbers are measured on
DATA_SYNTHETIC = Path(__file__).resolve().parents[1] / "data_synthetic"


def reference_dice(predictor, cases) -> dict[str, float]:
    """Whole-heart Dice of the last block's S for each case folder (``{relative name: dice}``).

    The numbers ``pretrained/metrics.json`` records under ``data_synthetic`` and that
    ``tests/test_pretrained.py`` reproduces.
    """
    from .io.nifti import read_nifti
    from .metrics.dice import dice
    from .metrics.voxelize import mesh_to_labels

    out = {}
    for c in cases:
        c = Path(c)
        p = predictor.predict_file(c / "image.nii.gz")
        lab, aff = read_nifti(c / "label.nii.gz")
        m = p.mesh(-1, "S")
        F = np.asarray(m.faces).reshape(-1, 4)[:, 1:]
        pl = mesh_to_labels(np.asarray(m.points), F, np.asarray(m.point_data["RegionId"]), lab.shape, aff)
        out[f"{c.parent.name}/{c.name}"] = float(dice(pl, lab)["WH"])
    return out


def _export(out: Path, dest: Path, m: dict) -> None:
    """Copy the trained model (weights-only payload), config, log and metrics to ``dest`` (e.g. pretrained/).

    Also measures the model on ``data_synthetic/ct`` and ``data_synthetic/mr`` and records
    the per-case whole-heart Dice of S in ``metrics.json["data_synthetic"]``. ``dest`` is
    replaced as a whole (atomically); a ``README.md`` already there is kept.
    """
    import torch

    from .io.atomic import atomic_dir, atomic_path, atomic_write_json
    from .prediction import Predictor
    from .training.checkpoint import read_checkpoint

    payload = read_checkpoint(out / "train" / "best.pt")
    keep = {k: payload[k] for k in ("kind", "version", "config", "state_dict", "space_hash", "template_hash", "handle_counts") if k in payload}
    pred = Predictor.from_checkpoint(out / "train" / "best.pt", space=out / "space.npz")
    cases = [c for sub in ("ct", "mr") for c in sorted((DATA_SYNTHETIC / sub).glob("case_*"))]
    m = dict(m, data_synthetic=reference_dice(pred, cases))
    with atomic_dir(dest, overwrite=True) as tmp:
        with atomic_path(tmp / "model.pt") as p:
            torch.save(keep, p)
        for f in ("config.yaml", "log.csv", "loss_curve.png"):
            if (out / "train" / f).exists():
                shutil.copyfile(out / "train" / f, tmp / f)
        if (out / "report.md").exists():
            shutil.copyfile(out / "report.md", tmp / "report.md")
            shutil.copytree(out / "figures", tmp / "figures")
        atomic_write_json(tmp / "metrics.json", m)
        for keep_file in ("README.md", "localiser.pt"):  # the folder's documentation and the localiser survive
            if (dest / keep_file).is_file():
                shutil.copyfile(dest / keep_file, tmp / keep_file)


def configure(p):
    p.add_argument("--out", default="runs/demo", help="output folder (stages already done there are reused)")
    p.add_argument("--fast", action="store_true", help="tiny smoke-test plan (also HEARTKIT_FAST=1)")
    p.add_argument("--fresh", action="store_true", help="remove --out first and redo every stage")
    p.add_argument("--train-minutes", type=float, default=None, help="wall-clock budget of the training stage")
    p.add_argument("--export", default=None, help="also copy the trained model, config, log and metrics to this folder (e.g. pretrained/)")


def run(args) -> int:
    plan = DemoPlan.fast() if (args.fast or fast_mode()) else DemoPlan.default()
    if args.train_minutes is not None:
        if not args.train_minutes > 0:
            raise InputError(f"--train-minutes: must be positive, got {args.train_minutes}")
        plan.train_minutes = float(args.train_minutes)
    m = run_demo(args.out, plan, fresh=args.fresh, export=args.export)
    for key in ("ct", "mr"):
        if key in m:
            print(f"{key.upper()}: whole-heart Dice of S {m[key]['dice_s']['WH']:.4f}, of V {m[key]['dice_v']['WH']:.4f}")
    print(f"self-intersecting faces {m['self_intersection_pct']}%; training {m['train_seconds']:.0f} s; "
          f"demo {m['demo_seconds']:.0f} s; inference {m['inference_seconds_per_volume']:.3f} s/volume")
    print(f"report: {Path(args.out) / 'report.md'}")
    return 0
