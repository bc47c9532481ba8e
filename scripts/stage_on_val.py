"""Joint head or separate stage: the study's ``kit`` and ``unet_fit`` arms scored on the study's validation split.

Issue 23 asks whether the dense head that feeds the fit should be trained jointly with the mesh
blocks (the kit's model: an 8-class head beside three deformation blocks) or as its own stage (a
residual UNet, the study's ``unet_mc`` network, whose probabilities the template is then fitted to
from rest). Both arms of a finished ``heartkit study`` run were trained on the same cohorts for the
same minutes; this script scores their chosen checkpoints on the study's *validation* cohorts
(``val_ct``, ``val_mr``, ``val_4d``), which no reported number uses, so the choice is made there.

    .venv/bin/python scripts/stage_on_val.py --study runs/study --out runs/stage_on_val.json

A candidate that no finished arm holds is trained here first, on the study's own cohorts and budget
(``--variant NAME BASE [SECTION.KEY=VALUE ...]``: arm ``BASE`` with those training-config changes,
trained into ``STUDY/val_arms/NAME/train``; a variant of an arm that reuses another's network trains
its own). So one session can compare candidates trained on the same host, one after the other:

    .venv/bin/python scripts/stage_on_val.py --study runs/study --arms \
        --variant kit_joint kit --variant kit_staged kit train.seg_stage=0.7 --variant unet_fit_now unet_fit

Reported per arm: the mean whole-heart Dice against each validation label map (CT, MR), the mean
|EF error| (points) and LV volume error (mean over phases) of the validation series, and the
training steps the budget allowed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def _plan():
    from heartkit._log import fast_mode
    from heartkit.study.plan import StudyPlan

    return StudyPlan.fast() if fast_mode() else StudyPlan.default()


def variant(name: str, base: str, sets: list[str]):
    """Arm ``base`` renamed ``name``, training its own network, with ``section.key=value`` config changes.

    Raises:
        ValueError naming the variant: an unknown arm, or a change not written ``SECTION.KEY=VALUE``.
    """
    import dataclasses

    import yaml
    from heartkit.study.arms import ARM_BY_NAME

    if base not in ARM_BY_NAME:
        raise ValueError(f"--variant {name}: unknown arm {base!r}; known: {', '.join(ARM_BY_NAME)}")
    extra = []
    for s in sets:
        key, sep, value = s.partition("=")
        if not sep or key.count(".") != 1:
            raise ValueError(f"--variant {name}: expected SECTION.KEY=VALUE, got {s!r}")
        section, k = key.split(".")
        extra.append((section, k, yaml.safe_load(value)))
    arm = ARM_BY_NAME[base]
    return dataclasses.replace(arm, name=name, source=None, overrides=tuple(arm.overrides) + tuple(extra))


def train_variant(study: Path, arm) -> Path:
    """Train ``arm`` (unless done) on the study's cohorts for its budget; returns its run folder."""
    from heartkit.demo.stages import make_cohorts
    from heartkit.study.run import arm_space
    from heartkit.study.train import train_arm

    plan = _plan()
    run_dir = study / "val_arms" / arm.name / "train"
    if not (run_dir / "summary.json").exists():
        cohorts = make_cohorts(plan, study / "data")
        space, space_path = arm_space(arm, study)
        train_arm(arm, plan, cohorts, space, space_path, run_dir)
    return run_dir


def score(study: Path, arm, run_dir: Path) -> dict:
    """Validation numbers of one arm (its ``best.pt`` in ``run_dir``) on the validation cohorts of ``study``."""
    from heartkit.study.evaluate import load_arm, score_cases, score_series
    from heartkit.study.run import arm_space

    name = arm.name
    am = load_arm(arm, _plan(), run_dir, arm_space(arm, study)[0])
    out = {"arm": name, "trained_by": arm.trained_by,
           "steps": json.loads((run_dir / "summary.json").read_text()).get("steps")}
    for mod in ("ct", "mr"):
        rows, secs = score_cases(am, study / "data" / f"val_{mod}")
        out[f"dice_wh_{mod}"] = float(np.mean([r["dice"]["WH"] for r in rows]))
        out["seconds_per_volume"] = float(np.median(secs))
    ef, rel = [], []
    for s in score_series(am, study / "data" / "val_4d")["series"]:
        ef.append(100.0 * abs(s["ef_pred"] - s["ef_truth"]))
        rel.append(float(np.mean(np.abs(np.subtract(s["lv_ml_pred"], s["lv_ml_truth"])) / np.asarray(s["lv_ml_truth"]))))
    out["ef_abs_error_pts"] = float(np.mean(ef))
    out["lv_volume_rel_error"] = float(np.mean(rel))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", type=Path, default=Path("runs/study"), help="a finished heartkit study folder")
    ap.add_argument("--arms", nargs="*", default=["kit", "unet_fit"],
                    help="arms of the finished study to score (default kit unet_fit; none with --arms alone)")
    ap.add_argument("--variant", nargs="+", action="append", default=[], metavar="NAME BASE [SECTION.KEY=VALUE]",
                    help="train arm BASE with these config changes as NAME (in STUDY/val_arms), then score it")
    ap.add_argument("--out", type=Path, default=Path("runs/stage_on_val.json"), help="where the numbers go")
    a = ap.parse_args(argv)
    from heartkit.io import atomic_write_json
    from heartkit.study.arms import ARM_BY_NAME

    unknown = [n for n in a.arms if n not in ARM_BY_NAME]
    if unknown:
        ap.error(f"--arms: unknown arm(s) {unknown}; known: {', '.join(ARM_BY_NAME)}")
    variants = []  # every variant is checked before anything trains
    for v in a.variant:
        if len(v) < 2:
            ap.error(f"--variant {' '.join(v)}: expected NAME BASE [SECTION.KEY=VALUE ...]")
        try:
            variants.append(variant(v[0], v[1], v[2:]))
        except ValueError as e:
            ap.error(str(e))
    res = {}
    for n in a.arms:
        arm = ARM_BY_NAME[n]
        res[n] = score(a.study, arm, a.study / "arms" / arm.trained_by / "train")
    for arm in variants:
        res[arm.name] = score(a.study, arm, train_variant(a.study, arm))
        res[arm.name]["overrides"] = [list(o) for o in arm.overrides]
        atomic_write_json(a.out, res)
    atomic_write_json(a.out, res)
    for n, r in res.items():
        print(f"{n:10s} steps {r['steps']}  WH Dice CT {r['dice_wh_ct']:.3f} MR {r['dice_wh_mr']:.3f}  "
              f"EF err {r['ef_abs_error_pts']:.1f} pts  LV err {100 * r['lv_volume_rel_error']:.1f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
