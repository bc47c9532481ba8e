"""``heartkit study``: the paper's comparisons and ablations on a laptop, one command, resumable."""

from __future__ import annotations

from pathlib import Path

from .._log import fast_mode
from .arms import ARMS
from .plan import StudyPlan
from .run import run_study


def configure(p):
    p.add_argument("--out", default="runs/study", help="run folder (a killed study resumes there)")
    p.add_argument("--minutes-per-arm", type=float, default=None,
                   help=f"training budget of every arm (default {StudyPlan.minutes_per_arm:g}; 14 arms)")
    p.add_argument("--only", nargs="+", default=None, metavar="ARM",
                   help="run these arms only (ours is always run); known: " + ", ".join(a.name for a in ARMS))
    p.add_argument("--fast", action="store_true", help="tiny smoke-test plan (also HEARTKIT_FAST=1)")
    p.add_argument("--fresh", action="store_true", help="remove --out first")


def run(args) -> int:
    changes = {} if args.minutes_per_arm is None else {"minutes_per_arm": float(args.minutes_per_arm)}
    plan = StudyPlan.fast(**changes) if (args.fast or fast_mode()) else StudyPlan.default(**changes)
    m = run_study(args.out, plan, only=args.only, fresh=args.fresh)
    for name, a in m.get("arms", {}).items():
        ct, mr = a.get("ct", {}).get("dice_s", {}).get("WH"), a.get("mr", {}).get("dice_s", {}).get("WH")
        fmt = lambda v: "-" if v is None else f"{100 * v:.1f}"  # noqa: E731
        print(f"{name:22s} WH Dice CT {fmt(ct)}  MR {fmt(mr)}")
    print(f"report: {Path(args.out) / 'report.md'}")
    return 0
