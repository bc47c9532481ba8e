"""Predict a 4D series onto a simulation template and write a deforming-domain CFD mesh (svMultiPhysics layout).

Writes ``OUT/mesh-complete/`` (tets and boundary faces with GlobalNodeID / ModelFaceID), the
wall motion (``OUT/motion/frame_NNN.vtp``, ``OUT/motion.pvd``, ``OUT/motion/<face>_displacement.dat``),
``volumes.csv``, ``volume_curve.png`` and ``quality.json``; see ``docs/cfd.md``.
"""

from __future__ import annotations

from ..io.output import add_output_flags, refuse_existing
from ..errors import InputError
from .pipeline import cfd_mesh


def configure(p):
    p.add_argument("series", help="a 4D series: a folder of phase_*/image.nii.gz, or a 4D NIfTI (at least 3 phases)")
    p.add_argument("--checkpoint", required=True, help="model or training checkpoint (.pt)")
    p.add_argument("--template", default="lv", help="lv, lh (templates/<kind>_sim.vtp) or a simulation template .vtp "
                   "in the model's grid frame (default lv)")
    p.add_argument("--frames", type=int, default=50, help="frames over one cycle (default 50)")
    p.add_argument("--out", required=True, help="output folder (refused if it exists, unless --overwrite)")
    p.add_argument("--period", type=float, default=None, help="cycle length in s (default: the 4D NIfTI's time step x "
                   "frames, else 1.0)")
    p.add_argument("--edge-mm", type=float, default=3.0, help="target tet edge in mm: TetGen's maximum volume is "
                   "edge^3 / (6 sqrt 2) (default 3.0)")
    add_output_flags(p)


def run(args) -> int:

    out = refuse_existing(args.out, args.overwrite)
    if args.frames < 2:
        raise InputError(f"--frames: need at least 2, got {args.frames}")
    if args.period is not None and not args.period > 0:
        raise InputError(f"--period: must be > 0 s, got {args.period}")
    if not args.edge_mm > 0:
        raise InputError(f"--edge-mm: must be > 0, got {args.edge_mm}")
    res = cfd_mesh(args.series, checkpoint=args.checkpoint, template=args.template, frames=args.frames,
                   period=args.period, edge_mm=args.edge_mm)
    res.write(out, overwrite=args.overwrite)
    q = res.quality
    si = q["self_intersections"]
    print(f"{res.name}: {q['phases']} phases -> {q['frames']} frames over {q['period_s']:g} s; {q['tets']} tets "
          f"(min dihedral {q['min_dihedral_deg']:.1f} deg); self-intersections {sum(si['before'])} -> {sum(si['after'])} "
          f"({sum(si['faces_touched'])} faces smoothed); {res.cavity} {res.volumes_ml.min():.1f}-{res.volumes_ml.max():.1f} mL "
          f"-> {out}")
    return 0
