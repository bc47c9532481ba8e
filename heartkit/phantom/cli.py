"""Generate a synthetic whole-heart cohort: images, labels, ground-truth meshes and caps.

Example::

    heartkit phantom --out data/ct --n 8 --size 64 --modality ct --seed 0
    heartkit phantom --out data/ct4d --n 1 --phases 10 --seed 200
    heartkit phantom --out data/cycle --n 8 --phase random --seed 400
    heartkit phantom --out data/cropped --n 3 --crop --seed 300
"""

from __future__ import annotations

import argparse

from ..io.layout import MANIFEST
from ..io.output import add_output_flags
from ..errors import InputError
from .cohort import write_cohort


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="cohort folder to create (an existing, non-empty one is refused unless --overwrite)")
    parser.add_argument("--n", type=int, default=1, help="number of subjects (seeds SEED .. SEED+N-1); default 1")
    parser.add_argument("--size", type=int, default=64, help="voxels per axis of the render grid (32-256) over each subject's field of view (170-240 mm); default 64")
    parser.add_argument("--modality", default="ct", help="ct (HU, stored int16) or mr (a.u., float32); default ct")
    parser.add_argument("--seed", type=int, default=0, help="first subject seed; default 0")
    parser.add_argument("--phases", type=int, default=None, help="write a 4D series of T phases per subject (T >= 2)")
    parser.add_argument("--phase", default=None,
                        help="cardiac phase of every subject in [0, 1) (0 = end-diastole, the default), or 'random': "
                             "each subject at its own phase, so the cohort covers the whole cycle")
    parser.add_argument("--crop", nargs="?", const=True, default=False, metavar="SIDE",
                        help="cut a random top or bottom slab off each image (or --crop top / --crop bottom); the ground truth stays whole")
    parser.add_argument("--variant", default="wh", help="wh (pulmonary veins and venae cavae in LA / RA) or mmwhs; default wh")
    parser.add_argument("--spacing", type=float, default=None, help="isotropic RAS voxel spacing in mm (replaces each subject's field of view, slice spacing and axis codes)")
    parser.add_argument("--fov-mm", type=float, default=None, metavar="F",
                        help="every subject's field of view in mm (100-400; default: each subject's own draw, 190-250); "
                             "wide fields are centred on the body, with the heart off-centre as in a chest scan")
    parser.add_argument("--workers", type=int, default=1, help="processes generating subjects in parallel (same files); default 1")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_output_flags(parser)


def run(args) -> int:
    import json

    phase = args.phase
    if phase is not None and phase != "random":
        try:
            phase = float(phase)
        except ValueError:
            raise InputError(f"--phase: expected a number in [0, 1) or 'random', got {args.phase!r}") from None
    out = write_cohort(args.out, n=args.n, size=args.size, modality=args.modality, seed=args.seed,
                       phases=args.phases, crop=args.crop, variant=args.variant, spacing=args.spacing,
                       show_progress=not args.no_progress, phase=phase, workers=args.workers,
                       fov_mm=args.fov_mm, overwrite=args.overwrite)
    man = json.loads((out / MANIFEST).read_text())
    print(f"wrote {man['n']} subject(s) to {out} ({man['modality']}, {man['size']}^3, variant {man['variant']})")
    for s in man["subjects"][:20]:
        v = s.get("volumes_ml") or s["volumes_ml_by_phase"][0]
        print(f"  {s['folder']}  seed {s['seed']:>5}  " + "  ".join(f"{k} {x:6.1f}" for k, x in v.items()) + " mL")
    return 0
