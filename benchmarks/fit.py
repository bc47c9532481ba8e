"""Handle-fit benchmark: seconds per 64^3 volume of ``fit_handles`` (75 then 600 handles), against a reference.

On the committed cohort (``data_synthetic/ct`` and ``/mr``), for each case: the targets are made from the
label map (``label_targets``), then the default space's handles are fitted to them from the template at
rest, as ``heartkit predict --fit labels`` does from the network's mesh (which starts closer, so this is the
slower case). The one-off factorisation of each handle set is timed apart. Timings are the median over the
cases, and each is also given as a ratio to a reference measured in the same run (a 1500 x 1500 float64
matrix product), so runs on other machines compare. The last lines print the whole-heart Dice of the fitted
meshes (the fit's accuracy at that speed) and ``fit seconds: X``.

    .venv/bin/python benchmarks/fit.py [--rounds 6] [--cases 8]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    from heartkit.frames import Cube
    from heartkit.io import read_nifti
    from heartkit.metrics.evaluate import evaluate_case
    from heartkit.space import default_space
    from heartkit.space.fit import _factor, fit_handles
    from heartkit.space.targets import label_targets

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=6, help="ICP rounds per handle set (default 6, as predict)")
    ap.add_argument("--cases", type=int, default=8, help="cases of data_synthetic/ct and /mr to time (default 8)")
    args = ap.parse_args(argv)

    A = np.random.default_rng(0).normal(size=(1500, 1500))

    def reference() -> float:
        t = time.perf_counter()
        A @ A
        return time.perf_counter() - t

    space = default_space("wh")
    t = time.perf_counter()
    for c in space.counts:
        _factor(space, c, 0.02, 0.05)
    t_factor = time.perf_counter() - t
    cases = [c for sub in ("ct", "mr") for c in sorted((ROOT / "data_synthetic" / sub).glob("case_*"))][: args.cases]
    t_targets, t_fit, refs, dice = [], [], [], []
    for case in cases:
        lab, aff = read_nifti(case / "label.nii.gz")
        cube = Cube.for_image(lab.shape, aff, 64)
        refs.append(reference())
        t = time.perf_counter()
        tg = label_targets(lab, aff, cube)
        t_targets.append(time.perf_counter() - t)
        r = fit_handles(space, tg, rounds=args.rounds)
        t_fit.append(r.seconds)
        m = space.template.moved(r.vertices, cube).to_polydata("world")
        dice.append(evaluate_case(m, lab, aff, metrics=["dice"])["dice"]["WH"])
    ref = float(np.median(refs))
    print(f"cases: {len(cases)}; space: {space.template.n_vertices} vertices, handle sets {space.counts}; rounds {args.rounds}")
    print(f"reference (1500^2 float64 matmul): {ref:.3f} s")
    print(f"factorisation, once per space:     {t_factor:.2f} s  ({t_factor / ref:.1f} x reference)")
    print(f"targets from the label map:        {np.median(t_targets):.2f} s  ({np.median(t_targets) / ref:.1f} x reference)")
    print(f"fit 75 + 600 handles:              {np.median(t_fit):.2f} s  ({np.median(t_fit) / ref:.1f} x reference)")
    print(f"whole-heart Dice of the fitted meshes: mean {np.mean(dice):.3f}, min {np.min(dice):.3f}")
    print(f"fit seconds: {np.median(t_fit) + np.median(t_targets):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
