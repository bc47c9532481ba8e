"""Benchmark: a 10-phase 64^3 phantom series to an LV simulation mesh with 50 frames (target <= 60 s on 2 cores).

Writes a fresh phantom series, then times ``heartkit.cfd.cfd_mesh`` + ``write`` with the committed
model (its deformation space built into an empty cache first, as on a fresh clone, and counted).
Last line: ``cfd seconds: X``.

    .venv/bin/python benchmarks/cfd.py
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    os.environ.setdefault("HEARTKIT_NO_PROGRESS", "1")
    tmp = Path(tempfile.mkdtemp(prefix="heartkit-bench-cfd-"))
    os.environ["HEARTKIT_CACHE"] = str(tmp / "cache")
    sys.path.insert(0, str(ROOT))
    from heartkit.phantom.cohort import write_series

    write_series(tmp / "series", seed=4242, phases=10, size=64)
    from heartkit.cfd import cfd_mesh

    t0 = time.perf_counter()
    res = cfd_mesh(tmp / "series", checkpoint=ROOT / "pretrained" / "model.pt", template="lv", frames=50)
    res.write(tmp / "out")
    secs = time.perf_counter() - t0
    q = res.quality
    print(f"{q['phases']} phases, {q['frames']} frames, {q['tets']} tets, min dihedral {q['min_dihedral_deg']:.2f} deg, "
          f"LV {res.volumes_ml.min():.1f}-{res.volumes_ml.max():.1f} mL (out: {tmp / 'out'})")
    print(f"cfd seconds: {secs:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
