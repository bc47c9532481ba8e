"""Biharmonic-coordinates benchmark: heartkit's solver against libigl's, on the same tet mesh, in one run.

Tet mesh: the union surface of the kit's committed whole-heart template
``templates/wh_template.vtp`` tetrahedralised to about 20k vertices; a sphere when that
file is absent. 600 handles by farthest-point sampling on the surface, k = 2.
Checks that the solvers agree to 1e-6 in every entry, prints their times (wall
and CPU; best of ``--repeat`` rounds, each round runs every solver once), the
time to build the whole deformation space of ``wh_template.vtp`` (75 and 600
handles), and as its last line ``speedup: X`` (libigl time / heartkit time).
Solvers: libigl (the reference), heartkit (its own sparse Cholesky, the
default) and, when the ``cholespy`` package is installed, CHOLMOD through
cholespy (``solver="cholespy"``), so the two factorisations are compared on
the same mesh in the same run.

    .venv/bin/python benchmarks/biharmonic.py [--vertices 20000] [--handles 600] [--k 2] [--repeat 1] [--no-space]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
WH = ROOT / "templates" / "wh_template.vtp"


def surface():
    """(V, F, name): the union surface of wh_template (grid frame), or a sphere."""
    if WH.exists():
        from heartkit.space.union import union_surface
        from heartkit.template import read_template

        V, F = union_surface(read_template(WH))
        return V, F, "wh_template union surface"
    import pyvista as pv

    s = pv.Icosphere(radius=0.6, nsub=5)
    return np.asarray(s.points, np.float64), s.faces.reshape(-1, 4)[:, 1:].astype(np.int64), "sphere (wh_template.vtp not found)"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vertices", type=int, default=20000, help="target tet vertices (default 20000)")
    ap.add_argument("--handles", type=int, default=600)
    ap.add_argument("--k", type=int, default=2, choices=[2, 3])
    ap.add_argument("--repeat", type=int, default=1, help="rounds of timing; the best of each solver is kept")
    ap.add_argument("--no-space", action="store_true", help="skip timing the full wh_template space build")
    a = ap.parse_args(argv)

    from heartkit.space.biharmonic import biharmonic_coordinates
    from heartkit.space.handles import farthest_point_sampling
    from heartkit.space.tets import tetrahedralize

    if not a.no_space and WH.exists():
        from heartkit.space.build import build_space
        from heartkit.template import read_template

        t = read_template(WH)
        t0 = time.perf_counter()
        sp = build_space(t, (75, 600), k=a.k)
        dt = time.perf_counter() - t0
        tm = sp.meta["timings"]
        print(f"build_space(wh_template.vtp, 75 + 600 handles, k={a.k}): {dt:.2f} s "
              f"({t.n_vertices} template vertices, {len(sp.tet_vertices)} tet vertices; "
              + ", ".join(f"{k[:-2]} {v:.2f} s" for k, v in tm.items() if k != "total_s") + ")")
        for c, e in sp.meta["linear_precision"].items():
            print(f"  linear precision, {c} handles: {e:.2e} of the bounding-box diagonal")

    V, F, name = surface()
    TV, TT = tetrahedralize(V, F, target_vertices=a.vertices, name=name)
    H = farthest_point_sampling(V, F, a.handles)  # surface vertices come first in TV
    print(f"tet mesh: {name}: {len(TV)} vertices, {len(TT)} tets; {len(H)} handles, k = {a.k}")

    solvers = ["libigl", "heartkit"]
    try:
        import cholespy  # noqa: F401

        solvers.append("cholespy")
    except ImportError:
        print("cholespy not installed: its solver is skipped")
    wall = {n: [] for n in solvers}
    cpu = {n: [] for n in solvers}
    W = {}
    for r in range(max(1, a.repeat)):
        for n in solvers:
            t0, c0 = time.perf_counter(), time.process_time()
            W[n] = biharmonic_coordinates(TV, TT, H, k=a.k, solver=n)
            wall[n].append(time.perf_counter() - t0)
            cpu[n].append(time.process_time() - c0)
        print(f"round {r + 1}: " + ", ".join(f"{n} {wall[n][-1]:.2f} s (CPU {cpu[n][-1]:.2f} s)" for n in solvers),
              flush=True)
    tw = {n: min(v) for n, v in wall.items()}
    tc = {n: min(v) for n, v in cpu.items()}
    W_igl, W_hk = W["libigl"], W["heartkit"]
    diag = float(np.linalg.norm(np.ptp(TV, axis=0)))
    fail = False
    for n in solvers:
        print(f"{n:<9}biharmonic_coordinates: {tw[n]:.2f} s (CPU {tc[n]:.2f} s)")
    for n in solvers[1:]:
        diff = float(np.abs(W_igl - W[n]).max())
        lp = float(np.abs(W[n] @ TV[H] - TV).max() / diag)
        print(f"{n}: speedup over libigl {tw['libigl'] / tw[n]:.2f} (CPU-time ratio {tc['libigl'] / tc[n]:.2f}); "
              f"max |W_libigl - W_{n}| = {diff:.2e} (limit 1e-6), rows sum to 1 within "
              f"{np.abs(W[n].sum(1) - 1).max():.1e}, linear precision {lp:.1e} of the diagonal")
        fail |= diff > 1e-6
    if "cholespy" in W:
        print(f"max |W_heartkit - W_cholespy| = {np.abs(W_hk - W['cholespy']).max():.2e}; "
              f"cholespy takes {tw['cholespy'] / tw['heartkit']:.2f}x heartkit's wall time "
              f"({tc['cholespy'] / tc['heartkit']:.2f}x its CPU time)")
    if fail:
        print("FAIL: the solvers disagree", file=sys.stderr)
        return 1
    t_igl, t_hk = tw["libigl"], tw["heartkit"]
    print(f"speedup: {t_igl / t_hk:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
