"""Choose the fit's weights on a wider validation cohort than the demo's.

The demo's validation split (8 CT, 4 MR, two 4-phase series) is small for a fold budget: the share of
self-intersecting faces of 12 meshes says little about the next 16. This script adds subjects drawn from the
validation splits' own seed blocks, past the demo's (the demo plan's ``val_ct``, ``val_mr`` and ``val_4d``
offsets; no training or test seed is near them), and 10-phase series like the test split's. The network runs
once per image; then the template is fitted to its class probabilities with each setting of the membrane
(``smooth``, the left atrium's multiplier) and of the LV's volume term, and each setting is scored: whole-heart
Dice against the label maps, self-intersecting faces, LV EF error and LV volume error against the phantom's
label volumes. No test subject is made or read.

    .venv/bin/python scripts/fit_on_val.py --checkpoint runs/demo/train/best.pt [--data runs/val_wide] \\
        [--settings 0.2:100:1 0.5:40:1 ...] [--out fit_on_val.json]

A setting ``MU:LA:NU`` is the membrane weight, the left atrium's multiplier of it, and the LV volume weight;
``MU:LA:NU:RA`` adds the right atrium's multiplier (default 1). ``--finer-handles N`` scores every setting a
second time with one more, finer handle set of N handles fitted last (a space of the same template with the
demo space's counts and N, built once and cached), to ask whether the fit, not the network, limits the numbers.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


#: subjects added past the demo's own validation subjects (their seeds follow the demo's in each block)
EXTRA = {"val_ct": 16, "val_mr": 16, "val_4d": 3}


def _cohorts(data: Path, fast: bool) -> dict[str, Path]:
    """The wider validation cohorts under ``data`` (made once): ``val_ct``, ``val_mr`` and ``val_4d``."""
    from heartkit.demo.plan import SPLITS, DemoPlan
    from heartkit.phantom.cohort import MANIFEST, write_cohort

    plan = DemoPlan.fast() if fast else DemoPlan.default()
    out = {}
    for name, n_extra in EXTRA.items():
        modality, offset, crop, is4d = SPLITS[name]
        n = 1 if fast else n_extra
        folder = data / name
        if not (folder / MANIFEST).exists():
            kw = dict(n=n, modality=modality, seed=plan.seed + offset + getattr(plan, name), crop=crop,
                      size=plan.size, variant="wh", workers=2, overwrite=True)
            kw.update(phases=2 if fast else 10) if is4d else kw.update(phase="random")
            write_cohort(folder, **kw)
        out[name] = folder
    return out


def _network_outputs(checkpoint: Path, space, cohorts: dict) -> dict:
    """The network's logits, cube and direct mesh for every validation image, run once."""
    from heartkit.prediction import Predictor
    from heartkit.prediction.series import check_series

    pred = Predictor.from_checkpoint(checkpoint, space=space, fit="probabilities")
    stash = []
    pred._fit_block = lambda logits, cube, start: (stash.append((logits.detach().cpu(), cube, start)) or
                                                   {"S": start, "V": start, "count": 0, "fitted": False, "residual": float("nan"),
                                                    "targets": {}, "volumes": {}, "volume_weight": 0.0})
    static = {}
    for split in ("val_ct", "val_mr"):
        static[split] = []
        for c in sorted(p for p in cohorts[split].iterdir() if (p / "image.nii.gz").exists()):
            stash.clear()
            pred.predict_file(c / "image.nii.gz")
            static[split].append((c, *stash[0]))
    series = []
    for s in sorted(p for p in cohorts["val_4d"].iterdir() if (p / "phase_00").is_dir()):
        stash.clear()
        check_series(s)
        pred.predict_series(s)
        series.append((s, list(stash)))
    return {"static": static, "series": series}


def _fit(space, logits, cube, start, mu: float, la: float, nu: float, ra: float = 1.0):
    """The fitted vertices of one setting (the prediction's own fit, its weights replaced), or None when the
    segmentation misses a structure."""
    from heartkit.prediction.segfit import fit_to_segmentation

    blk = fit_to_segmentation(space, logits, cube, "probabilities", start=start, volume_weight=nu,
                              smooth=mu, smooth_structures={"LA": la, "RA": ra})
    return blk["V"] if blk["fitted"] else None


def _score(space, outs: dict, mu: float, la: float, nu: float, ra: float = 1.0) -> dict:
    from heartkit.io import read_nifti
    from heartkit.metrics.evaluate import evaluate_case
    from heartkit.metrics.intersection import self_intersection_pct
    from heartkit.metrics.motion import ejection_fraction, mesh_volumes_ml, truth_volumes_ml
    from heartkit.metrics.surface import as_surface
    from heartkit.prediction.meshes import to_world_mesh

    T = space.template
    row = {"smooth": mu, "la": la, "ra": ra, "volume_weight": nu}
    si_all, si_by = [], []
    for split, cases in outs["static"].items():
        dice, si = [], []
        for c, logits, cube, start in cases:
            V = _fit(space, logits, cube, start, mu, la, nu, ra)
            m = to_world_mesh(start if V is None else V, T, cube)
            lab, aff = read_nifti(c / "label.nii.gz")
            dice.append(evaluate_case(m, lab, aff, metrics=["dice"])["dice"]["WH"])
            s = as_surface(m, "fit")
            by = self_intersection_pct(s.vertices, s.faces, s.face_region)
            si.append(by["WH"])
            si_by.append(by)
        row[f"dice_wh_{split[4:]}"] = float(np.mean(dice))
        row[f"self_intersect_pct_{split[4:]}"] = float(np.mean(si))
        si_all += si
    row["self_intersect_pct_static"] = float(np.mean(si_all))
    row["self_intersect_pct_static_by_structure"] = {k: float(np.mean([d[k] for d in si_by])) for k in si_by[0]}
    ef, rel, si4 = [], [], []
    for s, phases in outs["series"]:
        lv = []
        for logits, cube, start in phases:
            V = _fit(space, logits, cube, start, mu, la, nu, ra)
            m = to_world_mesh(start if V is None else V, T, cube)
            lv.append(mesh_volumes_ml(m, ("LV",))["LV"])
            sf = as_surface(m, "fit")
            si4.append(self_intersection_pct(sf.vertices, sf.faces, sf.face_region)["WH"])
        truth = truth_volumes_ml(s, structures=("LV",))[0]["LV"]
        ef.append(100.0 * abs(ejection_fraction(lv) - ejection_fraction(truth)))
        rel += [abs(a - b) / b for a, b in zip(lv, truth)]
    row.update(ef_abs_error_pts=float(np.mean(ef)), lv_volume_rel_error=float(np.mean(rel)),
               self_intersect_pct_series=float(np.mean(si4)),
               self_intersect_pct=float(np.mean(si_all + si4)))
    return row


def main(argv=None) -> int:
    from heartkit.demo.stages import demo_space
    from heartkit.io.atomic import atomic_write_json
    from heartkit.viz.report import md_table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", type=Path, required=True, help="a model with an 8-class head")
    ap.add_argument("--data", type=Path, default=Path("runs/val_wide"), help="where the wider cohorts are made")
    ap.add_argument("--space-run", type=Path, default=Path("runs/demo"), help="a run folder with the space")
    ap.add_argument("--settings", nargs="+", default=["0.2:100:0", "0.2:100:1", "0.5:40:1", "1:20:1"],
                    metavar="MU:LA:NU[:RA]", help="membrane weight : LA multiplier : LV volume weight "
                                                  "[: RA multiplier]")
    ap.add_argument("--finer-handles", type=int, default=None, metavar="N",
                    help="also score each setting with a finer last handle set of N handles (e.g. 2400)")
    ap.add_argument("--fast", action="store_true", help="one tiny subject per split (checks the script)")
    ap.add_argument("--out", type=Path, default=None, help="write the table as JSON here")
    args = ap.parse_args(argv)
    try:
        settings = [tuple(float(x) for x in s.split(":")) for s in args.settings]
        assert all(len(s) in (3, 4) for s in settings)
    except (ValueError, AssertionError):
        ap.error(f"--settings: expected MU:LA:NU or MU:LA:NU:RA, got {args.settings}")
    space, _ = demo_space(args.space_run)
    spaces = {"": space}
    if args.finer_handles is not None:
        if args.finer_handles <= max(space.counts):
            ap.error(f"--finer-handles: expected more handles than the space's {max(space.counts)}, "
                     f"got {args.finer_handles}")
        from heartkit.space import load_or_build_space

        spaces[f"@{args.finer_handles}"] = load_or_build_space(
            space.template, tuple(sorted(set(space.counts))) + (args.finer_handles,), k=space.k)
    cohorts = _cohorts(args.data, args.fast)
    outs = _network_outputs(args.checkpoint, space, cohorts)
    rows = {}
    for st in settings:
        for tag, sp in spaces.items():
            key = ":".join(f"{x:g}" for x in st) + tag
            rows[key] = r = _score(sp, outs, *st)
            r["handles"] = [int(c) for c in sorted(sp.counts)]
            print(f"{key} " + " ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                                                   for k, v in r.items()), flush=True)
    n = {k: len(v) for k, v in outs["static"].items()}
    print(f"{n['val_ct']} CT, {n['val_mr']} MR, {len(outs['series'])} series")
    print("\n".join(md_table(
        ["handles", "membrane", "LA x", "RA x", "LV volume weight", "WH Dice CT", "WH Dice MR", "self-intersections (static)",
         "self-intersections (series)", "LV EF error", "LV volume error"],
        [["/".join(map(str, r["handles"])), f"{r['smooth']:g}", f"{r['la']:g}", f"{r['ra']:g}", f"{r['volume_weight']:g}", f"{r['dice_wh_ct']:.3f}",
          f"{r['dice_wh_mr']:.3f}", f"{r['self_intersect_pct_static']:.3f}%", f"{r['self_intersect_pct_series']:.3f}%",
          f"{r['ef_abs_error_pts']:.1f} pts", f"{100 * r['lv_volume_rel_error']:.1f}%"] for r in rows.values()])))
    if args.out:
        atomic_write_json(args.out, {"checkpoint": str(args.checkpoint), "cohorts": {k: str(v) for k, v in cohorts.items()},
                                     "n_static": n, "n_series": len(outs["series"]), "settings": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
