"""The study's report: per-arm evaluations -> ``metrics.json``, figures and ``report.md``.

Input: ``{arm: eval}``, one eval dict per arm as the runner writes it (``arms/<ARM>/eval.json``)::

    {"arm": "ours", "method": "ours" | "ffd" | "vertex_gcn" | "unet_mc",
     "group": ["methods", "handles", ...],          # tables the arm appears in ("ours" is in all)
     "label": "Ours (75/75/600)", "description": "one line",
     "params": {"encoder": int, "decoder": int, "total": int},
     "handles": [75, 75, 600] | None, "controls": int | None,   # controls: FFD lattice size
     "train": {"steps", "epochs", "seconds", "best_val_dice"},
     "inference_seconds": float,                                # per test volume
     "cases": {"ct": [CASE, ...], "mr": [CASE, ...]},           # same case ids for every arm
     "completion": None | {"fractions": [0, 0.075, ...], "p2p_mm": {structure | "WH": [mm per fraction]}, "n": int},
     "motion": None | {"series": [{"series", "dice_wh": [per phase] | None, "lv_ml_pred": [mL per phase],
                                   "lv_ml_truth": [mL per phase], "ef_pred": fraction, "ef_truth": fraction}],
                       "correspondence": bool}}

    CASE = {"case": id, "dice": {Myo..PA, "WH": 0..1}, "hd": {... mm}, "assd": {... mm},
            "self_intersection_pct": {... %}, "intersect_other_pct": {... %},
            "cap_coplanarity": {cap: mm}, "cap_wall_orthogonality": {cap: 0..2}}

Undefined values (None/NaN) are skipped per value (means) and per pair (tests); ``metrics.json``
holds no NaN (``None`` instead). The report compares every arm with the reference arm ``"ours"``
and writes, under each table, which of the paper's findings the numbers here reproduce.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from .._log import get_logger
from ..errors import InputError
from ..io.atomic import atomic_write_bytes, atomic_write_json, json_safe
from .stats import KEYS, MODALITIES, case_ids, compare_arms, finite, summarise

log = get_logger(__name__)

__all__ = ["REF", "ALPHA", "TITLES", "CAVEAT", "LOSS_CLAIMS", "metrics_json", "report_md", "figures", "write_report",
           "finding_methods", "finding_handles", "finding_losses", "finding_quality", "finding_params",
           "finding_completion", "finding_motion", "save_png"]

#: the reference arm every other arm is tested against
REF = "ours"
#: significance level of the table stars (paired t-test)
ALPHA = 0.05
#: "comparable" Dice: within this many points (the paper's Ours vs MeshDeformNet WH gap is 0.04-0.8)
COMPARABLE_PTS = 2.0
#: the arm trained without random-crop augmentation (shape-completion comparison)
NO_CROP_AUG = "no_crop_aug"
#: verdicts of the finding lines
HOLDS, NOT_HOLD, MIXED, UNCHECKED = "holds", "does not hold", "mixed", "cannot be checked here"
NO_CLAIM = "no paper claim"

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

_STRUCT_COLORS = {"Myo": "tab:brown", "LA": "tab:orange", "LV": "tab:red", "RA": "tab:cyan", "RV": "tab:blue",
                  "Ao": "tab:purple", "PA": "tab:green", "WH": "black"}


# --------------------------------------------------------------------------------------------- metrics.json
def _clean(o):
    """JSON-clean copy (:func:`heartkit.io.atomic.json_safe`)."""
    return json_safe(o)


def _groups(ev: dict) -> list[str]:
    g = ev.get("group") or []
    return [g] if isinstance(g, str) else [str(x) for x in g]


def _all_cases(ev: dict) -> list[dict]:
    cases = ev.get("cases") or {}
    return [c for mod in MODALITIES for c in (cases.get(mod) or [])]


def _mean_wh(cases: list[dict], field: str) -> float | None:
    """Mean of ``case[field]["WH"]`` over the cases (undefined skipped)."""
    return summarise([(c.get(field) or {}).get("WH") for c in cases])["mean"]


def _mean_caps(cases: list[dict], field: str) -> float | None:
    """Mean of every cap's value of ``case[field]`` (``{cap: value}``) over caps and cases; None if there are none."""
    return summarise([v for c in cases for v in (c.get(field) or {}).values()])["mean"]


def _modality_entry(ev: dict, mod: str) -> dict:
    cases = (ev.get("cases") or {}).get(mod) or []
    out: dict = {}
    for metric, field in (("dice", "dice_s"), ("hd", "hd")):
        s = {k: summarise([(c.get(metric) or {}).get(k) for c in cases]) for k in KEYS}
        out[field] = {k: s[k]["mean"] for k in KEYS}
        out[f"{field}_std"] = {k: s[k]["std"] for k in KEYS}
        out[f"{field}_n"] = {k: s[k]["n"] for k in KEYS}
    return {k: out[k] for k in ("dice_s", "hd", "dice_s_std", "hd_std", "dice_s_n", "hd_n")}


def _motion_entry(arm: str, motion: dict | None) -> dict | None:
    """The summary of one arm's 4D evaluation (fractions -> points, mL -> relative errors)."""
    if not motion:
        return None
    series, all_rel, all_dice, ef_err = [], [], [], []
    for i, s in enumerate(motion.get("series") or []):
        name = str(s.get("series", f"series_{i}"))
        pred = [finite(v) for v in s.get("lv_ml_pred") or []]
        truth = [finite(v) for v in s.get("lv_ml_truth") or []]
        if len(pred) != len(truth):
            raise InputError(f"{arm}: motion series {name!r} has {len(pred)} predicted LV volumes but "
                             f"{len(truth)} true ones (one per phase each)")
        efs = {}
        for key in ("ef_pred", "ef_truth"):
            v = finite(s.get(key))
            if v is not None and not -0.01 <= v <= 1.01:
                raise InputError(f"{arm}: motion series {name!r} {key}: expected a fraction in [0, 1], got {v}")
            efs[key] = v
        rel = [abs(p - t) / t for p, t in zip(pred, truth) if p is not None and t is not None and t > 0]
        dice = [finite(v) for v in s.get("dice_wh") or []] if s.get("dice_wh") is not None else []
        err = (abs(efs["ef_pred"] - efs["ef_truth"]) * 100.0
               if efs["ef_pred"] is not None and efs["ef_truth"] is not None else None)
        all_rel += rel
        all_dice += dice
        if err is not None:
            ef_err.append(err)
        series.append({"series": name, "ef_truth": efs["ef_truth"], "ef_pred": efs["ef_pred"], "ef_abs_error_pts": err,
                       "lv_volume_rel_error": summarise(rel)["mean"], "dice_wh_mean": summarise(dice)["mean"],
                       "lv_ml_pred": pred, "lv_ml_truth": truth})
    corr = motion.get("correspondence")
    return {"lv_volume_rel_error": summarise(all_rel)["mean"], "ef_abs_error_pts": summarise(ef_err)["mean"],
            "dice_wh_mean": summarise(all_dice)["mean"], "correspondence": None if corr is None else bool(corr),
            "n_series": len(series), "series": series}


def _completion_entry(arm: str, comp: dict | None) -> dict | None:
    if not comp:
        return None
    fr = [finite(f) for f in comp.get("fractions") or []]
    p2p = comp.get("p2p_mm") or {}
    for k, v in p2p.items():
        if len(v) != len(fr):
            raise InputError(f"{arm}: completion p2p_mm[{k!r}] has {len(v)} values for {len(fr)} crop fractions")
    return {"fractions": fr, "p2p_mm": {k: [finite(x) for x in v] for k, v in p2p.items()}, "n": comp.get("n")}


def metrics_json(evals: dict, plan: dict) -> dict:
    """``metrics.json`` of the study: per-arm means over the test subjects and the paired tests.

    Args:
        evals: ``{arm: eval dict}`` (the module docstring gives the eval dict); ``"ours"`` is the
            reference of the tests (without it, ``p_values`` is empty).
        plan: what was run (subjects, minutes per arm, seeds ...), copied as it is.
    Returns:
        ``{"n_test": {"ct": int, "mr": int}, "plan": plan, "arms": {arm: {...}}, "p_values": ...}``.
        Per arm: ``label``, ``method``, ``group``, ``description``; ``ct`` and ``mr`` each
        ``{"dice_s": {Myo..PA, "WH": mean 0..1}, "hd": {... mean mm}, "dice_s_std", "hd_std"
        (sample sd), "dice_s_n", "hd_n" (cases used)}``; ``self_intersection_pct`` and
        ``intersect_other_pct`` (% of faces, WH, mean over all test cases); ``cap_coplanarity_mm`` and
        ``cap_wall_orthogonality`` (mean over caps and cases, None without caps); ``params``,
        ``handles``, ``controls``, ``train``, ``inference_seconds`` (s per volume), ``completion`` (as
        given) and ``motion`` (None or ``{"lv_volume_rel_error": mean |V_pred - V_true| / V_true over
        phases and series, "ef_abs_error_pts": mean |EF error| in points, "dice_wh_mean": mean
        per-phase WH Dice or None, "correspondence", "n_series", "series": per-series rows}``).
        ``p_values`` is :func:`~heartkit.study.stats.compare_arms`'s result. No NaN anywhere.
    Raises:
        InputError: no arms, an eval without cases or naming another arm, case ids that differ
            between arms (naming the arm), malformed completion or motion entries.
    """
    if not evals:
        raise InputError("evals: no arms to report on")
    for arm, ev in evals.items():
        if not isinstance(ev, dict) or not isinstance(ev.get("cases"), dict):
            raise InputError(f"{arm}: its eval has no 'cases' dict")
        if ev.get("arm") not in (None, arm):
            raise InputError(f"{arm}: its eval says it is arm {ev['arm']!r}")
    ref = REF if REF in evals else next(iter(evals))
    if REF in evals:
        p_values = compare_arms(evals, ref=REF)
    else:
        log.warning("arm %r was not run: no paired tests, no stars", REF)
        compare_arms(evals, ref=ref)  # still refuse arms evaluated on different subjects
        p_values = {}
    arms = {}
    for arm, ev in evals.items():
        cases = _all_cases(ev)
        params = ev.get("params") or {}
        train = ev.get("train") or {}
        arms[arm] = {
            "label": ev.get("label") or arm, "method": ev.get("method") or arm, "group": _groups(ev),
            "description": ev.get("description") or "",
            **{mod: _modality_entry(ev, mod) for mod in MODALITIES},
            "self_intersection_pct": _mean_wh(cases, "self_intersection_pct"),
            "intersect_other_pct": _mean_wh(cases, "intersect_other_pct"),
            "cap_coplanarity_mm": _mean_caps(cases, "cap_coplanarity"),
            "cap_wall_orthogonality": _mean_caps(cases, "cap_wall_orthogonality"),
            "params": {k: params.get(k) for k in ("encoder", "decoder", "total")},
            "handles": ev.get("handles"), "controls": ev.get("controls"),
            "train": {k: train.get(k) for k in ("steps", "epochs", "seconds", "best_val_dice")},
            "inference_seconds": ev.get("inference_seconds"),
            "completion": _completion_entry(arm, ev.get("completion")),
            "motion": _motion_entry(arm, ev.get("motion")),
        }
    m = {"n_test": {mod: len(case_ids(evals[ref], mod)) for mod in MODALITIES}, "plan": plan or {},
         "arms": arms, "p_values": p_values}
    return _clean(m)


# --------------------------------------------------------------------------------------------- formatting
def _num(x, nd: int = 1, scale: float = 1.0) -> str:
    return "–" if x is None else f"{x * scale:.{nd}f}"


def _pfmt(p) -> str:
    if p is None:
        return "n/a"
    return "<0.001" if p < 0.001 else f"{p:.3f}"


def _ptext(p) -> str:
    """``"p=0.012"``, ``"p<0.001"`` or ``"p n/a"``."""
    return "p n/a" if p is None else "p<0.001" if p < 0.001 else f"p={p:.3f}"


def _int(x) -> str:
    return "–" if x is None else f"{int(x):,}"


def _order(m: dict) -> list[str]:
    """Arms in report order: the reference first, then as given."""
    arms = list(m["arms"])
    return ([REF] if REF in arms else []) + [a for a in arms if a != REF]


def _in_group(m: dict, group: str) -> list[str]:
    return [a for a in _order(m) if group in m["arms"][a]["group"] or (a == REF and group in _GROUP_TABLES)]


_GROUP_TABLES = ("methods", "handles", "losses", "completion")


def _group_run(m: dict, group: str) -> bool:
    """A group was run when at least one arm besides the reference belongs to it."""
    return any(a != REF for a in _in_group(m, group))


def _by_method(m: dict, method: str, arms=None) -> str | None:
    """The first arm (of ``arms``, default the methods group) whose method is ``method``, besides the reference."""
    for a in arms if arms is not None else _in_group(m, "methods"):
        if a != REF and m["arms"][a]["method"] == method:
            return a
    return None


def _tp(m: dict, arm: str, mod: str, metric: str, key: str):
    return (((m.get("p_values") or {}).get(arm) or {}).get(mod) or {}).get(metric, {}).get(key) or {}


def _mods(m: dict) -> list[str]:
    return [mod for mod in MODALITIES if (m["n_test"].get(mod) or 0) > 0]


def _label(m: dict, arm: str) -> str:
    return m["arms"][arm]["label"]


def _handles_label(m: dict, arm: str) -> str:
    h = m["arms"][arm]["handles"]
    return "/".join(str(x) for x in h) if h else _label(m, arm)


def _line(paper: str, here: str, verdict: str) -> str:
    """One finding line: the paper's claim, what the numbers here say, and the verdict."""
    return f"Paper: {paper} Here: {here}: **{verdict}**."


def _wh(m: dict, arm: str, mod: str, field: str = "dice_s"):
    return m["arms"][arm][mod][field]["WH"]


def _wh_vs(m: dict, arm: str, field: str = "dice_s") -> tuple[str, list]:
    """``"CT 84.1 vs 80.2 (p=0.003), MR ..."`` of ours against ``arm`` on WH and ``[(mod, ours, theirs, t_p)]``."""
    scale, nd, metric = (100.0, 1, "dice") if field == "dice_s" else (1.0, 2, "hd")
    parts, rows = [], []
    for mod in _mods(m):
        a, b = _wh(m, REF, mod, field), _wh(m, arm, mod, field)
        p = _tp(m, arm, mod, metric, "WH").get("t_p")
        rows.append((mod, a, b, p))
        parts.append(f"{mod.upper()} {_num(a, nd, scale)} vs {_num(b, nd, scale)} ({_ptext(p)})")
    return ", ".join(parts), rows


def _sig(p) -> bool:
    return p is not None and p < ALPHA


def _count_verdict(wins: int, total: int) -> str:
    if total == 0:
        return UNCHECKED
    return HOLDS if wins == total else NOT_HOLD if wins == 0 else MIXED


# --------------------------------------------------------------------------------------------- finding lines
def finding_methods(m: dict) -> list[str]:
    """The paper's method comparisons, checked on the methods table (WH Dice/HD of ours vs each baseline).

    Rules: *FFD* holds when ours has the higher mean Dice in every (modality, structure) cell and a
    significantly higher WH Dice (t-test p < 0.05) in every modality, does not hold when ours' WH Dice
    is not higher in any modality, else mixed. *Vertex GCN* holds when the WH Dice differs by at
    most ``COMPARABLE_PTS`` points in every modality. *UNet + marching cubes* holds when ours has the
    higher WH Dice and the lower WH HD in every modality, does not hold when neither in any, else mixed.
    """
    if REF not in m["arms"]:
        return [f"The method comparisons {UNCHECKED}: arm {REF!r} was not run."]
    lines = []
    a = _by_method(m, "ffd")
    if a:
        text, rows = _wh_vs(m, a)
        wins = total = 0
        for mod in _mods(m):
            for k in KEYS:
                x, y = m["arms"][REF][mod]["dice_s"][k], m["arms"][a][mod]["dice_s"][k]
                if x is not None and y is not None:
                    total += 1
                    wins += x > y
        higher = [r[1] is not None and r[2] is not None and r[1] > r[2] for r in rows]
        if total and wins == total and all(h and _sig(r[3]) for h, r in zip(higher, rows)):
            v = HOLDS
        elif not any(higher):
            v = NOT_HOLD
        else:
            v = MIXED
        ctrl = m["arms"][a]["controls"]
        lines.append(_line("deforming the template with biharmonic coordinates of a few hundred handles gives a higher "
                           "Dice than free-form deformation (HeartFFDNet, 4096 control points) on every structure, "
                           "CT and MR, significantly so for the whole heart.",
                           f"WH Dice ours vs {a} ({_int(ctrl)} controls) {text}; ours higher in {wins}/{total} "
                           "structure cells", v))
    a = _by_method(m, "vertex_gcn")
    if a:
        text, rows = _wh_vs(m, a)
        diffs = [abs(r[1] - r[2]) * 100 for r in rows if r[1] is not None and r[2] is not None]
        v = UNCHECKED if not diffs else HOLDS if max(diffs) <= COMPARABLE_PTS else NOT_HOLD
        lines.append(_line("a GCN that moves every template vertex (MeshDeformNet) reaches about the same whole-heart "
                           "Dice as ours (within a point).",
                           f"WH Dice ours vs {a} {text}; largest gap {_num(max(diffs) if diffs else None, 1)} points "
                           f"(comparable: <= {COMPARABLE_PTS:g})", v))
    a = _by_method(m, "unet_mc")
    if a:
        text, rows = _wh_vs(m, a)
        htext, hrows = _wh_vs(m, a, "hd")
        ok = [r[1] is not None and r[2] is not None and r[1] > r[2] for r in rows]
        ok += [r[1] is not None and r[2] is not None and r[1] < r[2] for r in hrows]
        v = _count_verdict(sum(ok), len(ok))
        lines.append(_line("a voxel-wise 3D UNet (meshed by marching cubes) has a lower Dice and a larger whole-heart "
                           "Hausdorff distance than ours in CT and MR.",
                           f"ours vs {a}: WH Dice {text}; WH HD (mm) {htext}", v))
    if not lines:
        lines.append(f"No baseline method was run: the method comparisons {UNCHECKED}.")
    return lines


def finding_handles(m: dict) -> list[str]:
    """The paper's handle-count findings, checked on the handles table.

    Rules: *fewer last-block handles* (same first blocks as ours) holds when ours' WH Dice is higher
    in every modality for every such arm (does not hold when in none, else mixed); *more handles*
    (more in total than ours) holds when no such arm is significantly better than ours on WH Dice;
    *robustness* holds when the WH Dice spread over all handle settings is at most
    ``COMPARABLE_PTS`` points in every modality.
    """
    if REF not in m["arms"] or not m["arms"][REF]["handles"]:
        return [f"The handle-count findings {UNCHECKED}: no reference arm with handles."]
    h0 = list(m["arms"][REF]["handles"])
    arms = [a for a in _in_group(m, "handles") if a != REF and m["arms"][a]["handles"]]
    fewer = [a for a in arms if list(m["arms"][a]["handles"])[:-1] == h0[:-1] and m["arms"][a]["handles"][-1] < h0[-1]]
    more = [a for a in arms if sum(m["arms"][a]["handles"]) > sum(h0)]
    lines = []
    if fewer:
        parts, wins, total = [], 0, 0
        for a in fewer:
            text, rows = _wh_vs(m, a)
            parts.append(f"vs {_handles_label(m, a)} {text}")
            for r in rows:
                if r[1] is not None and r[2] is not None:
                    total += 1
                    wins += r[1] > r[2]
        lines.append(_line(f"more handles in the last block ({'/'.join(map(str, h0))} rather than fewer) raise the "
                           "whole-heart Dice by about a point, significantly.",
                           f"WH Dice {_handles_label(m, REF)} " + "; ".join(parts), _count_verdict(wins, total)))
    if more:
        parts, bad = [], 0
        for a in more:
            text, rows = _wh_vs(m, a)
            parts.append(f"vs {_handles_label(m, a)} {text}")
            bad += sum(r[1] is not None and r[2] is not None and r[2] > r[1] and _sig(r[3]) for r in rows)
        lines.append(_line("still more handles (in the last block or in every block) bring no significant gain.",
                           f"WH Dice {_handles_label(m, REF)} " + "; ".join(parts), HOLDS if bad == 0 else NOT_HOLD))
    if arms:
        spreads = []
        for mod in _mods(m):
            vals = [_wh(m, a, mod) for a in [REF] + arms if _wh(m, a, mod) is not None]
            if len(vals) > 1:
                spreads.append((mod, 100 * (max(vals) - min(vals))))
        v = UNCHECKED if not spreads else HOLDS if max(s for _, s in spreads) <= COMPARABLE_PTS else NOT_HOLD
        lines.append(_line("the whole-heart Dice changes by only about a point over all handle settings, so few "
                           "handles suffice.",
                           "WH Dice spread over " + ", ".join(_handles_label(m, a) for a in [REF] + arms) + ": "
                           + ", ".join(f"{mod.upper()} {s:.1f} points" for mod, s in spreads)
                           + f" (small: <= {COMPARABLE_PTS:g})", v))
    return lines or [f"No handle-count arm was run: these findings {UNCHECKED}."]


#: which of the paper's claims each loss-ablation arm tests: "dice" (removing the term lowers the WH Dice
#: significantly, the paper's ablation table), "caps" (without the cap terms the caps are less planar and less
#: orthogonal, its cap-loss table) or None (an ablation of this kit the paper has no number for); arms not
#: listed test the Dice claim
LOSS_CLAIMS: dict = {"no_consistency": "dice", "no_seg_head": "dice", "no_cap_losses": "caps",
                     "no_bbox_mask": None, "k3": None}


def finding_losses(m: dict) -> list[str]:
    """The paper's loss ablations, checked on the losses table: one line per ablation arm.

    Rules (which claim an arm tests: :data:`LOSS_CLAIMS`): *Dice* holds when ours' WH Dice is higher
    with t-test p < 0.05 in every modality, is mixed when in some, and does not hold when in none;
    *caps* holds when ours has both the lower cap-wall orthogonality and the lower cap coplanarity
    (mixed when one); an arm without a paper claim gets its numbers and the verdict "no paper claim".
    """
    if REF not in m["arms"]:
        return [f"The loss ablations {UNCHECKED}: arm {REF!r} was not run."]
    A = m["arms"]
    lines = []
    for a in _in_group(m, "losses"):
        if a == REF:
            continue
        text, rows = _wh_vs(m, a)
        what = f"{A[a]['label']} ({A[a]['description'] or a})"
        claim = LOSS_CLAIMS.get(a, "dice")
        if claim == "caps":
            pairs = [(name, A[REF][k], A[a][k]) for k, name in (("cap_wall_orthogonality", "cap-wall orthogonality"),
                                                                ("cap_coplanarity_mm", "coplanarity (mm)"))]
            ok = [x < y for _, x, y in pairs if x is not None and y is not None]
            lines.append(_line("the coplanarity and orthogonality losses on the vessel caps make the caps flatter and "
                               "more orthogonal to the walls than training without any cap term.",
                               f"{what}: " + ", ".join(f"{n} ours {_num(x, 3)} vs {_num(y, 3)}" for n, x, y in pairs),
                               _count_verdict(sum(ok), len(ok))))
        elif claim == "dice":
            good = [r[1] is not None and r[2] is not None and r[1] > r[2] and _sig(r[3]) for r in rows]
            lines.append(_line("every term of the training loss helps: removing one (segmentation, S-V consistency, "
                               "supervision of S or of V) lowers the whole-heart Dice significantly.",
                               f"{what}: WH Dice ours vs {a} {text}", _count_verdict(sum(good), len(good))))
        else:
            lines.append(_line(f"no number for this change ({what}); it is an ablation of this kit.",
                               f"WH Dice ours vs {a} {text}", NO_CLAIM))
    return lines or [f"No loss ablation was run: these findings {UNCHECKED}."]


def finding_quality(m: dict) -> list[str]:
    """The paper's mesh-quality findings, checked on the mesh-quality table against the mesh baselines.

    Rules (baselines: the FFD and vertex-GCN arms of the methods group): *caps* holds when ours has
    the lower cap-wall orthogonality and the lower cap coplanarity than every baseline (mixed when
    only some, does not hold when none); *self-intersection* holds when ours has the lowest % of
    self-intersecting faces; *neighbours* holds when ours has fewer faces inside another structure
    than the vertex GCN.
    """
    if REF not in m["arms"]:
        return [f"The mesh-quality findings {UNCHECKED}: arm {REF!r} was not run."]
    A = m["arms"]
    base = [a for a in (_by_method(m, "ffd"), _by_method(m, "vertex_gcn")) if a]
    if not base:
        return [f"No mesh baseline (ffd, vertex_gcn) was run: the mesh-quality findings {UNCHECKED}."]
    lines = []
    wins = total = 0
    parts = []
    for key, name in (("cap_wall_orthogonality", "cap-wall orthogonality"), ("cap_coplanarity_mm", "coplanarity (mm)")):
        for a in base:
            x, y = A[REF][key], A[a][key]
            if x is not None and y is not None:
                total += 1
                wins += x < y
        parts.append(f"{name} ours {_num(A[REF][key], 3)} vs " + ", ".join(f"{a} {_num(A[a][key], 3)}" for a in base))
    lines.append(_line("ours gives more planar caps that are more orthogonal to the vessel walls than HeartFFDNet "
                       "and MeshDeformNet.", "; ".join(parts), _count_verdict(wins, total)))
    x = A[REF]["self_intersection_pct"]
    ys = [(a, A[a]["self_intersection_pct"]) for a in base if A[a]["self_intersection_pct"] is not None]
    v = UNCHECKED if x is None or not ys else _count_verdict(sum(x < y for _, y in ys), len(ys))
    lines.append(_line("ours has the smallest share of self-intersecting faces among the deep-learning meshes.",
                       f"self-intersecting faces ours {_num(x, 3)}% vs "
                       + ", ".join(f"{a} {_num(y, 3)}%" for a, y in ys), v))
    g = _by_method(m, "vertex_gcn")
    if g:
        x, y = A[REF]["intersect_other_pct"], A[g]["intersect_other_pct"]
        v = UNCHECKED if x is None or y is None else HOLDS if x < y else NOT_HOLD
        lines.append(_line("deforming the space around one coupled whole-heart template keeps neighbouring structures "
                           "apart, whereas separately deformed meshes (MeshDeformNet) cross or leave gaps.",
                           f"faces inside another structure ours {_num(x, 3)}% vs {g} {_num(y, 3)}%", v))
    return lines


def finding_params(m: dict) -> list[str]:
    """The paper's model-size and timing findings, checked on the parameter table.

    Rules: *size* holds when ours has fewer parameters in total than the vertex GCN; *test time*
    holds when ours is faster per volume than the vertex GCN and the UNet (mixed when than one);
    *training* (a proxy: the paper's 18 h vs 32 h to converge cannot be measured in a fixed budget)
    holds when ours' whole-heart test Dice reached within the budget (mean of CT and MR) is at least
    the vertex GCN's.
    """
    if REF not in m["arms"]:
        return [f"The size findings {UNCHECKED}: arm {REF!r} was not run."]
    A = m["arms"]
    lines = []
    g, f, u = _by_method(m, "vertex_gcn"), _by_method(m, "ffd"), _by_method(m, "unet_mc")
    if g:
        x, y = A[REF]["params"]["total"], A[g]["params"]["total"]
        v = UNCHECKED if x is None or y is None else HOLDS if x < y else NOT_HOLD
        extra = f", {f} {_int(A[f]['params']['total'])}" if f else ""
        lines.append(_line("ours needs about half the parameters of MeshDeformNet (8.7M vs 16.8M) and about as many "
                           "as HeartFFDNet (8.5M).",
                           f"total parameters ours {_int(x)} vs {g} {_int(y)}{extra}", v))
    comp = [a for a in (g, u) if a and A[a]["inference_seconds"] is not None]
    x = A[REF]["inference_seconds"]
    if comp and x is not None:
        v = _count_verdict(sum(x < A[a]["inference_seconds"] for a in comp), len(comp))
        lines.append(_line("ours predicts faster than MeshDeformNet and the 3D UNet (0.23 s vs 0.43 s and 0.37 s per "
                           "volume on a GPU).",
                           f"inference ours {x:.3f} s vs " + ", ".join(
                               f"{a} {A[a]['inference_seconds']:.3f} s" for a in comp) + " per volume", v))
    if g:
        def test_wh(a):  # mean over the modalities of the whole-heart test Dice
            v = [A[a][mod]["dice_s"]["WH"] for mod in _mods(m) if A[a][mod]["dice_s"]["WH"] is not None]
            return float(np.mean(v)) if v else None

        x, y = test_wh(REF), test_wh(g)
        v = UNCHECKED if x is None or y is None else HOLDS if x >= y else NOT_HOLD
        lines.append(_line("ours trains faster than MeshDeformNet (18 h vs 32 h to converge).",
                           f"in the same budget ours ran {_int(A[REF]['train']['steps'])} steps to a whole-heart test "
                           f"Dice of {_num(x, 1, 100)}, {g} {_int(A[g]['train']['steps'])} steps to {_num(y, 1, 100)} "
                           "(proxy: accuracy reached within the budget, mean of CT and MR)", v))
    same = [a for a in _order(m) if A[a]["method"] == "ours" and A[a]["train"]["steps"]]
    if REF in same and len(same) > 1:
        steps = {a: int(A[a]["train"]["steps"]) for a in same}
        lo, hi = min(steps.values()), max(steps.values())
        lines.append(_line("every network is trained to convergence (a day on a GPU each), so a difference is the "
                           "design's, not the training's.",
                           f"in one budget the arms of our network took {lo}-{hi} steps (ours {steps[REF]}), one seed "
                           "each: Dice differences of about a point between them are within what the step counts "
                           "and the seed alone can change", NO_CLAIM))
    return lines or [f"No baseline was run: the size findings {UNCHECKED}."]


def _at(comp: dict, key: str, fraction: float):
    for f, v in zip(comp["fractions"], comp["p2p_mm"].get(key) or []):
        if f is not None and abs(f - fraction) < 1e-9:
            return v
    return None


def finding_completion(m: dict) -> list[str]:
    """The paper's shape-completion findings, checked on the completion table.

    Rules: *augmentation* holds when, at the largest crop fraction both arms share, ours (trained
    with random-crop augmentation) has the smaller p2p error than ``no_crop_aug`` for both Ao and PA
    (mixed when for one); *growth* holds when ours' WH error at the largest fraction exceeds its
    error at the smallest.
    """
    A = m["arms"]
    c0 = A[REF]["completion"] if REF in A else None
    if not c0:
        return [f"The shape-completion findings {UNCHECKED}: {REF!r} has no completion evaluation."]
    lines = []
    c1 = A[NO_CROP_AUG]["completion"] if NO_CROP_AUG in A else None
    if c1:
        common = sorted({f for f in c0["fractions"] if f is not None} & {f for f in c1["fractions"] if f is not None})
        fmax = common[-1] if common else None
        pairs = [(k, _at(c0, k, fmax), _at(c1, k, fmax)) for k in ("Ao", "PA")] if fmax is not None else []
        pairs = [p for p in pairs if p[1] is not None and p[2] is not None]
        v = _count_verdict(sum(x < y for _, x, y in pairs), len(pairs))
        lines.append(_line("training with random crops keeps the aorta and pulmonary-artery errors far smaller when "
                           "much of the image is cut away (about 1 cm against 2.5 cm at 30%).",
                           (f"at {_num(fmax, 1, 100)}% removed, with vs without crop augmentation: "
                            + ", ".join(f"{k} {x:.1f} vs {y:.1f} mm" for k, x, y in pairs)) if pairs
                           else "no shared crop fraction with values", v))
    else:
        lines.append(f"The crop-augmentation comparison {UNCHECKED}: arm {NO_CROP_AUG!r} was not run.")
    fr = [f for f in c0["fractions"] if f is not None]
    lo, hi = (_at(c0, "WH", min(fr)), _at(c0, "WH", max(fr))) if fr else (None, None)
    v = UNCHECKED if lo is None or hi is None or min(fr) == max(fr) else HOLDS if hi > lo else NOT_HOLD
    lines.append(_line("the error grows as more of the image is removed.",
                       f"ours WH error {_num(lo, 2)} mm at {_num(min(fr) if fr else None, 1, 100)}% and {_num(hi, 2)} mm "
                       f"at {_num(max(fr) if fr else None, 1, 100)}%", v))
    return lines


def _motion_arms(m: dict) -> list[str]:
    return [a for a in _order(m) if m["arms"][a]["motion"]]


def finding_motion(m: dict) -> list[str]:
    """The paper's 4D findings, checked on the 4D table.

    Rules: *volumes* holds when ours' mean LV volume error is below every other 4D arm's (mixed when
    below some); *correspondence* holds when ours' meshes keep vertex correspondence over the phases.
    """
    A = m["arms"]
    if REF not in A or not A[REF]["motion"]:
        return [f"The 4D findings {UNCHECKED}: {REF!r} has no 4D evaluation."]
    mo = A[REF]["motion"]
    others = [a for a in _motion_arms(m) if a != REF and A[a]["motion"]["lv_volume_rel_error"] is not None]
    x = mo["lv_volume_rel_error"]
    lines = []
    if others and x is not None:
        v = _count_verdict(sum(x < A[a]["motion"]["lv_volume_rel_error"] for a in others), len(others))
        lines.append(_line("ours follows the LV volume over the cycle at least as closely as HeartFFDNet (mean LV "
                           "volume error about 6%).",
                           f"mean LV volume error ours {100 * x:.1f}% vs " + ", ".join(
                               f"{a} {100 * A[a]['motion']['lv_volume_rel_error']:.1f}%" for a in others), v))
    else:
        lines.append(f"The LV-volume comparison {UNCHECKED}: no other arm has a 4D evaluation.")
    c = mo["correspondence"]
    lines.append(_line("deforming one template gives meshes in vertex correspondence across the phases without any "
                       "extra training.", f"ours correspondence {'yes' if c else 'no' if c is not None else 'unknown'}",
                       UNCHECKED if c is None else HOLDS if c else NOT_HOLD))
    return lines


# --------------------------------------------------------------------------------------------- tables
_ACC_ROWS = (("dice", "dice_s", "Dice (%)", 100.0, 1, max), ("hd", "hd", "HD (mm)", 1.0, 2, min))


def _accuracy_table(m: dict, arms: list[str], first_col: str, row_label) -> list[str]:
    """The paper's accuracy layout: Dice block then HD block, columns CT Myo..WH | MR Myo..WH, mean ± sd."""
    cols = [f"{mod.upper()} {k}" for mod in MODALITIES for k in KEYS]
    L = [f"| | {first_col} | " + " | ".join(cols) + " |", "|---|---|" + "---|" * len(cols)]
    for metric, field, title, scale, nd, best in _ACC_ROWS:
        bests = {}
        for mod in MODALITIES:
            for k in KEYS:
                vals = [round(v * scale, nd) for a in arms if (v := m["arms"][a][mod][field][k]) is not None]
                bests[mod, k] = best(vals) if len(vals) > 1 else None  # best as printed: ties are all bold
        for i, a in enumerate(arms):
            cells = []
            for mod in MODALITIES:
                e = m["arms"][a][mod]
                for k in KEYS:
                    mean, sd, n = e[field][k], e[f"{field}_std"][k], e[f"{field}_n"][k]
                    if mean is None:
                        cells.append("–")
                        continue
                    s = _num(mean, nd, scale)
                    s = f"**{s}**" if bests[mod, k] is not None and round(mean * scale, nd) == bests[mod, k] else s
                    s += f" ± {_num(sd, nd, scale)}"
                    if a != REF and _sig(_tp(m, a, mod, metric, k).get("t_p")):
                        s += "*"
                    if n < (m["n_test"].get(mod) or 0):
                        s += f" (n={n})"
                    cells.append(s)
            L.append(f"| {title if i == 0 else ''} | {row_label(a)} | " + " | ".join(cells) + " |")
    return L


_STAR_NOTE = (f"Mean ± sd over the test subjects; **bold**: best in the column; `*`: differs from ours on the same "
              f"subjects by a two-sided paired t-test with p < {ALPHA:g} (Wilcoxon signed-rank p-values in the "
              "appendix); (n=k): only k subjects had the structure.")


def _findings(lines: list[str]) -> list[str]:
    return ["Findings:", ""] + [f"- {x}" for x in lines] + [""]


def _section_accuracy(m: dict, group: str, first_col: str, row_label, finder, figs: dict, fig_key: str | None):
    L = [f"## {TITLES[group]}", ""]
    if not _group_run(m, group):
        return L + ["not run", ""]
    arms = _in_group(m, group)
    L += [_STAR_NOTE, ""] + _accuracy_table(m, arms, first_col, row_label) + [""] + _findings(finder(m))
    for key in ((fig_key,) if isinstance(fig_key, str) else (fig_key or ())):
        if key in figs:
            L += [f"![{key}]({figs[key]})", ""]
    return L


def _section_quality(m: dict) -> list[str]:
    L = [f"## {TITLES['quality']}", ""]
    arms = _in_group(m, "methods") + [a for a in _order(m) if a not in _in_group(m, "methods")]
    if not arms:
        return L + ["not run", ""]
    L += ["Means over the caps and all test subjects (CT and MR); the intersection shares are of the whole-heart "
          "mesh's faces. Lower is better in every column; – where a method has no caps (a marching-cubes surface).", "",
          "| Method | Cap-wall orthogonality | Cap coplanarity (mm) | Self-intersecting faces (%) | "
          "Faces inside another structure (%) |", "|---|---|---|---|---|"]
    for a in arms:
        e = m["arms"][a]
        L.append(f"| {e['label']} | {_num(e['cap_wall_orthogonality'], 3)} | {_num(e['cap_coplanarity_mm'], 3)} | "
                 f"{_num(e['self_intersection_pct'], 3)} | {_num(e['intersect_other_pct'], 3)} |")
    return L + [""] + _findings(finding_quality(m))


def _section_params(m: dict) -> list[str]:
    L = [f"## {TITLES['params']}", "",
         "Decoder: everything but the image encoder (the GCN and segmentation head, or the UNet decoder). "
         "Every arm had the same training time budget.", "",
         "| Method | Encoder | Decoder | Total | Training steps | Epochs | Training (min) | Best val. Dice (%) | "
         "Inference (s/volume) |", "|---|---|---|---|---|---|---|---|---|"]
    for a in _in_group(m, "methods") + [x for x in _order(m) if x not in _in_group(m, "methods")]:
        e = m["arms"][a]
        p, t = e["params"], e["train"]
        L.append(f"| {e['label']} | {_int(p['encoder'])} | {_int(p['decoder'])} | {_int(p['total'])} | "
                 f"{_int(t['steps'])} | {_int(t['epochs'])} | {_num(t['seconds'], 1, 1 / 60)} | "
                 f"{_num(t['best_val_dice'], 1, 100)} | {_num(e['inference_seconds'], 3)} |")
    return L + [""] + _findings(finding_params(m))


def _section_completion(m: dict, figs: dict) -> list[str]:
    L = [f"## {TITLES['completion']}", ""]
    arms = [a for a in _order(m) if m["arms"][a]["completion"]]
    if not arms:
        return L + ["not run", ""]
    fr = sorted({f for a in arms for f in m["arms"][a]["completion"]["fractions"] if f is not None})
    ns = ", ".join(f"{_label(m, a)} n={m['arms'][a]['completion'].get('n')}" for a in arms)
    L += [f"Mean point-to-point distance (mm) between the meshes predicted from the uncropped and from the cropped "
          f"image, per structure, against the share of the image removed ({ns}).", "",
          "| Structure | Crop augmentation | " + " | ".join(f"{100 * f:g}%" for f in fr) + " |",
          "|---|---|" + "---|" * len(fr)]
    aug = {REF: "with", NO_CROP_AUG: "without"}
    for k in KEYS:
        for a in arms:
            c = m["arms"][a]["completion"]
            if k not in c["p2p_mm"]:
                continue
            L.append(f"| {k} | {aug.get(a, _label(m, a))} | " + " | ".join(_num(_at(c, k, f), 2) for f in fr) + " |")
    L += [""] + _findings(finding_completion(m))
    if "completion" in figs:
        L += [f"![completion]({figs['completion']})", ""]
    return L


def _section_motion(m: dict, figs: dict) -> list[str]:
    L = [f"## {TITLES['motion']}", ""]
    arms = _motion_arms(m)
    if not arms:
        return L + ["not run", ""]
    L += ["Per held-out series: LV ejection fraction (truth: the phantom's label volumes), the mean relative LV "
          "volume error over the phases, and the mean whole-heart Dice over the phases (– for methods scored on "
          "volumes only).", "",
          "| Method | Series | EF truth (%) | EF predicted (%) | EF error (pts) | LV volume error (%) | "
          "Mean per-phase WH Dice (%) | Vertex correspondence |", "|---|---|---|---|---|---|---|---|"]
    for a in arms:
        mo = m["arms"][a]["motion"]
        corr = "yes" if mo["correspondence"] else "no" if mo["correspondence"] is not None else "–"
        for s in mo["series"]:
            L.append(f"| {_label(m, a)} | {s['series']} | {_num(s['ef_truth'], 1, 100)} | {_num(s['ef_pred'], 1, 100)} | "
                     f"{_num(s['ef_abs_error_pts'], 1)} | {_num(s['lv_volume_rel_error'], 1, 100)} | "
                     f"{_num(s['dice_wh_mean'], 1, 100)} | {corr} |")
        L.append(f"| **{_label(m, a)}** | **mean of {mo['n_series']} series** | | | **{_num(mo['ef_abs_error_pts'], 1)}** | "
                 f"**{_num(mo['lv_volume_rel_error'], 1, 100)}** | **{_num(mo['dice_wh_mean'], 1, 100)}** | {corr} |")
    L += [""] + _findings(finding_motion(m))
    if "motion" in figs:
        L += [f"![LV volume curves]({figs['motion']})", ""]
    return L


def _section_appendix(m: dict) -> list[str]:
    L = [f"## {TITLES['appendix']}", ""]
    pv = m.get("p_values") or {}
    if not pv:
        return L + ["not run", ""]
    L += ["Two-sided p-values of the paired t-test (the table stars) / the Wilcoxon signed-rank test, on the "
          "subjects where both arms have the value; n: pairs used (smallest-largest over the columns).", "",
          "| Arm | Modality | Metric | " + " | ".join(KEYS) + " | n |", "|---|---|---|" + "---|" * (len(KEYS) + 1)]
    for a in _order(m):
        if a not in pv:
            continue
        for mod in MODALITIES:
            for metric in pv[a].get(mod, {}):
                d = pv[a][mod][metric]
                ns = [d[k]["n"] for k in KEYS if k in d]
                cells = [f"{_pfmt(d[k]['t_p'])} / {_pfmt(d[k]['wilcoxon_p'])}" if k in d else "–" for k in KEYS]
                nn = "–" if not ns else str(min(ns)) if min(ns) == max(ns) else f"{min(ns)}-{max(ns)}"
                L.append(f"| {a} | {mod.upper()} | {metric} | " + " | ".join(cells) + f" | {nn} |")
    return L + [""]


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
        metrics: :func:`metrics_json`'s result.
        figures: ``{name: path relative to report.md}`` (names from :func:`figures`; missing ones are left out).
    Returns:
        the Markdown text. Tables list only the arms present; a group with no arm besides ours says "not run".
    """
    m, figs = metrics, figures or {}
    L = ["# heartkit study report", "", f"> {CAVEAT}", "", f"## {TITLES['run']}", ""] + _plan_lines(m)
    L += [f"## {TITLES['arms']}", "", "| Arm | Label | Method | Tables | Description |", "|---|---|---|---|---|"]
    for a in _order(m):
        e = m["arms"][a]
        L.append(f"| {a} | {e['label']} | {e['method']} | {', '.join(e['group'])} | {e['description']} |")
    L.append("")
    L += _section_accuracy(m, "methods", "Method", lambda a: _label(m, a), finding_methods, figs,
                          ("dice_wh", "cases_ct", "cases_mr"))
    L += _section_accuracy(m, "handles", "B1/B2/B3", lambda a: _handles_label(m, a), finding_handles, figs, "handles")
    L += _section_accuracy(m, "losses", "Model", lambda a: _label(m, a), finding_losses, figs, None)
    L += _section_quality(m)
    L += _section_params(m)
    L += _section_completion(m, figs)
    L += _section_motion(m, figs)
    L += _section_appendix(m)
    return "\n".join(L).rstrip() + "\n"


# --------------------------------------------------------------------------------------------- figures
def save_png(fig, path: Path) -> Path:
    """Render ``fig`` with the Agg canvas and write it as PNG atomically."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return atomic_write_bytes(path, buf.getvalue())


def _fig_dice_wh(m: dict, path: Path) -> Path:
    from matplotlib.figure import Figure

    arms = _order(m)
    fig = Figure(figsize=(max(5.0, 1.0 + 0.9 * len(arms)), 3.8), layout="constrained")
    ax = fig.add_subplot()
    x = np.arange(len(arms))
    for j, (mod, color) in enumerate((("ct", "tab:blue"), ("mr", "tab:orange"))):
        mean = [100 * v if (v := _wh(m, a, mod)) is not None else np.nan for a in arms]
        sd = [100 * v if (v := m["arms"][a][mod]["dice_s_std"]["WH"]) is not None else np.nan for a in arms]
        ax.bar(x + (j - 0.5) * 0.38, mean, 0.38, yerr=sd, capsize=3, color=color, label=mod.upper())
    ax.set_xticks(x, [_label(m, a) for a in arms], rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("whole-heart Dice (%)")
    ax.set_ylim(0, 100)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title("Whole-heart Dice per arm (mean ± sd over the test subjects)", fontsize=10)
    return save_png(fig, path)


def _fig_completion(m: dict, path: Path) -> Path:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.2), layout="constrained")
    ax = fig.add_subplot()
    styles = {REF: ("-", "o", "with crop augmentation"), NO_CROP_AUG: ("--", "s", "without crop augmentation")}
    arms = [a for a in _order(m) if m["arms"][a]["completion"]]
    for i, a in enumerate(arms):
        ls, mk, name = styles.get(a, (":", "^", _label(m, a)))
        c = m["arms"][a]["completion"]
        x = [100 * f if f is not None else np.nan for f in c["fractions"]]
        for k, ys in c["p2p_mm"].items():
            ax.plot(x, [np.nan if y is None else y for y in ys], ls, marker=mk, ms=3, color=_STRUCT_COLORS.get(k, "0.5"),
                    label=k if i == 0 else None)
        ax.plot([], [], ls, marker=mk, color="0.3", label=name)
    ax.set_xlabel("image removed (%)")
    ax.set_ylabel("point-to-point distance (mm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("Shape completion: error against the share of the image cut away", fontsize=10)
    return save_png(fig, path)


def _fig_motion(m: dict, path: Path) -> Path:
    from matplotlib.figure import Figure

    arms = _motion_arms(m)
    first = m["arms"][arms[0]]["motion"]["series"][0]
    name = first["series"]
    fig = Figure(figsize=(6.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    truth = [np.nan if v is None else v for v in first["lv_ml_truth"]]
    ax.plot(range(len(truth)), truth, "k--", lw=2, label="truth")
    for a in arms:
        ser = m["arms"][a]["motion"]["series"]
        s = next((x for x in ser if x["series"] == name), ser[0] if ser else None)
        if s is None:
            continue
        pred = [np.nan if v is None else v for v in s["lv_ml_pred"]]
        ax.plot(range(len(pred)), pred, "-o", ms=3, label=_label(m, a))
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("phase index")
    ax.set_ylabel("LV volume (mL)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"LV volume over the cycle, series {name}", fontsize=10)
    return save_png(fig, path)


def _fig_handles(m: dict, path: Path) -> Path:
    from matplotlib.figure import Figure

    arms = [a for a in _in_group(m, "handles") if m["arms"][a]["handles"]]
    fig = Figure(figsize=(8.0, 3.6), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    prefixes = sorted({tuple(m["arms"][a]["handles"][:-1]) for a in arms})
    for ax, mod in zip(axes, MODALITIES):
        for pre in prefixes:
            pts = sorted((m["arms"][a]["handles"][-1], _wh(m, a, mod)) for a in arms
                         if tuple(m["arms"][a]["handles"][:-1]) == pre and _wh(m, a, mod) is not None)
            if pts:
                ax.plot([p[0] for p in pts], [100 * p[1] for p in pts], "-o", ms=4,
                        label="B1/B2 = " + "/".join(map(str, pre)))
        ax.set_xlabel("handles in the last block")
        ax.set_title(mod.upper(), fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("whole-heart Dice (%)")
    return save_png(fig, path)


def figures(metrics: dict, out_dir) -> dict:
    """The study's figures, written as PNG into ``out_dir`` (atomically, Agg canvas).

    Args:
        metrics: :func:`metrics_json`'s result.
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
    ma = _motion_arms(m)
    if ma and m["arms"][ma[0]]["motion"]["series"]:
        figs["motion"] = _fig_motion(m, out / "motion_lv_volume.png")
    if _group_run(m, "handles") and sum(1 for a in _in_group(m, "handles") if m["arms"][a]["handles"]) >= 2:
        figs["handles"] = _fig_handles(m, out / "handles.png")
    log.info("study figures: %s", ", ".join(str(p) for p in figs.values()))
    return figs


def write_report(evals: dict, plan: dict, out_dir, command: str | None = None, minutes: float | None = None,
                 extra_figures: dict | None = None) -> Path:
    """Write ``metrics.json``, ``figures/*.png`` and ``report.md`` under ``out_dir`` (each file atomically).

    Args:
        evals, plan: as :func:`metrics_json`.
        command: the command line that made the study (recorded in both files).
        minutes: the study's wall-clock minutes in this invocation.
        extra_figures: ``{name: Path}`` made elsewhere, under ``out_dir`` (``cases_ct``, ``cases_mr``:
            :func:`heartkit.study.cases.case_figure`, shown with the methods table).
    Returns:
        the path of ``report.md``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    m = metrics_json(evals, plan)
    if command:
        m["command"] = command
    if minutes:
        m["study_minutes"] = float(minutes)
    json.dumps(m, allow_nan=False)  # the promise: no NaN in metrics.json
    atomic_write_json(out / "metrics.json", m)
    figs = figures(m, out / "figures")
    figs.update({k: Path(v) for k, v in (extra_figures or {}).items()})
    rel = {k: Path(p).relative_to(out).as_posix() for k, p in figs.items()}
    path = atomic_write_bytes(out / "report.md", report_md(m, rel).encode())
    log.info("study report: %s", path)
    return path

