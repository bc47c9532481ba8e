"""The study's rendering: ``report.md`` (the paper's table layout, each table followed by its findings) and the figures.

Both read :func:`heartkit.study.aggregate.metrics_json`'s dict; tables, numbers and PNG files come from the
report toolkit :mod:`heartkit.viz.report`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._log import get_logger
from ..viz.report import (LINE_COLORS, MISSING, fmt_int, fmt_num, fmt_p, md_bullets, md_image, md_table, new_figure,
                          save_figure)
from .aggregate import (NO_CROP_AUG, REF, arm_label, arms_in_group, completion_at, group_was_run, handles_label,
                        motion_arms, order_arms, paired_result, wh_mean)
from .findings import (ALPHA, finding_completion, finding_handles, finding_losses, finding_methods, finding_motion,
                       finding_params, finding_quality, significant)
from .stats import KEYS, MODALITIES

log = get_logger(__name__)

__all__ = ["TITLES", "CAVEAT", "report_md", "figures"]

#: section headers of report.md, in order
TITLES = {
    "run": "What was run",
    "arms": "Arms",
    "methods": "(a) Comparison with other methods: Dice (%) and HD (mm)",
    "handles": "(b) Number of control handles: Dice (%) and HD (mm)",
    "losses": "(c) Loss terms (ablations): Dice (%) and HD (mm)",
    "quality": "(d) Mesh quality: caps and intersections",
    "params": "(e) Model size and training budget",
    "completion": "(f) Shape completion of cropped images",
    "motion": "(g) The cardiac cycle (4D)",
    "appendix": "Appendix: paired tests against ours",
}

CAVEAT = ("**Caveat:** this is a CPU-budget study on synthetic phantoms (small volumes, minutes of training "
          "per arm, a handful of test subjects), not the paper's MMWHS and 4D CT data and GPU-days of training. "
          "Absolute numbers are therefore not the paper's; the finding lines compare only the direction "
          "(and, where stated, the size or significance) of the differences.")

# --------------------------------------------------------------------------------------------- tables
_ACC_ROWS = (("dice", "dice_s", "Dice (%)", 100.0, 1, max), ("hd", "hd", "HD (mm)", 1.0, 2, min))

_STAR_NOTE = (f"Mean ± sd over the test subjects; **bold**: best in the column; `*`: differs from ours on the same "
              f"subjects by a two-sided paired t-test with p < {ALPHA:g} (Wilcoxon signed-rank p-values in the "
              "appendix); (n=k): only k subjects had the structure.")


def _accuracy_cell(m: dict, a: str, mod: str, k: str, row: tuple, best) -> str:
    """``"**84.1** ± 2.0* (n=5)"``: mean ± sd, bold when ``best`` (as printed), ``*`` when it differs from ours."""
    metric, field, _, scale, nd, _ = row
    e = m["arms"][a][mod]
    mean, sd, n = e[field][k], e[f"{field}_std"][k], e[f"{field}_n"][k]
    if mean is None:
        return MISSING
    s = fmt_num(mean, nd, scale)
    s = f"**{s}**" if best is not None and round(mean * scale, nd) == best else s
    s += f" ± {fmt_num(sd, nd, scale)}"
    if a != REF and significant(paired_result(m, a, mod, metric, k).get("t_p")):
        s += "*"
    if n < (m["n_test"].get(mod) or 0):
        s += f" (n={n})"
    return s


def _accuracy_table(m: dict, arms: list[str], first_col: str, row_label) -> list[str]:
    """The paper's accuracy layout: Dice block then HD block, columns CT Myo..WH | MR Myo..WH, mean ± sd."""
    rows = []
    for row in _ACC_ROWS:
        _, field, title, scale, nd, best = row
        bests = {}
        for mod in MODALITIES:
            for k in KEYS:
                vals = [round(v * scale, nd) for a in arms if (v := m["arms"][a][mod][field][k]) is not None]
                bests[mod, k] = best(vals) if len(vals) > 1 else None  # best as printed: ties are all bold
        for i, a in enumerate(arms):
            rows.append([title if i == 0 else "", row_label(a)]
                        + [_accuracy_cell(m, a, mod, k, row, bests[mod, k]) for mod in MODALITIES for k in KEYS])
    return md_table(["", first_col] + [f"{mod.upper()} {k}" for mod in MODALITIES for k in KEYS], rows)


def _findings(lines: list[str]) -> list[str]:
    return ["Findings:", ""] + md_bullets(lines) + [""]


def _figure(figs: dict, key: str, alt: str | None = None) -> list[str]:
    return [md_image(alt or key, figs[key]), ""] if key in figs else []


def _section_accuracy(m: dict, group: str, first_col: str, row_label, finder, figs: dict, fig_keys=()) -> list[str]:
    L = [f"## {TITLES[group]}", ""]
    if not group_was_run(m, group):
        return L + ["not run", ""]
    arms = arms_in_group(m, group)
    L += [_STAR_NOTE, ""] + _accuracy_table(m, arms, first_col, row_label) + [""] + _findings(finder(m))
    for key in fig_keys:
        L += _figure(figs, key)
    return L


def _methods_first(m: dict) -> list[str]:
    """Every arm, the methods table's first."""
    first = arms_in_group(m, "methods")
    return first + [a for a in order_arms(m) if a not in first]


def _section_quality(m: dict) -> list[str]:
    L = [f"## {TITLES['quality']}", ""]
    arms = _methods_first(m)
    if not arms:
        return L + ["not run", ""]
    L += ["Means over the caps and all test subjects (CT and MR); the intersection shares are of the whole-heart "
          "mesh's faces. Lower is better in every column; – where a method has no caps (a marching-cubes surface).", ""]
    rows = [[e["label"], fmt_num(e["cap_wall_orthogonality"], 3), fmt_num(e["cap_coplanarity_mm"], 3),
             fmt_num(e["self_intersection_pct"], 3), fmt_num(e["intersect_other_pct"], 3)]
            for e in (m["arms"][a] for a in arms)]
    L += md_table(["Method", "Cap-wall orthogonality", "Cap coplanarity (mm)", "Self-intersecting faces (%)",
                   "Faces inside another structure (%)"], rows)
    return L + [""] + _findings(finding_quality(m))


def _section_params(m: dict) -> list[str]:
    L = [f"## {TITLES['params']}", "",
         "Decoder: everything but the image encoder (the GCN and segmentation head, or the UNet decoder). "
         "Every arm had the same training time budget.", ""]
    rows = []
    for a in _methods_first(m):
        e = m["arms"][a]
        p, t = e["params"], e["train"]
        rows.append([e["label"], fmt_int(p["encoder"]), fmt_int(p["decoder"]), fmt_int(p["total"]),
                     fmt_int(t["steps"]), fmt_int(t["epochs"]), fmt_num(t["seconds"], 1, 1 / 60),
                     fmt_num(t["best_val_dice"], 1, 100), fmt_num(e["inference_seconds"], 3)])
    L += md_table(["Method", "Encoder", "Decoder", "Total", "Training steps", "Epochs", "Training (min)",
                   "Best val. Dice (%)", "Inference (s/volume)"], rows)
    return L + [""] + _findings(finding_params(m))


def _section_completion(m: dict, figs: dict) -> list[str]:
    L = [f"## {TITLES['completion']}", ""]
    arms = [a for a in order_arms(m) if m["arms"][a]["completion"]]
    if not arms:
        return L + ["not run", ""]
    fr = sorted({f for a in arms for f in m["arms"][a]["completion"]["fractions"] if f is not None})
    ns = ", ".join(f"{arm_label(m, a)} n={m['arms'][a]['completion'].get('n')}" for a in arms)
    L += [f"Mean point-to-point distance (mm) between the meshes predicted from the uncropped and from the cropped "
          f"image, per structure, against the share of the image removed ({ns}).", ""]
    aug = {REF: "with", NO_CROP_AUG: "without"}
    rows = [[k, aug.get(a, arm_label(m, a))] + [fmt_num(completion_at(c, k, f), 2) for f in fr]
            for k in KEYS for a in arms if k in (c := m["arms"][a]["completion"])["p2p_mm"]]
    L += md_table(["Structure", "Crop augmentation"] + [f"{100 * f:g}%" for f in fr], rows)
    return L + [""] + _findings(finding_completion(m)) + _figure(figs, "completion")


def _section_motion(m: dict, figs: dict) -> list[str]:
    L = [f"## {TITLES['motion']}", ""]
    arms = motion_arms(m)
    if not arms:
        return L + ["not run", ""]
    L += ["Per held-out series: LV ejection fraction (truth: the phantom's label volumes), the mean relative LV "
          "volume error over the phases, and the mean whole-heart Dice over the phases (– for methods scored on "
          "volumes only).", ""]
    rows = []
    for a in arms:
        mo = m["arms"][a]["motion"]
        corr = "yes" if mo["correspondence"] else "no" if mo["correspondence"] is not None else MISSING
        for s in mo["series"]:
            rows.append([arm_label(m, a), s["series"], fmt_num(s["ef_truth"], 1, 100), fmt_num(s["ef_pred"], 1, 100),
                         fmt_num(s["ef_abs_error_pts"], 1), fmt_num(s["lv_volume_rel_error"], 1, 100),
                         fmt_num(s["dice_wh_mean"], 1, 100), corr])
        rows.append([f"**{arm_label(m, a)}**", f"**mean of {mo['n_series']} series**", "", "",
                     f"**{fmt_num(mo['ef_abs_error_pts'], 1)}**", f"**{fmt_num(mo['lv_volume_rel_error'], 1, 100)}**",
                     f"**{fmt_num(mo['dice_wh_mean'], 1, 100)}**", corr])
    L += md_table(["Method", "Series", "EF truth (%)", "EF predicted (%)", "EF error (pts)", "LV volume error (%)",
                   "Mean per-phase WH Dice (%)", "Vertex correspondence"], rows)
    return L + [""] + _findings(finding_motion(m)) + _figure(figs, "motion", "LV volume curves")


def _section_appendix(m: dict) -> list[str]:
    L = [f"## {TITLES['appendix']}", ""]
    pv = m.get("p_values") or {}
    if not pv:
        return L + ["not run", ""]
    L += ["Two-sided p-values of the paired t-test (the table stars) / the Wilcoxon signed-rank test, on the "
          "subjects where both arms have the value; n: pairs used (smallest-largest over the columns).", ""]
    rows = []
    for a in order_arms(m):
        if a not in pv:
            continue
        for mod in MODALITIES:
            for metric in pv[a].get(mod, {}):
                d = pv[a][mod][metric]
                ns = [d[k]["n"] for k in KEYS if k in d]
                cells = [f"{fmt_p(d[k]['t_p'])} / {fmt_p(d[k]['wilcoxon_p'])}" if k in d else MISSING for k in KEYS]
                nn = MISSING if not ns else str(min(ns)) if min(ns) == max(ns) else f"{min(ns)}-{max(ns)}"
                rows.append([a, mod.upper(), metric] + cells + [nn])
    return L + md_table(["Arm", "Modality", "Metric"] + list(KEYS) + ["n"], rows) + [""]


def _plan_lines(m: dict) -> list[str]:
    plan = m.get("plan") or {}

    def pick(*names):
        for n in names:
            if plan.get(n) is not None:
                return plan[n]
        return None

    subj = pick("subjects", "n_subjects", "train_subjects", "n_train")
    if subj is None:  # a StudyPlan: train_ct, val_mr, test_4d ... subject counts
        counts = [f"{k.replace('_', ' ')} {v}" for k, v in plan.items()
                  if k.split("_")[0] in ("train", "val", "test") and isinstance(v, int) and not isinstance(v, bool)]
        subj = ", ".join(counts) or None
    mins = pick("minutes_per_arm", "minutes", "budget_minutes")
    seeds = pick("seeds", "seed")
    bits = [f"held-out test subjects: {m['n_test']['ct']} CT and {m['n_test']['mr']} MR"]
    if subj is not None:
        bits.append(f"subjects: {json.dumps(subj) if isinstance(subj, (dict, list)) else subj}")
    if mins is not None:
        bits.append(f"training budget: {mins} min per arm")
    if seeds is not None:
        bits.append(f"seeds: {json.dumps(seeds) if isinstance(seeds, (dict, list)) else seeds}")
    text = "; ".join(bits)
    L = [text[:1].upper() + text[1:] + f"; {len(m['arms'])} arms.", ""]
    if m.get("command"):
        L += [f"Made by `{m['command']}`" + (f" (its last invocation took {m['study_minutes']:.0f} min; arms "
                                             "already done in the run folder were not run again)"
                                             if m.get("study_minutes") else "") + ".", ""]
    if plan:
        L += ["Plan: " + ", ".join(f"`{k}` = {json.dumps(v) if isinstance(v, (dict, list)) else v}"
                                   for k, v in plan.items()) + ".", ""]
    return L


def report_md(metrics: dict, figures: dict) -> str:
    """``report.md``: the study's tables in the paper's layout, each followed by its finding lines.

    Args:
        metrics: :func:`heartkit.study.aggregate.metrics_json`'s result.
        figures: ``{name: path relative to report.md}`` (names from :func:`figures`; missing ones are left out).
    Returns:
        the Markdown text. Tables list only the arms present; a group with no arm besides ours says "not run".
    """
    m, figs = metrics, figures or {}
    L = ["# heartkit study report", "", f"> {CAVEAT}", "", f"## {TITLES['run']}", ""] + _plan_lines(m)
    L += [f"## {TITLES['arms']}", ""]
    L += md_table(["Arm", "Label", "Method", "Tables", "Description"],
                  [[a, e["label"], e["method"], ", ".join(e["group"]), e["description"]]
                   for a, e in ((a, m["arms"][a]) for a in order_arms(m))]) + [""]
    L += _section_accuracy(m, "methods", "Method", lambda a: arm_label(m, a), finding_methods, figs,
                          ("dice_wh", "cases_ct", "cases_mr"))
    L += _section_accuracy(m, "handles", "B1/B2/B3", lambda a: handles_label(m, a), finding_handles, figs, ("handles",))
    L += _section_accuracy(m, "losses", "Model", lambda a: arm_label(m, a), finding_losses, figs)
    L += _section_quality(m)
    L += _section_params(m)
    L += _section_completion(m, figs)
    L += _section_motion(m, figs)
    L += _section_appendix(m)
    return "\n".join(L).rstrip() + "\n"

# --------------------------------------------------------------------------------------------- figures
def _fig_dice_wh(m: dict, path: Path) -> Path:
    arms = order_arms(m)
    fig = new_figure((max(5.0, 1.0 + 0.9 * len(arms)), 3.8))
    ax = fig.add_subplot()
    x = np.arange(len(arms))
    for j, (mod, color) in enumerate((("ct", "tab:blue"), ("mr", "tab:orange"))):
        mean = [100 * v if (v := wh_mean(m, a, mod)) is not None else np.nan for a in arms]
        sd = [100 * v if (v := m["arms"][a][mod]["dice_s_std"]["WH"]) is not None else np.nan for a in arms]
        ax.bar(x + (j - 0.5) * 0.38, mean, 0.38, yerr=sd, capsize=3, color=color, label=mod.upper())
    ax.set_xticks(x, [arm_label(m, a) for a in arms], rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("whole-heart Dice (%)")
    ax.set_ylim(0, 100)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title("Whole-heart Dice per arm (mean ± sd over the test subjects)", fontsize=10)
    return save_figure(fig, path)


def _fig_completion(m: dict, path: Path) -> Path:
    fig = new_figure((6.5, 4.2))
    ax = fig.add_subplot()
    styles = {REF: ("-", "o", "with crop augmentation"), NO_CROP_AUG: ("--", "s", "without crop augmentation")}
    arms = [a for a in order_arms(m) if m["arms"][a]["completion"]]
    for i, a in enumerate(arms):
        ls, mk, name = styles.get(a, (":", "^", arm_label(m, a)))
        c = m["arms"][a]["completion"]
        x = [100 * f if f is not None else np.nan for f in c["fractions"]]
        for k, ys in c["p2p_mm"].items():
            ax.plot(x, [np.nan if y is None else y for y in ys], ls, marker=mk, ms=3, color=LINE_COLORS.get(k, "0.5"),
                    label=k if i == 0 else None)
        ax.plot([], [], ls, marker=mk, color="0.3", label=name)
    ax.set_xlabel("image removed (%)")
    ax.set_ylabel("point-to-point distance (mm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("Shape completion: error against the share of the image cut away", fontsize=10)
    return save_figure(fig, path)


def _fig_motion(m: dict, path: Path) -> Path:
    arms = motion_arms(m)
    first = m["arms"][arms[0]]["motion"]["series"][0]
    name = first["series"]
    fig = new_figure((6.0, 4.0))
    ax = fig.add_subplot()
    truth = [np.nan if v is None else v for v in first["lv_ml_truth"]]
    ax.plot(range(len(truth)), truth, "k--", lw=2, label="truth")
    for a in arms:
        ser = m["arms"][a]["motion"]["series"]
        s = next((x for x in ser if x["series"] == name), ser[0] if ser else None)
        if s is None:
            continue
        pred = [np.nan if v is None else v for v in s["lv_ml_pred"]]
        ax.plot(range(len(pred)), pred, "-o", ms=3, label=arm_label(m, a))
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("phase index")
    ax.set_ylabel("LV volume (mL)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"LV volume over the cycle, series {name}", fontsize=10)
    return save_figure(fig, path)


def _fig_handles(m: dict, path: Path) -> Path:
    arms = [a for a in arms_in_group(m, "handles") if m["arms"][a]["handles"]]
    fig = new_figure((8.0, 3.6))
    axes = fig.subplots(1, 2, sharey=True)
    prefixes = sorted({tuple(m["arms"][a]["handles"][:-1]) for a in arms})
    for ax, mod in zip(axes, MODALITIES):
        for pre in prefixes:
            pts = sorted((m["arms"][a]["handles"][-1], wh_mean(m, a, mod)) for a in arms
                         if tuple(m["arms"][a]["handles"][:-1]) == pre and wh_mean(m, a, mod) is not None)
            if pts:
                ax.plot([p[0] for p in pts], [100 * p[1] for p in pts], "-o", ms=4,
                        label="B1/B2 = " + "/".join(map(str, pre)))
        ax.set_xlabel("handles in the last block")
        ax.set_title(mod.upper(), fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("whole-heart Dice (%)")
    return save_figure(fig, path)


def figures(metrics: dict, out_dir) -> dict:
    """The study's figures, written as PNG into ``out_dir`` (:func:`heartkit.viz.report.save_figure`).

    Args:
        metrics: :func:`heartkit.study.aggregate.metrics_json`'s result.
        out_dir: the folder of the PNGs (created).
    Returns:
        ``{name: Path}`` for the figures the data allow: ``dice_wh`` (grouped bars, WH Dice per arm,
        CT and MR, sd error bars), ``completion`` (p2p mm against % removed per structure, solid with
        / dashed without crop augmentation), ``motion`` (LV volume in mL per phase of the first series,
        truth and each 4D arm), ``handles`` (WH Dice against the last block's handle count).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    m = metrics
    figs = {}
    if m["arms"]:
        figs["dice_wh"] = _fig_dice_wh(m, out / "dice_wh.png")
    if any(m["arms"][a]["completion"] for a in m["arms"]):
        figs["completion"] = _fig_completion(m, out / "completion.png")
    ma = motion_arms(m)
    if ma and m["arms"][ma[0]]["motion"]["series"]:
        figs["motion"] = _fig_motion(m, out / "motion_lv_volume.png")
    if group_was_run(m, "handles") and sum(1 for a in arms_in_group(m, "handles") if m["arms"][a]["handles"]) >= 2:
        figs["handles"] = _fig_handles(m, out / "handles.png")
    log.info("study figures: %s", ", ".join(str(p) for p in figs.values()))
    return figs
