"""Train the heart localiser that ``heartkit predict --roi auto`` runs first.

Example (the committed ``pretrained/localiser.pt``)::

    heartkit localiser --out pretrained/localiser.pt --n 240 --seed 900000 --max-steps 1500 --minutes 25 --workers 2 --overwrite
"""

from __future__ import annotations

from ..io.atomic import check_output_file
from ..io.output import add_output_flags
from .train import train_localiser


def configure(p) -> None:
    p.add_argument("--out", required=True, metavar="LOCALISER.pt", help="the localiser file to write")
    p.add_argument("--n", type=int, default=240, help="training phantoms (every tenth held out); default 240")
    p.add_argument("--seed", type=int, default=900000, help="first phantom seed; default 900000")
    p.add_argument("--minutes", type=float, default=8.0, help="training time after the data is made; default 8")
    p.add_argument("--max-steps", type=int, default=None, help="or stop after this many steps")
    p.add_argument("--workers", type=int, default=1, help="processes making phantoms; default 1")
    add_output_flags(p)


def run(args) -> int:

    out = check_output_file(args.out, ".pt", args.overwrite)
    meta = train_localiser(out, n=args.n, seed=args.seed, minutes=args.minutes, max_steps=args.max_steps,
                           workers=args.workers)
    t, h = meta["trained"], meta["trained"]["held_out"]
    print(f"localiser: {t['steps']} steps in {t['train_seconds']:.0f} s (data {t['data_seconds']:.0f} s) -> {out}")
    print(f"held out ({h['n']} phantoms): centre error {h['center_error_mm_mean']:.1f} mm mean, "
          f"{h['center_error_mm_max']:.1f} mm max, Dice {h['dice']:.3f}")
    return 0
