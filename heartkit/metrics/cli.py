"""Compare predicted meshes with the ground truth: per-case CSV and a paper-style summary table.

``heartkit evaluate --pred PRED_DIR --truth TRUTH_DIR --out RESULTS`` finds the
truth cases (folders holding ``label.nii.gz``) and their predictions
(``PRED_DIR/<case>/mesh_block<b>.vtp``, ``mesh_S_block<b>.vtp``; by default the last block written), and writes
``RESULTS/per_case.csv``, ``RESULTS/summary.md`` and ``RESULTS/summary.json``
atomically (all three or none).

When truth cases are 4D series (folders holding ``phase_XX/`` case folders), every
phase is evaluated as a case as above, and the motion metrics of
:mod:`heartkit.metrics.motion` are added to the same folder, in the same
all-or-nothing step: ``motion_volumes.csv`` (per phase, predicted and truth volumes
of every structure, mL), ``motion_summary.json`` (LV/RV ejection fraction errors in
percentage points, LV volume relative error, per series and summarised) and one
``motion_<series>_<mesh>_block<b>.png`` volume-curve figure per series.
"""

from __future__ import annotations

import argparse

from ..io.output import add_output_flags, refuse_existing
from .case_files import Layout
from .evaluate import evaluate_dirs, summary_table, write_results
from .motion import evaluate_series_dirs


def configure(parser: argparse.ArgumentParser) -> None:
    d = Layout()
    parser.add_argument("--pred", required=True, help="folder of per-case prediction folders")
    parser.add_argument("--truth", required=True, help="folder of per-case truth folders (label map, truth.vtp)")
    parser.add_argument("--out", required=True, help="results folder to create")
    parser.add_argument("--blocks", type=int, nargs="+", default=[-1],
                        help="blocks to evaluate (default: -1, the last one written: the fitted mesh when predict "
                             "fitted one, else the network's block 3; 3 is always the network's direct path)")
    parser.add_argument("--kinds", nargs="+", choices=["S", "V"], default=["S", "V"], help="mesh kinds (default: S V)")
    parser.add_argument("--priority", default="volume", choices=["volume", "original"],
                        help="overlap rule when rasterising meshes: smaller structure wins (volume) or the original code's order")
    parser.add_argument("--cwo-form", default="normal", choices=["normal", "centroid"], help="cap-wall orthogonality definition")
    parser.add_argument("--pred-mesh", default=d.pred_mesh, help=f"V mesh file name pattern (default: {d.pred_mesh})")
    parser.add_argument("--pred-mesh-s", default=d.pred_mesh_s, help=f"S mesh file name pattern (default: {d.pred_mesh_s})")
    parser.add_argument("--truth-labels", default=d.truth_labels, help=f"truth label file name (default: {d.truth_labels})")
    parser.add_argument("--truth-mesh", default=d.truth_mesh, help=f"truth surface file name (default: {d.truth_mesh})")
    parser.add_argument("--motion-truth", default="labels", choices=["labels", "mesh"],
                        help="4D series: truth volumes from the phantom's label voxel counts (subject.json "
                             "volumes_ml_by_phase; default) or the truth.vtp enclosed volumes")
    add_output_flags(parser)


def run(args) -> int:
    refuse_existing(args.out, args.overwrite)
    layout = Layout(args.pred_mesh, args.pred_mesh_s, args.truth_labels, args.truth_mesh)
    rows = evaluate_dirs(args.pred, args.truth, blocks=args.blocks, kinds=args.kinds, layout=layout,
                         priority=args.priority, cwo_form=args.cwo_form)
    motion = evaluate_series_dirs(args.pred, args.truth, blocks=args.blocks, kinds=args.kinds, layout=layout,
                                  truth=args.motion_truth, require=False)  # [] for a static cohort
    out = write_results(rows, args.out, overwrite=args.overwrite, motion=motion)
    print(summary_table(rows))
    print(f"wrote {out / 'per_case.csv'}, {out / 'summary.md'}, {out / 'summary.json'} ({len(rows)} rows)")
    if motion:
        for r in motion:
            print(f"{r['series']} ({r['mesh']} mesh, block {r['block']}, {len(r['phases'])} phases): "
                  + ", ".join(f"{s} EF {100 * r['ef'][s]['pred']:.1f}% vs {100 * r['ef'][s]['truth']:.1f}% "
                              f"(error {r['ef'][s]['abs_error_pts']:.2f} points)" for s in ("LV", "RV"))
                  + f", LV volume error {100 * r['lv_volume_rel_error']:.2f}%")
        print(f"wrote {out / 'motion_volumes.csv'}, {out / 'motion_summary.json'} and {len(motion)} volume-curve figure(s)")
    return 0
