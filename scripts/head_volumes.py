"""The segmentation head's left-ventricle volume, phase by phase, against the phantom's, on validation series.

The fitted meshes take their LV volume from the network's own segmentation (the fit's volume term,
docs/method.md §8.4), so an ejection fraction error of the fitted path is, to within a percent, the head's.
This script shows where in the cycle that error lives. For each checkpoint (a model with an 8-class head)
and each phase of each series under ``--series``, it reports the LV volume three ways, in mL:

* ``truth``: the phantom's label map (voxel count x voxel volume), as the demo's report measures it;
* ``soft``: the sum of the head's LV probabilities times the voxel volume (what ``--fit probabilities``,
  the default, pulls the mesh to: :func:`heartkit.prediction.segfit.segmentation_volumes`);
* ``hard``: the head's argmax voxel count times the voxel volume (``--fit labels``).

The summary splits each series' phases in two by their true volume: the smaller half (around end-systole)
and the larger half (around end-diastole), and gives the mean signed error of each half in mL.

    .venv/bin/python scripts/head_volumes.py --checkpoints runs/select/joint15/best.pt [...] \\
        --series runs/demo/data/val_4d [--out head_volumes.json]

A folder whose name starts with ``test`` is refused: this is a validation tool, and no choice may read
the test split. ``--fast`` checks the script itself on one tiny generated series.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

def _lv_label() -> int:
    from heartkit.labels import LABELS

    return LABELS["LV"]


def _lv_ml(pred) -> float:
    """The fitted block's LV target volume (grid units cubed, :func:`segmentation_volumes`) in mL."""
    grid_mm = pred.cube.extent / 2.0  # one grid unit, in mm
    return float(pred.blocks[-1]["volumes"].get(_lv_label(), 0.0)) * grid_mm ** 3 / 1000.0


def _truth_ml(label_path: Path) -> float:
    from heartkit.io import read_nifti

    lab, aff = read_nifti(label_path)
    return float(np.count_nonzero(np.asarray(lab) == _lv_label())) * abs(float(np.linalg.det(aff[:3, :3]))) / 1000.0


def _phases(series_root: Path) -> list[tuple[str, list[Path]]]:
    """``[(series name, [phase folders])]`` of every series folder under ``series_root``."""
    out = []
    for s in sorted(p for p in series_root.iterdir() if p.is_dir()):
        ph = sorted(p for p in s.iterdir() if (p / "image.nii.gz").exists() and (p / "label.nii.gz").exists())
        if ph:
            out.append((s.name, ph))
    return out


def _summary(rows: list[dict]) -> dict:
    """Mean signed error (mL) of ``soft`` and ``hard`` over each series' smaller and larger half of phases."""
    res = {}
    for half in ("small", "large"):
        sel = []
        for s in sorted({r["series"] for r in rows}):
            rs = sorted((r for r in rows if r["series"] == s), key=lambda r: r["truth_ml"])
            k = len(rs) // 2
            sel += rs[:k] if half == "small" else rs[len(rs) - k:]
        res[half] = {m: float(np.mean([r[f"{m}_ml"] - r["truth_ml"] for r in sel])) if sel else float("nan")
                     for m in ("soft", "hard")}
        res[half]["truth_ml"] = float(np.mean([r["truth_ml"] for r in sel])) if sel else float("nan")
    return res


def main(argv=None) -> int:
    from heartkit._log import get_logger
    from heartkit.io.atomic import atomic_write_json
    from heartkit.prediction import Predictor
    from heartkit.space import DeformationSpace

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoints", type=Path, nargs="+", help="models with an 8-class head")
    ap.add_argument("--series", type=Path, help="a folder of series folders (phase_*/image.nii.gz, label.nii.gz)")
    ap.add_argument("--space", type=Path, default=None,
                    help="the models' space (default: found by the hash each checkpoint records)")
    ap.add_argument("--out", type=Path, default=None, help="write every row and the summary as JSON here")
    ap.add_argument("--fast", action="store_true", help="one tiny generated series and model (checks the script)")
    args = ap.parse_args(argv)
    log = get_logger("heartkit.head_volumes")

    if args.fast:
        from heartkit.demo.plan import SPLITS, DemoPlan
        from heartkit.phantom.cohort import write_cohort

        work = Path(args.out).parent if args.out else Path("runs/head_volumes_fast")
        args.series = args.series or work / "val_4d"
        if not args.series.exists():
            write_cohort(args.series, n=1, modality="ct", seed=DemoPlan.default().seed + SPLITS["val_4d"][1], size=32,
                         variant="wh", phases=2, workers=1, overwrite=True)
    if not args.checkpoints or args.series is None:
        ap.error("--checkpoints and --series are required")
    if args.series.resolve().name.startswith("test"):
        ap.error(f"--series {args.series}: a test split; this script reads validation series only")
    for p in [args.series, *args.checkpoints]:
        if not p.exists():
            ap.error(f"{p}: no such file or folder")
    series = _phases(args.series)
    if not series:
        ap.error(f"--series {args.series}: no series folders with phase_*/image.nii.gz and label.nii.gz")
    if args.space is not None and not args.space.exists():
        ap.error(f"--space {args.space}: no such file")
    space = DeformationSpace.load(args.space) if args.space is not None else None

    results = {}
    for ck in args.checkpoints:
        first = Predictor.from_checkpoint(ck, space=space, fit="none")
        classes = first.model.config.seg_classes if first.model.decoder is not None else 0
        if classes != 8:
            ap.error(f"{ck}: its head has {classes} class(es); this needs the 8-class head")
        preds = {m: Predictor.from_checkpoint(ck, space=first.space, fit=m) for m in ("probabilities", "labels")}
        rows = []
        for name, phases in series:
            for ph in phases:
                row = {"series": name, "phase": ph.name, "truth_ml": _truth_ml(ph / "label.nii.gz")}
                row["soft_ml"] = _lv_ml(preds["probabilities"].predict_file(ph / "image.nii.gz"))
                row["hard_ml"] = _lv_ml(preds["labels"].predict_file(ph / "image.nii.gz"))
                rows.append(row)
                log.info("%s %s %s: %s", ck, name, ph.name, json.dumps(row))
        results[str(ck)] = {"rows": rows, "summary": _summary(rows)}

    print("| checkpoint | phases | true LV, smaller half | soft error | hard error | true LV, larger half "
          "| soft error | hard error |")
    print("|---|---|---|---|---|---|---|---|")
    for ck, r in results.items():
        s, l = r["summary"]["small"], r["summary"]["large"]
        print(f"| {ck} | {len(r['rows'])} | {s['truth_ml']:.1f} mL | {s['soft']:+.1f} | {s['hard']:+.1f} "
              f"| {l['truth_ml']:.1f} mL | {l['soft']:+.1f} | {l['hard']:+.1f} |")
    if args.out:
        atomic_write_json(args.out, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
