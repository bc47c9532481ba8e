"""Build a simulation template (lv, lh) from the committed whole-heart template, by code (``templates/README.md``)."""

from __future__ import annotations

from ..io.output import add_output_flags
from ..io.atomic import check_output_file
from .templates import build_simulation_template, write_simulation_template


def configure(p):
    p.add_argument("kind", choices=("lv", "lh"), help="lv: LV blood pool, mitral and aortic caps; lh: LA + LV + aortic "
                   "root, four pulmonary-vein caps and the aortic outlet")
    p.add_argument("--out", required=True, help="the template .vtp to write (refused if it exists, unless --overwrite)")
    add_output_flags(p)


def run(args) -> int:

    out = check_output_file(args.out, ".vtp", args.overwrite, "--out")
    t = build_simulation_template(args.kind)
    write_simulation_template(out, t)
    print(f"{out}: {args.kind} simulation template, {t.n_vertices} vertices, {len(t.faces)} faces, hash {t.hash()}")
    return 0
