"""The demo's report: ``metrics.json``, the figures and ``report.md``."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from .._log import get_logger
from ..io.layout import IMAGE, LABEL, TRUTH, case_folders
from ..metrics import mesh_labels
from ..viz.report import fmt_num, md_image, md_table
from .plan import NAMES, STATIC_TEST, DemoPlan
from ..frames import reorient
from ..io.mesh import read_mesh
from ..io.nifti import read_nifti
from ..metrics.evaluate import summary_table
from ..viz.contours import save_contours
from ..viz.render import save_render

log = get_logger(__name__)


def roi_section(m: dict) -> str:
    r = m.get("roi")
    if not r:
        return ""
    L = [f"## Wide fields of view ({r['n']} held-out subjects at 180 mm and at {r['fov_mm']:.0f} mm, heart off-centre)", "",
         f"Whole-heart Dice (S) {100 * r['dice_180']:.1f} at 180 mm, {100 * r['dice_wide']:.1f} at {r['fov_mm']:.0f} mm: "
         f"a drop of **{r['dice_drop_pts']:.1f} points**. The coarse pass puts the heart's centre "
         f"**{r['center_error_mm']:.1f} mm** (max {r['center_error_mm_max']:.1f} mm) from the labelled heart's centroid, "
         f"in {r['localise_seconds']:.3f} s per volume.", "", md_image("the two passes", "figures/roi_wide.png"), ""]
    return "\n".join(L) + "\n"


def _mean(rows, key):
    vals = [r[key] for r in rows if key in r and r[key] is not None and np.isfinite(r[key])]
    return float(np.mean(vals)) if vals else None


def metrics_json(ev: dict, times: dict, summary: dict, t_demo: float, ref: dict, block: int = 3) -> dict:
    """The demo's ``metrics.json``: the static test splits read at ``block`` (the default path), plus the run."""
    m: dict = {}
    allrows = []
    for split, key in (("test_ct", "ct"), ("test_mr", "mr")):
        if split not in ev:
            continue
        rows = ev[split]["rows"]
        entry = {"n_cases": len({r["case"] for r in rows})}
        for kind in ("S", "V"):
            rs = [r for r in rows if r["mesh"] == kind and int(r["block"]) == block]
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


def motion_json(motion: dict) -> dict:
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


def motion_section(out: Path, motion: dict | None) -> str:
    if motion is None:
        return ""
    sm = motion["summary"]
    L = ["## The cardiac cycle (held-out 4D series, last block, S)", "",
         f"Mean |LV EF error| **{sm['ef_abs_error_pts']:.1f} points**, mean LV volume error over phases and series "
         f"**{100 * sm['lv_volume_rel_error']:.1f}%** ({sm['n_series']} series; truth: the phantom's label volumes).", ""]
    L += md_table(["series", "LV EF truth", "LV EF predicted", "|error| (pts)", "RV |error| (pts)", "LV volume error"],
                  [[r["series"], fmt_num(r["ef"]["LV"]["truth"], 1, 100), fmt_num(r["ef"]["LV"]["pred"], 1, 100),
                    fmt_num(r["ef"]["LV"]["abs_error_pts"], 1), fmt_num(r["ef"]["RV"]["abs_error_pts"], 1),
                    fmt_num(r["lv_volume_rel_error"], 1, 100) + "%"] for r in motion["results"]])
    L.append("")
    for f in motion["figures"]:
        L += [md_image("volume curves", Path(f).relative_to(out).as_posix()), ""]
    return "\n".join(L) + "\n"


def figures(cohorts: dict, pred_dir: Path, fig_dir: Path, run_dir: Path, space, block: int = 3) -> dict:
    """Slice overlays of predicted contours and 3D renders (prediction beside truth) for one CT and one MR case."""

    figs = {}
    if (run_dir / "loss_curve.png").exists():
        shutil.copyfile(run_dir / "loss_curve.png", fig_dir / "loss_curve.png")
        figs["loss"] = "figures/loss_curve.png"
    for split in STATIC_TEST:
        if split not in cohorts:
            continue
        case = case_folders(cohorts[split])[0]
        img, aff0 = read_nifti(case / IMAGE, dtype=np.float32)
        lab, _ = read_nifti(case / LABEL)
        (img, lab), aff = reorient([img, lab], aff0, "RAS")  # the figure's axial slices are RAS k-slices
        mesh = read_mesh(pred_dir / split / case.name / f"mesh_S_block{block}.vtp")
        pl = mesh_labels(mesh, lab.shape, aff)
        name = f"contours_{split}.png"
        save_contours(fig_dir / name, img, lab, pl, modality="ct" if "ct" in split else "mr",
                      title=f"{case.name}: truth (dashed) vs predicted S (colour)")
        figs[f"contours_{split}"] = f"figures/{name}"
        truth = read_mesh(case / TRUTH)
        name = f"render_{split}.png"
        save_render(fig_dir / name, [mesh, truth.translate((-160.0, 0, 0), inplace=False)], views=("anterior", "posterior"),
                    titles=None)
        figs[f"render_{split}"] = f"figures/{name}"
    return figs


def report_md(out: Path, m: dict, ev: dict, figs: dict, plan: DemoPlan, summary: dict) -> str:

    L = ["# heartkit demo report", "",
         f"Synthetic whole-heart phantoms at {plan.size}^3; trained {m['train_steps']} steps / {m['train_epochs']} epochs "
         f"in {m['train_seconds'] / 60:.1f} min on {summary.get('device', 'cpu')}; whole demo {m['demo_seconds'] / 60:.1f} min; "
         f"inference {m['inference_seconds_per_volume']:.3f} s per volume."
         + (f" This invocation reused stages done earlier in the same folder ({', '.join(m['reused_stages'])}); "
            "their time is not in the whole-demo time." if m.get("reused_stages") else ""), "",
         "## Headline (held-out test subjects, last block)", ""]
    rows = []
    for key in ("ct", "mr"):
        if key not in m:
            continue
        dice = [(f"{key.upper()} Dice {kind.upper()} (%)", m[key][f"dice_{kind}"]) for kind in ("s", "v")]
        if key in m.get("direct", {}):
            dice.append((f"{key.upper()} Dice S, direct path (%)", m["direct"][key]["dice_s"]))
        rows += [[title] + [fmt_num(d[n], 1, 100, missing="-") for n in NAMES + ["WH"]] for title, d in dice]
    L += md_table([""] + NAMES + ["WH"], rows)
    path = m.get("path", {})
    if path.get("fit", "none") != "none":
        dm = m.get("direct", {}).get("motion")
        L += ["", f"The headline is the kit's default path: the template's handles fitted to the network's own "
              f"{path['seg_classes']}-class segmentation ({path['fit']}, block {path['block']}); the *direct path* "
              "rows are the network's own last block (the paper's path)."
              + (f" Direct path over the cycle: LV EF error {dm['ef_abs_error_pts']:.1f} points, LV volume error "
                 f"{100 * dm['lv_volume_rel_error']:.1f}%." if dm else "")]
    L += ["", md_image("a test subject: slices with labels", "figures/phantom_slices.png"), "",
          md_image("its ground-truth surfaces", "figures/phantom_3d.png"), ""]
    L += ["", f"Self-intersecting faces (S, all test cases): {m['self_intersection_pct']:.3f}%. "
          f"Template's own cap coplanarity {m['template']['cap_coplanarity_mm']:.3f} mm and cap-wall orthogonality "
          f"{m['template']['cap_wall_orthogonality']:.3f} (predicted values are in the tables below).", ""]
    if "loss" in figs:
        L += ["## Training", "", md_image("loss curves", figs["loss"]), ""]
    for split in ("test_ct", "test_mr"):
        if f"contours_{split}" in figs:
            L += [f"## {split}", "", md_image("contours", figs[f"contours_{split}"]), "",
                  md_image("prediction (left) and truth (right)", figs[f"render_{split}"]), ""]
    for split, e in ev.items():
        L += [f"## Metric tables: {split}", "", summary_table(e["rows"]).replace("# Evaluation summary", "").strip(), ""]
    return "\n".join(L) + "\n"


def ceiling_section(m: dict) -> str:
    """The space's ceiling (``m["ceiling"]``) as a markdown table, or ``""``."""
    c = m.get("ceiling")
    if not c:
        return ""
    L = ["", "## The deformation space's ceiling (validation split)", "",
         "The template's handles fitted to each validation subject's true surface (no network): the best any "
         "network could reach with these handles.", ""]
    L += md_table(["handles", "WH Dice (%)", "WH HD (mm)", "fit residual (mm)", "LV volume error (%)", "EF error (pts)"],
                  [[key, fmt_num(r["dice_wh"], 1, 100), fmt_num(r["hd_wh"], 1), fmt_num(r["residual_mm"], 2),
                    fmt_num(r["lv_volume_rel_error"], 1, 100), fmt_num(r["ef_abs_error_pts"], 1)]
                   for key, r in c["schedules"].items()])
    return "\n".join(L) + "\n"
