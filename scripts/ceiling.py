"""The deformation space's ceiling for several handle counts, on the demo's validation split.

For each count (75, 150, 300, 600 by default) a space of the committed whole-heart template with that
handle set is built (cached like every space), its handles are fitted to each validation subject's true
surface (``truth.vtp``; 75 first, then the count, as ``heartkit.metrics.ceiling`` does), and the fitted
meshes are scored like predictions: whole-heart Dice and Hausdorff, LV volume and EF error over the two
validation series. No network is involved; the test split is neither made nor read.

    .venv/bin/python scripts/ceiling.py [--data runs/demo/data] [--counts 75 150 300 600] [--out ceiling.json]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv=None) -> int:
    from heartkit.demo.plan import DemoPlan
    from heartkit.demo.stages import make_cohorts
    from heartkit.io import atomic_write_json
    from heartkit.metrics.ceiling import space_ceiling
    from heartkit.space import load_or_build_space
    from heartkit.template.defaults import default_template

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("runs/demo/data"), help="the demo's cohorts folder")
    ap.add_argument("--counts", type=int, nargs="+", default=[75, 150, 300, 600], help="handle counts")
    ap.add_argument("--out", type=Path, default=None, help="write the table as JSON here")
    args = ap.parse_args(argv)
    plan = DemoPlan.default()
    plan = type(plan)(**{**plan.__dict__, "test_ct": 0, "test_mr": 0, "test_4d": 0, "test_roi": 0})
    cohorts = make_cohorts(plan, args.data)
    counts = sorted(set(args.counts) | {75})
    space = load_or_build_space(default_template("wh"), counts)
    cases = [c for s in ("val_ct", "val_mr") for c in sorted(cohorts[s].iterdir()) if (c / "truth.vtp").exists()]
    series = sorted(p for p in cohorts["val_4d"].iterdir() if (p / "phase_00").is_dir())
    schedules = [(75,)] + [(75, c) for c in counts if c != 75]
    res = space_ceiling(space, cases, series, schedules)
    print("| handles | WH Dice | WH HD (mm) | residual (mm) | LV volume error | LV EF error (pts) |")
    print("|---|---|---|---|---|---|")
    for k, r in res.items():
        print(f"| {k} | {r['dice_wh']:.3f} | {r['hd_wh']:.1f} | {r['residual_mm']:.2f} | "
              f"{100 * r['lv_volume_rel_error']:.1f}% | {r['ef_abs_error_pts']:.1f} |")
    if args.out:
        atomic_write_json(args.out, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
