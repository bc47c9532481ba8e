"""Compute handles and biharmonic coordinates (the deformation space) of a template.

Examples::

    heartkit space --template templates/wh_template.vtp --handles 75 600 --out wh_space.npz
    heartkit space --template wh_template.vtp --handles 75 600 --k 3 --solver libigl --out wh_k3.npz
    heartkit space --template wh_template.vtp --handles 75 600 --onto lv_template.vtp --out lv_space.npz

With ``--onto`` the output is the space of OTHER: its vertices, its rows of W
(interpolated from the template's tet mesh), the same handle sets (ids of the
template's vertices, whose positions are stored too). ``--space`` reuses a
space file instead of building one.
"""

from __future__ import annotations

import time

from ..errors import InputError
from ..io.atomic import check_output_file
from ..io.output import add_output_flags
from ..template.core import read_any_template, read_template
from .build import DEFAULT_COUNTS, DEFAULT_TET_VERTICES
from .build import build_space, swap_template
from .container import DeformationSpace


def configure(p) -> None:

    p.add_argument("--template", required=True, metavar="T.vtp", help="template (.vtp; heartkit's grid frame or the original's [0, 1] frame)")
    p.add_argument("--handles", type=int, nargs="+", default=list(DEFAULT_COUNTS), metavar="C",
                   help=f"handle counts, one W each (default {' '.join(map(str, DEFAULT_COUNTS))})")
    p.add_argument("--k", type=int, default=2, choices=[2, 3], help="Laplacian power: 2 biharmonic (default), 3 triharmonic (the original)")
    p.add_argument("--solver", default="heartkit", choices=["heartkit", "libigl"], help="linear solver (default heartkit)")
    p.add_argument("--max-volume", type=float, default=None, metavar="V",
                   help="TetGen max tet volume in grid units^3 (default: chosen for --tet-vertices)")
    p.add_argument("--tet-vertices", type=int, default=DEFAULT_TET_VERTICES, metavar="N",
                   help=f"target tet-mesh size when --max-volume is not given (default {DEFAULT_TET_VERTICES})")
    p.add_argument("--resolution", type=int, default=80, metavar="R",
                   help="union-surface voxels along the template's longest side (default 80)")
    p.add_argument("--union-vertices", type=int, default=5000, metavar="N", help="union-surface vertices (default 5000)")
    p.add_argument("--onto", metavar="OTHER.vtp", help="write the space of this other mesh (same frame) instead")
    p.add_argument("--space", metavar="SPACE.npz", help="with --onto: use this space of --template instead of building one")
    p.add_argument("--outside", default="clamp", choices=["clamp", "extrapolate"],
                   help="with --onto: weights of points outside the tet mesh (default clamp)")
    p.add_argument("--out", required=True, metavar="SPACE.npz", help="output deformation space (.npz)")
    add_output_flags(p)


def run(args) -> int:

    out = check_output_file(args.out, ".npz", args.overwrite)
    if args.space and not args.onto:
        raise InputError("--space: only used with --onto")
    t0 = time.perf_counter()
    template = read_template(args.template)
    if args.space:
        space = DeformationSpace.load(args.space, template=template)
        missing = sorted(set(args.handles) - set(space.counts))
        if missing:
            raise InputError(f"--handles: {args.space} has handle sets {space.counts}, not {missing}")
    else:
        space = build_space(
            template, args.handles, k=args.k, solver=args.solver, max_volume=args.max_volume,
            tet_vertices=args.tet_vertices, resolution=args.resolution, union_vertices=args.union_vertices,
        )
    if args.onto:
        other = read_any_template(args.onto)
        space = swap_template(space, other, outside=args.outside)
    space.meta["source"] = str(args.template)
    space.save(out)
    m = space.meta
    print(f"space of {space.template.name}: {space.template.n_vertices} vertices, handle sets {space.counts}, k={space.k}")
    print(f"  tet mesh: {len(space.tet_vertices)} vertices, {len(space.tets)} tets; solver {m.get('solver')}")
    for c, e in m.get("linear_precision", {}).items():
        print(f"  {c:>5} handles: linear precision error {e:.2e} of the bounding-box diagonal")
    if args.onto:
        print(f"  {m.get('outside_vertices', 0)} vertices outside the tet mesh ({args.outside})")
    print(f"wrote {out} in {time.perf_counter() - t0:.1f} s")
    return 0
