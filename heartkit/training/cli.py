"""Train the mesh-deformation network from a YAML config (see heartkit/training/default.yaml).

Examples::

    heartkit train --config my.yaml --out runs/r1
    heartkit train --config my.yaml --out runs/r1 --resume          # after an interruption
    heartkit train --config my.yaml --out runs/r1 --overwrite       # replace the run in runs/r1
    heartkit train --config real.yaml --out runs/ft --init pretrained/model.pt   # fine-tune a trained model
    heartkit train --config my.yaml --out runs/r1 --set train.epochs=5 --set data.size=32
    heartkit train --config my.yaml --out runs/r1 --nproc 2          # 2 processes (torchrun, DDP)
    heartkit train --print-default > my.yaml                         # every setting, documented
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from ..io.output import add_output_flags
from ..errors import HeartkitError
from ..errors import InputError
from .config import load_config
from .ddp import launch
from .trainer import train


def configure(p: argparse.ArgumentParser) -> None:
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = __doc__.split("\n", 1)[1]
    p.add_argument("--config", metavar="CONFIG.yaml", help="training config (merged onto the packaged defaults)")
    p.add_argument("--out", metavar="RUN", help="run folder (checkpoints, log.csv, loss_curve.png, config.yaml)")
    add_output_flags(p, resume="continue the run in --out from its last checkpoint")
    p.add_argument("--init", metavar="CKPT", default=None,
                   help="fine-tune: start from this checkpoint's model weights (best.pt, last.pt or model.pt); "
                        "optimiser, schedule and step count start fresh (= train.init)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one config value, e.g. train.epochs=5 (repeatable; values are YAML)")
    p.add_argument("--nproc", type=int, default=None, metavar="N",
                   help="train in N processes with DistributedDataParallel (starts torchrun)")
    p.add_argument("--print-default", action="store_true", help="print the default config (YAML) and exit")


def run(args) -> int:

    if args.print_default:
        from importlib import resources

        sys.stdout.write(resources.files("heartkit.training").joinpath("default.yaml").read_text())
        return 0
    if not args.out:
        raise InputError("--out: the run folder is required")
    init = getattr(args, "init", None)
    if init and args.resume:
        raise InputError(f"--init: {init} cannot be combined with --resume (--resume continues the run in --out "
                         "from its own last.pt; --init starts a new run from another model's weights)")
    if args.overwrite and args.resume:
        raise InputError("--overwrite: cannot be combined with --resume (replace the run in --out, or continue it)")
    # an existing run in --out is refused by train() unless --resume; --overwrite removes it first, here,
    # before any process starts (it is not passed on to --nproc's processes)
    if args.overwrite and Path(args.out).exists():
        shutil.rmtree(args.out)
    if args.nproc and args.nproc > 1:

        argv = ["--out", args.out] + (["--config", args.config] if args.config else [])
        argv += ["--resume"] if args.resume else []
        argv += ["--init", init] if init else []
        for o in args.overrides:
            argv += ["--set", o]
        return launch(args.nproc, argv)

    cfg = load_config(args.config, args.overrides)
    summary = train(cfg, args.out, resume=args.resume, init=init)
    import os

    if int(os.environ.get("RANK", "0")) == 0:
        keep = ("run", "epochs", "steps", "monitor", "best_value", "best_epoch", "stopped_early", "seconds",
                "step_seconds_mean", "checkpoint", "device", "world_size", "ranks_in_sync", "init", "init_val")
        print(json.dumps({k: summary[k] for k in keep}, indent=2, default=str))
    return 0


def main(argv=None) -> int:
    """``python -m heartkit.training.cli ...``: the train subcommand alone (what ``--nproc`` starts under torchrun)."""
    import logging

    p = argparse.ArgumentParser(prog="heartkit train", description=__doc__.strip().splitlines()[0])
    configure(p)
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        return run(args)
    except HeartkitError as e:
        print(f"heartkit train: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
