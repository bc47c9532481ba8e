"""The whole job on a CPU: synthetic cohorts -> template and space -> training -> prediction -> evaluation -> report."""

from __future__ import annotations

from pathlib import Path

from .._log import fast_mode
from ..errors import InputError
from ..io.output import add_output_flags, refuse_existing
from .plan import DemoPlan
from .run import run_demo


def configure(p):
    p.add_argument("--out", default="runs/demo", help="output folder (an existing one is refused unless --resume: "
                   "reuse the stages done there, or --overwrite: start over)")
    p.add_argument("--fast", action="store_true", help="tiny smoke-test plan (also HEARTKIT_FAST=1)")
    add_output_flags(p, resume="continue the demo in --out: the stages already done there are reused", fresh_alias=True)
    p.add_argument("--train-minutes", type=float, default=None, help="wall-clock budget of the training stage")
    p.add_argument("--seg-weight", type=float, default=None,
                   help=f"weight of the segmentation head's loss against the mesh losses (default "
                        f"{DemoPlan.seg_weight:g}, chosen on validation; pretrained/ was trained with 100)")
    p.add_argument("--mesh-every", type=int, default=None,
                   help=f"run the mesh blocks every N-th training step, the head alone in the steps between (default "
                        f"{DemoPlan.mesh_every}, chosen on validation; pretrained/ was trained with 1)")
    p.add_argument("--export", default=None, help="also copy the trained model, config, log and metrics to this folder (e.g. pretrained/)")


def run(args) -> int:
    refuse_existing(args.out, args.overwrite, args.resume, allow_empty=True)
    plan = DemoPlan.fast() if (args.fast or fast_mode()) else DemoPlan.default()
    if args.train_minutes is not None:
        if not args.train_minutes > 0:
            raise InputError(f"--train-minutes: must be positive, got {args.train_minutes}")
        plan.train_minutes = float(args.train_minutes)
    if args.seg_weight is not None:
        if not args.seg_weight > 0:
            raise InputError(f"--seg-weight: must be positive, got {args.seg_weight}")
        plan.seg_weight = float(args.seg_weight)
    if args.mesh_every is not None:
        if not args.mesh_every > 0:
            raise InputError(f"--mesh-every: must be positive, got {args.mesh_every}")
        plan.mesh_every = int(args.mesh_every)
    m = run_demo(args.out, plan, fresh=args.overwrite, export=args.export)
    for key in ("ct", "mr"):
        if key in m:
            print(f"{key.upper()}: whole-heart Dice of S {m[key]['dice_s']['WH']:.4f}, of V {m[key]['dice_v']['WH']:.4f}")
    print(f"self-intersecting faces {m['self_intersection_pct']}%; training {m['train_seconds']:.0f} s; "
          f"demo {m['demo_seconds']:.0f} s; inference {m['inference_seconds_per_volume']:.3f} s/volume")
    print(f"report: {Path(args.out) / 'report.md'}")
    return 0
