"""Inference on one volume: the mesh model and the localiser at batch 1 against two copies (single_forward).

PyTorch's CPU convolution runs a slow reference kernel for batch 1 below about 20k ``N C D H``
elements per layer (ATen ``ConvParams::use_mkldnn``), oneDNN for batch 2; ``heartkit.nn.single``
runs one image as two copies. This prints, on this machine, both timings of the default mesh model
(64^3, ``ModelConfig()``, committed template, synthetic W) and of the localiser's coarse pass
(resampling a 400 mm, 0.8 mm image onto 48^3 plus the network), and their ratio measured in the
same run. Two threads, median of ``--repeats`` runs after a warm-up.

    .venv/bin/python benchmarks/inference.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _median(f, repeats):
    f()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main(argv=None) -> int:
    from network import benchmark_space

    from heartkit.nn import HeartDeformNet, ModelConfig
    from heartkit.nn.single import single_forward
    from heartkit.roi import Localiser, coarse_cube, coarse_volume

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    torch.manual_seed(0)
    space, source = benchmark_space(counts=(75, 600))
    model = HeartDeformNet(ModelConfig(handle_counts=(75, 75, 600)), space, device="cpu").eval()
    x = torch.randn(1, 1, 64, 64, 64)
    from heartkit.roi import load_localiser

    root = Path(__file__).resolve().parents[1]
    loc = load_localiser(root / "pretrained" / "localiser.pt")[0] if (root / "pretrained" / "localiser.pt").is_file() \
        else Localiser().eval()
    img = np.random.default_rng(0).normal(size=(500, 500, 160)).astype(np.float32)
    A = np.diag([0.8, 0.8, 2.5, 1.0])
    print(f"template {source}; mesh model input 64^3, localiser 48^3 over a {500 * 0.8:.0f} mm field")
    print(f"{'':<34}{'batch 1 (s)':>12}{'2 copies (s)':>14}{'ratio':>8}")
    with torch.no_grad():
        a = _median(lambda: model(x, with_seg=False), args.repeats)
        b = _median(lambda: single_forward(model, x, with_seg=False), args.repeats)
        print(f"{'mesh model forward':<34}{a:>12.3f}{b:>14.3f}{a / b:>8.2f}")
        cube = coarse_cube(img.shape, A)
        r = _median(lambda: coarse_volume(img, A, cube), args.repeats)
        xc = torch.from_numpy(coarse_volume(img, A, cube))[None, None]
        a = _median(lambda: loc(xc), args.repeats)
        b = _median(lambda: single_forward(loc, xc), args.repeats)
        print(f"{'localiser forward':<34}{a:>12.3f}{b:>14.3f}{a / b:>8.2f}")
        print(f"{'coarse resampling (500x500x160)':<34}{r:>12.3f}")
    # the whole coarse pass as prediction runs it (normalise, resample, network on one thread, region)
    from heartkit.phantom import generate_subject
    from heartkit.roi import locate_heart

    s = generate_subject(8001, size=124, modality="ct", scanner=False, fov_mm=350)
    t = _median(lambda: locate_heart(loc, s.image, s.affine, "ct"), args.repeats)
    print(f"{'locate_heart, 124^3 phantom (350 mm)':<34}{t:>12.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
