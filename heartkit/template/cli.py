"""Build a whole-heart template mesh (.vtp, grid frame) from a label volume.

Examples::

    heartkit template --labels runs/ref/label.nii.gz --out my_template.vtp --variant wh
    heartkit template --reference wh --out templates/wh_template.vtp

    heartkit template --labels seg.nii.gz --caps caps.yaml --out my_template.vtp
    heartkit template --labels seg.nii.gz --caps auto --out my_template.vtp

``--caps`` takes a caps file (centres in world mm, RAS, as picked in 3D
Slicer or ParaView; or ``frame: original01`` / ``frame: grid``; see
:func:`heartkit.template.caps.read_cap_centers`) or ``auto``. Without
``--caps``, cap centres are read from a ``subject.json`` next to the label
file (a phantom subject folder) when there is one. ``--reference`` builds from
the phantom's reference subject (its labels and caps) directly.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from ..errors import FileFormatError, InputError
from ..io.atomic import check_output_file
from ..io.layout import SUBJECT
from ..io.output import add_output_flags
from ..io import read_nifti
from ..phantom import reference_subject
from .build import DEFAULT_SMOOTH_ITERATIONS, DEFAULT_TARGET_VERTICES
from .build import build_template, structure_summary
from .caps import cap_report
from .caps import read_cap_centers
from .core import write_template


def configure(p) -> None:

    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--labels", metavar="LABEL.nii.gz",
                     help="label volume: heartkit labels 1..7 or raw MMWHS values (205, 420, 421, 500, 550, 600, 820, 850)")
    src.add_argument("--reference", choices=["wh", "mmwhs"],
                     help="build from the phantom's reference subject of this variant (labels and caps); sets --variant")
    p.add_argument("--size", type=int, default=64, help="voxels per axis of the --reference subject (default 64)")
    p.add_argument("--out", required=True, metavar="TEMPLATE.vtp", help="output template (.vtp, grid frame)")
    p.add_argument("--target-vertices", type=int, default=DEFAULT_TARGET_VERTICES, metavar="N",
                   help=f"vertices per structure (default {DEFAULT_TARGET_VERTICES}; the original used 3260)")
    p.add_argument("--smooth-iterations", type=int, default=DEFAULT_SMOOTH_ITERATIONS, metavar="N",
                   help=f"windowed-sinc smoothing iterations (default {DEFAULT_SMOOTH_ITERATIONS})")
    p.add_argument("--variant", choices=["wh", "mmwhs"], default="wh", help="template variant (default wh)")
    p.add_argument("--caps", metavar="CAPS.yaml|auto",
                   help="cap centres: a caps file naming its frame (world mm, the default; original01; grid; the "
                        "original's vessel_centers.yaml is read as original01), or 'auto' (found where a vessel label "
                        "ends in a flat cut); default: the caps of a subject.json next to the labels, if any")
    p.add_argument("--no-caps", action="store_true", help="build without caps even if subject.json has them")
    p.add_argument("--structures", type=int, nargs="+", metavar="L",
                   help="structure labels to build (default all of 1..7)")
    p.add_argument("--name", help="template name (default <variant>_template)")
    add_output_flags(p)


def _subject_caps(labels: Path):
    sj = labels.parent / SUBJECT
    if not sj.exists():
        return None, None
    try:
        caps = json.loads(sj.read_text()).get("caps")
    except (OSError, ValueError, AttributeError) as e:
        raise FileFormatError(f"{sj}: not a readable subject.json ({e})") from None
    if caps is not None and not isinstance(caps, list):
        raise FileFormatError(f"{sj}: 'caps' should be a list of cap dicts")
    return caps, sj


def run(args) -> int:

    out = check_output_file(args.out, ".vtp", args.overwrite)
    caps, source = None, None
    if args.caps and args.no_caps:
        raise InputError("--caps: cannot be combined with --no-caps")
    variant = args.variant
    if args.reference:

        variant = args.reference
        subj = reference_subject(variant=variant, size=args.size)
        labels, affine = subj.labels, subj.affine
        if not args.no_caps and not args.caps:
            caps, source = list(subj.caps), f"reference_subject(variant={variant!r}, size={args.size})"
    else:
        labels_path = Path(args.labels)
        if not args.caps and not args.no_caps:
            caps, source = _subject_caps(labels_path)
        labels, affine = read_nifti(labels_path)
    if args.caps == "auto":
        caps, source = "auto", "auto: flat vessel ends of the labels"
    elif args.caps:

        caps = read_cap_centers(args.caps)  # read first: a bad file fails before the surfaces are built
        source = f"{args.caps}, frame {caps[0]['frame'] if caps else 'none'}"
    t0 = time.perf_counter()
    t = build_template(labels, affine, target_vertices=args.target_vertices,
                       smooth_iterations=args.smooth_iterations, caps=caps or None,
                       variant=variant, name=args.name, structures=args.structures)
    dt = time.perf_counter() - t0
    write_template(out, t)
    print(f"template {t.name}: {t.n_vertices} vertices, {len(t.faces)} faces, built in {dt:.1f} s -> {out}")
    print(f"cube: centre {[round(c, 2) for c in t.cube.center]} mm, extent {t.cube.extent:.1f} mm, size {t.cube.size}")
    print(f"{'label':>5} {'name':<4} {'verts':>6} {'faces':>6} {'genus':>5} {'closed':>6} {'manifold':>8} {'outward':>7} {'vol mL':>8}")
    for s in structure_summary(t):
        print(f"{s['label']:>5} {s['name']:<4} {s['vertices']:>6} {s['faces']:>6} {s['genus']:>5g} "
              f"{str(s['closed']):>6} {str(s['manifold']):>8} {str(s['outward']):>7} {s['volume_ml']:>8.1f}")
    caps_rep = cap_report(t)
    if caps_rep:
        print(f"caps (from {source}):")
        print(f"{'id':>3} {'name':<10} {'region':>6} {'faces':>5} {'wall':>5} {'planarity mm':>12}")
        for c in caps_rep:
            print(f"{c['id']:>3} {c['name']:<10} {c['region']:>6} {c['faces']:>5} {c['wall_faces']:>5} {c['planarity']:>12.3f}")
    else:
        print("caps: none")
    print(f"hash: {t.hash()}")
    return 0
